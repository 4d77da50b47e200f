//! Python bindings of vibrosync (`import vibrosync`): scenarios, the time-domain simulation with
//! its trajectory as numpy arrays, the averaged theory, the design check and sweeps (local, on a
//! Dask cluster, or sharded).
//!
//! Everything here is a thin layer over the library: a scenario is validated by
//! [`vibrosync::Spec::validate`] exactly as the command line validates it, results are the
//! library's serde types turned into Python dicts (the same fields as the CLI's JSON files), and
//! the trajectory's buffers are handed to numpy without a copy ([`numpy::PyArray1::from_vec`]
//! and [`numpy::IntoPyArray`] move a `Vec<f64>` into the array: numpy reads the Rust allocation,
//! which is freed when the array is). The GIL is released during every computation.
//!
//! The pure-Python layer (`python/vibrosync`) adds the pandas tables and the Dask driver.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use vibrosync::analysis::analyze_run;
use vibrosync::sweep::{self, store, Plan, PointRecord, Shard, SweepSpec};
use vibrosync::trajectory_table::TrajectoryTable;
use vibrosync::{Error, FieldError, Model, Spec};

create_exception!(
    vibrosync,
    ScenarioError,
    PyValueError,
    "A scenario (or a change of it) breaks a rule. `path`, `value` and `rule` name the first \
violated rule (None where the error has no field, e.g. a TOML syntax error); `errors` lists \
every (path, value, rule). The message is the command line's."
);
create_exception!(
    vibrosync,
    SimulationError,
    PyRuntimeError,
    "The integrator failed (step size underflow, non-finite state, too many steps); `t` is the \
time of the failure, s."
);
create_exception!(
    vibrosync,
    SweepError,
    PyValueError,
    "A sweep description is invalid or its directory holds another sweep; `path`, `value` and \
`rule` as for ScenarioError where the error names a field."
);

/// Sets `path`, `value`, `rule` and `errors` on an exception instance.
fn with_fields(py: Python<'_>, err: PyErr, fields: &[FieldError]) -> PyErr {
    let v = err.value(py);
    let first = fields.first();
    let _ = v.setattr("path", first.map(|f| f.path.clone()));
    let _ = v.setattr("value", first.map(|f| f.value.clone()));
    let _ = v.setattr("rule", first.map(|f| f.rule.clone()));
    let list: Vec<(String, String, String)> = fields
        .iter()
        .map(|f| (f.path.clone(), f.value.clone(), f.rule.clone()))
        .collect();
    let _ = v.setattr("errors", list);
    err
}

/// The field errors an error carries (through the wrappers that name the scenario).
fn fields_of(e: &Error) -> Vec<FieldError> {
    match e {
        Error::Invalid(v) | Error::InvalidSettings(v) => v.clone(),
        Error::InScenario { error, .. } | Error::InScenarioFile { error, .. } => fields_of(error),
        Error::UnknownScenario(name, known) => vec![FieldError {
            path: "SCENARIO".into(),
            value: format!("\"{name}\""),
            rule: format!("must be a built-in scenario ({known})"),
        }],
        Error::ScenarioNotFound { given, known } => vec![FieldError {
            path: "SCENARIO".into(),
            value: format!("\"{given}\""),
            rule: format!("must be a built-in scenario ({known}) or an existing file"),
        }],
        _ => Vec::new(),
    }
}

/// A library error as a Python exception, with the library's message.
fn py_err(py: Python<'_>, e: Error) -> PyErr {
    match &e {
        Error::Integration { t, .. } => {
            let err = SimulationError::new_err(e.to_string());
            let _ = err.value(py).setattr("t", *t);
            err
        }
        // Refused before its start (over its work budget): a simulation error at t = 0.
        Error::Budget(_) => {
            let err = SimulationError::new_err(e.to_string());
            let _ = err.value(py).setattr("t", 0.0);
            err
        }
        Error::ScenarioRead { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        _ => {
            let fields = fields_of(&e);
            with_fields(py, ScenarioError::new_err(e.to_string()), &fields)
        }
    }
}

fn field_err(py: Python<'_>, f: FieldError) -> PyErr {
    with_fields(py, ScenarioError::new_err(f.to_string()), &[f])
}

fn sweep_err(py: Python<'_>, e: sweep::SweepError) -> PyErr {
    let fields = match &e {
        sweep::SweepError::Invalid(v) | sweep::SweepError::InvalidBase(v) => v.clone(),
        sweep::SweepError::Scenario(inner) => fields_of(inner),
        _ => Vec::new(),
    };
    with_fields(py, SweepError::new_err(e.to_string()), &fields)
}

/// A serde value as a Python object (through JSON: the fields of the CLI's JSON files, NaN as
/// None as there).
fn to_py<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<PyObject> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A Python object (dict, list, number, text, bool) as a TOML value, through JSON; a None in
/// a dict means "not given" (the field's default), as an absent key in TOML.
fn to_toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let py = obj.py();
    let text: String = py
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract()?;
    let mut v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| PyTypeError::new_err(format!("not a TOML value ({e})")))?;
    drop_nulls(&mut v);
    serde_json::from_value::<toml::Value>(v)
        .map_err(|e| PyTypeError::new_err(format!("not a TOML value ({e})")))
}

