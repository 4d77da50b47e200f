/*
 * Peer 3: paper-fig9 in hand-written C (C99, libm only).
 *
 * The same 20-state model as model.py (and vibrosync's Dynamics::rhs): body x, y, psi, theta
 * and their velocities, the two rotor angles and speeds, four fluxes per motor (no energy
 * accumulators), with the parameters of scenarios/paper-fig9.toml and vibrosync's derivations
 * (l0 = r_psi sqrt(J_psi / M), J_0 = j_0 + m r^2, gravity off, friction torque 0). The schedule
 * is run interval by interval: [0, 3] (motor 1 on), [3, 30] (both on), [30, 40] (motor 2 off,
 * its stator flux set to the open-circuit value, model.py open_stator_flux).
 *
 * The right-hand side is written for speed, as a C programmer would write it for this one
 * machine: the constant body mass matrix M_b is inverted once (it has the (x, theta) and (y, psi)
 * blocks of two rotors on the axis), the coupled mass matrix [[M_b, B], [B^T, diag J_0]] is
 * solved by block elimination with the 2 x 2 Schur complement of the rotors
 * (S = diag J_0 - B^T M_b^-1 B, closed-form solve), the motor currents use precomputed
 * inverse-inductance factors and the torque 1.5 n_p (L_m / D) (psi_sq psi_rd - psi_sd psi_rq),
 * the friction term (zero on paper-fig9) is skipped, and sin/cos of the rotor angles come from
 * one Cody-Waite reduction and the two fdlibm kernels (--libm-sincos: libm's sin and cos).
 * This is the same algebra as vibrosync's Dynamics::mechanics; the results differ from it by
 * rounding only.
 *
 * The integrator is Dormand-Prince 5(4) as in vibrosync's Dp54 (and dopri5): FSAL, the error
 * norm sqrt(mean((e_i / sc_i)^2)) with sc_i = rtol max(|y_i|, |y_new_i|) + rtol scale_i
 * (vibrosync's nominal scales; the rotor angles absolute: sc = rtol * 1 rad), dopri5's
 * stabilized PI controller (beta 0.04, safety 0.9, h_new / h in [0.2, 10], err_old carried
 * across intervals from 1e-4, no growth right after a rejection), first trial step 1e-5 s,
 * later intervals from the controller's last step, the largest step --max-step (default
 * 0.05 s, vibrosync bench's), and dopri5's 4th-order dense output (contd5) at the 1 kHz
 * samples: all 20 states and the time of every sample into a preallocated array (40001 x 20),
 * reused between repetitions as vibrosync bench reuses its record. It takes vibrosync's steps
 * at the same rtol and max step (a port of numba_peer.py's dp54 loop, itself a port of
 * vibrosync's driver), so the accuracy of a setting is vibrosync's.
 *
 * Timed: the whole schedule (state reset, events, integration, sampling) per repetition,
 * CLOCK_MONOTONIC; the window analysis (model.py analyze, vibrosync's analysis.rs) is not.
 *
 *   c_peer [--rtol R] [--max-step H] [--repeat N] [--json FILE] [--libm-sincos] [--quiet]
 *
 * Build: gcc -O2 -march=x86-64 (or -march=native) -std=c11 -o c_peer c_peer.c -lm
 * (run.sh passes -DPEER_CFLAGS="..." and -DPEER_CPU_LEVEL="portable" or "native" so that
 * the JSON names the flags).
 */

#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef PEER_CFLAGS
#define PEER_CFLAGS "unknown"
#endif
/* "portable" (-march=x86-64) or "native" (-march=native): compare.py matches the row with the
 * vibrosync build of the same CPU level. */
#ifndef PEER_CPU_LEVEL
#define PEER_CPU_LEVEL "unknown"
#endif

#define N 20
#define PI 3.14159265358979323846
#define DURATION 40.0
#define SAMPLE_RATE 1000.0
#define FLUX_FLOOR 1e-100
#define FIRST_STEP 1e-5

/* ---------------------------------------------------------------------------------------- */
/* Parameters (model.py paper_fig9 and pack).                                                 */

typedef struct {
    /* M_b^-1 in its two 2 x 2 blocks: (x, theta) = (0, 3) and (y, psi) = (1, 2). */
    double mi00, mi03, mi33, mi11, mi12, mi22;
    double k[4], f[4];
    /* Rotors: m r, s m r, axial position c, J_0 = j_0 + m r^2, 1 / J_0, shaft damping. */
    double mr[2], smr[2], c[2], j0[2], ij0[2], fs[2], dir[2];
    /* Motors (dynamic induction): the currents i = A psi with A = [[a_s, -a_m], [-a_m, a_r]]. */
    double rs[2], rr[2], a_s[2], a_m[2], a_r[2], np_[2], usd[2], ws[2], tk[2], inv_lr[2],
        k_open[2];
} Params;

