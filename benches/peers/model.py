"""The paper-fig9 machine of vibrosync, re-implemented in plain Python for the peer benchmarks.

Transcribed from the Rust code (crates/vibrosync/src/): `Dynamics::rhs`, `full_body_mass`,
`apply_switch` and `initial_state` (dynamics.rs); `InductionPrepared::dq`, `currents`
and `open_stator_flux` (motor/induction.rs); the derived rotor positions and inertias and the
defaults (model/machine.rs, model/run.rs, model/validate/); the scenario scenarios/paper-fig9.toml. The energy accumulators of the
Rust state are left out.

State (20 entries, the order of vibrosync's layout without the accumulators):

    0..4    body x, y, psi, theta            (m, m, rad, rad)
    4..8    their velocities
    8, 9    rotor angles phi_1, phi_2        (rad)
    10, 11  rotor speeds omega_1, omega_2    (rad/s)
    12..16  motor 1 fluxes psi_sd, psi_sq, psi_rd, psi_rq  (Wb, synchronous frame)
    16..20  motor 2 fluxes

`rhs_write` is written in scalar code only (no numpy), so that CPython runs it fast on lists
and numba can compile the very same function (numba_peer.py).
"""

import math

N_STATES = 20
PHI = (8, 9)
OMEGA = (10, 11)
FLUX = (12, 16)

# vibrosync's `FRICTION_SPEED` (model/machine.rs): friction torque T_f tanh(omega / 0.5 rad/s).
FRICTION_SPEED = 0.5

# The schedule of paper-fig9: (t, motor index, on).
SCHEDULE = ((0.0, 0, True), (3.0, 1, True), (30.0, 1, False))
DURATION = 40.0
SAMPLE_RATE = 1000.0


def paper_fig9():
    """The parameters of scenarios/paper-fig9.toml with vibrosync's derivations, as a dict."""
    body_mass = 230.0
    j_psi, j_theta = 67.0, 67.0
    # model/validate/rotor.rs: position[2] = axial_r_psi * l_psi, l_psi = sqrt(J_psi / M).
    l_psi = math.sqrt(j_psi / body_mass)
    rotors = []
    for r_psi in (0.6, -0.6):
        rotors.append(
            dict(
                mass=7.6,
                radius=0.042,
                position=(0.0, 0.0, r_psi * l_psi),
                direction=1.0,
                inertia=0.005,  # j_0, without m r^2
                shaft_damping=0.003473,
                friction_torque=0.0,  # default
                initial_angle=0.0,  # default
                initial_speed=0.0,  # default
            )
        )
    motor = dict(
        rs=22.89,
        rr=13.34,
        ls=0.873,
        lr=0.875,
        lm=0.830,
        pole_pairs=3.0,
        voltage_rms=198.0,
        omega_s=2.0 * math.pi * 45.0,
    )
    return dict(
        body=dict(
            mass=body_mass,
            inertia=(j_psi, j_theta),
            stiffness=(160e3, 160e3, 47e3, 47e3),
            damping=(270.0, 270.0, 79.0, 79.0),
        ),
        rotors=rotors,
        motors=[dict(motor), dict(motor)],
        gravity=0.0,  # default (gravity off)
    )


def full_body_mass(p):
    """dynamics.rs `full_body_mass`: the constant 4x4 body mass matrix (x, y, psi, theta)."""
    b = p["body"]
    m = [[0.0] * 4 for _ in range(4)]
    m[0][0] = b["mass"]
    m[1][1] = b["mass"]
    m[2][2] = b["inertia"][0]
    m[3][3] = b["inertia"][1]
    for r in p["rotors"]:
        a, bb, c = r["position"]
        m[0][3] += r["mass"] * c
        m[3][0] += r["mass"] * c
        m[1][2] -= r["mass"] * c
        m[2][1] -= r["mass"] * c
        m[2][3] -= r["mass"] * a * bb
        m[3][2] -= r["mass"] * a * bb
    return m


def pack(p):
    """The flat tuple of floats that `rhs_write` reads (numba-friendly: one homogeneous tuple)."""
    mb = full_body_mass(p)
    b = p["body"]
    out = [mb[0][0], mb[0][1], mb[0][2], mb[0][3], mb[1][1], mb[1][2], mb[1][3],
           mb[2][2], mb[2][3], mb[3][3]]
    out += list(b["stiffness"]) + list(b["damping"])
    for r in p["rotors"]:
        out += [
            r["mass"] * r["radius"],  # m r
            r["direction"],
            r["position"][2],  # c
            r["inertia"] + r["mass"] * r["radius"] ** 2,  # J_0 = j_0 + m r^2 (total_inertia)
            r["shaft_damping"],
            r["friction_torque"],
            r["direction"] * r["mass"] * p["gravity"] * r["radius"],  # s m g r
        ]
    for m in p["motors"]:
        out += [m["rs"], m["rr"], m["ls"], m["lr"], m["lm"], m["pole_pairs"],
                math.sqrt(2.0) * m["voltage_rms"], m["omega_s"]]
    return tuple(float(v) for v in out)


