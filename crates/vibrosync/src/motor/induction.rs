//! The three-phase induction motor: the dynamic dq model (four flux linkages as states), its
//! steady state, eq. (18), and the quasi-static model (the torque of eq. 18 at the
//! instantaneous speed, no states). The dynamic and the quasi-static model are the two
//! [`MotorModel`]s of this one kind (module docs of [`crate::motor`]).
//!
//! Conventions (model-notes §5): space vectors are amplitude-invariant, the reference frame
//! rotates synchronously with the supply at `omega_s = 2 pi f`, the stator voltage is
//! `u_sd = sqrt(2) U`, `u_sq = 0`, the torque is `T_e = 1.5 n_p (psi_sd i_sq - psi_sq i_sd)`
//! and the stator RMS current is `|i_s| / sqrt(2)`. In this frame the flux linkages are
//! constant in steady state.
//!
//! The dq equations (flux derivatives, torque, currents) are written once, in
//! [`InductionPrepared::dq`]; the right-hand side uses it, the implicit solve of `ark436`
//! ([`Prepared::solve_implicit`]) documents its linear structure next to the solve.

use super::{Check, Kind, MotorModel, MotorOutput, Prepared, StateInfo};
use crate::provenance::Source;
use crate::spec::MotorSpec;

/// Flux linkage below which the fluxes of a switched-off motor are set to zero, Wb (about 200
/// rotor time constants after switch-off for O(1) Wb fluxes).
pub const FLUX_FLOOR: f64 = 1e-100;

/// Electrical parameters of one induction motor (per phase, referred to the stator).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct InductionParams {
    /// R_s, ohm.
    pub rs: f64,
    /// R_r, ohm.
    pub rr: f64,
    /// L_s, H.
    pub ls: f64,
    /// L_r, H.
    pub lr: f64,
    /// L_m, H.
    pub lm: f64,
    /// n_p, pole pairs.
    pub pole_pairs: f64,
    /// U, RMS phase voltage, V.
    pub voltage_rms: f64,
    /// omega_s = 2 pi f, supply angular frequency, rad/s.
    pub omega_s: f64,
}

impl InductionParams {
    /// D = L_s L_r - L_m^2 (> 0 by validation).
    fn det(&self) -> f64 {
        self.ls * self.lr - self.lm * self.lm
    }

    /// Synchronous mechanical speed omega_s / n_p, rad/s.
    pub fn synchronous_speed(&self) -> f64 {
        self.omega_s / self.pole_pairs
    }

    /// Stator and rotor currents (i_sd, i_sq, i_rd, i_rq) from the flux linkages.
    pub fn currents(&self, psi: &[f64; 4]) -> [f64; 4] {
        let d = self.det();
        [
            (self.lr * psi[0] - self.lm * psi[2]) / d,
            (self.lr * psi[1] - self.lm * psi[3]) / d,
            (self.ls * psi[2] - self.lm * psi[0]) / d,
            (self.ls * psi[3] - self.lm * psi[1]) / d,
        ]
    }

    /// Magnetic energy 0.75 (psi_s . i_s + psi_r . i_r), J.
    pub fn magnetic_energy(&self, psi: &[f64; 4]) -> f64 {
        let i = self.currents(psi);
        0.75 * (psi[0] * i[0] + psi[1] * i[1] + psi[2] * i[2] + psi[3] * i[3])
    }

    /// Stator flux that makes the stator current zero for the given rotor flux: the state right
    /// after the inverter output is disabled (open stator, model-notes §4).
    pub fn open_stator_flux(&self, psi: &[f64; 4]) -> [f64; 4] {
        let k = self.lm / self.lr;
        [k * psi[2], k * psi[3], psi[2], psi[3]]
    }

    /// The steady-state phasors at constant mechanical speed `omega_m`: the complex solution
    /// of the flux equations with d/dt = 0, as (u_s, i_s, i_r) with u_s = (sqrt(2) U, 0).
    fn steady_phasors(&self, omega_m: f64) -> (Complex, Complex, Complex) {
        // Complex arithmetic by hand: (re, im).
        let ws = self.omega_s;
        let wsl = ws - self.pole_pairs * omega_m;
        // i_r = -j wsl L_m i_s / (R_r + j wsl L_r)  =>  i_r = g i_s
        let g = cdiv((0.0, -wsl * self.lm), (self.rr, wsl * self.lr));
        // u = (R_s + j ws L_s) i_s + j ws L_m i_r = z i_s
        let z = cadd((self.rs, ws * self.ls), cmul((0.0, ws * self.lm), g));
        let u = (std::f64::consts::SQRT_2 * self.voltage_rms, 0.0);
        let is = cdiv(u, z);
        let ir = cmul(g, is);
        (u, is, ir)
    }