static void paper_fig9(Params *p) {
    const double body_mass = 230.0, j_psi = 67.0, j_theta = 67.0;
    const double l_psi = sqrt(j_psi / body_mass);
    const double r_psi[2] = {0.6, -0.6};
    double m00 = body_mass, m11 = body_mass, m22 = j_psi, m33 = j_theta, m03 = 0.0, m12 = 0.0;
    for (int i = 0; i < 2; i++) {
        const double mass = 7.6, radius = 0.042, inertia = 0.005;
        p->dir[i] = 1.0;
        p->c[i] = r_psi[i] * l_psi;
        p->mr[i] = mass * radius;
        p->smr[i] = p->dir[i] * mass * radius;
        p->j0[i] = inertia + mass * radius * radius;
        p->ij0[i] = 1.0 / p->j0[i];
        p->fs[i] = 0.003473;
        /* full_body_mass: rotors at (0, 0, c): m[0][3] += m c, m[1][2] -= m c. */
        m03 += mass * p->c[i];
        m12 -= mass * p->c[i];
    }
    double d1 = m00 * m33 - m03 * m03, d2 = m11 * m22 - m12 * m12;
    p->mi00 = m33 / d1;
    p->mi03 = -m03 / d1;
    p->mi33 = m00 / d1;
    p->mi11 = m22 / d2;
    p->mi12 = -m12 / d2;
    p->mi22 = m11 / d2;
    const double k[4] = {160e3, 160e3, 47e3, 47e3}, f[4] = {270.0, 270.0, 79.0, 79.0};
    for (int d = 0; d < 4; d++) {
        p->k[d] = k[d];
        p->f[d] = f[d];
    }
    for (int m = 0; m < 2; m++) {
        const double rs = 22.89, rr = 13.34, ls = 0.873, lr = 0.875, lm = 0.830, np_ = 3.0;
        const double det = ls * lr - lm * lm;
        p->rs[m] = rs;
        p->rr[m] = rr;
        p->a_s[m] = lr / det;
        p->a_m[m] = lm / det;
        p->a_r[m] = ls / det;
        p->np_[m] = np_;
        p->usd[m] = sqrt(2.0) * 198.0;
        p->ws[m] = 2.0 * PI * 45.0;
        p->tk[m] = 1.5 * np_ * lm / det;
        p->inv_lr[m] = 1.0 / lr;
        p->k_open[m] = lm / lr;
    }
}

/* The schedule: (t, motor, on). */
static const double EV_T[3] = {0.0, 3.0, 30.0};
static const int EV_M[3] = {0, 1, 1};
static const int EV_ON[3] = {1, 1, 0};
/* Intervals of the run (model.py intervals): [0, 3], [3, 30], [30, 40]. */
#define N_IV 3
static const double IV[N_IV][2] = {{0.0, 3.0}, {3.0, 30.0}, {30.0, 40.0}};

/* ---------------------------------------------------------------------------------------- */
/* sin and cos together: Cody-Waite reduction by pi/2 (fdlibm's two-part split) and the two   */
/* fdlibm kernels, as vibrosync's fastmath.rs; libm beyond |x| = 1e6 rad.                      */

static int use_libm = 0;
/* --sweep-point: samples before this time are neither interpolated nor stored. */
static double rec_from = 0.0;

static inline void sin_cos(double x, double *s, double *c) {
    if (use_libm || !(fabs(x) < 1e6)) {
        *s = sin(x);
        *c = cos(x);
        return;
    }
    const double two_over_pi = 0.63661977236758134308, pio2_1 = 1.57079632673412561417e+00,
                 pio2_1t = 6.07710050650619224932e-11, shift = 6755399441055744.0;
    double kf = (x * two_over_pi + shift) - shift;
    double r = (x - kf * pio2_1) - kf * pio2_1t;
    double z = r * r;
    double sn = r + r * z * (-1.66666666666666324348e-01 +
                             z * (8.33333333332248946124e-03 +
                                  z * (-1.98412698298579493134e-04 +
                                       z * (2.75573137070700676789e-06 +
                                            z * (-2.50507602534068634195e-08 +
                                                 z * 1.58969099521155010221e-10)))));
    double hz = 0.5 * z, w = 1.0 - hz;
    double pc = z * z * (4.16666666666666019037e-02 +
                         z * (-1.38888888888741095749e-03 +
                              z * (2.48015872894767294178e-05 +
                                   z * (-2.75573143513906633035e-07 +
                                        z * (2.08757232129817482790e-09 +
                                             z * -1.13596475577881948265e-11)))));
    double cs = w + (((1.0 - w) - hz) + pc);
    switch ((long long)kf & 3) {
    case 0: *s = sn; *c = cs; break;
    case 1: *s = cs; *c = -sn; break;
    case 2: *s = -sn; *c = -cs; break;
    default: *s = -cs; *c = sn; break;
    }
}

