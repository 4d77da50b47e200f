"""The stable phase difference 2alpha of the paper's rig against r_psi, from the averaged theory
and from the time-domain simulation, both motors on (Chen et al. 2016, Figs. 3 and 9).

    python examples/phase_vs_r_psi.py [OUT.png] [--count N]

r_psi = l0 / l_psi places the two rotors on the common axis (eq. 14). Below r_psi = 1 the
theory's stable state is 2alpha = 180 deg (Region II, spatial cone motion), above it 0 deg
(Region I, circle motion). Each point is one 40 s run of the built-in scenario paper-fig9 with
r_psi changed; the simulated 2alpha is the mean over the steady window of the interval with
both motors on (3-30 s). Writes the picture (default phase_vs_r_psi.png) and prints a table.
"""

import argparse

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vibrosync  # noqa: E402


def fold(deg):
    """2alpha in [-90, 270) deg: each region's states stay in one piece of the axis."""
    return (np.asarray(deg) + 90.0) % 360.0 - 90.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default="phase_vs_r_psi.png")
    ap.add_argument("--count", type=int, default=9)
    args = ap.parse_args()

    base = vibrosync.Scenario("paper-fig9")
    r_psi = np.linspace(0.3, 1.5, args.count)
    theory, simulated = [], []
    for r in r_psi:
        s = base.with_params({"r_psi": float(r)})
        # The averaged theory: the configuration with both motors on, its stable state.
        a = vibrosync.analyze(s)
        both = next(
            c for c in a["configurations"] if all(m["motor_on"] for m in c["motors_on"])
        )
        # `stable_state` (1-based) is absent when no state is stable (docs/outputs.md).
        k = both.get("stable_state")
        theory.append(np.nan if k is None else both["steady_states"][k - 1]["two_alpha_deg"])
        # The simulation: the window of the interval with both motors on.
        w = next(w for w in vibrosync.simulate(s).windows if len(w["motors_on"]) == 2)
        simulated.append(w["phase_deg"][0] if w["synchronized"] else np.nan)
    theory, simulated = fold(theory), fold(simulated)

    print(" r_psi   2alpha theory (deg)   2alpha simulation (deg)")
    for r, t, m in zip(r_psi, theory, simulated):
        print(f"{r:6.3f}   {t:19.2f}   {m:23.2f}")

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(r_psi, theory, "-", drawstyle="steps-mid", label="averaged theory (stable state)")
    ax.plot(r_psi, simulated, "o", label="simulation (both motors on)")
    ax.axvline(1.0, color="0.7", lw=0.8)
    ax.set_xlabel("r_psi = l0 / l_psi")
    ax.set_ylabel("2alpha (deg, in [-90, 270))")
    ax.set_ylim(-90, 270)
    ax.set_title("paper-fig9: stable phase difference against r_psi")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