fn drop_nulls(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|_, x| !x.is_null());
            m.values_mut().for_each(drop_nulls);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_nulls),
        _ => {}
    }
}

/// Text of a number as the sweep's error messages write it (the shortest form that reads
/// back to the same bits).
fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v}")
    }
}

/// A machine to simulate or analyse: the scenario as written (`Spec`) and its validated model.
///
/// Scenario(source): a built-in name (`paper-fig9`, ...), a path to a scenario TOML file
/// (str or os.PathLike), a TOML text, or a dict with the TOML structure. Invalid input raises
/// ScenarioError with the command line's message. Units are the scenario format's (SI: kg, m,
/// s, N/m, V, Hz; docs/scenario-format.md).
#[pyclass(module = "vibrosync._core", frozen)]
struct Scenario {
    spec: Spec,
    model: Model,
}

impl Scenario {
    fn from_spec(py: Python<'_>, spec: Spec) -> PyResult<Scenario> {
        let model = spec.validate().map_err(|e| py_err(py, e))?;
        Ok(Scenario { spec, model })
    }

    fn from_text(py: Python<'_>, text: &str) -> PyResult<Scenario> {
        let spec = Spec::from_toml(text).map_err(|e| py_err(py, e))?;
        Scenario::from_spec(py, spec)
    }

    fn from_arg(py: Python<'_>, arg: &str) -> PyResult<Scenario> {
        let (spec, model) = vibrosync::scenarios::load(arg).map_err(|e| py_err(py, e))?;
        Ok(Scenario { spec, model })
    }

    /// The ScenarioError of a variant that no longer reads as a scenario: the first parameter
    /// that alone breaks it is blamed (an unknown field: "is not a scenario parameter", as a
    /// sweep axis says).
    fn blame(&self, py: Python<'_>, params: &Bound<'_, PyDict>, e: &toml::de::Error) -> PyErr {
        let msg = e.to_string().trim().replace('\n', " ");
        let root = toml::Value::try_from(&self.spec).ok();
        for (k, v) in params.iter() {
            let (Ok(path), Some(mut one)) = (k.extract::<String>(), root.clone()) else {
                continue;
            };
            let set = match v.extract::<f64>() {
                Ok(x) if !v.is_instance_of::<pyo3::types::PyBool>() => {
                    sweep::path::set_number(&mut one, &path, x)
                }
                _ => match to_toml_value(&v) {
                    Ok(t) => sweep::path::set_value(&mut one, &path, t),
                    Err(_) => continue,
                },
            };
            if set.is_ok() {
                if let Err(e1) = one.try_into::<Spec>() {
                    let m1 = e1.to_string().trim().replace('\n', " ");
                    let rule = if m1.contains("unknown field") {
                        format!("is not a scenario parameter ({m1})")
                    } else {
                        format!("must leave a valid scenario ({m1})")
                    };
                    return field_err(
                        py,
                        FieldError {
                            path: path.clone(),
                            value: v.str().map_or(String::new(), |s| s.to_string()),
                            rule,
                        },
                    );
                }
            }
        }
        let keys: Vec<String> = params
            .keys()
            .iter()
            .filter_map(|k| k.extract::<String>().ok())
            .collect();
        field_err(
            py,
            FieldError {
                path: keys.join(", "),
                value: "(the changed values together)".into(),
                rule: format!("must leave a valid scenario ({msg})"),
            },
        )
    }

    fn from_value(py: Python<'_>, v: toml::Value) -> PyResult<Scenario> {
        let spec: Spec = v.try_into().map_err(|e: toml::de::Error| {
            py_err(
                py,
                Error::Parse(vibrosync::error::shorten_lines(e.to_string().trim())),
            )
        })?;
        Scenario::from_spec(py, spec)
    }
}

#[pymethods]
impl Scenario {
    #[new]
    fn new(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Scenario> {
        if source.is_instance_of::<PyDict>() {
            return Scenario::from_value(py, to_toml_value(source)?);
        }
        if let Ok(s) = source.extract::<String>() {
            if vibrosync::scenarios::names().contains(&s.as_str()) {
                return Scenario::from_arg(py, &s);
            }
            if s.contains('\n') || (s.contains('=') && !std::path::Path::new(&s).exists()) {
                return Scenario::from_text(py, &s);
            }
            return Scenario::from_arg(py, &s);
        }
        if let Ok(p) = source.extract::<PathBuf>() {
            return Scenario::from_arg(py, &p.to_string_lossy());
        }
        Err(PyTypeError::new_err(
            "Scenario(source): source must be a built-in name, a path, a TOML text or a dict",
        ))
    }

    /// A scenario from a TOML text.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Scenario> {
        Scenario::from_text(py, text)
    }

