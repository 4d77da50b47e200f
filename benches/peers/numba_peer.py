#!/usr/bin/env python3
"""Peer 2: paper-fig9 with a numba-compiled DOP853 (or DP54) loop and the same right-hand side.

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

`--method dp54` runs a numba port of vibrosync's Dp54 instead (crates/vibrosync/src/
integrator/dp54.rs and integrator/driver.rs, dopri5's method): Dormand-Prince 5(4) with FSAL, error norm
sqrt(mean((e_i / sc_i)^2)) with sc_i = w_rel_i max(|y_i|, |y_new_i|) + rtol scale_i (w_rel = rtol,
0 for the rotor angles), dopri5's stabilized controller (beta 0.04, safety 0.9, h_new / h in
[0.2, 10], err_old carried across intervals from 1e-4, no growth right after a rejection),
first trial step 1e-5 s, later intervals from the last controller step, the 4th-order dense
output of dopri5 (contd5), run_schedule's sampling of all 20 states at 1 kHz into a
preallocated array, and System::after_step's zeroing of a switched-off motor's fluxes below
1e-100 Wb (it never triggers within 40 s). It takes exactly vibrosync's steps (30069 RHS
evaluations, 5009 steps, 2 rejected at rtol 1e-4, max step 0.05 s; 56463 / 9408 / 2 at 1e-6).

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


# ---------------------------------------------------------------------------------------------
# dp54: a port of vibrosync's Dp54 (crates/vibrosync/src/integrator/dp54.rs), dopri5's method.

# Dormand & Prince (1980) coefficients, as in integrator/dp54.rs (the RHS is autonomous: no c_i).
DP_A21 = 1.0 / 5.0
DP_A31, DP_A32 = 3.0 / 40.0, 9.0 / 40.0
DP_A41, DP_A42, DP_A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
DP_A51, DP_A52, DP_A53, DP_A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, \
    -212.0 / 729.0
DP_A61, DP_A62, DP_A63, DP_A64, DP_A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, \
    49.0 / 176.0, -5103.0 / 18656.0
DP_A71, DP_A73, DP_A74, DP_A75, DP_A76 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, \
    -2187.0 / 6784.0, 11.0 / 84.0
DP_E1, DP_E3, DP_E4, DP_E5, DP_E6, DP_E7 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, \
    -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
# Dense output (dopri5 `contd5`).
DP_D1 = -12715105075.0 / 11282082432.0
DP_D3 = 87487479700.0 / 32700410799.0
DP_D4 = -10690763975.0 / 1880347072.0
DP_D5 = 701980252875.0 / 199316789632.0
DP_D6 = -1453857185.0 / 822651844.0
DP_D7 = 69997945.0 / 29380423.0
# dopri5's controller: safety 0.9, stabilization beta 0.04, h_new / h in [0.2, 10].
DP_SAFE = 0.9
DP_BETA = 0.04
DP_EXPO1 = 0.2 - DP_BETA * 0.75
DP_FACC1 = 1.0 / 0.2
DP_FACC2 = 1.0 / 10.0
# simulate.rs FLUX_FLOOR: a switched-off motor's fluxes are set to zero below it.
FLUX_FLOOR = 1e-100


@njit
def integrate_dp54(y, t0, t1, on1, on2, P, w_rel, w_abs, ctl, grid, nxt0, duration, out,
                   stats, max_step):
    """vibrosync's Dp54::integrate with run_schedule's observer: integrates y from t0 to t1
    in place and writes the samples of this interval into `out`, starting at grid index nxt0;
    returns the next grid index. ctl[0]: the step carried between calls (0: none yet, 1e-5 s);
    ctl[1]: err_old of the stabilized controller (initially 1e-4). stats: steps, rejected, RHS
    evaluations."""
    n = y.shape[0]
    ns = grid.shape[0]
    dt = grid[1] - grid[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    yt = np.empty(n)
    yn = np.empty(n)
    c0 = np.empty(n)
    c1 = np.empty(n)
    c2 = np.empty(n)
    c3 = np.empty(n)
    c4 = np.empty(n)
    # run_schedule: a sample exactly at t0 belongs to this interval (after the events).
    nxt = nxt0
    while nxt < ns and grid[nxt] <= t0 + 1e-12:
        if abs(grid[nxt] - t0) <= 1e-12:
            out[nxt, :] = y
        nxt += 1
    if t1 <= t0:
        return nxt
    t = t0
    rhs_nb(y, k1, on1, on2, P)
    stats[2] += 1
    h = ctl[0] if ctl[0] > 0.0 else 1e-5
    h = min(h, max_step)
    rejected = False
    while True:
        last = t + h >= t1 - 1e-12 * max(abs(t1), 1.0)
        if last:
            h = t1 - t
        for i in range(n):
            yt[i] = y[i] + h * (DP_A21 * k1[i])
        rhs_nb(yt, k2, on1, on2, P)
        for i in range(n):
            yt[i] = y[i] + h * (DP_A31 * k1[i] + DP_A32 * k2[i])
        rhs_nb(yt, k3, on1, on2, P)
        for i in range(n):
            yt[i] = y[i] + h * (DP_A41 * k1[i] + DP_A42 * k2[i] + DP_A43 * k3[i])
        rhs_nb(yt, k4, on1, on2, P)
        for i in range(n):
            yt[i] = y[i] + h * (DP_A51 * k1[i] + DP_A52 * k2[i] + DP_A53 * k3[i]
                                + DP_A54 * k4[i])
        rhs_nb(yt, k5, on1, on2, P)
        for i in range(n):
            yt[i] = y[i] + h * (DP_A61 * k1[i] + DP_A62 * k2[i] + DP_A63 * k3[i]
                                + DP_A64 * k4[i] + DP_A65 * k5[i])
        rhs_nb(yt, k6, on1, on2, P)
        for i in range(n):
            yn[i] = y[i] + h * (DP_A71 * k1[i] + DP_A73 * k3[i] + DP_A74 * k4[i]
                                + DP_A75 * k5[i] + DP_A76 * k6[i])
        rhs_nb(yn, k7, on1, on2, P)
        stats[2] += 6
        err = 0.0
        for i in range(n):
            e = h * (DP_E1 * k1[i] + DP_E3 * k3[i] + DP_E4 * k4[i] + DP_E5 * k5[i]
                     + DP_E6 * k6[i] + DP_E7 * k7[i])
            sc = w_rel[i] * max(abs(y[i]), abs(yn[i])) + w_abs[i]
            err += (e / sc) * (e / sc)
        err = np.sqrt(err / n)
        if not np.isfinite(err):
            stats[1] += 1
            rejected = True
            h *= 0.1
            if h < 1e-14 * max(abs(t), 1.0):
                raise RuntimeError("non-finite state")
            continue
        fac11 = err ** DP_EXPO1
        if err <= 1.0:
            # Stabilized step-size factor (dopri5): h_new = h / fac.
            fac = min(max(fac11 / ctl[1] ** DP_BETA / DP_SAFE, DP_FACC2), DP_FACC1)
            ctl[1] = max(err, 1e-4)
            for i in range(n):
                ydiff = yn[i] - y[i]
                bspl = h * k1[i] - ydiff
                c0[i] = y[i]
                c1[i] = ydiff
                c2[i] = bspl
                c3[i] = ydiff - h * k7[i] - bspl
                c4[i] = h * (DP_D1 * k1[i] + DP_D3 * k3[i] + DP_D4 * k4[i] + DP_D5 * k5[i]
                             + DP_D6 * k6[i] + DP_D7 * k7[i])
            for i in range(n):
                y[i] = yn[i]
                k1[i] = k7[i]
            stats[0] += 1
            # The observer of run_schedule: samples in (t, t + h], the one at t1 belongs to
            # the next interval unless t1 is the end of the run.
            t_end = t + h
            while nxt < ns:
                ts = grid[nxt]
                if ts > t_end + 1e-9 * dt or (ts >= t1 - 1e-12 and t1 < duration):
                    break
                s = (min(max(ts, t), t_end) - t) / h
                s1 = 1.0 - s
                for i in range(n):
                    out[nxt, i] = c0[i] + s * (c1[i] + s1 * (c2[i] + s * (c3[i] + s1 * c4[i])))
                nxt += 1
            # System::after_step: a switched-off motor's fluxes below FLUX_FLOOR become zero.
            changed = False
            for m in range(2):
                if (on1 if m == 0 else on2):
                    continue
                o = 12 + 4 * m
                nz = y[o] != 0.0 or y[o + 1] != 0.0 or y[o + 2] != 0.0 or y[o + 3] != 0.0
                if nz and abs(y[o + 2]) < FLUX_FLOOR and abs(y[o + 3]) < FLUX_FLOOR:
                    for j in range(4):
                        y[o + j] = 0.0
                    changed = True
            if changed:
                rhs_nb(y, k1, on1, on2, P)
                stats[2] += 1
            if last:
                # Keep the step size that the controller wanted, not the clipped one.
                ctl[0] = max(ctl[0], h)
                return nxt
            t += h
            hn = min(h / fac, max_step)
            if rejected:
                hn = min(hn, h)
            rejected = False
            ctl[0] = hn
            h = hn
        else:
            stats[1] += 1
            rejected = True
            h /= min(DP_FACC1, fac11 / DP_SAFE)
            if h < 1e-14 * max(abs(t), 1.0):
                raise RuntimeError("step size underflow")


def simulate_dp54(params, packed, rtol, grid, scale, relative, max_step=MAX_STEP):
    """run_schedule with a fresh Dp54 (bench.rs `run_once`): interval by interval, events at
    each interval start, all 20 states at every grid time into a preallocated array."""
    out = np.empty((grid.shape[0], model.N_STATES))
    y = np.array(model.initial_state(params), dtype=np.float64)
    on = [False, False]
    stats = np.zeros(3, dtype=np.int64)
    ctl = np.array([0.0, 1e-4])
    w_rel = np.where(relative, rtol, 0.0)
    w_abs = rtol * scale
    nxt = 0
    for t0, t1 in model.intervals():
        for te, m, o in model.SCHEDULE:
            if te == t0:
                if not o:
                    yl = y.tolist()
                    model.open_stator_flux(params, m, yl)
                    y[:] = yl
                on[m] = o
        nxt = integrate_dp54(y, t0, t1, on[0], on[1], packed, w_rel, w_abs, ctl, grid, nxt,
                             model.DURATION, out, stats, max_step)
    return out, stats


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
    ap.add_argument("--method", choices=("dop853", "dp54"), default="dop853",
                    help="the port of vibrosync's Dop853 (default) or of its Dp54")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    sim = simulate_dp54 if a.method == "dp54" else simulate

    params = model.paper_fig9()
    packed = model.pack(params)
    glist, _ = model.sample_grid()
    grid = np.array(glist)
    scale = np.array(model.nominal_scales())
    relative = np.ones(model.N_STATES, dtype=np.bool_)
    relative[list(model.PHI)] = False

    t_start = time.perf_counter()
    sim(params, packed, a.rtol, grid, scale, relative, a.max_step)  # compiles, then runs once
    first = time.perf_counter() - t_start
    walls = []
    for _ in range(max(1, a.repeat)):
        t_start = time.perf_counter()
        samples, stats = sim(params, packed, a.rtol, grid, scale, relative, a.max_step)
        walls.append(time.perf_counter() - t_start)
    windows = model.analyze(glist, samples[:, model.PHI[0]], samples[:, model.PHI[1]])
    res = {
        "peer": "numba DOP853 (port of vibrosync's loop)" if a.method == "dop853"
        else "numba DP54 (port of vibrosync's loop)",
        "method": f"{a.method} loop in numba, njit RHS",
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
                  f"phase {w['phase_deg'][0]:.6f} deg"
                  f"{'' if w.get('synchronized') else ' (not synchronized)'}")


if __name__ == "__main__":
    main()
