#!/usr/bin/env python3
"""Peer 2: paper-fig9 with a numba-compiled DOP853 loop and the same right-hand side.

The right-hand side is model.rhs_write compiled with numba.njit (the very function the SciPy
peer runs in CPython). The integrator is a numba port of vibrosync's own Dop853
(crates/vibrosync/src/integrator/dop853.rs, itself Hairer's dop853.f): 12 stages, the 5th/3rd
order error estimate of dop853.f, safety 0.9, step ratio in [1/3, 6], exponent 1/8, no growth
right after a rejection, max_step 0.01 s, first trial step 1e-5 s kept across intervals, the
7th-order dense output (3 extra stages every accepted step) sampled at 1 kHz into memory.
The error scale is vibrosync's: rtol (max(|y|, |y_new|) + scale) with vibrosync's nominal
scales, and rtol * scale alone for the rotor angles. The coefficients are SciPy's
(scipy.integrate._ivp.dop853_coefficients, the published digits of dop853.f).

numbalsoda (whose dop853 the task first suggested) has no wheel for this Python and its
source build needs a Fortran compiler, so this peer carries its own loop; being a port of
vibrosync's loop, it also takes the same steps, which isolates the language from the method.

Compile time (the first call, which numba compiles) is reported separately and excluded from
the wall times.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numba
import numpy as np
import scipy
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as dc

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model  # noqa: E402

MAX_STEP = 0.01
H0 = 1e-5
SAFETY = 0.9
FAC_MIN = 1.0 / 3.0
FAC_MAX = 6.0

rhs_nb = njit(model.rhs_write)

A = np.ascontiguousarray(dc.A, dtype=np.float64)  # 16 x 16; row 12 = B (stage f(t+h, y_new))
C = np.ascontiguousarray(dc.C, dtype=np.float64)
B = np.ascontiguousarray(dc.B, dtype=np.float64)
E3 = np.ascontiguousarray(dc.E3[:12], dtype=np.float64)  # B - BHH
E5 = np.ascontiguousarray(dc.E5[:12], dtype=np.float64)  # dop853.f er1..er12
D = np.ascontiguousarray(dc.D, dtype=np.float64)  # 4 x 16, d41..d716


@njit
def _stage(ytmp, y, h, K, A, s, n):
    for i in range(n):
        acc = 0.0
        for j in range(s):
            a = A[s, j]
            if a != 0.0:
                acc += a * K[j, i]
        ytmp[i] = y[i] + h * acc


@njit
def integrate(y, t0, t1, on1, on2, P, rtol, scale, relative, h_state, grid, lo, hi, out,
              stats, A, C, B, E3, E5, D, max_step):
    """Integrates y from t0 to t1 in place; writes grid samples lo..hi-1 into out.
    h_state[0]: trial step carried between calls. stats: steps, rejected, rhs evaluations."""
    n = y.shape[0]
    K = np.empty((16, n))
    ytmp = np.empty(n)
    ynew = np.empty(n)
    kb = np.empty(n)
    cont = np.empty((8, n))
    nxt = lo
    if nxt < hi and abs(grid[nxt] - t0) <= 1e-12:
        out[nxt, :] = y
        nxt += 1
    if t1 <= t0:
        return
    dt = grid[1] - grid[0]
    t = t0
    rhs_nb(y, K[0], on1, on2, P)
    stats[2] += 1
    h = h_state[0] if h_state[0] > 0.0 else H0
    h = min(h, max_step)
    rejected = False
    while True:
        last = t + h >= t1 - 1e-12 * max(abs(t1), 1.0)
        if last:
            h = t1 - t
        for s in range(1, 12):
            _stage(ytmp, y, h, K, A, s, n)
            rhs_nb(ytmp, K[s], on1, on2, P)
        stats[2] += 11
        for i in range(n):
            acc = 0.0
            for j in range(12):
                acc += B[j] * K[j, i]
            kb[i] = acc
            ynew[i] = y[i] + h * acc
        err5 = 0.0
        err3 = 0.0
        for i in range(n):
            mag = max(abs(y[i]), abs(ynew[i])) if relative[i] else 0.0
            sk = rtol * (mag + scale[i])
            e5 = 0.0
            e3 = 0.0
            for j in range(12):
                e5 += E5[j] * K[j, i]
                e3 += E3[j] * K[j, i]
            err5 += (e5 / sk) * (e5 / sk)
            err3 += (e3 / sk) * (e3 / sk)
        deno = err5 + 0.01 * err3
        if deno <= 0.0:
            deno = 1.0
        err = abs(h) * err5 * np.sqrt(1.0 / (n * deno))
        if not np.isfinite(err):
            stats[1] += 1
            rejected = True
            h *= 0.1
            if h < 1e-14 * max(abs(t), 1.0):
                raise RuntimeError("non-finite state")
            continue
        fac = min(max(SAFETY * err ** (-1.0 / 8.0), FAC_MIN), FAC_MAX)
        if err <= 1.0:
            t_new = t1 if last else t + h
            rhs_nb(ynew, K[12], on1, on2, P)
            stats[2] += 1
            for s in range(13, 16):
                _stage(ytmp, y, h, K, A, s, n)
                rhs_nb(ytmp, K[s], on1, on2, P)
            stats[2] += 3
            for i in range(n):
                ydiff = ynew[i] - y[i]
                bspl = h * K[0, i] - ydiff
                cont[0, i] = y[i]
                cont[1, i] = ydiff
                cont[2, i] = bspl
                cont[3, i] = ydiff - h * K[12, i] - bspl
                for r in range(4):
                    acc = 0.0
                    for j in range(16):
                        acc += D[r, j] * K[j, i]
                    cont[4 + r, i] = h * acc
            # Samples in (t, t_new] (the one at t1 belongs to the next interval unless hi
            # includes it).
            while nxt < hi and grid[nxt] <= t_new + 1e-9 * dt:
                ts = min(max(grid[nxt], t), t_new)
                sx = (ts - t) / h
                s1 = 1.0 - sx
                for i in range(n):
                    conpar = cont[4, i] + sx * (cont[5, i] + s1 * (cont[6, i] + sx * cont[7, i]))
                    out[nxt, i] = cont[0, i] + sx * (
                        cont[1, i] + s1 * (cont[2, i] + sx * (cont[3, i] + s1 * conpar)))
                nxt += 1
            for i in range(n):
                y[i] = ynew[i]
                K[0, i] = K[12, i]
            stats[0] += 1
            if last:
                h_state[0] = max(h_state[0], h)
                return
            t = t_new
            hn = min(h * fac, max_step)
            if rejected:
                hn = min(hn, h)
            rejected = False
            h_state[0] = hn
            h = hn
        else:
            stats[1] += 1
            rejected = True
            h *= min(fac, 1.0)
            if h < 1e-14 * max(abs(t), 1.0):
                raise RuntimeError("step size underflow")


def simulate(params, packed, rtol, grid, scale, relative, max_step=MAX_STEP):
    out = np.empty((grid.shape[0], model.N_STATES))
    y = np.array(model.initial_state(params), dtype=np.float64)
    on = [False, False]
    stats = np.zeros(3, dtype=np.int64)
    h_state = np.zeros(1)
    ivs = model.intervals()
    glist = grid.tolist()
    for k, (t0, t1) in enumerate(ivs):
        for te, m, o in model.SCHEDULE:
            if te == t0:
                if not o:
                    yl = y.tolist()
                    model.open_stator_flux(params, m, yl)
                    y[:] = yl
                on[m] = o
        last = k == len(ivs) - 1
        lo, hi = model.interval_samples(glist, t0, t1, last)
        integrate(y, t0, t1, on[0], on[1], packed, rtol, scale, relative, h_state, grid,
                  lo, hi, out, stats, A, C, B, E3, E5, D, max_step)
    return out, stats


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-step", type=float, default=MAX_STEP,
                    help="largest step, s (default 0.01, vibrosync's simulate default)")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()

    params = model.paper_fig9()
    packed = model.pack(params)
    glist, _ = model.sample_grid()
    grid = np.array(glist)
    scale = np.array(model.nominal_scales())
    relative = np.ones(model.N_STATES, dtype=np.bool_)
    relative[list(model.PHI)] = False

    t_start = time.perf_counter()
    simulate(params, packed, a.rtol, grid, scale, relative, a.max_step)  # compiles, then runs once
    first = time.perf_counter() - t_start
    walls = []
    for _ in range(max(1, a.repeat)):
        t_start = time.perf_counter()
        samples, stats = simulate(params, packed, a.rtol, grid, scale, relative, a.max_step)
        walls.append(time.perf_counter() - t_start)
    windows = model.analyze(glist, samples[:, model.PHI[0]], samples[:, model.PHI[1]])
    res = {
        "peer": "numba DOP853 (port of vibrosync's loop)",
        "method": "dop853 loop in numba, njit RHS",
        "rtol": a.rtol,
        "atol": "vibrosync's error scale: rtol (|y| + nominal scale), phi absolute",
        "max_step": a.max_step,
        "repeat": len(walls),
        "compile_ms": 1e3 * (first - statistics.median(walls)),
        "first_call_ms": 1e3 * first,
        "wall_ms_median": 1e3 * statistics.median(walls),
        "wall_ms_min": 1e3 * min(walls),
        "wall_ms_all": [1e3 * w for w in walls],
        "rhs_evaluations": int(stats[2]),
        "steps": int(stats[0]),
        "rejected": int(stats[1]),
        "samples": int(samples.shape[0]),
        "windows": windows,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
    }
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    if not a.quiet:
        print(f"{res['peer']}, rtol {a.rtol:g}: median {res['wall_ms_median']:.1f} ms, "
              f"min {res['wall_ms_min']:.1f} ms over {len(walls)} runs "
              f"(compile {res['compile_ms']:.0f} ms excluded), {res['rhs_evaluations']} RHS "
              f"evaluations, {res['steps']} steps, {res['rejected']} rejected")
        for w in windows:
            sp = " / ".join(f"{v:.6f}" for v in w["speed_rpm"])
            print(f"  [{w['interval'][0]:g}, {w['interval'][1]:g}] window "
                  f"[{w['window'][0]:g}, {w['window'][1]:g}]: {sp} r/min, "
                  f"phase {w['phase_deg'][0]:.6f} deg")


if __name__ == "__main__":
    main()
