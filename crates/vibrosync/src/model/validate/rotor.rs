//! Validation of the `[[rotor]]` sections and of what the rotors imply for the body.

use super::{src, Checker};
use crate::model::{Body, Dof, Motor, Rotor, Source};
use crate::spec::Spec;
/// Largest eccentric radius, m.
pub const MAX_RADIUS: f64 = 1.0;
/// Largest free amplitude m_i r_i / M of the body that one rotor may impose, m.
pub const MAX_FREE_AMPLITUDE: f64 = 0.1;
/// The most rotors a machine may have.
pub const MAX_ROTORS: usize = 64;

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
    if spec.rotors.len() > MAX_ROTORS {
        c.err(
            "rotor",
            format!("{} [[rotor]] tables", spec.rotors.len()),
            format!("at most {MAX_ROTORS} rotors are supported"),
        );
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
        // Proportion to the body: an eccentric radius is centimetres to decimetres, and the
        // free amplitude m r / M of the body driven far above its modes (model-notes §2) must
        // stay a small vibration, which the model (linear supports, small rotations) assumes.
        if r.radius.is_finite() && r.radius > MAX_RADIUS {
            c.err(
                p("radius"),
                r.radius,
                format!("must be <= {MAX_RADIUS} m (an eccentric radius, not a body size)"),
            );
        } else if r.radius.is_finite()
            && r.mass.is_finite()
            && b.mass.is_finite()
            && b.mass > 0.0
            && r.mass * r.radius / b.mass > MAX_FREE_AMPLITUDE
        {
            c.err(
                p("radius"),
                r.radius,
                format!(
                    "makes the body's free amplitude m r / M = {:.3} m (mass {} kg, body.mass {} kg) \
                     larger than {MAX_FREE_AMPLITUDE} m: out of proportion to the body, beyond \
                     the small vibrations the model assumes",
                    r.mass * r.radius / b.mass,
                    r.mass,
                    b.mass
                ),
            );
        }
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
        // A reversed supply drives the rotor the other way: its geometric sense is -direction
        // (motor/supply.rs), phi stays positive in the driving sense.
        let reversed = spec
            .motors
            .iter()
            .find(|m| m.name == r.motor)
            .is_some_and(|m| m.reversed == Some(true));
        let dir = if reversed { -dir } else { dir };
        if reversed {
            c.note(
                &p("direction"),
                dir as f64,
                "",
                Source::Derived,
                &format!(
                    "direction {} with motor \"{}\" reversed: the rotor turns the other way",
                    -dir, r.motor
                ),
            );
        } else {
            c.note(
                &p("direction"),
                dir as f64,
                "",
                src(r.direction.is_some()),
                "",
            );
        }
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

/// Two rotor centres closer than this are "on top of each other", m.
pub const MIN_ROTOR_DISTANCE: f64 = 1e-3;

/// With the rotors known: the default off-diagonal inertia entries (the eccentric masses'
/// share), no two rotors in one place, the body without the eccentric masses keeps positive
/// mass and inertia, the body mass matrix is positive definite, and supports restrain every
/// active DOF.
pub(super) fn body_with_rotors(c: &mut Checker, spec: &Spec, body: &mut Body, rotors: &[Rotor]) {
    let given = [
        spec.body.inertia.xy,
        spec.body.inertia.xz,
        spec.body.inertia.yz,
    ];
    let pairs = [(0usize, 1usize, "xy"), (0, 2, "xz"), (1, 2, "yz")];
    for (k, &(a, b, name)) in pairs.iter().enumerate() {
        let share: f64 = rotors
            .iter()
            .map(|r| -r.mass * r.position[a] * r.position[b])
            .sum();
        match given[k] {
            Some(v) => c.note(
                &format!("body.inertia.{name}"),
                v,
                "kg m^2",
                Source::Scenario,
                "tensor entry of the whole machine",
            ),
            None => {
                body.products[k] = share;
                if share != 0.0 {
                    c.note(
                        &format!("body.inertia.{name}"),
                        share,
                        "kg m^2",
                        Source::Default,
                        "the eccentric masses' share -sum m_i p_a p_b at their centres (rest of the body symmetric)",
                    );
                }
            }
        }
    }
    for i in 0..rotors.len() {
        for j in 0..i {
            if !c.errors.is_empty() {
                // Positions derived from invalid inputs are not worth comparing.
                break;
            }
            let d: f64 = (0..3)
                .map(|k| (rotors[i].position[k] - rotors[j].position[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if d < MIN_ROTOR_DISTANCE {
                c.err(
                    format!("rotor[{i}].position"),
                    format!("{:?}", rotors[i].position),
                    format!(
                        "lies on top of rotor[{j}] (centres {d:.3e} m apart, at least {MIN_ROTOR_DISTANCE} m required)"
                    ),
                );
            }
        }
    }
    body_exceeds_eccentric_share(c, body, rotors);
    if !c.errors.is_empty() || body.dofs.is_empty() {
        return;
    }
    let machine_mass = crate::model::Machine::mass_matrix_of(body, rotors);
    let nb = body.dofs.len();
    if crate::linalg::cholesky(&body.active(&machine_mass), nb, 1e-12).is_none() {
        c.err(
            "body.inertia",
            format!(
                "moments {:?}, off-diagonal entries {:?}",
                body.inertia, body.products
            ),
            "the body mass matrix (M, the inertia tensor and the eccentric masses' first moments) must be positive definite on the active DOFs",
        );
        return;
    }
    if body.has_supports() {
        let k = body.active(&body.stiffness_matrix());
        if crate::linalg::cholesky(&k, nb, 1e-12).is_none() {
            let (values, vectors) = crate::linalg::symmetric_eigen(&k, nb);
            // The softest direction, described by its largest components.
            let mut parts: Vec<(f64, &str)> = (0..nb)
                .map(|r| (vectors[r * nb].abs(), body.dofs[r].name()))
                .collect();
            parts.sort_by(|a, b| b.0.total_cmp(&a.0));
            let free: Vec<&str> = parts
                .iter()
                .filter(|(v, _)| *v > 0.1 * parts[0].0)
                .map(|(_, n)| *n)
                .collect();
            c.err(
                "support",
                format!("stiffness eigenvalue {:.3e}", values[0]),
                format!(
                    "the supports leave the body free along {} (the stiffness matrix on the active DOFs must be positive definite: add or move a support, or deactivate the DOF)",
                    free.join(" + ")
                ),
            );
        }
    }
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
        for (k, d) in [(0usize, Dof::Psi), (1, Dof::Theta), (2, Dof::Rz)] {
            if !body.has(d) {
                continue;
            }
            let (a, b) = [(1, 2), (0, 2), (0, 1)][k];
            let own: f64 = rotors
                .iter()
                .map(|r| {
                    let spin = if k == 2 { r.total_inertia() } else { 0.0 };
                    r.mass * (r.position[a].powi(2) + r.position[b].powi(2)) + spin
                })
                .sum();
            if inertia[k] <= own {
                let lever = [
                    "m_i (y_i^2 + z_i^2)",
                    "m_i (x_i^2 + z_i^2)",
                    "[m_i (x_i^2 + y_i^2) + J_0i]",
                ][k];
                c.err(
                    format!("body.inertia.{}", d.name()),
                    inertia[k],
                    format!(
                        "must exceed sum {lever} = {own:.6} kg m^2, the share of the \
                         eccentric masses it includes (the rotors sit too far from G)"
                    ),
                );
            }
        }
    }
}

/// Every motor can start its rotor: its locked-rotor torque (the steady torque at standstill
/// with the rated supply: eq. (18) at slip 1 for an induction motor, k U / R for a DC motor)
/// is not below the rotor's load at rest, its friction torque plus, with gravity, the largest
/// torque of gravity on its eccentric mass, m g r (the shaft damping gives no torque at rest).
/// A motor of 0 V (no torque, and no load) is left to the run, which reports "not running".
pub(super) fn motors_start_rotors(c: &mut Checker, rotors: &[Rotor], motors: &[Motor], g: f64) {
    for (i, r) in rotors.iter().enumerate() {
        let Some(m) = motors.get(r.motor) else {
            continue;
        };
        let own = format!("motor[{}].", r.motor);
        if c.errors.iter().any(|e| e.path.starts_with(&own)) {
            continue;
        }
        let locked = m.params.steady_torque(0.0).abs();
        let gravity = r.mass * g * r.radius;
        let load = r.friction_torque + gravity;
        if locked.is_finite() && load.is_finite() && locked < load {
            c.err(
                format!("motor[{}]", r.motor),
                format!("\"{}\"", m.name),
                format!(
                    "cannot start rotor[{i}]: its locked-rotor torque {} N m is below the \
                     rotor's load at rest {} N m (friction_torque {} N m + m g r {} N m); raise \
                     the motor's voltage or lower the load",
                    num(locked),
                    num(load),
                    num(r.friction_torque),
                    num(gravity)
                ),
            );
        }
    }
}

/// A torque for a message: 4 decimals in the usual range, else exponent form.
fn num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.4e}")
    }
}
