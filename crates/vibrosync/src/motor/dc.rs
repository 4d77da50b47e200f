//! The DC motor with constant excitation, as used in the literature on dual-rotor exciters:
//! separately excited with a constant field current, or with permanent magnets. Either way the
//! excitation flux is constant, so the torque constant k (N m/A) and the back-emf constant
//! k_e (V s/rad) are one number, k = k_e in SI units.
//!
//! Armature circuit (resistance R, inductance L) on a constant supply voltage U, rotor at
//! mechanical speed omega:
//!
//! ```text
//! L di/dt = U - R i - k omega,   T_e = k i,   P_in = U i,   P_cu = R i^2
//! ```
//!
//! (energy: d(L i^2 / 2)/dt = P_in - P_cu - T_e omega). `MotorModel::Dynamic` integrates the
//! armature current i (needs L > 0); `MotorModel::QuasiStatic` has no state and uses the
//! steady armature current i = (U - k omega) / R at the instantaneous speed, which is the
//! exact model for L = 0 (the default model when `armature_inductance = 0`).
//!
//! Switching off opens the armature circuit (as the induction motor's open stator): the
//! current drops to zero at once, the magnetic energy L i^2 / 2 is released (booked as
//! switching loss), the torque is zero and the rotor coasts.
//!
//! Steady state at constant speed: T(omega) = k (U - k omega) / R, no-load speed U / k; with a
//! load torque T_L, omega = (U - R T_L / k) / k; with viscous shaft damping f only,
//! omega = k U / (k^2 + R f).

use super::{Check, Kind, MotorModel, MotorOutput, Prepared, StateInfo};
use crate::provenance::Source;
use crate::spec::MotorSpec;

/// Parameters of one DC motor with constant excitation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DcParams {
    /// R: armature resistance, ohm.
    pub armature_resistance: f64,
    /// L: armature inductance, H (0: no current state).
    pub armature_inductance: f64,
    /// k: torque constant = back-emf constant, N m/A = V s/rad.
    pub torque_constant: f64,
    /// U: supply voltage, V.
    pub voltage: f64,
}

impl DcParams {
    /// Steady armature current (U - k omega) / R at mechanical speed `omega_m`, A.
    pub fn steady_current(&self, omega_m: f64) -> f64 {
        (self.voltage - self.torque_constant * omega_m) / self.armature_resistance
    }

    /// The steady speed with viscous shaft damping f as the only load: k i = f omega with
    /// i = (U - k omega) / R gives omega = k U / (k^2 + R f), rad/s.
    pub fn steady_speed_with_damping(&self, f: f64) -> f64 {
        let k = self.torque_constant;
        k * self.voltage / (k * k + self.armature_resistance * f)
    }
}

impl Kind for DcParams {
    const NAME: &'static str = "dc";
    const ADJECTIVE: &'static str = "a DC-motor";
    const SPEC_FIELDS: &'static [&'static str] = crate::spec::DC_MOTOR_FIELDS;
    const STATES: &'static [StateInfo] = &[StateInfo {
        name: "i_a",
        unit: "A",
        scale: 1.0,
    }];
    const NO_LOAD_SPEED_NAME: &'static str = "no-load speed";
    const CURRENT_NAME: &'static str = "armature current";
    const NO_LOAD_SPEED_KEY: &'static str = "no_load_speed";
    type Prepared = DcPrepared;

    /// armature_resistance > 0, armature_inductance >= 0, torque_constant > 0, voltage >= 0.
    fn from_spec(spec: &MotorSpec, path: &dyn Fn(&str) -> String, check: &mut Check) -> Self {
        let fields = [
            ("armature_resistance", spec.armature_resistance, "ohm"),
            ("armature_inductance", spec.armature_inductance, "H"),
            ("torque_constant", spec.torque_constant, "N m/A"),
            ("voltage", spec.voltage, "V"),
        ];
        let mut v = [f64::NAN; 4];
        for (k, (f, value, unit)) in fields.into_iter().enumerate() {
            v[k] = check.required(&path(f), value, Self::NAME);
            if value.is_some() {
                if k == 0 || k == 2 {
                    check.positive(&path(f), v[k]);
                } else {
                    check.non_negative(&path(f), v[k]);
                }
            }
            check.note(&path(f), v[k], unit, Source::Scenario, "");
        }
        DcParams {
            armature_resistance: v[0],
            armature_inductance: v[1],
            torque_constant: v[2],
            voltage: v[3],
        }
    }

    /// `dynamic` (armature current as state) when L > 0, `quasi-static` when L = 0.
    fn default_model(&self) -> (MotorModel, &'static str, &'static str) {
        if self.armature_inductance == 0.0 {
            (
                MotorModel::QuasiStatic,
                "quasi-static",
                "armature_inductance = 0: no current state, i = (U - k omega) / R",
            )
        } else {
            (MotorModel::Dynamic, "dynamic", "armature current as state")
        }
    }

    /// The dynamic model integrates L di/dt: it needs L > 0.
    fn check_model(&self, model: MotorModel, path: &dyn Fn(&str) -> String, check: &mut Check) {
        if model == MotorModel::Dynamic && self.armature_inductance == 0.0 {
            check.err(
                path("armature_inductance"),
                0,
                "must be > 0 for model = \"dynamic\" (the armature current is a state, \
                 L di/dt = U - R i - k omega); with 0 leave `model` out or write \"quasi-static\"",
            );
        }
    }

    fn prepare(&self, model: MotorModel, states: usize, omega: usize) -> DcPrepared {
        DcPrepared {
            current: (model == MotorModel::Dynamic).then_some(states),
            omega,
            r: self.armature_resistance,
            inv_l: 1.0 / self.armature_inductance,
            k: self.torque_constant,
            u: self.voltage,
            params: *self,
        }
    }

    /// U / k.
    fn no_load_speed(&self) -> f64 {
        self.voltage / self.torque_constant
    }

    /// T(omega) = k (U - k omega) / R.
    fn steady_torque(&self, omega_m: f64) -> f64 {
        self.torque_constant * self.steady_current(omega_m)
    }

    /// k_e0 = -omega dT/domega = omega k^2 / R.
    fn steady_torque_slope(&self, omega_m: f64) -> f64 {
        omega_m * self.torque_constant * self.torque_constant / self.armature_resistance
    }

    fn steady_state(&self, omega_m: f64) -> MotorOutput {
        let i = self.steady_current(omega_m);
        MotorOutput {
            torque: self.torque_constant * i,
            current_rms: i.abs(),
            power_in: self.voltage * i,
            copper_loss: self.armature_resistance * i * i,
        }
    }
}

