//! The trajectory's support-force columns (`simulate --columns forces`, docs/outputs.md)
//! against the body's equilibrium, sample by sample: the force the supports exert on the body,
//! minus the `support_total_f*` columns, equals the rate of change of the machine's momentum,
//! M a_G + sum_i m_i d^2/dt^2 (r_i (cos beta_i, sin beta_i)) with beta_i = direction_i phi_i
//! the eccentric masses' angles (docs/model.md, docs/measured.md eq. M8).

use vibrosync::simulate::simulate;
use vibrosync::spec::Spec;
use vibrosync::trajectory_table::{ExtraColumns, TrajectoryTable};

/// A body on two support elements and a per-DOF damper along x, in the x-y plane, with two
/// counter-rotating rotors of different masses.
fn machine() -> vibrosync::model::Model {
    let motor = |name: &str| {
        format!(
            "[[motor]]\nname = \"{name}\"\nmodel = \"dynamic\"\nrs = 22.89\nrr = 13.34\nls = 0.873\nlr = 0.875\nlm = 0.830\npole_pairs = 3\nvoltage_rms = 198.0\nfrequency = 45.0\n"
        )
    };
    let text = format!(
        "name = \"two-supports\"\ndescription = \"a body on two elements\"\nduration = 3.0\nsample_rate = 2000\n\n\
         [body]\nmass = 120.0\ndofs = [\"x\", \"y\"]\n[body.damping]\nx = 80.0\n\n\
         [[support]]\nname = \"left\"\nposition = [-0.3, -0.2, 0.0]\nstiffness = [6e4, 9e4, 0.0]\ndamping = [100.0, 150.0, 0.0]\n\n\
         [[support]]\nname = \"right\"\nposition = [0.3, -0.2, 0.0]\nstiffness = [6e4, 9e4, 0.0]\ndamping = [100.0, 150.0, 0.0]\n\n\
         [[rotor]]\nmass = 3.0\nradius = 0.05\ninertia = 0.02\nshaft_damping = 0.003\nmotor = \"m1\"\nposition = [0.0, 0.0, 0.1]\n\n\
         [[rotor]]\nmass = 2.0\nradius = 0.04\ninertia = 0.02\nshaft_damping = 0.003\nmotor = \"m2\"\nposition = [0.0, 0.0, -0.1]\ndirection = -1\n\n\
         {}\n{}\n\
         [[schedule]]\nt = 0.0\nmotor = \"m1\"\naction = \"on\"\n\n\
         [[schedule]]\nt = 0.0\nmotor = \"m2\"\naction = \"on\"\n",
        motor("m1"),
        motor("m2")
    );
    Spec::from_toml(&text)
        .expect("the scenario parses")
        .validate()
        .expect("the scenario is valid")
}

#[test]
fn support_forces_and_rotor_inertia_balance_the_body_sample_by_sample() {
    let model = machine();
    let r = simulate(&model).unwrap();
    let tr = &r.trajectory;
    let t = TrajectoryTable::with_extra(
        &model,
        tr,
        &[ExtraColumns::Acceleration, ExtraColumns::Forces],
        1,
    );
    let col = |h: &str| {
        &t.column(h)
            .unwrap_or_else(|| panic!("column {h} in {:?}", head(&t)))
            .values
    };
    // The columns exist, with their units, and the total is the sum of the parts.
    for s in ["left", "right"] {
        for a in ["x", "y", "z"] {
            col(&format!("support_{s}_f{a}_n"));
        }
    }
    let (ftx, fty) = (col("support_total_fx_n"), col("support_total_fy_n"));
    let damper = col("spring_x_n");
    assert!(t.column("spring_y_n").is_none(), "no spring or damper on y");
    for s in 0..t.len() {
        let sum_x = col("support_left_fx_n")[s] + col("support_right_fx_n")[s] + damper[s];
        let sum_y = col("support_left_fy_n")[s] + col("support_right_fy_n")[s];
        assert!((sum_x - ftx[s]).abs() <= 1e-9 * (1.0 + ftx[s].abs()));
        assert!((sum_y - fty[s]).abs() <= 1e-9 * (1.0 + fty[s].abs()));
    }

    // The eccentric masses' positions relative to G: r_i (cos beta_i, sin beta_i).
    let rotors = [(3.0, 0.05, 1.0), (2.0, 0.04, -1.0)];
    let rel = |s: usize, axis: usize| -> f64 {
        rotors
            .iter()
            .enumerate()
            .map(|(i, &(m, r, dir))| {
                let b = dir * tr.phi(s, i);
                m * r * if axis == 0 { b.cos() } else { b.sin() }
            })
            .sum()
    };
    let (ax, ay) = (col("G_ax_m_s2"), col("G_ay_m_s2"));
    let dt = model.run().sample_interval();
    let big_m = 120.0;
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    // From 0.5 s on (the start-up's transient through resonance included), away from the ends
    // of the fourth-order difference.
    let from = (0.5 / dt) as usize;
    for s in from..t.len() - 2 {
        for (axis, (a, f)) in [(ax, ftx), (ay, fty)].into_iter().enumerate() {
            // Fourth-order central difference of sum m_i r_i (cos, sin): the rotors' part of
            // the momentum's rate.
            let d2 = (-rel(s + 2, axis) + 16.0 * rel(s + 1, axis) - 30.0 * rel(s, axis)
                + 16.0 * rel(s - 1, axis)
                - rel(s - 2, axis))
                / (12.0 * dt * dt);
            let residual = big_m * a[s] + d2 + f[s];
            worst = worst.max(residual.abs());
            scale = scale.max(f[s].abs());
        }
    }
    println!("largest |M a_G + rotors' inertia + F_support| {worst:.3e} N, support force up to {scale:.3e} N");
    assert!(scale > 10.0, "the machine vibrates: {scale} N");
    assert!(worst < 1e-5 * scale, "{worst} N vs {scale} N");
}

fn head(t: &TrajectoryTable) -> Vec<String> {
    t.columns.iter().map(|c| c.header()).collect()
}

#[test]
fn the_forces_group_is_named_forces_and_comes_last() {
    assert_eq!(ExtraColumns::parse("forces"), Some(ExtraColumns::Forces));
    assert_eq!(ExtraColumns::ALL.last(), Some(&ExtraColumns::Forces));
    let model = machine();
    let r = simulate(&model).unwrap();
    let t = TrajectoryTable::with_extra(&model, &r.trajectory, &[ExtraColumns::Forces], 10);
    let h = head(&t);
    let first = h.iter().position(|c| c.starts_with("support_")).unwrap();
    assert_eq!(
        &h[first..],
        [
            "support_left_fx_n",
            "support_left_fy_n",
            "support_left_fz_n",
            "support_right_fx_n",
            "support_right_fy_n",
            "support_right_fz_n",
            "spring_x_n",
            "support_total_fx_n",
            "support_total_fy_n",
            "support_total_fz_n",
            "support_total_mx_nm",
            "support_total_my_nm",
            "support_total_mz_nm",
        ]
    );
    // No z DOF: no z force.
    assert!(t
        .column("support_left_fz_n")
        .unwrap()
        .values
        .iter()
        .all(|v| *v == 0.0));
}
