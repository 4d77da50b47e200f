"""Shared fixtures: the `vibrosync` binary of the same workspace (built by `cargo build
--release` or `cargo test --release`; VIBROSYNC_CLI overrides it) and small sweeps."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]

# A small version of the built-in paper-regions sweep: the same base, overrides and compare,
# 5 x 4 points (both theory and simulation, 25 s each).
SMALL_SWEEP = """
name = "small-regions"
base = "paper-fig9"
compute = "both"

[overrides]
duration = 25.0
"rotor[1].initial_angle" = 0.3
schedule = [
    { t = 0.0, motor = "motor1", action = "on" },
    { t = 0.0, motor = "motor2", action = "on" },
]

[[axis]]
path = "r_psi"
from = 0.4
to = 1.6
count = 5

[[axis]]
path = "eta"
from = 0.6
to = 1.0
count = 4
"""


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("VIBROSYNC_CLI") or str(REPO / "target" / "release" / "vibrosync")
    if not os.path.exists(exe):
        pytest.fail(f"the vibrosync binary is needed: {exe} (cargo build --release)")

    def run(*args, check=True):
        p = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"vibrosync {' '.join(map(str, args))}: {p.stderr}")
        return p

    return run


@pytest.fixture()
def sigint():
    """Ctrl-C raises KeyboardInterrupt, also where the test runner was started with SIGINT
    ignored (a shell's background job)."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


@pytest.fixture()
def small_sweep(tmp_path):
    p = tmp_path / "small-regions.toml"
    p.write_text(SMALL_SWEEP)
    return p


def load_json(path):
    with open(path) as f:
        return json.load(f)