    /// Steady state of the dq model at constant mechanical speed `omega_m`
    /// (the phasor solution with d/dt = 0): torque, stator RMS current and powers.
    pub fn steady_state(&self, omega_m: f64) -> MotorOutput {
        let (u, is, ir) = self.steady_phasors(omega_m);
        let psis = cadd(cmul((self.ls, 0.0), is), cmul((self.lm, 0.0), ir));
        let torque = 1.5 * self.pole_pairs * (psis.0 * is.1 - psis.1 * is.0);
        let is2 = is.0 * is.0 + is.1 * is.1;
        let ir2 = ir.0 * ir.0 + ir.1 * ir.1;
        MotorOutput {
            torque,
            current_rms: (is2 / 2.0).sqrt(),
            power_in: 1.5 * u.0 * is.0,
            copper_loss: 1.5 * (self.rs * is2 + self.rr * ir2),
        }
    }

    /// Steady-state flux linkages at constant speed (the initial state of a motor switched on
    /// at that speed is not this; it is used by tests and by the theory).
    pub fn steady_fluxes(&self, omega_m: f64) -> [f64; 4] {
        let (_, is, ir) = self.steady_phasors(omega_m);
        let psis = cadd(cmul((self.ls, 0.0), is), cmul((self.lm, 0.0), ir));
        let psir = cadd(cmul((self.lm, 0.0), is), cmul((self.lr, 0.0), ir));
        [psis.0, psis.1, psir.0, psir.1]
    }

    /// Eq. (18): T_e0 = k (omega_s - omega_0) / (a_2 omega_0^2 + a_1 omega_0 + a_0) with
    /// omega_0 = n_p omega_m the rotor electrical speed and `T_si` read as T_s (model-notes §2).
    pub fn torque_eq18(&self, omega_m: f64) -> f64 {
        let (k, a0, a1, a2) = self.eq18_coefficients();
        let w0 = self.pole_pairs * omega_m;
        k * (self.omega_s - w0) / (a2 * w0 * w0 + a1 * w0 + a0)
    }

    /// Eq. (18): k_e0 = k [-a_2 w0^3 + 2 a_2 w_s w0^2 + (a_1 w_s + a_0) w0] / (den)^2, the
    /// stiffness of eq. (17): T_e = T_e0 - k_e0 eps, i.e. k_e0 = -omega_m dT_e0/domega_m.
    pub fn torque_slope_eq18(&self, omega_m: f64) -> f64 {
        let (k, a0, a1, a2) = self.eq18_coefficients();
        let w0 = self.pole_pairs * omega_m;
        let ws = self.omega_s;
        let den = a2 * w0 * w0 + a1 * w0 + a0;
        k * (-a2 * w0.powi(3) + 2.0 * a2 * ws * w0 * w0 + (a1 * ws + a0) * w0) / (den * den)
    }

    /// The constants k, a_0, a_1, a_2 of eq. (18).
    pub fn eq18_coefficients(&self) -> (f64, f64, f64, f64) {
        let ts = self.ls / self.rs;
        let tr = self.lr / self.rr;
        let sigma = 1.0 - self.lm * self.lm / (self.ls * self.lr);
        let ws = self.omega_s;
        let k = 3.0 * self.pole_pairs * self.lm * self.lm * self.voltage_rms * self.voltage_rms
            / (self.rs * self.rs * self.rr);
        let p = 1.0 - ws * ws * ts * tr * sigma;
        let a0 = p * p + ws * ws * (tr + ts) * (tr + ts);
        let a1 = 2.0 * p * ws * ts * tr * sigma - 2.0 * ws * (tr + ts) * tr;
        let a2 = tr * tr + ws * ws * ts * ts * tr * tr * sigma * sigma;
        (k, a0, a1, a2)
    }
}

