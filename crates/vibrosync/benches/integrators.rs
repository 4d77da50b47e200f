//! Integrator evaluation on the paper's rig: vibrosync's Dormand–Prince 5(4) and 8(5,3) against
//! the DOPRI5 and DOP853 of the `ode_solvers` crate, on the same right-hand side. vibrosync's
//! dop853 always computes its three dense-output stages (the simulation samples every step);
//! the crate's sparse runs do not.
//!
//! The problem: `paper-fig9` with both motors on from t = 0 (rotor 2 one radian ahead), 10 s,
//! one interval. For each method and tolerance: right-hand-side evaluations, the median wall
//! time of 5 runs, and the final errors of the phase difference and the speed against a
//! reference run (vibrosync dp54 at rtol 1e-13). Run with `cargo bench --bench integrators`.

use std::cell::RefCell;
use std::time::Instant;
use vibrosync::dynamics::{Dynamics, Workspace};
use vibrosync::integrator::{Dop853, Dp54, Integrator, OdeSystem};
use vibrosync::spec::SwitchSpec;

type V = ode_solvers::DVector<f64>;

struct Ours<'a, 'm> {
    d: &'a Dynamics<'m>,
    ws: Workspace,
    scales: Vec<f64>,
}
impl OdeSystem for Ours<'_, '_> {
    fn dim(&self) -> usize {
        self.d.layout.len
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        self.d.rhs(&[true, true], y, dy, &mut self.ws);
    }
    fn scale(&self, i: usize) -> f64 {
        self.scales[i]
    }
}

struct Theirs<'a, 'm> {
    d: &'a Dynamics<'m>,
    ws: RefCell<Workspace>,
}
impl ode_solvers::System<f64, V> for Theirs<'_, '_> {
    fn system(&self, _x: f64, y: &V, dy: &mut V) {
        self.d.rhs(
            &[true, true],
            y.as_slice(),
            dy.as_mut_slice(),
            &mut self.ws.borrow_mut(),
        );
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // Both motors on at t = 0, rotor 2 starting 1 rad ahead.
    let mut spec = vibrosync::scenarios::builtin("paper-fig9").unwrap();
    spec.schedule = ["motor1", "motor2"]
        .map(|motor| SwitchSpec {
            t: 0.0,
            motor: motor.into(),
            action: "on".into(),
        })
        .to_vec();
    spec.rotors[1].initial_angle = Some(1.0);
    let model = spec.validate().unwrap();
    let t_end = 10.0;
    let d = Dynamics::new(&model);
    let y0 = d.initial_state();
    let (p0, p1, w0) = (d.layout.phi(0), d.layout.phi(1), d.layout.omega(0));
    let ours = |rtol: f64, high_order: bool| {
        let mut sys = Ours {
            d: &d,
            ws: d.workspace(),
            scales: d.nominal_scales(),
        };
        let mut y = y0.clone();
        let mut dp: Box<dyn Integrator> = if high_order {
            Box::new(Dop853::new(rtol, 0.01, 100_000_000))
        } else {
            Box::new(Dp54::new(rtol, 0.01, 100_000_000))
        };
        dp.integrate(&mut sys, 0.0, t_end, &mut y, &mut |_| {})
            .unwrap();
        (y, dp.stats().rhs_evaluations, String::new())
    };
    let (reference, _, _) = ours(1e-13, false);
    let (check, _, _) = ours(1e-13, true);
    println!(
        "integrator evaluation: paper-fig9, both motors on, {t_end} s, {} states",
        y0.len()
    );
    println!(
        "reference: dp54 at rtol 1e-13; dop853 at 1e-13 differs by {:.1e} deg, {:.1e} r/min",
        ((check[p0] - check[p1]) - (reference[p0] - reference[p1]))
            .to_degrees()
            .abs(),
        (check[w0] - reference[w0]).abs() * 60.0 / (2.0 * std::f64::consts::PI)
    );
    println!(
        "{:<26} {:>8} {:>10} {:>10} {:>14} {:>14}  note",
        "method", "rtol", "rhs evals", "median ms", "phase err deg", "speed err rpm"
    );
    for rtol in [1e-6, 1e-8, 1e-9, 1e-10] {
        type Row = (String, Vec<f64>, u64, Vec<f64>, String);
        let mut rows: Vec<Row> = vec![];
        // vibrosync dp54 and dop853
        for (name, high_order) in [("vibrosync dp54", false), ("vibrosync dop853", true)] {
            let mut times = vec![];
            let mut last = None;
            for _ in 0..5 {
                let s = Instant::now();
                last = Some(ours(rtol, high_order));
                times.push(s.elapsed().as_secs_f64() * 1e3);
            }
            let (y, n, note) = last.unwrap();
            rows.push((name.into(), y, n, times, note));
        }
        // ode_solvers Dopri5 and Dop853 (atol = 1e-3 rtol, the body's scale)
        for (which, out_type) in [
            ("ode_solvers Dopri5 sparse", true),
            ("ode_solvers Dopri5 dense", false),
            ("ode_solvers Dop853 sparse", true),
            ("ode_solvers Dop853 dense", false),
        ] {
            let sparse = out_type;
            let mut times = vec![];
            let mut out = (y0.clone(), 0u64, String::new());
            for _ in 0..5 {
                let f = Theirs {
                    d: &d,
                    ws: RefCell::new(d.workspace()),
                };
                let s = Instant::now();
                let yv = V::from_vec(y0.clone());
                let res = if which.contains("Dopri5") {
                    let mut st =
                        ode_solvers::Dopri5::new(f, 0.0, t_end, t_end, yv, rtol, 1e-3 * rtol);
                    st.set_output(if sparse {
                        ode_solvers::OutputType::Sparse
                    } else {
                        ode_solvers::OutputType::Dense
                    });
                    let r = st.integrate();
                    (
                        r.map(|s| s.num_eval as u64),
                        st.y_out().last().map(|v| v.as_slice().to_vec()),
                    )
                } else {
                    let mut st =
                        ode_solvers::Dop853::new(f, 0.0, t_end, t_end, yv, rtol, 1e-3 * rtol);
                    st.set_output(if sparse {
                        ode_solvers::OutputType::Sparse
                    } else {
                        ode_solvers::OutputType::Dense
                    });
                    let r = st.integrate();
                    (
                        r.map(|s| s.num_eval as u64),
                        st.y_out().last().map(|v| v.as_slice().to_vec()),
                    )
                };
                times.push(s.elapsed().as_secs_f64() * 1e3);
                out = match res {
                    (Ok(n), Some(y)) => (y, n, String::new()),
                    (Err(e), _) => (vec![f64::NAN; y0.len()], 0, format!("failed: {e}")),
                    (Ok(n), None) => (vec![f64::NAN; y0.len()], n, "no output".into()),
                };
            }
            rows.push((which.into(), out.0, out.1, times, out.2));
        }
        for (name, y, n, times, note) in rows {
            let phase = ((y[p0] - y[p1]) - (reference[p0] - reference[p1]))
                .to_degrees()
                .abs();
            let speed = (y[w0] - reference[w0]).abs() * 60.0 / (2.0 * std::f64::consts::PI);
            println!(
                "{name:<26} {rtol:>8.0e} {n:>10} {:>10.1} {phase:>14.3e} {speed:>14.3e}  {note}",
                median(times)
            );
        }
    }
}
