//! # vibrosync
//!
//! Self-synchronization of eccentric rotors driven by motors (induction or DC) on an elastically
//! supported rigid body, after Chen, Kong, Zhang, Li and Wen, "On the Synchronization of Two
//! Eccentric Rotors with Common Rotational Axis: Theory and Experiment", Shock and Vibration
//! (2016). Equation numbers in the documentation are the paper's.
//!
//! ## The data path
//!
//! ```text
//! scenario TOML ──Spec::from_toml──▶ Spec ──Spec::validate──▶ Model = Machine + Run
//!   (what the user wrote)           (plain data)              (immutable, SI, provenance)
//!      Model ──simulate::simulate──▶ SimulationResult ──analysis::analyze_windows──▶ windows
//!      Model ──theory::analyze──▶ the averaged theory per motor configuration
//!      Model::variant(what, edit) ──▶ another Model, validated again, the change recorded
//! ```
//!
//! ```
//! use vibrosync::{analysis, scenarios, simulate, theory};
//!
//! // Load and validate a built-in scenario (a TOML file works the same way through Spec).
//! let model = scenarios::builtin("paper-fig9")?.validate()?;
//! // A shorter run with both motors on from the start, rotor 2 starting 1 rad ahead (from
//! // equal angles identical rotors would stay on the symmetric state phi_1 = phi_2): a
//! // variant, validated again.
//! let model = model.variant("both motors on, 10 s", |s| {
//!     s.duration = 10.0;
//!     s.rotors[1].initial_angle = Some(1.0);
//!     s.schedule.retain(|e| e.t == 0.0);
//!     s.schedule.push(vibrosync::spec::SwitchSpec {
//!         t: 0.0,
//!         motor: "motor2".into(),
//!         action: "on".into(),
//!     });
//! })?;
//! let result = simulate::simulate(&model)?;
//! let windows = analysis::analyze_windows(&model, &result.trajectory);
//! let theory = theory::analyze(&model, &theory::Options::default())?;
//! let predicted = theory.configurations[0].stable().expect("a stable state");
//! // The simulated steady state agrees with the averaged theory's: 896 r/min, 2alpha = 180 deg.
//! let (speed, phase) = (windows[0].speed_rpm[0], windows[0].phase_deg[0]);
//! assert!((speed - predicted.quantities.speed_rpm).abs() < 0.05, "{speed}");
//! assert!((phase - predicted.quantities.two_alpha_deg).abs() < 0.5, "{phase}");
//! # Ok::<(), vibrosync::Error>(())
//! ```
//!
//! `examples/simulate_and_analyze.rs` is the same path as a program.
//!
//! ## Layers
//!
//! Each module uses only the modules of the layers below it (a test, `tests/layering.rs`,
//! reads the sources and keeps it so):
//!
//! | layer | module | may use |
//! |---|---|---|
//! | bottom | [`units`], [`error`], `fastmath` (internal: sin and cos of the rotor angles), [`linalg`] (small dense matrices), [`interrupt`] (what an interrupted process leaves on disk) | nothing |
//! | | [`motion`] (motion types from the response) | linalg |
//! | | [`provenance`] | units |
//! | | [`field_check`] | error, provenance |
//! | format | [`spec`] | error |
//! | motors | [`motor`] (one file per kind) | provenance, field_check, spec |
//! | machine | [`model`] (machine, run, validation, variants) | units, error, linalg, provenance, field_check, spec, motor |
//! | | [`scenarios`] | error, spec, model |
//! | numerics | [`integrator`] | error: it knows nothing of the machine |
//! | equations | [`dynamics`] | error, fastmath, linalg, model, motor |
//! | theory | [`theory`] | units, error, linalg, motion, model, motor, scenarios: never the simulator |
//! | time domain | [`simulate`] | error, model, integrator, dynamics |
//! | | [`measure`] (vibration as it is measured) | units, linalg, motion, model, motor, dynamics, simulate |
//! | | [`resonance`] (start-up and run-down through the resonances) | units, error, model, dynamics, simulate |
//! | | [`analysis`] | units, motion, model, dynamics, simulate, measure, resonance |
//! | | [`trajectory_table`] | units, model, dynamics, simulate, measure |
//! | | [`stream`] (runs streamed to disk, their summary on the fly) | error, model, simulate, resonance, analysis, trajectory_table |
//! | applications | [`bench`](mod@bench) | units, error, model, integrator, dynamics, simulate, analysis |
//! | | [`stability`] (Floquet multipliers of the full model) | units, error, linalg, spec, model, integrator, dynamics, simulate, analysis, theory |
//! | | [`check`] | units, error, spec, model, simulate, analysis, theory, resonance |
//! | | [`sweep`] (its exact columns: stability) | units, error, interrupt, spec, model, scenarios, dynamics, simulate, measure, analysis, theory, stability |
//! | | [`design`] (with its pass / warn / fail verdicts) | units, error, model, analysis, resonance, theory, stability, check, sweep |
//! | | [`scaling`] (how the cost grows with the duration, rotors, sweep points) | error, spec, model, scenarios, integrator, dynamics, simulate, bench, sweep |
//!
//! (Unit tests inside a module may use any module.)
//!
//! The motor kinds sit below the model because the machine holds their parameters (the
//! scenario format lists each kind's fields, [`spec::MOTOR_KIND_FIELDS`]); the theory sits
//! beside the equations of motion and shares only the machine with them.

pub mod analysis;
pub mod bench;
pub mod check;
pub mod design;
pub mod dynamics;
pub mod error;
pub(crate) mod fastmath;
pub mod field_check;
pub mod integrator;
pub mod interrupt;
pub mod linalg;
pub mod measure;
pub mod model;
pub mod motion;
pub mod motor;
pub mod provenance;
pub mod resonance;
pub mod scaling;
pub mod scenarios;
pub mod simulate;
pub mod spec;
pub mod stability;
pub mod stream;
pub mod sweep;
pub mod theory;
pub mod trajectory_table;
pub mod units;

pub use error::{Error, FieldError, Result};
pub use model::Model;
pub use spec::Spec;