impl Kind for InductionParams {
    const NAME: &'static str = "induction";
    const ADJECTIVE: &'static str = "an induction-motor";
    const SPEC_FIELDS: &'static [&'static str] = crate::spec::INDUCTION_MOTOR_FIELDS;
    const STATES: &'static [StateInfo] = &[
        StateInfo {
            name: "psi_sd",
            unit: "Wb",
            scale: 1.0,
        },
        StateInfo {
            name: "psi_sq",
            unit: "Wb",
            scale: 1.0,
        },
        StateInfo {
            name: "psi_rd",
            unit: "Wb",
            scale: 1.0,
        },
        StateInfo {
            name: "psi_rq",
            unit: "Wb",
            scale: 1.0,
        },
    ];
    const NO_LOAD_SPEED_NAME: &'static str = "synchronous speed";
    const CURRENT_NAME: &'static str = "stator current (RMS)";
    const NO_LOAD_SPEED_KEY: &'static str = "synchronous_speed";
    type Prepared = InductionPrepared;

    /// rs, rr, ls, lr, lm, frequency > 0; voltage_rms >= 0; lm < min(ls, lr) (so that
    /// D = L_s L_r - L_m^2 > 0); pole_pairs >= 1.
    ///
    /// With a `[motor.nameplate]` and none of rs, rr, ls, lr, lm, pole_pairs, the circuit is
    /// fitted to the nameplate ([`super::nameplate`]); with some of them, all are required.
    fn from_spec(spec: &MotorSpec, path: &dyn Fn(&str) -> String, check: &mut Check) -> Self {
        if let Some(np) = &spec.nameplate {
            if !super::nameplate::circuit_given(spec) {
                return super::nameplate::fitted_params(spec, np, path, check);
            }
        }
        let with_nameplate = spec.nameplate.is_some();
        let mut get = |f: &str, v: Option<f64>| {
            if v.is_none() {
                if with_nameplate && crate::spec::INDUCTION_CIRCUIT_FIELDS.contains(&f) {
                    check.err(
                        path(f),
                        "missing",
                        "is required: the circuit is given in part; give all of rs, rr, ls, lr, \
                         lm, pole_pairs, or none of them (then they are fitted to \
                         [motor.nameplate])",
                    );
                } else {
                    check.required(&path(f), None, Self::NAME);
                }
            }
            v
        };
        let rs = get("rs", spec.rs);
        let rr = get("rr", spec.rr);
        let ls = get("ls", spec.ls);
        let lr = get("lr", spec.lr);
        let lm = get("lm", spec.lm);
        let pole_pairs = get("pole_pairs", spec.pole_pairs.map(f64::from));
        let voltage_rms = get("voltage_rms", spec.voltage_rms);
        let frequency = get("frequency", spec.frequency);
        for (f, v) in [
            ("rs", rs),
            ("rr", rr),
            ("ls", ls),
            ("lr", lr),
            ("lm", lm),
            ("frequency", frequency),
        ] {
            if let Some(v) = v {
                check.positive(&path(f), v);
            }
        }
        if let Some(v) = voltage_rms {
            check.non_negative(&path("voltage_rms"), v);
        }
        // Only when ls, lr and lm are themselves valid (else their own error says it).
        if let (Some(ls), Some(lr), Some(lm)) = (ls, lr, lm) {
            if lm.is_finite()
                && ls.is_finite()
                && lr.is_finite()
                && ls > 0.0
                && lr > 0.0
                && lm >= ls.min(lr)
                && lm > 0.0
            {
                check.err(
                    path("lm"),
                    lm,
                    format!("must be < min(ls, lr) = {}", ls.min(lr)),
                );
            }
        }
        if spec.pole_pairs == Some(0) {
            check.err(path("pole_pairs"), 0, "must be >= 1");
        }
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        for (f, v, unit) in [
            ("rs", rs, "ohm"),
            ("rr", rr, "ohm"),
            ("ls", ls, "H"),
            ("lr", lr, "H"),
            ("lm", lm, "H"),
            ("pole_pairs", pole_pairs, ""),
            ("voltage_rms", voltage_rms, "V"),
            ("frequency", frequency, "Hz"),
        ] {
            check.note(&path(f), nan(v), unit, Source::Scenario, "");
        }
        InductionParams {
            rs: nan(rs),
            rr: nan(rr),
            ls: nan(ls),
            lr: nan(lr),
            lm: nan(lm),
            pole_pairs: nan(pole_pairs),
            voltage_rms: nan(voltage_rms),
            omega_s: 2.0 * std::f64::consts::PI * nan(frequency),
        }
    }

    fn default_model(&self) -> (MotorModel, &'static str, &'static str) {
        (MotorModel::Dynamic, "dynamic", "dq model with flux states")
    }

    fn prepare(&self, model: MotorModel, states: usize, omega: usize) -> InductionPrepared {
        let p = self;
        let d = p.ls * p.lr - p.lm * p.lm;
        InductionPrepared {
            flux: (model == MotorModel::Dynamic).then_some(states),
            omega,
            a_s: p.lr / d,
            a_m: p.lm / d,
            a_r: p.ls / d,
            rs: p.rs,
            rr: p.rr,
            usd: std::f64::consts::SQRT_2 * p.voltage_rms,
            ws: p.omega_s,
            np: p.pole_pairs,
            tk: 1.5 * p.pole_pairs * p.lm / d,
            k_open: p.lm / p.lr,
            inv_lr: 1.0 / p.lr,
            params: *p,
        }
    }

    fn no_load_speed(&self) -> f64 {
        self.synchronous_speed()
    }

    /// Eq. (18).
    fn steady_torque(&self, omega_m: f64) -> f64 {
        self.torque_eq18(omega_m)
    }

    /// k_e0 of eq. (18).
    fn steady_torque_slope(&self, omega_m: f64) -> f64 {
        self.torque_slope_eq18(omega_m)
    }

    /// The quasi-static model's outputs: the torque of eq. (18), current and powers of the
    /// phasor solution ([`InductionParams::steady_state`]; the two torques agree to 1e-9).
    fn steady_state(&self, omega_m: f64) -> MotorOutput {
        MotorOutput {
            torque: self.torque_eq18(omega_m),
            ..InductionParams::steady_state(self, omega_m)
        }
    }
}

/// Per-motor constants of the dq equations, computed once ([`Kind::prepare`]).
#[derive(Debug, Clone, Copy)]
pub struct InductionPrepared {
    /// Offset of the four flux states (`None`: quasi-static, eq. 18).
    flux: Option<usize>,
    /// Offset of the driving rotor's speed in the state.
    omega: usize,
    /// L_r / D, L_m / D, L_s / D.
    a_s: f64,
    a_m: f64,
    a_r: f64,
    rs: f64,
    rr: f64,
    /// sqrt(2) U.
    usd: f64,
    /// omega_s.
    ws: f64,
    /// n_p.
    np: f64,
    /// 1.5 n_p L_m / D: T_e = this * (psi_sq psi_rd - psi_sd psi_rq).
    tk: f64,
    /// L_m / L_r and 1 / L_r (open stator).
    k_open: f64,
    inv_lr: f64,
    /// The parameters (quasi-static model, outputs, energies).
    params: InductionParams,
}