def initial_state(p):
    """dynamics.rs `initial_state`: body at rest, rotors at their initial angles and speeds,
    fluxes zero."""
    y = [0.0] * N_STATES
    for i, r in enumerate(p["rotors"]):
        y[PHI[i]] = r["initial_angle"]
        y[OMEGA[i]] = r["initial_speed"]
    return y


def open_stator_flux(p, k, y):
    """dynamics.rs `apply_switch` for an off event: the stator flux that makes the stator
    current zero for the present rotor flux (motor/induction.rs `open_stator_flux`)."""
    m = p["motors"][k]
    o = FLUX[k]
    kk = m["lm"] / m["lr"]
    y[o] = kk * y[o + 2]
    y[o + 1] = kk * y[o + 3]


def nominal_scales():
    """dynamics.rs `nominal_scales` without the accumulators: 1e-3 m or rad for the body,
    1e-1 for its velocities, 1 rad, 100 rad/s, 1 Wb."""
    return [1e-3] * 4 + [1e-1] * 4 + [1.0] * 2 + [100.0] * 2 + [1.0] * 8


def rhs_write(y, dy, on1, on2, P):
    """dy = f(y) for the supply switches (on1, on2), in place. `P` is `pack(params)`.

    Transcribes `Dynamics::rhs`: the motor torques from the flux equations, then the coupled
    mass matrix [[M_b, B], [B^T, diag J_0]] solved by block elimination (Schur complement
    S = M_b - sum_i b_i b_i^T / J_0i, 4x4 Cholesky), the same solution as vibrosync's solve.
    """
    (m00, m01, m02, m03, m11, m12, m13, m22, m23, m33,
     k0, k1, k2, k3, f0, f1, f2, f3,
     mr1, s1, c1, j1, fs1, tf1, g1,
     mr2, s2, c2, j2, fs2, tf2, g2,
     rs1, rr1, ls1, lr1, lm1, np1, usd1, ws1,
     rs2, rr2, ls2, lr2, lm2, np2, usd2, ws2) = P

    q0 = y[0]
    q1 = y[1]
    q2 = y[2]
    q3 = y[3]
    v0 = y[4]
    v1 = y[5]
    v2 = y[6]
    v3 = y[7]
    w1 = y[10]
    w2 = y[11]

    # Motor 1 (drives rotor 1).
    p0 = y[12]
    p1 = y[13]
    p2 = y[14]
    p3 = y[15]
    slip = ws1 - np1 * w1
    if on1:
        d = ls1 * lr1 - lm1 * lm1
        isd = (lr1 * p0 - lm1 * p2) / d
        isq = (lr1 * p1 - lm1 * p3) / d
        ird = (ls1 * p2 - lm1 * p0) / d
        irq = (ls1 * p3 - lm1 * p1) / d
        dy[12] = usd1 - rs1 * isd + ws1 * p1
        dy[13] = -rs1 * isq - ws1 * p0
        dy[14] = -rr1 * ird + slip * p3
        dy[15] = -rr1 * irq - slip * p2
        te1 = 1.5 * np1 * (p0 * isq - p1 * isd)
    else:
        ird = p2 / lr1
        irq = p3 / lr1
        a = -rr1 * ird + slip * p3
        b = -rr1 * irq - slip * p2
        kk = lm1 / lr1
        dy[12] = kk * a
        dy[13] = kk * b
        dy[14] = a
        dy[15] = b
        te1 = 0.0

    # Motor 2 (drives rotor 2).
    p0 = y[16]
    p1 = y[17]
    p2 = y[18]
    p3 = y[19]
    slip = ws2 - np2 * w2
    if on2:
        d = ls2 * lr2 - lm2 * lm2
        isd = (lr2 * p0 - lm2 * p2) / d
        isq = (lr2 * p1 - lm2 * p3) / d
        ird = (ls2 * p2 - lm2 * p0) / d
        irq = (ls2 * p3 - lm2 * p1) / d
        dy[16] = usd2 - rs2 * isd + ws2 * p1
        dy[17] = -rs2 * isq - ws2 * p0
        dy[18] = -rr2 * ird + slip * p3
        dy[19] = -rr2 * irq - slip * p2
        te2 = 1.5 * np2 * (p0 * isq - p1 * isd)
    else:
        ird = p2 / lr2
        irq = p3 / lr2
        a = -rr2 * ird + slip * p3
        b = -rr2 * irq - slip * p2
        kk = lm2 / lr2
        dy[16] = kk * a
        dy[17] = kk * b
        dy[18] = a
        dy[19] = b
        te2 = 0.0

    # Body forces: support springs and dampers.
    u0 = -f0 * v0 - k0 * q0
    u1 = -f1 * v1 - k1 * q1
    u2 = -f2 * v2 - k2 * q2
    u3 = -f3 * v3 - k3 * q3

    # Rotor 1: b_1, centrifugal forces, shaft equation right-hand side.
    beta = s1 * y[8]
    sn = math.sin(beta)
    cs = math.cos(beta)
    smr = s1 * mr1
    bx1 = -smr * sn
    by1 = smr * cs
    bp1 = -smr * c1 * cs
    bt1 = -smr * c1 * sn
    cw = mr1 * w1 * w1
    u0 += cw * cs
    u1 += cw * sn
    u2 -= cw * c1 * sn
    u3 += cw * c1 * cs
    r1 = te1 - fs1 * w1 - tf1 * math.tanh(w1 / FRICTION_SPEED) - g1 * cs

    # Rotor 2.
    beta = s2 * y[9]
    sn = math.sin(beta)
    cs = math.cos(beta)
    smr = s2 * mr2
    bx2 = -smr * sn
    by2 = smr * cs
    bp2 = -smr * c2 * cs
    bt2 = -smr * c2 * sn
    cw = mr2 * w2 * w2
    u0 += cw * cs
    u1 += cw * sn
    u2 -= cw * c2 * sn
    u3 += cw * c2 * cs
    r2 = te2 - fs2 * w2 - tf2 * math.tanh(w2 / FRICTION_SPEED) - g2 * cs

    # Eliminate the rotor accelerations: S qdd = u - sum_i b_i r_i / J_0i,
    # S = M_b - sum_i b_i b_i^T / J_0i (symmetric positive definite).
    ij1 = 1.0 / j1
    ij2 = 1.0 / j2
    e1 = r1 * ij1
    e2 = r2 * ij2
    z0 = u0 - bx1 * e1 - bx2 * e2
    z1 = u1 - by1 * e1 - by2 * e2
    z2 = u2 - bp1 * e1 - bp2 * e2
    z3 = u3 - bt1 * e1 - bt2 * e2
    s00 = m00 - bx1 * bx1 * ij1 - bx2 * bx2 * ij2
    s10 = m01 - by1 * bx1 * ij1 - by2 * bx2 * ij2
    s20 = m02 - bp1 * bx1 * ij1 - bp2 * bx2 * ij2
    s30 = m03 - bt1 * bx1 * ij1 - bt2 * bx2 * ij2
    s11 = m11 - by1 * by1 * ij1 - by2 * by2 * ij2
    s21 = m12 - bp1 * by1 * ij1 - bp2 * by2 * ij2
    s31 = m13 - bt1 * by1 * ij1 - bt2 * by2 * ij2
    s22 = m22 - bp1 * bp1 * ij1 - bp2 * bp2 * ij2
    s32 = m23 - bt1 * bp1 * ij1 - bt2 * bp2 * ij2
    s33 = m33 - bt1 * bt1 * ij1 - bt2 * bt2 * ij2
    # Cholesky S = L L^T.
    l00 = math.sqrt(s00)
    l10 = s10 / l00
    l20 = s20 / l00
    l30 = s30 / l00
    l11 = math.sqrt(s11 - l10 * l10)
    l21 = (s21 - l20 * l10) / l11
    l31 = (s31 - l30 * l10) / l11
    l22 = math.sqrt(s22 - l20 * l20 - l21 * l21)
    l32 = (s32 - l30 * l20 - l31 * l21) / l22
    l33 = math.sqrt(s33 - l30 * l30 - l31 * l31 - l32 * l32)
    z0 = z0 / l00
    z1 = (z1 - l10 * z0) / l11
    z2 = (z2 - l20 * z0 - l21 * z1) / l22
    z3 = (z3 - l30 * z0 - l31 * z1 - l32 * z2) / l33
    a3 = z3 / l33
    a2 = (z2 - l32 * a3) / l22
    a1 = (z1 - l21 * a2 - l31 * a3) / l11
    a0 = (z0 - l10 * a1 - l20 * a2 - l30 * a3) / l00

    dy[0] = v0
    dy[1] = v1
    dy[2] = v2
    dy[3] = v3
    dy[4] = a0
    dy[5] = a1
    dy[6] = a2
    dy[7] = a3
    dy[8] = w1
    dy[9] = w2
    dy[10] = (r1 - bx1 * a0 - by1 * a1 - bp1 * a2 - bt1 * a3) * ij1
    dy[11] = (r2 - bx2 * a0 - by2 * a1 - bp2 * a2 - bt2 * a3) * ij2


