"""The documented example runs and says what the theory says: 2alpha = 180 deg below
r_psi = 1, 0 deg above it, the simulation within 1 deg of the theory."""

import pathlib
import subprocess
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "phase_vs_r_psi.py"


def test_phase_vs_r_psi_example(tmp_path):
    out = tmp_path / "phase.png"
    p = subprocess.run(
        [sys.executable, str(EXAMPLE), str(out), "--count", "5"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert out.stat().st_size > 10_000
    rows = [l.split() for l in p.stdout.splitlines()[1:6]]
    for r_psi, theory, sim in ((float(a), float(b), float(c)) for a, b, c in rows):
        assert abs(theory - (180.0 if r_psi < 1 else 0.0)) < 0.5, (r_psi, theory)
        assert abs(sim - theory) < 1.0, (r_psi, theory, sim)