impl InductionPrepared {
    /// The dq equations in the synchronous frame, with the rotor turning at mechanical speed
    /// `omega_m` (slip frequency omega_s - n_p omega_m):
    ///
    /// ```text
    /// dpsi_s/dt = u_s - R_s i_s - j omega_s psi_s
    /// dpsi_r/dt =     - R_r i_r - j (omega_s - n_p omega_m) psi_r
    /// i_s = (L_r psi_s - L_m psi_r) / D,  i_r = (L_s psi_r - L_m psi_s) / D,  D = L_s L_r - L_m^2
    /// T_e = 1.5 n_p (psi_sd i_sq - psi_sq i_sd)
    ///     = 1.5 n_p (L_m / D) (psi_sq psi_rd - psi_sd psi_rq)
    /// ```
    ///
    /// `on = false` is the open stator (model-notes §4): the stator current is held at zero,
    /// so psi_s = (L_m / L_r) psi_r, the rotor flux decays with T_r = L_r / R_r
    /// (dpsi_r/dt = -(R_r / L_r) psi_r - j (omega_s - n_p omega_m) psi_r), the torque is zero.
    ///
    /// Writes d(psi_sd, psi_sq, psi_rd, psi_rq)/dt (V) into `dpsi` and returns the torque T_e
    /// (N m) and the currents (i_sd, i_sq, i_rd, i_rq) (A; stator current zero with the stator
    /// open).
    #[inline(always)]
    pub fn dq(
        &self,
        on: bool,
        omega_m: f64,
        psi: [f64; 4],
        dpsi: &mut [f64; 4],
    ) -> (f64, [f64; 4]) {
        let [psd, psq, prd, prq] = psi;
        let slip = self.ws - self.np * omega_m;
        if on {
            let isd = self.a_s * psd - self.a_m * prd;
            let isq = self.a_s * psq - self.a_m * prq;
            let ird = self.a_r * prd - self.a_m * psd;
            let irq = self.a_r * prq - self.a_m * psq;
            dpsi[0] = self.usd - self.rs * isd + self.ws * psq;
            dpsi[1] = -self.rs * isq - self.ws * psd;
            dpsi[2] = -self.rr * ird + slip * prq;
            dpsi[3] = -self.rr * irq - slip * prd;
            let torque = self.tk * (psq * prd - psd * prq);
            (torque, [isd, isq, ird, irq])
        } else {
            let drd = -self.rr * self.inv_lr * prd + slip * prq;
            let drq = -self.rr * self.inv_lr * prq - slip * prd;
            dpsi[0] = self.k_open * drd;
            dpsi[1] = self.k_open * drq;
            dpsi[2] = drd;
            dpsi[3] = drq;
            (0.0, [0.0, 0.0, prd * self.inv_lr, prq * self.inv_lr])
        }
    }

    /// (electrical input 1.5 u_s . i_s, copper losses 1.5 (R_s |i_s|^2 + R_r |i_r|^2)), W, from
    /// the currents of [`InductionPrepared::dq`].
    #[inline(always)]
    fn powers(&self, on: bool, i: &[f64; 4]) -> (f64, f64) {
        let [isd, isq, ird, irq] = *i;
        if on {
            let copper = self.rs * (isd * isd + isq * isq) + self.rr * (ird * ird + irq * irq);
            (1.5 * self.usd * isd, 1.5 * copper)
        } else {
            (0.0, 1.5 * self.rr * (ird * ird + irq * irq))
        }
    }

    /// The four fluxes at `o` in `y` (one bounds check).
    #[inline(always)]
    fn fluxes(y: &[f64], o: usize) -> [f64; 4] {
        let psi: &[f64; 4] = y[o..o + 4].try_into().expect("four fluxes");
        *psi
    }
}

impl Prepared for InductionPrepared {
    #[inline(always)]
    fn omega(&self) -> usize {
        self.omega
    }

    #[inline(always)]
    fn rhs(
        &self,
        on: bool,
        y: &[f64],
        dy: &mut [f64],
        energy: bool,
        power: &mut (f64, f64),
    ) -> f64 {
        let w = y[self.omega];
        match self.flux {
            Some(o) => {
                let psi = Self::fluxes(y, o);
                let dpsi: &mut [f64; 4] = (&mut dy[o..o + 4]).try_into().expect("four fluxes");
                let (torque, i) = self.dq(on, w, psi, dpsi);
                if energy {
                    *power = self.powers(on, &i);
                }
                torque
            }
            None if on => {
                let p = &self.params;
                if energy {
                    let ss = p.steady_state(w);
                    *power = (ss.power_in, ss.copper_loss);
                }
                p.torque_eq18(w)
            }
            None => {
                *power = (0.0, 0.0);
                0.0
            }
        }
    }

