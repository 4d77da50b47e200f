//! Three-phase induction motors: the dynamic dq model, its steady state, and eq. (18).
//!
//! Conventions (model-notes §5): space vectors are amplitude-invariant, the reference frame
//! rotates synchronously with the supply at `omega_s = 2 pi f`, the stator voltage is
//! `u_sd = sqrt(2) U`, `u_sq = 0`, the torque is `T_e = 1.5 n_p (psi_sd i_sq - psi_sq i_sd)`
//! and the stator RMS current is `|i_s| / sqrt(2)`. In this frame the flux linkages are
//! constant in steady state.

/// How a motor is modelled in the time domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotorModel {
    /// dq model with the four flux linkages as states.
    Dynamic,
    /// Torque of eq. (18) at the instantaneous rotor speed (no electrical states).
    QuasiStatic,
}

/// Electrical parameters of one induction motor (per phase, referred to the stator).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MotorParams {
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

/// Instantaneous electrical quantities of a dynamic motor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MotorOutput {
    /// Electromagnetic torque T_e, N m.
    pub torque: f64,
    /// Stator RMS current |i_s| / sqrt(2), A.
    pub current_rms: f64,
    /// Electrical input power 1.5 u_s . i_s, W.
    pub power_in: f64,
    /// Copper losses 1.5 (R_s |i_s|^2 + R_r |i_r|^2), W.
    pub copper_loss: f64,
}

impl MotorParams {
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

    /// Time derivative of the flux linkages of the dq model in the synchronous frame, with the
    /// rotor turning at mechanical speed `omega_m`. `on = false` is the open stator: the stator
    /// current is held at zero, the rotor flux decays with T_r = L_r / R_r, the torque is zero.
    pub fn flux_derivative(
        &self,
        on: bool,
        omega_m: f64,
        psi: &[f64; 4],
        dpsi: &mut [f64; 4],
    ) -> MotorOutput {
        let slip = self.omega_s - self.pole_pairs * omega_m;
        if on {
            let i = self.currents(psi);
            let usd = std::f64::consts::SQRT_2 * self.voltage_rms;
            dpsi[0] = usd - self.rs * i[0] + self.omega_s * psi[1];
            dpsi[1] = -self.rs * i[1] - self.omega_s * psi[0];
            dpsi[2] = -self.rr * i[2] + slip * psi[3];
            dpsi[3] = -self.rr * i[3] - slip * psi[2];
            let torque = 1.5 * self.pole_pairs * (psi[0] * i[1] - psi[1] * i[0]);
            let is2 = i[0] * i[0] + i[1] * i[1];
            let ir2 = i[2] * i[2] + i[3] * i[3];
            MotorOutput {
                torque,
                current_rms: (is2 / 2.0).sqrt(),
                power_in: 1.5 * usd * i[0],
                copper_loss: 1.5 * (self.rs * is2 + self.rr * ir2),
            }
        } else {
            let ird = psi[2] / self.lr;
            let irq = psi[3] / self.lr;
            dpsi[2] = -self.rr * ird + slip * psi[3];
            dpsi[3] = -self.rr * irq - slip * psi[2];
            let k = self.lm / self.lr;
            dpsi[0] = k * dpsi[2];
            dpsi[1] = k * dpsi[3];
            MotorOutput {
                torque: 0.0,
                current_rms: 0.0,
                power_in: 0.0,
                copper_loss: 1.5 * self.rr * (ird * ird + irq * irq),
            }
        }
    }

    /// Steady state of the dq model at constant mechanical speed `omega_m` (complex phasor
    /// solution of the flux equations with d/dt = 0): torque and stator RMS current.
    pub fn steady_state(&self, omega_m: f64) -> MotorOutput {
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
        let ws = self.omega_s;
        let wsl = ws - self.pole_pairs * omega_m;
        let g = cdiv((0.0, -wsl * self.lm), (self.rr, wsl * self.lr));
        let z = cadd((self.rs, ws * self.ls), cmul((0.0, ws * self.lm), g));
        let is = cdiv((std::f64::consts::SQRT_2 * self.voltage_rms, 0.0), z);
        let ir = cmul(g, is);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's motor (Section 4) with the voltage and pole pairs of model-notes §3.
    pub(crate) fn paper_motor() -> MotorParams {
        MotorParams {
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
        let w = 0.995 * m.synchronous_speed();
        let mut psi = [0.0; 4];
        let h = 1e-5;
        let mut k = [[0.0; 4]; 4];
        for _ in 0..(1.0 / h) as usize {
            let mut tmp = psi;
            m.flux_derivative(true, w, &tmp, &mut k[0]);
            for j in 0..4 {
                tmp[j] = psi[j] + 0.5 * h * k[0][j];
            }
            m.flux_derivative(true, w, &tmp, &mut k[1]);
            for j in 0..4 {
                tmp[j] = psi[j] + 0.5 * h * k[1][j];
            }
            m.flux_derivative(true, w, &tmp, &mut k[2]);
            for j in 0..4 {
                tmp[j] = psi[j] + h * k[2][j];
            }
            m.flux_derivative(true, w, &tmp, &mut k[3]);
            for j in 0..4 {
                psi[j] += h / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
            }
        }
        let mut d = [0.0; 4];
        let out = m.flux_derivative(true, w, &psi, &mut d);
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
        let psi = [0.3, -0.7, 0.25, -0.6];
        let w = 80.0;
        let mut d = [0.0; 4];
        let out = m.flux_derivative(true, w, &psi, &mut d);
        let i = m.currents(&psi);
        let dw = 1.5 * (i[0] * d[0] + i[1] * d[1] + i[2] * d[2] + i[3] * d[3]);
        let rhs = out.power_in - out.copper_loss - out.torque * w;
        assert!(
            (dw - rhs).abs() < 1e-9 * out.power_in.abs().max(1.0),
            "{dw} vs {rhs}"
        );
        // Open stator: no input, no torque, the energy only decays.
        let psi_off = m.open_stator_flux(&psi);
        let out = m.flux_derivative(false, w, &psi_off, &mut d);
        let i = m.currents(&psi_off);
        assert!(i[0].abs() < 1e-12 && i[1].abs() < 1e-12);
        let dw = 1.5 * (i[0] * d[0] + i[1] * d[1] + i[2] * d[2] + i[3] * d[3]);
        assert!((dw + out.copper_loss).abs() < 1e-9 * out.copper_loss.max(1e-9));
    }
}