    /// A scenario from a TOML file (str or os.PathLike); its name defaults to the file's stem.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
        Scenario::from_arg(py, &path.to_string_lossy())
    }

    /// A built-in scenario by name (`vibrosync.builtin_scenarios()` lists them).
    #[staticmethod]
    fn builtin(py: Python<'_>, name: &str) -> PyResult<Scenario> {
        // Only a built-in name (not a file of that name).
        vibrosync::scenarios::builtin(name).map_err(|e| py_err(py, e))?;
        Scenario::from_arg(py, name)
    }

    /// A scenario from a dict with the structure of the TOML format.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Scenario> {
        Scenario::from_value(py, to_toml_value(d.as_any())?)
    }

    /// The scenario as TOML text (reads back to the same machine).
    fn to_toml(&self) -> String {
        self.spec.to_toml()
    }

    /// The scenario as a dict with the structure of the TOML format (fields left to their
    /// defaults are absent, as in the TOML text).
    fn to_dict(&self, py: Python<'_>) -> PyResult<PyObject> {
        let v = toml::Value::try_from(&self.spec)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        to_py(py, &v)
    }

    /// A variant with parameters changed by path, e.g. {"rotor[1].mass": 6.0, "r_psi": 0.8,
    /// "motor.motor2.voltage_rms": 200.0, "duration": 10.0}: the paths of a sweep axis
    /// (docs/sweeps.md, derived ones included); a value that is not a number (a list, a
    /// table, a text) sets a plain path to that TOML value. The variant is validated as the
    /// command line validates a file; a bad path or value raises ScenarioError naming it.
    fn with_params(&self, py: Python<'_>, params: &Bound<'_, PyDict>) -> PyResult<Scenario> {
        let mut root = toml::Value::try_from(&self.spec)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let mut derived: Vec<(String, f64)> = Vec::new();
        for (k, v) in params.iter() {
            let path: String = k.extract()?;
            let number = if v.is_instance_of::<pyo3::types::PyBool>() {
                None
            } else {
                v.extract::<f64>().ok()
            };
            match number {
                // Derived paths last (as a sweep does: `eta` scales the rotor[0].mass set).
                Some(x) if sweep::path::is_derived(&path) => derived.push((path, x)),
                Some(x) => sweep::path::set_number(&mut root, &path, x).map_err(|rule| {
                    field_err(
                        py,
                        FieldError {
                            path: path.clone(),
                            value: fmt_num(x),
                            rule,
                        },
                    )
                })?,
                None => {
                    let value = to_toml_value(&v)?;
                    sweep::path::set_value(&mut root, &path, value.clone()).map_err(|rule| {
                        field_err(
                            py,
                            FieldError {
                                path: path.clone(),
                                value: value.to_string(),
                                rule,
                            },
                        )
                    })?
                }
            }
        }
        for (path, x) in derived {
            sweep::path::set_number(&mut root, &path, x).map_err(|rule| {
                field_err(
                    py,
                    FieldError {
                        path: path.clone(),
                        value: fmt_num(x),
                        rule,
                    },
                )
            })?;
        }
        let spec: Spec = match root.try_into() {
            Ok(s) => s,
            Err(e) => return Err(self.blame(py, params, &e)),
        };
        Scenario::from_spec(py, spec)
    }

    /// The present value of a parameter by path (plain paths as written in the scenario,
    /// derived ones r_psi, eta, radius, spacing from the machine), in the scenario's unit.
    fn get(&self, py: Python<'_>, path: &str) -> PyResult<f64> {
        sweep::path::get_number(&self.model, path).map_err(|rule| {
            field_err(
                py,
                FieldError {
                    path: path.into(),
                    value: "(read)".into(),
                    rule,
                },
            )
        })
    }

    /// Name of the scenario.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Description of the machine.
    #[getter]
    fn description(&self) -> String {
        self.model.machine().description().to_string()
    }

    /// Derived quantities of the machine (natural frequencies in Hz, damping ratios, r_psi,
    /// ...), as summary.json's `derived`.
    #[getter]
    fn derived(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &vibrosync::analysis::derived_quantities(&self.model))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}': {} rotors, {} motors, {} s)",
            self.model.name(),
            self.model.machine().rotors().len(),
            self.model.machine().motors().len(),
            self.model.run().duration()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .downcast::<Scenario>()
            .is_ok_and(|o| o.get().spec == self.spec)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let ctor = py.get_type::<Scenario>().getattr("from_toml")?;
        PyTuple::new(
            py,
            [
                ctor.unbind(),
                PyTuple::new(py, [self.spec.to_toml()])?.into_any().unbind(),
            ],
        )
    }
}