/* max and min of finite numbers, inline (libm's fmax and fmin are calls at -O2). */
static inline double max2(double a, double b) { return a > b ? a : b; }
static inline double min2(double a, double b) { return a < b ? a : b; }

/* ---------------------------------------------------------------------------------------- */
/* Right-hand side.                                                                           */

static long long n_rhs;

static inline double motor(const Params *p, int m, int on, double w, const double *psi,
                           double *dpsi) {
    const double psd = psi[0], psq = psi[1], prd = psi[2], prq = psi[3];
    const double slip = p->ws[m] - p->np_[m] * w;
    if (on) {
        double isd = p->a_s[m] * psd - p->a_m[m] * prd;
        double isq = p->a_s[m] * psq - p->a_m[m] * prq;
        double ird = p->a_r[m] * prd - p->a_m[m] * psd;
        double irq = p->a_r[m] * prq - p->a_m[m] * psq;
        dpsi[0] = p->usd[m] - p->rs[m] * isd + p->ws[m] * psq;
        dpsi[1] = -p->rs[m] * isq - p->ws[m] * psd;
        dpsi[2] = -p->rr[m] * ird + slip * prq;
        dpsi[3] = -p->rr[m] * irq - slip * prd;
        return p->tk[m] * (psq * prd - psd * prq);
    }
    double drd = -p->rr[m] * p->inv_lr[m] * prd + slip * prq;
    double drq = -p->rr[m] * p->inv_lr[m] * prq - slip * prd;
    dpsi[0] = p->k_open[m] * drd;
    dpsi[1] = p->k_open[m] * drq;
    dpsi[2] = drd;
    dpsi[3] = drq;
    return 0.0;
}

/* M_b^-1 v for v in (x, y, psi, theta). */
static inline void minv(const Params *p, const double v[4], double out[4]) {
    out[0] = p->mi00 * v[0] + p->mi03 * v[3];
    out[1] = p->mi11 * v[1] + p->mi12 * v[2];
    out[2] = p->mi12 * v[1] + p->mi22 * v[2];
    out[3] = p->mi03 * v[0] + p->mi33 * v[3];
}

static void rhs(const Params *restrict p, const int on[2], const double *restrict y,
                double *restrict dy) {
    n_rhs++;
    double te[2];
    te[0] = motor(p, 0, on[0], y[10], y + 12, dy + 12);
    te[1] = motor(p, 1, on[1], y[11], y + 16, dy + 16);
    double f[4];
    for (int d = 0; d < 4; d++)
        f[d] = -p->f[d] * y[4 + d] - p->k[d] * y[d];
    double b[2][4], w[2][4], r[2];
    for (int i = 0; i < 2; i++) {
        double sn, cs;
        sin_cos(p->dir[i] * y[8 + i], &sn, &cs);
        const double smr = p->smr[i], om = y[10 + i];
        b[i][0] = -smr * sn;
        b[i][1] = smr * cs;
        b[i][2] = -smr * p->c[i] * cs;
        b[i][3] = -smr * p->c[i] * sn;
        const double mw2 = p->mr[i] * om * om, mwc = mw2 * p->c[i];
        f[0] += mw2 * cs;
        f[1] += mw2 * sn;
        f[2] -= mwc * sn;
        f[3] += mwc * cs;
        minv(p, b[i], w[i]);
        /* Friction torque and gravity are zero on paper-fig9. */
        r[i] = te[i] - p->fs[i] * om;
    }
    /* u = M_b^-1 f, S x = r - B^T u, qdd = u - W x. */
    double u[4];
    minv(p, f, u);
    double s00 = p->j0[0], s11 = p->j0[1], s01 = 0.0;
    for (int d = 0; d < 4; d++) {
        r[0] -= b[0][d] * u[d];
        r[1] -= b[1][d] * u[d];
        s00 -= b[0][d] * w[0][d];
        s11 -= b[1][d] * w[1][d];
        s01 -= b[1][d] * w[0][d];
    }
    const double inv_det = 1.0 / (s00 * s11 - s01 * s01);
    const double x0 = (s11 * r[0] - s01 * r[1]) * inv_det;
    const double x1 = (s00 * r[1] - s01 * r[0]) * inv_det;
    for (int d = 0; d < 4; d++) {
        dy[d] = y[4 + d];
        dy[4 + d] = u[d] - w[0][d] * x0 - w[1][d] * x1;
    }
    dy[8] = y[10];
    dy[9] = y[11];
    dy[10] = x0;
    dy[11] = x1;
}