# ---------------------------------------------------------------------------------------------
# The analysis of vibrosync (crates/vibrosync/src/analysis.rs), on a sampled trajectory.


def intervals():
    """The schedule intervals: [0, 3], [3, 30], [30, 40] (model/run.rs `event_times`)."""
    ts = sorted({t for t, _, _ in SCHEDULE if 0.0 < t < DURATION})
    b = [0.0] + ts + [DURATION]
    return list(zip(b[:-1], b[1:]))


def steady_window(t0, t1):
    """analysis.rs `steady_window` with the default rule: 4 s, or half an interval < 8 s."""
    ln = t1 - t0
    w = 4.0 if ln >= 8.0 else 0.5 * ln
    return (t1 - w, t1)


def _slope(x, y):
    n = len(x)
    if n < 2:
        return 0.0
    mx = sum(x) / n
    my = sum(y) / n
    sxy = 0.0
    sxx = 0.0
    for a, b in zip(x, y):
        sxy += (a - mx) * (b - my)
        sxx += (a - mx) * (a - mx)
    return sxy / sxx


def _wrap_360(a):
    w = a % 360.0  # Python's % has the sign of the divisor, like rem_euclid here
    return 0.0 if w >= 360.0 else w


# model/run.rs DEFAULT_MAX_DRIFT_DEG and DEFAULT_MAX_SPREAD_DEG (paper-fig9 sets no [analysis]):
# a window is synchronized when the phase difference drifts by at most 5 deg over it (least-
# squares slope times its length) and spans at most 90 deg peak to peak.
MAX_DRIFT_DEG = 5.0
MAX_SPREAD_DEG = 90.0