    fn outputs(&self, on: bool, y: &[f64]) -> MotorOutput {
        let w = y[self.omega];
        match self.flux {
            // The reported outputs come from the same dq equations as the right-hand side.
            Some(o) => {
                let (torque, i) = self.dq(on, w, Self::fluxes(y, o), &mut [0.0; 4]);
                let (power_in, copper_loss) = self.powers(on, &i);
                MotorOutput {
                    torque,
                    current_rms: ((i[0] * i[0] + i[1] * i[1]) / 2.0).sqrt(),
                    power_in,
                    copper_loss,
                }
            }
            None if on => Kind::steady_state(&self.params, w),
            None => MotorOutput::default(),
        }
    }

    /// In complex form (psi_s = psi_sd + j psi_sq, psi_r likewise) the equations of
    /// [`InductionPrepared::dq`] with the supply on are d psi / dt = L(omega) psi + u with
    ///
    /// ```text
    /// L = [ -R_s L_r/D - j omega_s      R_s L_m/D                     ]    u = (sqrt(2) U, 0)
    ///     [  R_r L_m/D                 -R_r L_s/D - j (omega_s - n_p omega) ]
    /// ```
    ///
    /// so (I - a L) psi = r + a u is one 2 x 2 complex solve (Cramer's rule). With the stator
    /// open, d psi_r / dt = lambda psi_r with lambda = -R_r / L_r - j (omega_s - n_p omega) and
    /// d psi_s / dt = (L_m / L_r) d psi_r / dt: psi_r = r_r / (1 - a lambda), psi_s = r_s +
    /// a (L_m / L_r) lambda psi_r. The quasi-static model has no states.
    #[inline]
    fn solve_implicit(&self, on: bool, a: f64, z: &mut [f64]) {
        let Some(o) = self.flux else { return };
        let slip = self.ws - self.np * z[self.omega];
        let (rs, rr) = ((z[o], z[o + 1]), (z[o + 2], z[o + 3]));
        let (ps, pr) = if on {
            // M = I - a L; right-hand side b = r + a u.
            let m11 = (1.0 + a * self.rs * self.a_s, a * self.ws);
            let m12 = -a * self.rs * self.a_m;
            let m21 = -a * self.rr * self.a_m;
            let m22 = (1.0 + a * self.rr * self.a_r, a * slip);
            let b1 = (rs.0 + a * self.usd, rs.1);
            let b2 = rr;
            let det = cmul(m11, m22);
            let inv = cinv((det.0 - m12 * m21, det.1));
            let ps = cmul(csub(cmul(b1, m22), cscale(b2, m12)), inv);
            let pr = cmul(csub(cmul(m11, b2), cscale(b1, m21)), inv);
            (ps, pr)
        } else {
            let lambda = (-self.rr * self.inv_lr, -slip);
            let pr = cmul(rr, cinv((1.0 - a * lambda.0, -a * lambda.1)));
            let d = cscale(cmul(lambda, pr), a * self.k_open);
            ((rs.0 + d.0, rs.1 + d.1), pr)
        };
        z[o] = ps.0;
        z[o + 1] = ps.1;
        z[o + 2] = pr.0;
        z[o + 3] = pr.1;
    }

    /// The inverter output is disabled: the stator current drops to zero at once (open stator,
    /// model-notes §4), the stator flux jumps to (L_m / L_r) psi_r.
    fn switch_off(&self, y: &mut [f64]) -> f64 {
        let Some(o) = self.flux else { return 0.0 };
        let p = &self.params;
        let psi = Self::fluxes(y, o);
        let before = p.magnetic_energy(&psi);
        let after_psi = p.open_stator_flux(&psi);
        y[o..o + 4].copy_from_slice(&after_psi);
        before - p.magnetic_energy(&after_psi)
    }

    fn magnetic_energy(&self, y: &[f64]) -> f64 {
        match self.flux {
            Some(o) => self.params.magnetic_energy(&Self::fluxes(y, o)),
            None => 0.0,
        }
    }

    /// U and omega_s scaled: u_sd = sqrt(2) U (U / U_n), omega_s (f / f_n) (the dq frame turns
    /// with the supply, [`super::supply`]).
    fn at_supply(&self, (u, f): super::supply::SupplyFactors) -> Self {
        let mut p = *self;
        p.usd *= u;
        p.ws *= f;
        p.params.voltage_rms *= u;
        p.params.omega_s *= f;
        p
    }

    /// The rotor flux of an open-stator motor decays as exp(-t R_r / L_r) and would reach
    /// subnormal numbers ~50 s after switch-off (each evaluation then costs ~3x more): below
    /// [`FLUX_FLOOR`] the fluxes are physically zero and are set to exactly zero, where they
    /// stay (zero is a fixed point of the open-stator equations).
    #[inline]
    fn after_step(&self, on: bool, y: &mut [f64]) -> bool {
        let (false, Some(o)) = (on, self.flux) else {
            return false;
        };
        let psi = &mut y[o..o + 4];
        // The open stator holds psi_s = (L_m / L_r) psi_r: the rotor flux decides (the stator
        // flux keeps the rounding residue of that constraint, ~1e-16).
        if psi.iter().any(|v| *v != 0.0) && psi[2].abs() < FLUX_FLOOR && psi[3].abs() < FLUX_FLOOR {
            psi.fill(0.0);
            true
        } else {
            false
        }
    }
}

