//! Validation of the `[[rotor]]` sections and of what the rotors imply for the body.

use super::{src, Checker};
use crate::model::{Body, Dof, Rotor, Source};
use crate::spec::Spec;
/// Index of the motor named `name`.
pub(super) fn motor_index(spec: &Spec, name: &str) -> Option<usize> {
    spec.motors.iter().position(|m| m.name == name)
}

/// Every rotor: mass, radius, position, direction, inertia, dampings, motor, initial state;
/// and every motor drives exactly one rotor.
pub(super) fn rotors(c: &mut Checker, spec: &Spec, body: &Body) -> Vec<Rotor> {
    let (b, inertia) = (&spec.body, body.inertia);
    let motor_index = |name: &str| motor_index(spec, name);
    if spec.rotors.is_empty() {
        c.err("rotor", "[]", "at least one [[rotor]] is required");
    }
    let l_psi = if b.mass > 0.0 && inertia[0] > 0.0 {
        (inertia[0] / b.mass).sqrt()
    } else {
        f64::NAN
    };
    let mut rotors = Vec::new();
    let mut driven_by: Vec<Option<usize>> = vec![None; spec.motors.len()];
    for (i, r) in spec.rotors.iter().enumerate() {
        let p = |f: &str| format!("rotor[{i}].{f}");
        c.positive(&p("mass"), r.mass);
        c.positive(&p("radius"), r.radius);
        c.positive(&p("inertia"), r.inertia);
        let shaft = r.shaft_damping.unwrap_or(0.0);
        c.non_negative(&p("shaft_damping"), shaft);
        let friction = r.friction_torque.unwrap_or(0.0);
        c.non_negative(&p("friction_torque"), friction);
        c.note(
            &p("friction_torque"),
            friction,
            "N m",
            src(r.friction_torque.is_some()),
            "",
        );
        c.note(
            &p("shaft_damping"),
            shaft,
            "N m s/rad",
            src(r.shaft_damping.is_some()),
            "",
        );
        let mut pos = r.position.unwrap_or([0.0; 3]);
        for (k, v) in pos.iter().enumerate() {
            c.finite(&format!("rotor[{i}].position[{k}]"), *v);
        }
        if let Some(rp) = r.axial_r_psi {
            if c.finite(&p("axial_r_psi"), rp) {
                if r.position.is_some_and(|q| q[2] != 0.0) {
                    c.err(
                        p("axial_r_psi"),
                        rp,
                        "give either axial_r_psi or a nonzero position[2], not both",
                    );
                } else if !l_psi.is_finite() {
                    c.err(
                        p("axial_r_psi"),
                        rp,
                        "needs body.mass > 0 and body.inertia.psi > 0 (l_psi = sqrt(J_psi / M))",
                    );
                } else {
                    pos[2] = rp * l_psi;
                    c.note(
                        &format!("rotor[{i}].position[2]"),
                        pos[2],
                        "m",
                        Source::Derived,
                        &format!("l0 = axial_r_psi {rp} * l_psi {l_psi:.6} m"),
                    );
                }
            }
        }
        let dir = r.direction.unwrap_or(1);
        if dir != 1 && dir != -1 {
            c.err(p("direction"), dir, "must be +1 or -1");
        }
        let motor = match motor_index(&r.motor) {
            Some(k) => {
                if let Some(prev) = driven_by[k] {
                    c.err(
                        p("motor"),
                        format!("\"{}\"", r.motor),
                        format!("motor already drives rotor[{prev}]; each motor drives one rotor"),
                    );
                }
                driven_by[k] = Some(i);
                k
            }
            None => {
                c.err(
                    p("motor"),
                    format!("\"{}\"", r.motor),
                    "must name a [[motor]] of the scenario",
                );
                0
            }
        };
        let a0 = r.initial_angle.unwrap_or(0.0);
        let w0 = r.initial_speed.unwrap_or(0.0);
        c.finite(&p("initial_angle"), a0);
        c.finite(&p("initial_speed"), w0);
        c.note(&p("mass"), r.mass, "kg", Source::Scenario, "");
        c.note(&p("radius"), r.radius, "m", Source::Scenario, "");
        c.note(
            &p("inertia"),
            r.inertia,
            "kg m^2",
            Source::Scenario,
            "j_0, without m r^2",
        );
        c.note(
            &p("direction"),
            dir as f64,
            "",
            src(r.direction.is_some()),
            "",
        );
        c.note(
            &p("initial_angle"),
            a0,
            "rad",
            src(r.initial_angle.is_some()),
            "",
        );
        c.note(
            &p("initial_speed"),
            w0,
            "rad/s",
            src(r.initial_speed.is_some()),
            "",
        );
        rotors.push(Rotor {
            mass: r.mass,
            radius: r.radius,
            position: pos,
            direction: dir as f64,
            inertia: r.inertia,
            shaft_damping: shaft,
            friction_torque: friction,
            motor,
            initial_angle: a0,
            initial_speed: w0,
        });
    }
    for (k, m) in spec.motors.iter().enumerate() {
        if driven_by[k].is_none() && c.errors.is_empty() {
            c.err(
                format!("motor[{k}].name"),
                format!("\"{}\"", m.name),
                "drives no rotor; every motor must drive one rotor",
            );
        }
    }
    rotors
}

/// The body without the eccentric masses must keep positive mass and inertia.
pub(super) fn body_exceeds_eccentric_share(c: &mut Checker, body: &Body, rotors: &[Rotor]) {
    let (b, inertia) = (body, body.inertia);
    if c.errors.is_empty() {
        let m_ecc: f64 = rotors.iter().map(|r| r.mass).sum();
        if b.mass <= m_ecc {
            c.err(
                "body.mass",
                b.mass,
                format!("must exceed the sum of eccentric masses {m_ecc} (M includes them)"),
            );
        }
        for (k, d) in [(0usize, Dof::Psi), (1, Dof::Theta)] {
            if !body.has(d) {
                continue;
            }
            let own: f64 = rotors
                .iter()
                .map(|r| r.mass * (r.position[2].powi(2) + r.position[1 - k].powi(2)))
                .sum();
            if inertia[k] <= own {
                let lever = ["y_i^2 + z_i^2", "x_i^2 + z_i^2"][k];
                c.err(
                    format!("body.inertia.{}", d.name()),
                    inertia[k],
                    format!(
                        "must exceed sum m_i ({lever}) = {own:.6} kg m^2, the share of the \
                         eccentric masses it includes (the rotors sit too far from G)"
                    ),
                );
            }
        }
    }
}