/* ---------------------------------------------------------------------------------------- */
/* Dormand-Prince 5(4) (dopri5 coefficients, as vibrosync's integrator/dp54.rs).               */

static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                    A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                    A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
static const double A71 = 35.0 / 384.0, A73 = 500.0 / 1113.0, A74 = 125.0 / 192.0,
                    A75 = -2187.0 / 6784.0, A76 = 11.0 / 84.0;
static const double E1 = 71.0 / 57600.0, E3 = -71.0 / 16695.0, E4 = 71.0 / 1920.0,
                    E5 = -17253.0 / 339200.0, E6 = 22.0 / 525.0, E7 = -1.0 / 40.0;
static const double D1 = -12715105075.0 / 11282082432.0, D3 = 87487479700.0 / 32700410799.0,
                    D4 = -10690763975.0 / 1880347072.0, D5 = 701980252875.0 / 199316789632.0,
                    D6 = -1453857185.0 / 822651844.0, D7 = 69997945.0 / 29380423.0;
/* dopri5's controller. */
static const double SAFE = 0.9, BETA = 0.04, FACC1 = 1.0 / 0.2, FACC2 = 1.0 / 10.0;

typedef struct {
    double h;       /* trial step carried between intervals (0: none yet) */
    double err_old; /* the stabilized controller's previous error */
    long long steps, rejected;
} Ctl;

typedef struct {
    double rtol, max_step;
    double w_rel[N], w_abs[N];
} Tol;

typedef struct {
    long ns;     /* samples of the grid */
    double dt;   /* sample interval */
    double *t;   /* ns sample times */
    double *y;   /* ns x N states, row-major */
} Record;

/* Integrates y from t0 to t1 in place with the motors `on`; writes the samples of the
 * interval from grid index nxt; returns the next index. Returns -1 on a failed step. */
