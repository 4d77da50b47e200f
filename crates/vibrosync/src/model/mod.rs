//! The validated, immutable model of a machine and its run: everything in SI, every derived
//! quantity computed once. Built from a [`Spec`] by [`Spec::validate`].
//!
//! A [`Model`] is a [`Machine`] (body, rotors, motors, points) and a [`Run`] (duration,
//! sample rate, schedule, solver and analysis settings), both immutable, with the provenance
//! of every parameter ([`Resolved`]). A variant (another parameter value, a failed motor, a
//! tighter tolerance) is a new model made by [`Model::variant`], which edits the scenario,
//! validates it again and records the change in the provenance; fields are never edited in
//! place.
//!
//! Validation lives in [`validate`](self): one function per section of the scenario (run,
//! body, motors, rotors, schedule, points, solver, analysis), each beside the rules it
//! checks.

mod machine;
mod run;
mod validate;

pub use crate::provenance::{Resolved, Source};
pub use machine::{
    point_map, Body, BodyPoint, Dof, Machine, Mat6, Mode, Motor, Rotor, Support, TimeScale,
    FRICTION_SPEED, NDOF,
};
pub use run::{
    AnalysisOptions, Limits, Method, Run, SolverOptions, SwitchEvent, DEFAULT_MAX_DRIFT_DEG,
    DEFAULT_MAX_MEMORY_MB, DEFAULT_MAX_SECONDS, DEFAULT_MAX_SPREAD_DEG, DEFAULT_MAX_STEP,
    DEFAULT_MAX_STEPS, DEFAULT_RK4_STEP, DEFAULT_RTOL_ARK436, DEFAULT_RTOL_DOP853,
    DEFAULT_RTOL_DP54, DEFAULT_SAMPLE_RATE, MAX_GRAVITY,
};

use crate::error::Result;
use crate::spec::Spec;
use serde::Serialize;

/// The validated model of a machine and its run.
#[derive(Debug, Clone, Serialize)]
pub struct Model {
    machine: Machine,
    run: Run,
    /// Every parameter with its source.
    resolved: Vec<Resolved>,
    /// The scenario this model was validated from (variants edit it and validate again).
    #[serde(skip)]
    spec: Spec,
    /// The variants applied since loading, in order (empty for a scenario as written).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    variants: Vec<String>,
}

impl Model {
    /// The machine.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }
    /// The run settings.
    pub fn run(&self) -> &Run {
        &self.run
    }
    /// Every resolved parameter with its source, in scenario order.
    pub fn resolved(&self) -> &[Resolved] {
        &self.resolved
    }
    /// The scenario this model was validated from.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }
    /// The variants applied since loading, each as `what` was given to [`Model::variant`].
    pub fn variants(&self) -> &[String] {
        &self.variants
    }
    /// Scenario name (of the machine).
    pub fn name(&self) -> &str {
        self.machine.name()
    }

    /// A variant of this model: `edit` changes a copy of the scenario, which is validated again
    /// exactly as a file would be. Every resolved parameter whose value or note the edit
    /// changed gets [`Source::Override`] with `what` as its note (a setting written as text,
    /// such as `solver.method`, keeps its text and gets `what` appended), and `what` is appended
    /// to [`Model::variants`], which the run's summary lists: inputs that are not resolved
    /// parameters (the schedule, initial angles, `solver.step`) are recorded there only. The
    /// model itself is unchanged.
    ///
    /// ```
    /// let model = vibrosync::scenarios::builtin("paper-fig9")?.validate()?;
    /// let tight = model.variant("set by --rtol", |s| {
    ///     s.solver.get_or_insert_with(Default::default).rtol = Some(1e-12);
    /// })?;
    /// assert_eq!(tight.run().solver().rtol, 1e-12);
    /// let p = tight.resolved().iter().find(|p| p.name == "solver.rtol").unwrap();
    /// assert_eq!(p.source, vibrosync::model::Source::Override);
    /// assert_eq!(model.run().solver().rtol, 1e-10); // the original is unchanged
    /// # Ok::<(), vibrosync::Error>(())
    /// ```
    pub fn variant(&self, what: &str, edit: impl FnOnce(&mut Spec)) -> Result<Model> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
        let mut m = spec.validate()?;
        // What the scenario itself resolves to before and after the edit (the earlier
        // variants' records live only in `self.resolved`).
        let fresh = self.spec.validate()?;
        for p in &mut m.resolved {
            let before = fresh.resolved.iter().find(|o| o.name == p.name);
            let unchanged = before.is_some_and(|o| {
                o.value.to_bits() == p.value.to_bits() && o.note == p.note && o.unit == p.unit
            });
            if !unchanged {
                p.source = Source::Override;
                // A text setting (value NaN) shows its note as its value: keep it.
                p.note = if p.value.is_nan() {
                    format!("{} ({what})", p.note)
                } else {
                    what.to_string()
                };
            } else if let Some(o) = self.resolved.iter().find(|o| o.name == p.name) {
                // Unchanged by this edit: keep the record it had, earlier overrides included.
                p.source = o.source;
                p.note.clone_from(&o.note);
            }
        }
        m.variants = self.variants.clone();
        m.variants.push(what.to_string());
        Ok(m)
    }

    /// A variant with another relative tolerance of the integrator (see [`Model::variant`]).
    pub fn with_rtol(&self, rtol: f64, what: &str) -> Result<Model> {
        self.variant(what, |s| {
            s.solver.get_or_insert_with(Default::default).rtol = Some(rtol);
        })
    }
}