/// The names of the built-in scenarios.
#[pyfunction]
fn builtin_scenarios() -> Vec<&'static str> {
    vibrosync::scenarios::names()
}

/// Marks an unwinding out of the simulation's observer: the run was interrupted.
struct Interrupted;

/// How often a running simulation looks for Ctrl-C (and any other pending signal).
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// Everything a run gives: the summary (summary.json's fields), the trajectory table as numpy
/// arrays keyed like trajectory.csv's columns, and the raw sampled states in SI units.
#[pyclass(module = "vibrosync._core", frozen)]
struct SimResult {
    /// summary.json as a dict: scenario, parameters, derived, modes, windows, energy, solver.
    #[pyo3(get)]
    summary: PyObject,
    /// trajectory.csv as a dict of numpy float64 arrays, keyed by its headers `name_unit`
    /// (t_s, phi1_rad, speed1_rpm, phase_1_2_unwrapped_deg, x_m, psi_rad, torque_motor1_nm,
    /// current_motor1_a, ...), one value per sample.
    #[pyo3(get)]
    trajectory: PyObject,
    /// Sample times, s, shape (n,).
    #[pyo3(get)]
    t: PyObject,
    /// Body coordinates (x, y, z in m; psi, theta, rz in rad), shape (n, 6); inactive DOFs 0.
    #[pyo3(get)]
    q: PyObject,
    /// Rotor angles, rad, shape (n, rotors).
    #[pyo3(get)]
    phi: PyObject,
    /// Rotor speeds, rad/s, shape (n, rotors).
    #[pyo3(get)]
    omega: PyObject,
    /// Motor torques, N m, shape (n, motors).
    #[pyo3(get)]
    torque: PyObject,
    /// Motor currents, A (induction: stator RMS; DC: |armature current|), shape (n, motors).
    #[pyo3(get)]
    current: PyObject,
}

#[pymethods]
impl SimResult {
    /// One dict per schedule interval (summary.json's `windows`): speeds in r/min, phase
    /// differences in deg, amplitudes in m and rad, synchronized/settled flags, motions.
    #[getter]
    fn windows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.summary.bind(py).get_item("windows")
    }

    /// The energy balance of the run, J (summary.json's `energy`).
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.summary.bind(py).get_item("energy")
    }

    /// Solver settings and statistics (summary.json's `solver`): method, rtol, max_step (s),
    /// steps, rejected_steps, rhs_evaluations, wall_seconds (s).
    #[getter]
    fn solver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.summary.bind(py).get_item("solver")
    }

    /// The trajectory as a pandas DataFrame with trajectory.csv's columns (`name_unit`), built
    /// on the same numpy arrays (no copy).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas")?;
        let kw = PyDict::new(py);
        kw.set_item("copy", false)?;
        pd.getattr("DataFrame")?
            .call((self.trajectory.bind(py),), Some(&kw))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let n = self
            .t
            .bind(py)
            .len()
            .map_or(String::from("?"), |n| n.to_string());
        format!("SimResult({n} samples)")
    }
}

/// A (samples, width) array of a row-major buffer, moved into numpy.
fn matrix(py: Python<'_>, v: Vec<f64>, width: usize) -> PyResult<PyObject> {
    let n = v.len().checked_div(width).unwrap_or(0);
    let a = Array2::from_shape_vec((n, width), v)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any().unbind())
}