def analyze(t, phi1, phi2):
    """analysis.rs `analyze_window` (speeds, phase, drift, spread, synchronized) for every
    schedule interval.

    `t`, `phi1`, `phi2`: sequences over the whole run (one sample per 1 ms grid point).
    Returns a list of {"interval", "window", "speed_rpm", "phase_deg", "phase_drift_deg",
    "phase_spread_deg", "synchronized"}.
    """
    eps = 1e-9
    out = []
    for t0, t1 in intervals():
        a, b = steady_window(t0, t1)
        idx = [s for s in range(len(t)) if a - eps <= t[s] <= b + eps]
        ts = [float(t[s]) for s in idx]
        p1 = [float(phi1[s]) for s in idx]
        p2 = [float(phi2[s]) for s in idx]
        rpm = 60.0 / (2.0 * math.pi)
        speed = [_slope(ts, p1) * rpm, _slope(ts, p2) * rpm]
        d = [math.degrees(x - y) for x, y in zip(p1, p2)]
        phase = [_wrap_360(sum(d) / len(d))]
        drift = _slope(ts, d) * (b - a)
        spread = max(d) - min(d)
        locked = abs(drift) <= MAX_DRIFT_DEG and spread <= MAX_SPREAD_DEG
        out.append(dict(interval=[t0, t1], window=[a, b], speed_rpm=speed, phase_deg=phase,
                        phase_drift_deg=[drift], phase_spread_deg=[spread],
                        synchronized=locked))
    return out


def sample_grid():
    """The 1 kHz output grid of vibrosync: t_s = s * dt with dt = 1 / sample_rate."""
    dt = 1.0 / SAMPLE_RATE
    n = int(math.floor(DURATION / dt + 1e-9)) + 1
    return [s * dt for s in range(n)], dt


def interval_samples(grid, t0, t1, last):
    """Indices of the grid samples that belong to interval [t0, t1] (simulate.rs): from t0
    (after its events) up to but excluding t1, except for the last interval, which keeps t1."""
    lo = next(s for s, ts in enumerate(grid) if ts >= t0 - 1e-12)
    if last:
        hi = len(grid)
    else:
        hi = next(s for s, ts in enumerate(grid) if ts >= t1 - 1e-12)
    return lo, hi
