#!/usr/bin/env python3
"""Peer 1: paper-fig9 with SciPy's solve_ivp (DOP853, or RK45) on the plain-Python right-hand side.

Integrates interval by interval ([0, 3], [3, 30], [30, 40] s), applying the switching events
at each interval start as vibrosync does (switch-off: open-stator flux jump), and samples all
20 states on the 1 kHz grid into memory (t_eval). Times the whole integration with
time.perf_counter, `--repeat` times, and analyses the steady windows exactly like vibrosync.

Tolerances: scalar rtol (default 1e-8) and per-state atol = rtol * vibrosync's nominal scale
(`Dynamics::nominal_scales`: 1e-3 m or rad for the body, 1e-1 for its velocities, 1 rad for the
rotor angles, 100 rad/s for the speeds, 1 Wb for the fluxes), so that solve_ivp's error scale
atol + rtol max(|y|, |y_new|) equals vibrosync's rtol (max(|y|, |y_new|) + scale) for every
state but the rotor angles, which vibrosync measures against the absolute scale alone (rtol
times 1 rad) while solve_ivp's scalar rtol also lets them err by rtol |phi|.
`--phi-absolute` passes an rtol vector with 100 eps (solve_ivp's floor) for the two angles
instead, the closest solve_ivp gets to vibrosync's rule. max_step = 0.01 s, vibrosync's default.

`--method RK45` runs solve_ivp's Dormand-Prince 5(4) instead, the SciPy analogue of vibrosync's
dp54 (same pair; SciPy's own controller without dopri5's stabilization, its own initial step
selection and its own 4th-order interpolant), with the same tolerances.
"""

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model  # noqa: E402

MAX_STEP = 0.01  # vibrosync's default solver.max_step, s


def tolerances(rtol, phi_absolute):
    atol = np.array(model.nominal_scales()) * rtol
    if phi_absolute:
        rt = np.full(model.N_STATES, rtol)
        rt[list(model.PHI)] = 100 * np.finfo(float).eps
        return rt, atol
    return rtol, atol


def simulate(params, packed, rtol, atol, max_step=MAX_STEP, method="DOP853"):
    """One run of the whole schedule. Returns (samples (n, 20), nfev)."""
    grid, _ = model.sample_grid()
    out = np.empty((len(grid), model.N_STATES))
    y = model.initial_state(params)
    on = [False, False]
    nfev = 0
    ivs = model.intervals()
    for k, (t0, t1) in enumerate(ivs):
        for te, m, o in model.SCHEDULE:
            if te == t0:
                if not o:
                    model.open_stator_flux(params, m, y)
                on[m] = o
        last = k == len(ivs) - 1
        lo, hi = model.interval_samples(grid, t0, t1, last)
        # t1 itself is always evaluated (the next interval starts from it); it is stored only
        # for the last interval.
        t_eval = grid[lo:hi] if last else grid[lo:hi] + [t1]
        on1, on2 = on

        def fun(t, yy, on1=on1, on2=on2, P=packed, rhs=model.rhs_write):
            dy = [0.0] * 20
            rhs(yy.tolist(), dy, on1, on2, P)
            return dy

        sol = solve_ivp(fun, (t0, t1), y, method=method, rtol=rtol, atol=atol,
                        t_eval=t_eval, max_step=max_step)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed on [{t0}, {t1}]: {sol.message}")
        nfev += sol.nfev
        out[lo:hi] = sol.y[:, : hi - lo].T
        y = sol.y[:, -1].tolist()
    return out, nfev


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-step", type=float, default=MAX_STEP,
                    help="largest step, s (default 0.01, vibrosync's simulate default)")
    ap.add_argument("--phi-absolute", action="store_true",
                    help="rotor angles: absolute error only (rtol 100 eps), like vibrosync")
    ap.add_argument("--method", choices=("DOP853", "RK45"), default="DOP853",
                    help="solve_ivp method (default DOP853; RK45 = Dormand-Prince 5(4))")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()

    params = model.paper_fig9()
    packed = model.pack(params)
    rtol, atol = tolerances(a.rtol, a.phi_absolute)
    walls = []
    for _ in range(max(1, a.repeat)):
        t_start = time.perf_counter()
        samples, nfev = simulate(params, packed, rtol, atol, a.max_step, a.method)
        walls.append(time.perf_counter() - t_start)
    grid, _ = model.sample_grid()
    windows = model.analyze(grid, samples[:, model.PHI[0]], samples[:, model.PHI[1]])
    res = {
        "peer": f"scipy solve_ivp {a.method}",
        "method": f"solve_ivp {a.method}, plain-Python RHS",
        "rtol": a.rtol,
        "atol": "rtol * nominal scale (1e-3 q, 1e-1 qd, 1 phi, 100 omega, 1 flux)"
        + ("; phi rtol 100 eps" if a.phi_absolute else ""),
        "max_step": a.max_step,
        "repeat": len(walls),
        "wall_ms_median": 1e3 * statistics.median(walls),
        "wall_ms_min": 1e3 * min(walls),
        "wall_ms_all": [1e3 * w for w in walls],
        "rhs_evaluations": int(nfev),
        "samples": int(samples.shape[0]),
        "windows": windows,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    if not a.quiet:
        print(f"{res['peer']}, rtol {a.rtol:g}{' (phi absolute)' if a.phi_absolute else ''}: "
              f"median {res['wall_ms_median']:.1f} ms, min {res['wall_ms_min']:.1f} ms "
              f"over {len(walls)} runs, {nfev} RHS evaluations")
        for w in windows:
            sp = " / ".join(f"{v:.6f}" for v in w["speed_rpm"])
            print(f"  [{w['interval'][0]:g}, {w['interval'][1]:g}] window "
                  f"[{w['window'][0]:g}, {w['window'][1]:g}]: {sp} r/min, "
                  f"phase {w['phase_deg'][0]:.6f} deg"
                  f"{'' if w.get('synchronized') else ' (not synchronized)'}")


if __name__ == "__main__":
    main()