/// Simulates a scenario (the full electromechanical model over its schedule) and returns a
/// SimResult: `windows` (per schedule interval: speed_rpm in r/min, phase_deg in deg,
/// synchronized, motion), `energy` (J), `solver` (steps, rhs_evaluations, wall_seconds in s),
/// `summary` (all of summary.json), `trajectory` (trajectory.csv's columns as numpy arrays,
/// `to_pandas()`), and the states `t` (s), `q` (m, rad), `phi` (rad), `omega` (rad/s),
/// `torque` (N m), `current` (A). `rtol` overrides the solver's relative tolerance (as
/// `--rtol`). The GIL is released during the run; Ctrl-C stops it within about 50 ms with
/// KeyboardInterrupt. Raises SimulationError if the integrator fails.
#[pyfunction]
#[pyo3(signature = (scenario, rtol = None))]
fn simulate(py: Python<'_>, scenario: &Scenario, rtol: Option<f64>) -> PyResult<SimResult> {
    let model = match rtol {
        Some(r) => scenario
            .model
            .with_rtol(r, "set by rtol=")
            .map_err(|e| py_err(py, e))?,
        None => scenario.model.clone(),
    };
    let mut interrupt: Option<PyErr> = None;
    let outcome = py.allow_threads(|| {
        catch_unwind(AssertUnwindSafe(|| {
            let mut last = Instant::now();
            let mut k = 0u32;
            let start = Instant::now();
            let r = vibrosync::simulate::simulate_observed(&model, &mut |_t| {
                k = k.wrapping_add(1);
                if k.is_multiple_of(256) && last.elapsed() >= SIGNAL_CHECK {
                    last = Instant::now();
                    if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                        interrupt = Some(e);
                        resume_unwind(Box::new(Interrupted));
                    }
                }
            });
            let wall = start.elapsed().as_secs_f64();
            r.map(|result| {
                let summary = analyze_run(&model, &result, wall);
                let table = TrajectoryTable::from_run(&model, &result);
                (result, summary, table)
            })
        }))
    });
    let (result, summary, table) = match outcome {
        Ok(Ok(v)) => v,
        Ok(Err(e)) => return Err(py_err(py, e)),
        Err(payload) if payload.is::<Interrupted>() => {
            return Err(interrupt
                .unwrap_or_else(|| pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")))
        }
        Err(payload) => resume_unwind(payload),
    };
    let columns = PyDict::new(py);
    for c in table.columns {
        columns.set_item(
            format!("{}_{}", c.name, c.unit),
            PyArray1::from_vec(py, c.values),
        )?;
    }
    let tr = result.trajectory;
    let (nr, nm) = (tr.nr, tr.nm);
    Ok(SimResult {
        summary: to_py(py, &summary)?,
        trajectory: columns.into_any().unbind(),
        t: PyArray1::from_vec(py, tr.t).into_any().unbind(),
        q: matrix(py, tr.q.into_flattened(), vibrosync::model::NDOF)?,
        phi: matrix(py, tr.phi, nr)?,
        omega: matrix(py, tr.omega, nr)?,
        torque: matrix(py, tr.torque, nm)?,
        current: matrix(py, tr.current, nm)?,
    })
}

/// The benchmark's reference: `repeat` times the work of `simulate` done in Rust alone (the
/// run, its summary and its trajectory table, no Python objects), GIL released; returns the
/// wall time of each, s, and of the run alone, s.
#[pyfunction]
fn _bench_rust(py: Python<'_>, scenario: &Scenario, repeat: usize) -> PyResult<Vec<(f64, f64)>> {
    let model = &scenario.model;
    py.allow_threads(|| {
        (0..repeat)
            .map(|_| {
                let start = Instant::now();
                let result = vibrosync::simulate::simulate(model)?;
                let run = start.elapsed().as_secs_f64();
                let summary = analyze_run(model, &result, run);
                let table = TrajectoryTable::from_run(model, &result);
                std::hint::black_box((&summary, &table));
                Ok((start.elapsed().as_secs_f64(), run))
            })
            .collect::<Result<Vec<_>, Error>>()
    })
    .map_err(|e| py_err(py, e))
}

/// The averaged theory for every motor configuration of the schedule, as `vibrosync analyze
/// --json` writes it: the paper's theory for its geometry, else (or with general=True) the
/// general theory (docs/theory.md §14). Speeds in r/min, phases in deg.
#[pyfunction]
#[pyo3(signature = (scenario, general = false))]
fn analyze(py: Python<'_>, scenario: &Scenario, general: bool) -> PyResult<PyObject> {
    use vibrosync::theory::{self, general as gen};
    let model = &scenario.model;
    let paper = if general {
        None
    } else {
        match py.allow_threads(|| theory::analyze(model, &theory::Options::default())) {
            Ok(a) => Some(a),
            Err(Error::TheoryNotApplicable(_)) => None,
            Err(e) => return Err(py_err(py, e)),
        }
    };
    match paper {
        Some(a) => to_py(py, &theory::json::analysis(&a)),
        None => {
            let g = py
                .allow_threads(|| gen::analyze_general(model, &gen::GeneralOptions::default()))
                .map_err(|e| py_err(py, e))?;
            to_py(py, &theory::json::general(&g))
        }
    }
}

/// The design check, as `vibrosync check` writes it into report.html's JSON: will it
/// synchronize, in which state, how robustly, what if a motor fails, what to change.
/// `along`: parameter paths to find the nearest change of the stable state along (as
/// `--along`).
#[pyfunction]
#[pyo3(signature = (scenario, along = Vec::new()))]
fn check(py: Python<'_>, scenario: &Scenario, along: Vec<String>) -> PyResult<PyObject> {
    let model = &scenario.model;
    for path in &along {
        sweep::path::get_number(model, path).map_err(|rule| {
            field_err(
                py,
                FieldError {
                    path: "along".into(),
                    value: format!("\"{path}\""),
                    rule,
                },
            )
        })?;
    }
    let findings =
        py.allow_threads(|| vibrosync::design::full_check(model, &along).map(|(f, _)| f));
    to_py(py, &findings.map_err(|e| py_err(py, e))?)
}

/// The exact stability of the synchronous motion (docs/stability.md), as `vibrosync stability
/// --json` writes it: per motor configuration of the schedule the periodic orbit of the full
/// model (period s, speed r/min, phases deg), its Floquet multipliers (modulus, rate 1/s,
/// frequency rad/s, mode), the verdict and the comparison with the averaged theory.
#[pyfunction]
fn stability(py: Python<'_>, scenario: &Scenario) -> PyResult<PyObject> {
    let model = &scenario.model;
    let a = py
        .allow_threads(|| {
            vibrosync::stability::analyze_stability(
                model,
                &vibrosync::stability::StabilityOptions::default(),
            )
        })
        .map_err(|e| py_err(py, e))?;
    to_py(py, &a)
}

/// A resolved sweep (docs/sweeps.md): base scenario with overrides, axes, what to compute,
/// and the fingerprint that identifies its results. Picklable: a Dask worker receives it whole
/// (the base scenario inline), needing no file.
///
/// SweepPlan(source): a built-in sweep name, a path to a sweep TOML file, a TOML text, or a
/// dict with the structure of the TOML format.
#[pyclass(module = "vibrosync._core", frozen)]
struct SweepPlan {
    plan: Plan,
}

/// The picklable state of a plan.
#[derive(serde::Serialize, serde::Deserialize)]
struct PlanState {
    name: String,
    description: String,
    compute: String,
    /// (path, values as f64 bit patterns, log): exact through JSON.
    axes: Vec<(String, Vec<u64>, bool)>,
    /// The base scenario as TOML text (its tables keep their order, which the fingerprint
    /// hashes).
    base: String,
    /// f64 bit pattern.
    tolerance_deg: u64,
    fingerprint: String,
    /// The measured vibration's columns (absent in the state of an older plan: false).
    #[serde(default)]
    measured: bool,
    /// The exact stability's columns (absent in the state of an older plan: false).
    #[serde(default)]
    exact: bool,
    /// The simulations' solver in words (absent in the state of an older plan: empty; the
    /// solver itself is in `base`).
    #[serde(default)]
    solver: String,
}

#[pymethods]
impl SweepPlan {
    #[new]
    fn new(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<SweepPlan> {
        let from_spec = |spec: SweepSpec| {
            Plan::new(&spec, None)
                .map(|plan| SweepPlan { plan })
                .map_err(|e| sweep_err(py, e))
        };
        if source.is_instance_of::<PyDict>() {
            let text: String = py
                .import("json")?
                .call_method1("dumps", (source,))?
                .extract()?;
            let spec: SweepSpec = serde_json::from_str(&text)
                .map_err(|e| sweep_err(py, sweep::SweepError::Parse(e.to_string())))?;
            return from_spec(spec);
        }
        let arg: String = match source.extract::<String>() {
            Ok(s) => s,
            Err(_) => source.extract::<PathBuf>()?.to_string_lossy().to_string(),
        };
        if sweep::builtin_text(&arg).is_none()
            && (arg.contains('\n') || (arg.contains('=') && !std::path::Path::new(&arg).exists()))
        {
            let spec = SweepSpec::from_toml(&arg).map_err(|e| sweep_err(py, e))?;
            return from_spec(spec);
        }
        Plan::load(&arg)
            .map(|plan| SweepPlan { plan })
            .map_err(|e| sweep_err(py, e))
    }

    /// Name of the sweep.
    #[getter]
    fn name(&self) -> String {
        self.plan.name.clone()
    }

    /// The fingerprint of the sweep's results (sweep.json's `fingerprint`).
    #[getter]
    fn fingerprint(&self) -> String {
        self.plan.fingerprint.clone()
    }

    /// The simulations' solver, in words (docs/sweeps.md, "The simulations' solver").
    #[getter]
    fn solver(&self) -> String {
        self.plan.solver.clone()
    }

    /// `theory`, `simulation` or `both`.
    #[getter]
    fn compute(&self) -> &'static str {
        self.plan.compute.name()
    }

    /// The axes as (path, values); point i is row-major over them, the last axis fastest.
    #[getter]
    fn axes(&self) -> Vec<(String, Vec<f64>)> {
        self.plan
            .axes
            .iter()
            .map(|a| (a.path.clone(), a.values.clone()))
            .collect()
    }

    /// The axis values of point i.
    fn values(&self, i: usize) -> PyResult<Vec<f64>> {
        if i >= self.plan.len() {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "point {i}: the sweep has {} points",
                self.plan.len()
            )));
        }
        Ok(self.plan.values(i))
    }

    /// The scenario of point i.
    fn scenario(&self, py: Python<'_>, i: usize) -> PyResult<Scenario> {
        let v = self.values(i)?;
        let spec = self
            .plan
            .spec(&v)
            .map_err(|e| py_err(py, Error::Parse(e)))?;
        Scenario::from_spec(py, spec)
    }

    fn __len__(&self) -> usize {
        self.plan.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "SweepPlan('{}': {} points, compute {}, fingerprint {})",
            self.plan.name,
            self.plan.len(),
            self.plan.compute.name(),
            self.plan.fingerprint
        )
    }

    /// The plan from its pickled state; refused when the state does not give the same
    /// fingerprint (another version of vibrosync on the worker).
    #[staticmethod]
    fn _from_state(py: Python<'_>, state: &str) -> PyResult<SweepPlan> {
        let s: PlanState = serde_json::from_str(state)
            .map_err(|e| sweep_err(py, sweep::SweepError::Parse(e.to_string())))?;
        let compute = match s.compute.as_str() {
            "theory" => sweep::Compute::Theory,
            "simulation" => sweep::Compute::Simulation,
            _ => sweep::Compute::Both,
        };
        let mut plan = Plan {
            name: s.name,
            description: s.description,
            compute,
            axes: s
                .axes
                .into_iter()
                .map(|(path, values, log)| sweep::Axis {
                    path,
                    values: values.into_iter().map(f64::from_bits).collect(),
                    log,
                })
                .collect(),
            base: toml::from_str(&s.base)
                .map_err(|e| sweep_err(py, sweep::SweepError::Parse(e.to_string())))?,
            tolerance_deg: f64::from_bits(s.tolerance_deg),
            fingerprint: String::new(),
            measured: s.measured,
            exact: s.exact,
            solver: s.solver,
        };
        plan.fingerprint = plan.compute_fingerprint();
        if plan.fingerprint != s.fingerprint {
            return Err(SweepError::new_err(format!(
                "the sweep plan gives fingerprint {} here, {} where it was made: another version of vibrosync?",
                plan.fingerprint, s.fingerprint
            )));
        }
        Ok(SweepPlan { plan })
    }

    fn _state(&self) -> PyResult<String> {
        let p = &self.plan;
        let s = PlanState {
            name: p.name.clone(),
            description: p.description.clone(),
            compute: p.compute.name().into(),
            axes: p
                .axes
                .iter()
                .map(|a| {
                    let bits = a.values.iter().map(|v| v.to_bits()).collect();
                    (a.path.clone(), bits, a.log)
                })
                .collect(),
            base: toml::to_string(&p.base).map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
            tolerance_deg: p.tolerance_deg.to_bits(),
            fingerprint: p.fingerprint.clone(),
            measured: p.measured,
            exact: p.exact,
            solver: p.solver.clone(),
        };
        serde_json::to_string(&s).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let ctor = py.get_type::<SweepPlan>().getattr("_from_state")?;
        PyTuple::new(
            py,
            [
                ctor.unbind(),
                PyTuple::new(py, [self._state()?])?.into_any().unbind(),
            ],
        )
    }
}