/// Constants of the armature equation, computed once ([`Kind::prepare`]).
#[derive(Debug, Clone, Copy)]
pub struct DcPrepared {
    /// Offset of the armature current state (`None`: quasi-static).
    current: Option<usize>,
    /// Offset of the driven rotor's speed in the state.
    omega: usize,
    /// R, 1 / L, k, U.
    r: f64,
    inv_l: f64,
    k: f64,
    u: f64,
    /// The parameters (quasi-static model).
    params: DcParams,
}

impl DcPrepared {
    /// The armature equation at current `i` and speed `omega_m`, the one place it is written:
    /// di/dt = (U - R i - k omega) / L, and the torque, current and powers. With the supply off
    /// the armature circuit is open: i = 0 is held (di/dt = 0), no torque, no power.
    #[inline(always)]
    pub fn armature(&self, on: bool, omega_m: f64, i: f64) -> (f64, MotorOutput) {
        if on {
            let di = (self.u - self.r * i - self.k * omega_m) * self.inv_l;
            let out = MotorOutput {
                torque: self.k * i,
                current_rms: i.abs(),
                power_in: self.u * i,
                copper_loss: self.r * i * i,
            };
            (di, out)
        } else {
            (0.0, MotorOutput::default())
        }
    }
}

impl Prepared for DcPrepared {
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
        let out = match self.current {
            Some(o) => {
                let (di, out) = self.armature(on, w, y[o]);
                dy[o] = di;
                out
            }
            None if on => self.params.steady_state(w),
            None => MotorOutput::default(),
        };
        if energy {
            *power = (out.power_in, out.copper_loss);
        }
        out.torque
    }

    fn outputs(&self, on: bool, y: &[f64]) -> MotorOutput {
        let w = y[self.omega];
        match self.current {
            Some(o) => self.armature(on, w, y[o]).1,
            None if on => self.params.steady_state(w),
            None => MotorOutput::default(),
        }
    }

    /// i - a (U - R i - k omega) / L = r gives i = (r + a (U - k omega) / L) / (1 + a R / L);
    /// with the circuit open di/dt = 0 and i = r.
    #[inline]
    fn solve_implicit(&self, on: bool, a: f64, z: &mut [f64]) {
        let Some(o) = self.current else { return };
        if on {
            let w = z[self.omega];
            z[o] =
                (z[o] + a * (self.u - self.k * w) * self.inv_l) / (1.0 + a * self.r * self.inv_l);
        }
    }

    /// The armature circuit is opened: i -> 0, releasing L i^2 / 2.
    fn switch_off(&self, y: &mut [f64]) -> f64 {
        let Some(o) = self.current else { return 0.0 };
        let released = self.magnetic_energy(y);
        y[o] = 0.0;
        released
    }

    /// L i^2 / 2.
    fn magnetic_energy(&self, y: &[f64]) -> f64 {
        match self.current {
            Some(o) => 0.5 * self.params.armature_inductance * y[o] * y[o],
            None => 0.0,
        }
    }

    /// The armature voltage scaled by U / U_n (a soft start; a DC motor has no supply
    /// frequency, the second factor is 1 by validation).
    fn at_supply(&self, (u, _): super::supply::SupplyFactors) -> Self {
        let mut p = *self;
        p.u *= u;
        p.params.voltage *= u;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small permanent-magnet DC motor (R = 2 ohm, L = 20 mH, k = 1.9 N m/A, U = 190 V:
    /// no-load speed 100 rad/s, electrical time constant 10 ms).
    fn motor() -> DcParams {
        DcParams {
            armature_resistance: 2.0,
            armature_inductance: 0.02,
            torque_constant: 1.9,
            voltage: 190.0,
        }
    }

    #[test]
    fn steady_curve_is_the_closed_form_and_its_slope_is_minus_omega_times_derivative() {
        let m = motor();
        assert_eq!(m.no_load_speed(), 100.0);
        assert!(m.steady_torque(100.0).abs() < 1e-12);
        let w = 90.0;
        assert!((m.steady_torque(w) - 1.9 * (190.0 - 1.9 * 90.0) / 2.0).abs() < 1e-12);
        let h = 1e-4;
        let d = (m.steady_torque(w + h) - m.steady_torque(w - h)) / (2.0 * h);
        assert!((m.steady_torque_slope(w) + w * d).abs() < 1e-9 * m.steady_torque_slope(w));
        // With a load T_L the speed is (U - R T_L / k) / k.
        let t_load = 5.0;
        let w_load =
            (m.voltage - m.armature_resistance * t_load / m.torque_constant) / m.torque_constant;
        assert!((m.steady_torque(w_load) - t_load).abs() < 1e-12);
    }

    #[test]
    fn the_armature_equation_settles_to_the_steady_state_and_balances_power() {
        let m = motor();
        let p = m.prepare(MotorModel::Dynamic, 0, 1);
        let w = 80.0;
        // Exact solution of L di/dt = U - R i - k w from i = 0: i(t) = i_ss (1 - exp(-t R / L)).
        let mut y = [0.0, w];
        let mut dy = [0.0; 2];
        let h = 1e-5;
        for _ in 0..20_000 {
            let mut power = (0.0, 0.0);
            p.rhs(true, &y, &mut dy, true, &mut power);
            // Power balance at every state: d(L i^2/2)/dt = P_in - P_cu - T w.
            let dw = m.armature_inductance * y[0] * dy[0];
            let t = m.torque_constant * y[0];
            assert!((dw - (power.0 - power.1 - t * w)).abs() < 1e-9 * power.0.abs().max(1.0));
            y[0] += h * dy[0];
        }
        let exact = m.steady_current(w)
            * (1.0 - (-0.2 * m.armature_resistance / m.armature_inductance).exp());
        assert!((y[0] - exact).abs() < 1e-3 * exact, "{} vs {exact}", y[0]);
        let out = p.outputs(true, &[m.steady_current(w), w]);
        assert_eq!(out, m.steady_state(w));
    }

    #[test]
    fn switch_off_opens_the_armature_and_releases_its_magnetic_energy() {
        let m = motor();
        let p = m.prepare(MotorModel::Dynamic, 0, 1);
        let mut y = [7.0, 50.0];
        let released = p.switch_off(&mut y);
        assert_eq!(y[0], 0.0);
        assert!((released - 0.5 * 0.02 * 49.0).abs() < 1e-15);
        let mut dy = [f64::NAN; 2];
        let mut power = (f64::NAN, f64::NAN);
        assert_eq!(p.rhs(false, &y, &mut dy, true, &mut power), 0.0);
        assert_eq!((dy[0], power), (0.0, (0.0, 0.0)));
        assert_eq!(p.outputs(false, &y), MotorOutput::default());
    }

    #[test]
    fn the_implicit_solve_inverts_the_stage_equation() {
        let m = motor();
        let p = m.prepare(MotorModel::Dynamic, 0, 1);
        for (on, a) in [(true, 1e-4), (true, 1.0), (false, 0.1)] {
            let r = [3.0, 60.0];
            let mut z = r;
            p.solve_implicit(on, a, &mut z);
            let mut dy = [0.0; 2];
            p.rhs(on, &z, &mut dy, false, &mut (0.0, 0.0));
            assert!((z[0] - a * dy[0] - r[0]).abs() < 1e-12, "on {on} a {a}");
            assert_eq!(z[1], 60.0);
        }
    }

    #[test]
    fn quasi_static_model_has_no_state_and_gives_the_steady_current() {
        let m = DcParams {
            armature_inductance: 0.0,
            ..motor()
        };
        assert_eq!(m.default_model().0, MotorModel::QuasiStatic);
        let p = m.prepare(MotorModel::QuasiStatic, 0, 0);
        let y = [70.0];
        let mut dy = [f64::NAN];
        let mut power = (0.0, 0.0);
        let t = p.rhs(true, &y, &mut dy, true, &mut power);
        assert!(dy[0].is_nan(), "no state written");
        assert_eq!(t, m.steady_torque(70.0));
        assert_eq!(
            power,
            (
                190.0 * m.steady_current(70.0),
                2.0 * m.steady_current(70.0).powi(2)
            )
        );
        assert_eq!(p.magnetic_energy(&y), 0.0);
    }
}