static long integrate(const Params *restrict p, const int on[2], const Tol *restrict tol,
                      Ctl *restrict ctl, Record *restrict rec, long nxt, double *restrict y,
                      double t0, double t1) {
    double k1[N], k2[N], k3[N], k4[N], k5[N], k6[N], k7[N], yt[N], yn[N];
    double c0[N], c1[N], c2[N], c3[N], c4[N];
    const double dt = rec->dt;
    const long ns = rec->ns;
    /* A sample exactly at t0 belongs to this interval (after its events). */
    while (nxt < ns && nxt * dt <= t0 + 1e-12) {
        if (fabs(nxt * dt - t0) <= 1e-12) {
            rec->t[nxt] = nxt * dt;
            memcpy(rec->y + nxt * N, y, sizeof(double) * N);
        }
        nxt++;
    }
    if (t1 <= t0)
        return nxt;
    double t = t0;
    rhs(p, on, y, k1);
    double h = ctl->h > 0.0 ? ctl->h : FIRST_STEP;
    if (h > tol->max_step)
        h = tol->max_step;
    int rejected = 0;
    const double expo1 = 0.2 - BETA * 0.75;
    for (;;) {
        const int last = t + h >= t1 - 1e-12 * max2(fabs(t1), 1.0);
        if (last)
            h = t1 - t;
        for (int i = 0; i < N; i++)
            yt[i] = y[i] + h * (A21 * k1[i]);
        rhs(p, on, yt, k2);
        for (int i = 0; i < N; i++)
            yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        rhs(p, on, yt, k3);
        for (int i = 0; i < N; i++)
            yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        rhs(p, on, yt, k4);
        for (int i = 0; i < N; i++)
            yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        rhs(p, on, yt, k5);
        for (int i = 0; i < N; i++)
            yt[i] = y[i] +
                    h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        rhs(p, on, yt, k6);
        for (int i = 0; i < N; i++)
            yn[i] = y[i] +
                    h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        rhs(p, on, yn, k7);
        double err = 0.0;
        for (int i = 0; i < N; i++) {
            double e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] +
                            E7 * k7[i]);
            double sc = tol->w_rel[i] * max2(fabs(y[i]), fabs(yn[i])) + tol->w_abs[i];
            double q = e / sc;
            err += q * q;
        }
        err = sqrt(err / N);
        if (!isfinite(err)) {
            ctl->rejected++;
            rejected = 1;
            h *= 0.1;
            if (h < 1e-14 * max2(fabs(t), 1.0)) {
                fprintf(stderr, "error: non-finite state at t = %g s\n", t);
                return -1;
            }
            continue;
        }
        const double fac11 = pow(err, expo1);
        if (err <= 1.0) {
            double fac = fac11 / pow(ctl->err_old, BETA) / SAFE;
            fac = fac < FACC2 ? FACC2 : (fac > FACC1 ? FACC1 : fac);
            ctl->err_old = max2(err, 1e-4);
            for (int i = 0; i < N; i++) {
                const double ydiff = yn[i] - y[i], bspl = h * k1[i] - ydiff;
                c0[i] = y[i];
                c1[i] = ydiff;
                c2[i] = bspl;
                c3[i] = ydiff - h * k7[i] - bspl;
                c4[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] +
                             D7 * k7[i]);
            }
            memcpy(y, yn, sizeof yn);
            memcpy(k1, k7, sizeof k7);
            ctl->steps++;
            /* Samples in (t, t + h]; the one at t1 belongs to the next interval unless t1
             * ends the run. */
            const double t_end = last ? t1 : t + h;
            while (nxt < ns) {
                const double ts = nxt * dt;
                if (ts > t_end + 1e-9 * dt || (ts >= t1 - 1e-12 && t1 < DURATION))
                    break;
                if (ts < rec_from - 1e-9) {
                    /* --sweep-point: only the steady window's samples are wanted. */
                    nxt++;
                    continue;
                }
                const double s = (min2(max2(ts, t), t_end) - t) / h, s1 = 1.0 - s;
                double *out = rec->y + nxt * N;
                for (int i = 0; i < N; i++)
                    out[i] = c0[i] + s * (c1[i] + s1 * (c2[i] + s * (c3[i] + s1 * c4[i])));
                rec->t[nxt] = ts;
                nxt++;
            }
            /* A switched-off motor's fluxes below FLUX_FLOOR become zero (vibrosync's
             * after_step; it never acts within 40 s). */
            int changed = 0;
            for (int m = 0; m < 2; m++) {
                if (on[m])
                    continue;
                double *q = y + 12 + 4 * m;
                int nz = q[0] != 0.0 || q[1] != 0.0 || q[2] != 0.0 || q[3] != 0.0;
                if (nz && fabs(q[2]) < FLUX_FLOOR && fabs(q[3]) < FLUX_FLOOR) {
                    q[0] = q[1] = q[2] = q[3] = 0.0;
                    changed = 1;
                }
            }
            if (changed)
                rhs(p, on, y, k1);
            if (last) {
                /* Keep the step the controller wanted, not the clipped last one. */
                if (h > ctl->h)
                    ctl->h = h;
                return nxt;
            }
            t += h;
            double hn = h / fac;
            if (hn > tol->max_step)
                hn = tol->max_step;
            if (rejected && hn > h)
                hn = h;
            rejected = 0;
            ctl->h = hn;
            h = hn;
        } else {
            ctl->rejected++;
            rejected = 1;
            h /= min2(FACC1, fac11 / SAFE);
            if (h < 1e-14 * max2(fabs(t), 1.0)) {
                fprintf(stderr, "error: step size underflow at t = %g s\n", t);
                return -1;
            }
        }
    }
}

/* One run of the whole schedule into rec; returns 0 on success. */
static int simulate(const Params *p, const Tol *tol, Record *rec, Ctl *ctl) {
    double y[N] = {0.0}; /* body at rest, rotors at angle 0 and speed 0, fluxes zero */
    int on[2] = {0, 0};
    ctl->h = 0.0;
    ctl->err_old = 1e-4;
    ctl->steps = ctl->rejected = 0;
    n_rhs = 0;
    long nxt = 0;
    for (int k = 0; k < N_IV; k++) {
        const double t0 = IV[k][0], t1 = IV[k][1];
        for (int e = 0; e < 3; e++) {
            if (EV_T[e] != t0)
                continue;
            const int m = EV_M[e];
            if (!EV_ON[e]) {
                /* open_stator_flux: zero stator current for the present rotor flux. */
                double *q = y + 12 + 4 * m;
                q[0] = p->k_open[m] * q[2];
                q[1] = p->k_open[m] * q[3];
            }
            on[m] = EV_ON[e];
        }
        nxt = integrate(p, on, tol, ctl, rec, nxt, y, t0, t1);
        if (nxt < 0)
            return -1;
    }
    return nxt == rec->ns ? 0 : -1;
}

/* One point of the `paper-regions` sweep as `vibrosync sweep` runs it: both motors on at
 * t = 0 for 25 s, rotor 2 starting at 0.3 rad, only the steady window's samples (21-25 s)
 * interpolated and stored (--sweep-point; the machine is paper-fig9's, r_psi = 0.6, eta = 1:
 * the cost of a run is set by the flux modes' stability limit, the same over the sweep's
 * plane). Returns the mean speed of rotor 1 over the window in r/min (NAN on failure). */