fn parse_shard(py: Python<'_>, shard: Option<&str>) -> PyResult<Option<Shard>> {
    shard
        .map(|s| {
            Shard::parse(s).map_err(|f| with_fields(py, SweepError::new_err(f.to_string()), &[f]))
        })
        .transpose()
}

/// Asks a running sweep to stop (Ctrl-C) before its next point.
struct StopFlag(AtomicBool);

impl sweep::Observer for StopFlag {
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Runs a sweep on this machine's cores (rayon), into `out` (journal and points.csv, resumed)
/// or in memory; returns (points.csv text, points computed, points found done). Ctrl-C stops
/// it with KeyboardInterrupt once the running points have finished (into the journal: the
/// same call continues).
#[pyfunction]
#[pyo3(signature = (plan, out = None, threads = None, shard = None))]
fn _sweep_local(
    py: Python<'_>,
    plan: &SweepPlan,
    out: Option<PathBuf>,
    threads: Option<usize>,
    shard: Option<&str>,
) -> PyResult<(String, usize, usize)> {
    let shard = parse_shard(py, shard)?;
    let stop = StopFlag(AtomicBool::new(false));
    let mut interrupt: Option<PyErr> = None;
    let outcome = py.allow_threads(|| {
        // The sweep runs on its pool; this (the calling, usually main) thread looks for Ctrl-C
        // every 50 ms and asks the sweep to stop, which it does before its next point.
        std::thread::scope(|sc| {
            let (tx, rx) = std::sync::mpsc::channel();
            let plan = &plan.plan;
            let out = out.as_deref();
            let stop = &stop;
            sc.spawn(move || {
                let r = sweep::run(
                    plan,
                    &sweep::RunOptions {
                        threads,
                        dir: out,
                        shard,
                    },
                    stop,
                );
                let _ = tx.send(r);
            });
            loop {
                match rx.recv_timeout(SIGNAL_CHECK) {
                    Ok(r) => return r,
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(sweep::SweepError::Threads("the sweep thread ended".into()))
                    }
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                        if interrupt.is_none() {
                            if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                                interrupt = Some(e);
                                stop.0.store(true, Ordering::Relaxed);
                            }
                        }
                    }
                }
            }
        })
    });
    let rep = match (outcome, interrupt) {
        (Err(sweep::SweepError::Cancelled { .. }), Some(e)) => return Err(e),
        (r, _) => r.map_err(|e| sweep_err(py, e))?,
    };
    Ok((rep.table.to_csv(), rep.computed, rep.skipped))
}

