//! Validation of a [`Spec`] into a [`Model`]: one function per section of the scenario, in the
//! files beside this one, called in the order of the scenario format so that all violations
//! are reported together and the resolved parameters keep their order.

mod analysis;
mod body;
mod motor;
mod points;
mod rotor;
mod run;
mod schedule;
mod solver;

use super::{Machine, Model, Run};
use crate::error::{Error, Result};
use crate::spec::Spec;

use crate::field_check::src;
/// The collector of the violations and resolved parameters (shared with the motor kinds).
use crate::field_check::Check as Checker;

/// Whether a name holds a character that would break a CSV header or a one-line listing:
/// any Unicode whitespace (tab, newline, no-break space, ...) or control character. The
/// name rules refuse spaces, commas and quotes first, with their own message; this is the
/// rule for the rest. The offending value is printed escaped (`"motor\t2"`), so that the
/// error stays on one line.
fn has_whitespace_or_control(name: &str) -> bool {
    name.chars().any(|ch| ch.is_whitespace() || ch.is_control())
}

impl Spec {
    /// Checks every rule and builds the [`Model`]. All violations are reported together, each
    /// with its field path, the value found and the rule.
    ///
    /// ```
    /// let mut spec = vibrosync::scenarios::builtin("paper-fig9")?;
    /// spec.rotors[1].mass = -7.6;
    /// spec.body.mass = 0.0;
    /// match spec.validate() {
    ///     Err(vibrosync::Error::Invalid(errors)) => {
    ///         let lines: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
    ///         assert!(lines.contains(&"body.mass: must be > 0, got 0".to_string()));
    ///         assert!(lines.contains(&"rotor[1].mass: must be > 0, got -7.6".to_string()));
    ///     }
    ///     other => panic!("expected the two violations, got {other:?}"),
    /// }
    /// # Ok::<(), vibrosync::Error>(())
    /// ```
    pub fn validate(&self) -> Result<Model> {
        let spec = self;
        let mut c = Checker::default();
        let sample_rate = run::duration_and_sampling(&mut c, spec);
        let limits = run::limits(&mut c, spec);
        let gravity = run::gravity(&mut c, spec, &limits);
        let mut body = body::body(&mut c, &spec.body, &spec.supports);
        let motors = motor::motors(&mut c, &spec.motors);
        run::sampling_resolves_motors(&mut c, sample_rate, &motors);
        let rotors = rotor::rotors(&mut c, spec, &body);
        rotor::body_with_rotors(&mut c, spec, &mut body, &rotors);
        rotor::motors_start_rotors(&mut c, &rotors, &motors, gravity);
        let schedule = schedule::schedule(&mut c, spec, &rotors);
        let points = points::points(&mut c, spec);
        let solver = solver::solver(&mut c, spec);
        let analysis = analysis::analysis(&mut c, spec, sample_rate);
        if !c.errors.is_empty() {
            return Err(Error::Invalid(c.errors));
        }
        let n_motors = motors.len();
        Ok(Model {
            machine: Machine {
                name: spec.name.clone().unwrap_or_else(|| "unnamed".into()),
                description: spec.description.clone().unwrap_or_default(),
                gravity,
                body,
                rotors,
                motors,
                points,
            },
            run: Run {
                limits,
                duration: spec.duration,
                sample_interval: 1.0 / sample_rate,
                schedule,
                solver,
                analysis,
                n_motors,
            },
            resolved: c.resolved,
            spec: spec.clone(),
            variants: Vec::new(),
        })
    }
}