/// A complex number as (re, im).
type Complex = (f64, f64);

/// Complex product, sum, quotient, difference, real scaling and reciprocal on (re, im) pairs.
#[inline]
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn cadd(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 + b.0, a.1 + b.1)
}

fn cdiv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

#[inline]
fn csub(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 - b.0, a.1 - b.1)
}

#[inline]
fn cscale(a: (f64, f64), s: f64) -> (f64, f64) {
    (a.0 * s, a.1 * s)
}

#[inline]
fn cinv(b: (f64, f64)) -> (f64, f64) {
    let d = 1.0 / (b.0 * b.0 + b.1 * b.1);
    (b.0 * d, -b.1 * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's motor (Section 4) with the voltage and pole pairs of model-notes §3.
    pub(crate) fn paper_motor() -> InductionParams {
        InductionParams {
            rs: 22.89,
            rr: 13.34,
            ls: 0.873,
            lr: 0.875,
            lm: 0.830,
            pole_pairs: 3.0,
            voltage_rms: 198.0,
            omega_s: 2.0 * std::f64::consts::PI * 45.0,
        }
    }

    /// The motor prepared for a state [psi_sd, psi_sq, psi_rd, psi_rq, omega_m].
    fn prepared(m: &InductionParams) -> InductionPrepared {
        m.prepare(MotorModel::Dynamic, 0, 4)
    }

    /// Flux derivatives and torque of [`InductionPrepared::dq`] at (psi, omega_m).
    fn derivative(p: &InductionPrepared, on: bool, w: f64, psi: &[f64; 4]) -> ([f64; 4], f64) {
        let mut dpsi = [0.0; 4];
        let (torque, _) = p.dq(on, w, *psi, &mut dpsi);
        (dpsi, torque)
    }

    /// Deterministic pseudo-random numbers in [-1, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// The flux equations as the right-hand side evaluated them before they moved into
    /// [`InductionPrepared::dq`] (`dynamics.rs`, `motor_torques`), verbatim: the oracle of the
    /// bit-for-bit test below. Returns (dpsi, torque, (power in, copper loss)).
    fn former_hot_path(
        mc: &InductionPrepared,
        on: bool,
        w: f64,
        psi: &[f64; 4],
    ) -> ([f64; 4], f64, (f64, f64)) {
        let (psd, psq, prd, prq) = (psi[0], psi[1], psi[2], psi[3]);
        let slip = mc.ws - mc.np * w;
        let mut d = [0.0; 4];
        let power;
        let torque = if on {
            let isd = mc.a_s * psd - mc.a_m * prd;
            let isq = mc.a_s * psq - mc.a_m * prq;
            let ird = mc.a_r * prd - mc.a_m * psd;
            let irq = mc.a_r * prq - mc.a_m * psq;
            d[0] = mc.usd - mc.rs * isd + mc.ws * psq;
            d[1] = -mc.rs * isq - mc.ws * psd;
            d[2] = -mc.rr * ird + slip * prq;
            d[3] = -mc.rr * irq - slip * prd;
            let copper = mc.rs * (isd * isd + isq * isq) + mc.rr * (ird * ird + irq * irq);
            power = (1.5 * mc.usd * isd, 1.5 * copper);
            mc.tk * (psq * prd - psd * prq)
        } else {
            let drd = -mc.rr * mc.inv_lr * prd + slip * prq;
            let drq = -mc.rr * mc.inv_lr * prq - slip * prd;
            d[0] = mc.k_open * drd;
            d[1] = mc.k_open * drq;
            d[2] = drd;
            d[3] = drq;
            let (ird, irq) = (prd * mc.inv_lr, prq * mc.inv_lr);
            power = (0.0, 1.5 * mc.rr * (ird * ird + irq * irq));
            0.0
        };
        (d, torque, power)
    }

    /// The dq equations as the former `MotorParams::flux_derivative` wrote them out (currents by division,
    /// T_e = 1.5 n_p psi_s x i_s), verbatim: the reference the folded constants must agree with.
    fn reference_dq(
        m: &InductionParams,
        on: bool,
        omega_m: f64,
        psi: &[f64; 4],
    ) -> ([f64; 4], MotorOutput) {
        let mut dpsi = [0.0; 4];
        let slip = m.omega_s - m.pole_pairs * omega_m;
        if on {
            let i = m.currents(psi);
            let usd = std::f64::consts::SQRT_2 * m.voltage_rms;
            dpsi[0] = usd - m.rs * i[0] + m.omega_s * psi[1];
            dpsi[1] = -m.rs * i[1] - m.omega_s * psi[0];
            dpsi[2] = -m.rr * i[2] + slip * psi[3];
            dpsi[3] = -m.rr * i[3] - slip * psi[2];
            let torque = 1.5 * m.pole_pairs * (psi[0] * i[1] - psi[1] * i[0]);
            let is2 = i[0] * i[0] + i[1] * i[1];
            let ir2 = i[2] * i[2] + i[3] * i[3];
            let out = MotorOutput {
                torque,
                current_rms: (is2 / 2.0).sqrt(),
                power_in: 1.5 * usd * i[0],
                copper_loss: 1.5 * (m.rs * is2 + m.rr * ir2),
            };
            (dpsi, out)
        } else {
            let ird = psi[2] / m.lr;
            let irq = psi[3] / m.lr;
            dpsi[2] = -m.rr * ird + slip * psi[3];
            dpsi[3] = -m.rr * irq - slip * psi[2];
            let k = m.lm / m.lr;
            dpsi[0] = k * dpsi[2];
            dpsi[1] = k * dpsi[3];
            let out = MotorOutput {
                torque: 0.0,
                current_rms: 0.0,
                power_in: 0.0,
                copper_loss: 1.5 * m.rr * (ird * ird + irq * irq),
            };
            (dpsi, out)
        }
    }

    #[test]
    fn the_dq_function_reproduces_the_former_right_hand_side_bit_for_bit() {
        let m = paper_motor();
        let p = prepared(&m);
        let mut rng = Lcg(3);
        for on in [true, false] {
            for _ in 0..200 {
                let psi = [rng.next(), rng.next(), rng.next(), rng.next()];
                let w = 100.0 * rng.next();
                let mut y = psi.to_vec();
                y.push(w);
                let mut dy = vec![f64::NAN; 5];
                let mut power = (f64::NAN, f64::NAN);
                let torque = p.rhs(on, &y, &mut dy, true, &mut power);
                let (d, t, pw) = former_hot_path(&p, on, w, &psi);
                assert_eq!(&dy[..4], &d[..], "on = {on}, psi = {psi:?}, w = {w}");
                assert_eq!(torque.to_bits(), t.to_bits(), "on = {on}");
                assert_eq!(power, pw, "on = {on}");
                assert!(dy[4].is_nan(), "the rotor row is not the motor's");
            }
        }
    }

    #[test]
    fn the_folded_dq_function_agrees_with_the_reference_dq_equations() {
        let m = paper_motor();
        let p = prepared(&m);
        let mut rng = Lcg(11);
        for on in [true, false] {
            for _ in 0..200 {
                let psi = [rng.next(), rng.next(), rng.next(), rng.next()];
                let w = 100.0 * rng.next();
                let (d, t) = derivative(&p, on, w, &psi);
                let (dref, oref) = reference_dq(&m, on, w, &psi);
                for c in 0..4 {
                    assert!(
                        (d[c] - dref[c]).abs() <= 1e-12 * dref[c].abs().max(1.0),
                        "on = {on} flux {c}: {} vs {}",
                        d[c],
                        dref[c]
                    );
                }
                assert!((t - oref.torque).abs() <= 1e-12, "{t} vs {}", oref.torque);
                // The reported outputs come from the same dq function as the right-hand side:
                // its torque exactly, and the reference's currents and powers to rounding; with
                // the stator open torque and current are exactly zero.
                let mut y = psi.to_vec();
                y.push(w);
                let out = p.outputs(on, &y);
                if on {
                    assert_eq!(out.torque, t);
                    for (a, b) in [
                        (out.current_rms, oref.current_rms),
                        (out.power_in, oref.power_in),
                        (out.copper_loss, oref.copper_loss),
                    ] {
                        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
                    }
                } else {
                    assert_eq!((out.torque, out.current_rms, out.power_in), (0.0, 0.0, 0.0));
                    let rel = (out.copper_loss - oref.copper_loss).abs() / oref.copper_loss;
                    assert!(
                        rel < 1e-14,
                        "copper {} vs {}",
                        out.copper_loss,
                        oref.copper_loss
                    );
                }
            }
        }
    }

    #[test]
    fn steady_state_matches_eq18_over_the_speed_range() {
        let m = paper_motor();
        let ws = m.synchronous_speed();
        for k in 0..=40 {
            let w = ws * (k as f64) / 40.0 * 1.2;
            let a = m.steady_state(w).torque;
            let b = m.torque_eq18(w);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1e-3),
                "omega_m = {w}: dq steady {a} vs eq18 {b}"
            );
        }
    }

    #[test]
    fn eq18_slope_is_minus_omega_times_derivative() {
        let m = paper_motor();
        let w = 0.99 * m.synchronous_speed();
        let h = 1e-5;
        let d = (m.torque_eq18(w + h) - m.torque_eq18(w - h)) / (2.0 * h);
        let k = m.torque_slope_eq18(w);
        assert!((k + w * d).abs() < 1e-6 * k.abs(), "{k} vs {}", -w * d);
    }

    #[test]
    fn the_steady_curve_of_the_kind_is_eq18() {
        let m = paper_motor();
        for w in [0.0, 50.0, 90.0, 94.0] {
            assert_eq!(Kind::steady_torque(&m, w), m.torque_eq18(w));
            assert_eq!(Kind::steady_torque_slope(&m, w), m.torque_slope_eq18(w));
            assert_eq!(Kind::steady_state(&m, w).torque, m.torque_eq18(w));
        }
        assert_eq!(m.no_load_speed(), m.omega_s / m.pole_pairs);
    }

    #[test]
    fn torque_vanishes_at_synchronous_speed_and_motors_below() {
        let m = paper_motor();
        let ws = m.synchronous_speed();
        assert!(m.torque_eq18(ws).abs() < 1e-12);
        assert!(m.torque_eq18(0.98 * ws) > 0.0);
        assert!(m.torque_eq18(1.02 * ws) < 0.0);
    }

    #[test]
    fn dynamic_motor_at_constant_speed_settles_to_eq18() {
        // Integrate the flux equations alone with RK4 at a fixed rotor speed.
        let m = paper_motor();
        let p = prepared(&m);
        let w = 0.995 * m.synchronous_speed();
        let f = |psi: &[f64; 4]| derivative(&p, true, w, psi).0;
        let mut psi = [0.0; 4];
        let h = 1e-5;
        for _ in 0..(1.0 / h) as usize {
            let k0 = f(&psi);
            let k1 = f(&std::array::from_fn(|j| psi[j] + 0.5 * h * k0[j]));
            let k2 = f(&std::array::from_fn(|j| psi[j] + 0.5 * h * k1[j]));
            let k3 = f(&std::array::from_fn(|j| psi[j] + h * k2[j]));
            for j in 0..4 {
                psi[j] += h / 6.0 * (k0[j] + 2.0 * k1[j] + 2.0 * k2[j] + k3[j]);
            }
        }
        let mut y = psi.to_vec();
        y.push(w);
        let out = p.outputs(true, &y);
        let t18 = m.torque_eq18(w);
        let rel = (out.torque - t18).abs() / t18.abs();
        assert!(
            rel < 1e-6,
            "dynamic {} vs eq18 {t18}: rel {rel}",
            out.torque
        );
        let ss = m.steady_state(w);
        assert!((out.current_rms - ss.current_rms).abs() < 1e-6 * ss.current_rms);
    }

    #[test]
    fn power_balance_of_the_flux_equations() {
        // dW/dt = P_in - P_cu - T omega_m at an arbitrary state.
        let m = paper_motor();
        let p = prepared(&m);
        let psi = [0.3, -0.7, 0.25, -0.6];
        let w = 80.0;
        let mut d = [0.0; 4];
        let (torque, currents) = p.dq(true, w, psi, &mut d);
        let (power_in, copper) = p.powers(true, &currents);
        let i = m.currents(&psi);
        let dw = 1.5 * (i[0] * d[0] + i[1] * d[1] + i[2] * d[2] + i[3] * d[3]);
        let rhs = power_in - copper - torque * w;
        assert!(
            (dw - rhs).abs() < 1e-9 * power_in.abs().max(1.0),
            "{dw} vs {rhs}"
        );
        // Open stator: no input, no torque, the energy only decays.
        let psi_off = m.open_stator_flux(&psi);
        let mut d = [0.0; 4];
        let (torque, currents) = p.dq(false, w, psi_off, &mut d);
        let (power_in, copper) = p.powers(false, &currents);
        assert_eq!((power_in, torque), (0.0, 0.0));
        let i = m.currents(&psi_off);
        assert!(i[0].abs() < 1e-12 && i[1].abs() < 1e-12);
        let dw = 1.5 * (i[0] * d[0] + i[1] * d[1] + i[2] * d[2] + i[3] * d[3]);
        assert!((dw + copper).abs() < 1e-9 * copper.max(1e-9));
    }

    #[test]
    fn switch_off_opens_the_stator_and_releases_the_magnetic_energy() {
        let m = paper_motor();
        let p = prepared(&m);
        let psi = m.steady_fluxes(0.99 * m.synchronous_speed());
        let mut y = psi.to_vec();
        y.push(90.0);
        let before = p.magnetic_energy(&y);
        let released = p.switch_off(&mut y);
        let i = m.currents(&[y[0], y[1], y[2], y[3]]);
        assert!(
            i[0].abs() < 1e-12 && i[1].abs() < 1e-12,
            "stator current {i:?}"
        );
        assert_eq!(&y[2..4], &psi[2..4], "the rotor flux is continuous");
        let after = p.magnetic_energy(&y);
        assert!(released > 0.0 && (before - after - released).abs() < 1e-12 * before);
    }

    #[test]
    fn the_implicit_solve_inverts_the_stage_equation() {
        // z - a f(z) = r with f the flux equations at the speed in z.
        let m = paper_motor();
        let p = prepared(&m);
        let mut rng = Lcg(5);
        for on in [true, false] {
            for a in [1e-4, 1e-2, 1.0] {
                let r = [rng.next(), rng.next(), rng.next(), rng.next(), 90.0];
                let mut z = r;
                p.solve_implicit(on, a, &mut z);
                let (d, _) = derivative(&p, on, z[4], &[z[0], z[1], z[2], z[3]]);
                for j in 0..4 {
                    let res = z[j] - a * d[j] - r[j];
                    assert!(
                        res.abs() < 1e-12 * (1.0 + a * d[j].abs()),
                        "on {on} a {a} row {j}: {res}"
                    );
                }
                assert_eq!(z[4], 90.0);
            }
        }
    }
}