/// Finished points in their journal text form: (index, [(column, text), ...]).
type Rows = Vec<(usize, Vec<(String, String)>)>;

/// Evaluates points of a plan one after the other (the task of a Dask worker); returns
/// [(index, [(column, text), ...]), ...], each cell in its journal text form.
#[pyfunction]
fn _evaluate_batch(py: Python<'_>, plan: &SweepPlan, indices: Vec<usize>) -> PyResult<Rows> {
    if let Some(&i) = indices.iter().find(|&&i| i >= plan.plan.len()) {
        return Err(pyo3::exceptions::PyIndexError::new_err(format!(
            "point {i}: the sweep has {} points",
            plan.plan.len()
        )));
    }
    Ok(py.allow_threads(|| {
        indices
            .iter()
            .map(|&i| {
                let r = sweep::evaluate(&plan.plan, i);
                (r.index, r.text_cells())
            })
            .collect()
    }))
}

/// The sweep directory driven from Python (the Dask driver): the points already done, the
/// journal that each finished point is appended to, and the final table. Opening it checks the
/// sweep's work budget first ([`sweep::estimate`]), as a local sweep does.
#[pyclass(module = "vibrosync._core")]
struct _SweepStore {
    points: usize,
    store: Option<store::Store>,
    done: BTreeMap<usize, PointRecord>,
    skipped: usize,
}