static double sweep_point(const Params *p, const Tol *tol, Record *rec, Ctl *ctl) {
    double y[N] = {0.0};
    y[9] = 0.3;
    int on[2] = {1, 1};
    ctl->h = 0.0;
    ctl->err_old = 1e-4;
    ctl->steps = ctl->rejected = 0;
    n_rhs = 0;
    rec_from = 21.0;
    long nxt = integrate(p, on, tol, ctl, rec, 0, y, 0.0, 25.0);
    rec_from = 0.0;
    if (nxt < 0)
        return NAN;
    double sum = 0.0;
    long n = 0;
    for (long k = (long)(21.0 / rec->dt + 0.5); k < nxt; k++, n++)
        sum += rec->y[k * N + 10];
    return n ? sum / n * 30.0 / PI : NAN;
}

/* ---------------------------------------------------------------------------------------- */
/* The window analysis (model.py analyze, vibrosync's analysis.rs analyze_window).            */

typedef struct {
    double interval[2], window[2], speed[2], phase, drift, spread;
    int synchronized;
} Window;

static double slope(const double *x, const double *y, long n) {
    if (n < 2)
        return 0.0;
    double mx = 0.0, my = 0.0;
    for (long i = 0; i < n; i++) {
        mx += x[i];
        my += y[i];
    }
    mx /= n;
    my /= n;
    double sxy = 0.0, sxx = 0.0;
    for (long i = 0; i < n; i++) {
        sxy += (x[i] - mx) * (y[i] - my);
        sxx += (x[i] - mx) * (x[i] - mx);
    }
    return sxy / sxx;
}

static void analyze(const Record *rec, Window out[N_IV]) {
    const double eps = 1e-9, rpm = 60.0 / (2.0 * PI), deg = 180.0 / PI;
    double *ts = malloc(sizeof(double) * rec->ns), *p1 = malloc(sizeof(double) * rec->ns),
           *p2 = malloc(sizeof(double) * rec->ns), *d = malloc(sizeof(double) * rec->ns);
    if (!ts || !p1 || !p2 || !d) {
        fprintf(stderr, "error: out of memory\n");
        exit(1);
    }
    for (int k = 0; k < N_IV; k++) {
        const double t0 = IV[k][0], t1 = IV[k][1], len = t1 - t0;
        const double w = len >= 8.0 ? 4.0 : 0.5 * len, a = t1 - w, b = t1;
        long n = 0;
        for (long s = 0; s < rec->ns; s++) {
            if (rec->t[s] >= a - eps && rec->t[s] <= b + eps) {
                ts[n] = rec->t[s];
                p1[n] = rec->y[s * N + 8];
                p2[n] = rec->y[s * N + 9];
                d[n] = (p1[n] - p2[n]) * deg;
                n++;
            }
        }
        Window *o = &out[k];
        o->interval[0] = t0;
        o->interval[1] = t1;
        o->window[0] = a;
        o->window[1] = b;
        o->speed[0] = slope(ts, p1, n) * rpm;
        o->speed[1] = slope(ts, p2, n) * rpm;
        double sum = 0.0, lo = INFINITY, hi = -INFINITY;
        for (long i = 0; i < n; i++) {
            sum += d[i];
            lo = fmin(lo, d[i]);
            hi = fmax(hi, d[i]);
        }
        double ph = fmod(sum / n, 360.0);
        if (ph < 0.0)
            ph += 360.0;
        if (ph >= 360.0)
            ph = 0.0;
        o->phase = ph;
        o->drift = slope(ts, d, n) * (b - a);
        o->spread = hi - lo;
        o->synchronized = fabs(o->drift) <= 5.0 && o->spread <= 90.0;
    }
    free(ts);
    free(p1);
    free(p2);
    free(d);
}

/* ---------------------------------------------------------------------------------------- */
/* Command line, timing, JSON.                                                                */

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double parse_num(const char *opt, const char *v, double lo, double hi,
                        const char *rule) {
    char *end;
    errno = 0;
    double x = strtod(v, &end);
    if (errno || end == v || *end || !isfinite(x) || x < lo || x > hi) {
        fprintf(stderr, "error: %s: invalid value '%s': %s\n", opt, v, rule);
        exit(2);
    }
    return x;
}

static void usage(FILE *f) {
    fprintf(f, "usage: c_peer [--rtol R] [--max-step H] [--repeat N] [--json FILE] "
               "[--libm-sincos] [--quiet]\n"
               "  paper-fig9 with Dormand-Prince 5(4) (vibrosync's dp54 loop) in C.\n"
               "  --rtol R        relative tolerance, in [1e-14, 1e-2] (default 1e-4)\n"
               "  --max-step H    largest step in s, >= 1e-5 (default 0.05)\n"
               "  --repeat N      timed runs, in [1, 100000] (default 20)\n"
               "  --json FILE     write the results as JSON (written to FILE.tmp, renamed)\n"
               "  --libm-sincos   libm's sin and cos instead of the fdlibm kernels\n"
               "  --quiet         print nothing but errors\n"
               "  --sweep-point   time one point of the paper-regions sweep instead (both\n"
               "                  motors on for 25 s, only the 21-25 s window's samples)\n");
}