#[pymethods]
impl _SweepStore {
    #[new]
    #[pyo3(signature = (plan, out = None))]
    fn new(py: Python<'_>, plan: &SweepPlan, out: Option<PathBuf>) -> PyResult<_SweepStore> {
        // The work budget before anything is written or sent to the cluster, as a local sweep
        // checks it (docs/limits.md): a point beyond it refuses the whole sweep, by name.
        let plan_ref = &plan.plan;
        py.allow_threads(|| sweep::estimate(plan_ref, None))
            .map_err(|e| sweep_err(py, e))?;
        let (store, done) = match &out {
            Some(d) => {
                let (s, done) = store::Store::open(d, &plan.plan).map_err(|e| sweep_err(py, e))?;
                (Some(s), done)
            }
            None => (None, BTreeMap::new()),
        };
        Ok(_SweepStore {
            points: plan.plan.len(),
            store,
            skipped: done.len(),
            done,
        })
    }

    /// The indices of the points still to compute, increasing.
    fn todo(&self) -> Vec<usize> {
        (0..self.points)
            .filter(|i| !self.done.contains_key(i))
            .collect()
    }

    /// Points found done when the directory was opened.
    #[getter]
    fn skipped(&self) -> usize {
        self.skipped
    }

    /// Records finished points (as `_evaluate_batch` returns them): each is appended to the
    /// journal (flushed) before the next; a point already recorded is ignored (a task that a
    /// scheduler ran twice). Returns how many were new.
    fn add(
        &mut self,
        py: Python<'_>,
        rows: Vec<(usize, Vec<(String, String)>)>,
    ) -> PyResult<usize> {
        let mut n = 0;
        for (i, cells) in rows {
            if i >= self.points || self.done.contains_key(&i) {
                continue;
            }
            let r = PointRecord::from_text(i, cells);
            if let Some(s) = &self.store {
                s.append(&r).map_err(|e| sweep_err(py, e))?;
            }
            self.done.insert(i, r);
            n += 1;
        }
        Ok(n)
    }

    /// Builds the table (sorted by index) and writes points.csv; returns its text.
    fn finish(&self, py: Python<'_>) -> PyResult<String> {
        let t = sweep::Table::from_records(self.done.values().cloned());
        let csv = t.to_csv();
        if let Some(s) = &self.store {
            s.write_table(&csv).map_err(|e| sweep_err(py, e))?;
        }
        Ok(csv)
    }
}

/// The version of the vibrosync library.
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", VERSION)?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("SweepError", py.get_type::<SweepError>())?;
    m.add_class::<Scenario>()?;
    m.add_class::<SimResult>()?;
    m.add_class::<SweepPlan>()?;
    m.add_class::<_SweepStore>()?;
    m.add_function(wrap_pyfunction!(builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(_sweep_local, m)?)?;
    m.add_function(wrap_pyfunction!(_evaluate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(_bench_rust, m)?)?;
    Ok(())
}