int main(int argc, char **argv) {
    double rtol = 1e-4, max_step = 0.05;
    long repeat = 20;
    const char *json = NULL;
    int quiet = 0, sweep = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--rtol") && has) {
            rtol = parse_num("--rtol", argv[++i], 1e-14, 1e-2, "must lie within [1e-14, 1e-2]");
        } else if (!strcmp(a, "--max-step") && has) {
            max_step = parse_num("--max-step", argv[++i], 1e-5, INFINITY, "must be >= 1e-5 s");
        } else if (!strcmp(a, "--repeat") && has) {
            const char *v = argv[++i];
            double r = parse_num("--repeat", v, 1, 100000, "must be an integer in [1, 100000]");
            if (r != floor(r)) {
                fprintf(stderr, "error: --repeat: invalid value '%s': must be an integer in "
                                "[1, 100000]\n", v);
                return 2;
            }
            repeat = (long)r;
        } else if (!strcmp(a, "--json") && has) {
            json = argv[++i];
        } else if (!strcmp(a, "--libm-sincos")) {
            use_libm = 1;
        } else if (!strcmp(a, "--quiet")) {
            quiet = 1;
        } else if (!strcmp(a, "--sweep-point")) {
            sweep = 1;
        } else if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "error: %s: %s\n", a,
                    has || a[0] != '-' ? "unknown argument" : "needs a value");
            usage(stderr);
            return 2;
        }
    }

    Params p;
    paper_fig9(&p);
    Tol tol;
    tol.rtol = rtol;
    tol.max_step = max_step;
    /* vibrosync's nominal scales: 1e-3 body coordinates, 1e-1 velocities, 1 rad angles
     * (absolute), 100 rad/s speeds, 1 Wb fluxes. */
    for (int i = 0; i < N; i++) {
        double scale = i < 4 ? 1e-3 : i < 8 ? 1e-1 : i < 10 ? 1.0 : i < 12 ? 100.0 : 1.0;
        tol.w_rel[i] = (i == 8 || i == 9) ? 0.0 : rtol;
        tol.w_abs[i] = rtol * scale;
    }
    Record rec;
    rec.dt = 1.0 / SAMPLE_RATE;
    rec.ns = (long)floor(DURATION / rec.dt + 1e-9) + 1;
    rec.t = malloc(sizeof(double) * rec.ns);
    rec.y = malloc(sizeof(double) * rec.ns * N);
    double *walls = malloc(sizeof(double) * repeat);
    if (!rec.t || !rec.y || !walls) {
        fprintf(stderr, "error: out of memory\n");
        return 1;
    }
    Ctl ctl = {0};
    if (sweep) {
        double speed = NAN;
        for (long r = 0; r < repeat; r++) {
            struct timespec a, b;
            clock_gettime(CLOCK_MONOTONIC, &a);
            speed = sweep_point(&p, &tol, &rec, &ctl);
            clock_gettime(CLOCK_MONOTONIC, &b);
            if (!isfinite(speed)) {
                fprintf(stderr, "error: the integration failed (rtol %g, max step %g s)\n", rtol,
                        max_step);
                return 1;
            }
            walls[r] = 1e3 * (b.tv_sec - a.tv_sec) + 1e-6 * (b.tv_nsec - a.tv_nsec);
        }
        qsort(walls, repeat, sizeof(double), cmp_double);
        double med = repeat % 2 ? walls[repeat / 2]
                                : 0.5 * (walls[repeat / 2 - 1] + walls[repeat / 2]);
        printf("sweep point: rtol %g, median %.3f ms, min %.3f ms, %lld RHS evaluations, "
               "%lld steps, %lld rejected, rotor 1 at %.6f r/min over 21-25 s\n",
               rtol, med, walls[0], n_rhs, ctl.steps, ctl.rejected, speed);
        return 0;
    }
    for (long r = 0; r < repeat; r++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        int ok = simulate(&p, &tol, &rec, &ctl);
        clock_gettime(CLOCK_MONOTONIC, &b);
        if (ok != 0) {
            fprintf(stderr, "error: the integration failed (rtol %g, max step %g s)\n", rtol,
                    max_step);
            return 1;
        }
        walls[r] = 1e3 * (b.tv_sec - a.tv_sec) + 1e-6 * (b.tv_nsec - a.tv_nsec);
    }
    Window win[N_IV];
    analyze(&rec, win);
    double *sorted = malloc(sizeof(double) * repeat);
    if (!sorted) {
        fprintf(stderr, "error: out of memory\n");
        return 1;
    }
    memcpy(sorted, walls, sizeof(double) * repeat);
    qsort(sorted, repeat, sizeof(double), cmp_double);
    double med = repeat % 2 ? sorted[repeat / 2]
                            : 0.5 * (sorted[repeat / 2 - 1] + sorted[repeat / 2]);
    double mn = sorted[0];

    if (json) {
        size_t L = strlen(json) + 8;
        char *tmp = malloc(L);
        if (!tmp) {
            fprintf(stderr, "error: out of memory\n");
            return 1;
        }
        snprintf(tmp, L, "%s.tmp", json);
        FILE *f = fopen(tmp, "w");
        if (!f) {
            fprintf(stderr, "error: --json: cannot write %s: %s\n", tmp, strerror(errno));
            return 1;
        }
        fprintf(f, "{\n  \"peer\": \"C DP54 (port of vibrosync's loop, %s)\",\n", PEER_CFLAGS);
        fprintf(f, "  \"method\": \"dp54 loop in C, %s\",\n",
                use_libm ? "libm sin/cos" : "fdlibm-kernel sin/cos");
        fprintf(f, "  \"rtol\": %.17g,\n", rtol);
        fprintf(f, "  \"atol\": \"vibrosync's error scale: rtol (|y| + nominal scale), phi "
                   "absolute\",\n");
        fprintf(f, "  \"max_step\": %.17g,\n  \"repeat\": %ld,\n", max_step, repeat);
        fprintf(f, "  \"wall_ms_median\": %.17g,\n  \"wall_ms_min\": %.17g,\n", med, mn);
        fprintf(f, "  \"wall_ms_all\": [");
        for (long r = 0; r < repeat; r++)
            fprintf(f, "%s%.17g", r ? ", " : "", walls[r]);
        fprintf(f, "],\n  \"rhs_evaluations\": %lld,\n  \"steps\": %lld,\n", n_rhs, ctl.steps);
        fprintf(f, "  \"rejected\": %lld,\n  \"samples\": %ld,\n  \"states\": %d,\n",
                ctl.rejected, rec.ns, N);
        fprintf(f, "  \"windows\": [\n");
        for (int k = 0; k < N_IV; k++) {
            const Window *w = &win[k];
            fprintf(f,
                    "    {\"interval\": [%.17g, %.17g], \"window\": [%.17g, %.17g], "
                    "\"speed_rpm\": [%.17g, %.17g], \"phase_deg\": [%.17g], "
                    "\"phase_drift_deg\": [%.17g], \"phase_spread_deg\": [%.17g], "
                    "\"synchronized\": %s}%s\n",
                    w->interval[0], w->interval[1], w->window[0], w->window[1], w->speed[0],
                    w->speed[1], w->phase, w->drift, w->spread,
                    w->synchronized ? "true" : "false", k + 1 < N_IV ? "," : "");
        }
        fprintf(f, "  ],\n  \"compiler\": \"%s\",\n  \"cflags\": \"%s\",\n",
#ifdef __VERSION__
                __VERSION__,
#else
                "unknown",
#endif
                PEER_CFLAGS);
        fprintf(f, "  \"cpu_level\": \"%s\",\n", PEER_CPU_LEVEL);
        fprintf(f, "  \"sincos\": \"%s\"\n}\n", use_libm ? "libm" : "fdlibm kernels");
        if (fclose(f) != 0 || rename(tmp, json) != 0) {
            fprintf(stderr, "error: --json: cannot write %s: %s\n", json, strerror(errno));
            remove(tmp);
            return 1;
        }
        free(tmp);
    }
    if (!quiet) {
        printf("C DP54 (%s), rtol %g, max step %g s: median %.3f ms, min %.3f ms over %ld runs, "
               "%lld RHS evaluations, %lld steps, %lld rejected\n",
               PEER_CFLAGS, rtol, max_step, med, mn, repeat, n_rhs, ctl.steps, ctl.rejected);
        for (int k = 0; k < N_IV; k++) {
            const Window *w = &win[k];
            printf("  [%g, %g] window [%g, %g]: %.6f / %.6f r/min, phase %.6f deg%s\n",
                   w->interval[0], w->interval[1], w->window[0], w->window[1], w->speed[0],
                   w->speed[1], w->phase, w->synchronized ? "" : " (not synchronized)");
        }
    }
    free(sorted);
    free(walls);
    free(rec.t);
    free(rec.y);
    return 0;
}
