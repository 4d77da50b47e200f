//! `vibrosync check`: the design check, in the terminal and as a self-contained HTML report.

use crate::output::{write_atomic, RunDir};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::check::Experiment;
use vibrosync::design::DesignFindings;
use vibrosync::theory::Motion;

/// Options of the command.
pub struct CheckArgs<'a> {
    /// Built-in name or TOML path.
    pub scenario: &'a str,
    /// Output directory of the report.
    pub out: &'a Path,
    /// One line per question (for CI logs).
    pub compact: bool,
    /// Parameters to find the nearest change of the stable state along.
    pub along: &'a [String],
    /// The parameters not from the scenario as a table under "What was assumed?" instead of a
    /// count line.
    pub verbose: bool,
    /// Only the one-line overall verdict on stdout (CI scripts read the exit status).
    pub quiet: bool,
}

/// The motion of a window: the paper's type where it applies, else the body's motion from the
/// response ([`vibrosync::motion`]).
fn motion_words(e: &Experiment) -> String {
    match (e.motion, &e.result.body_motion) {
        (Some(Motion::Circle), _) => "spatial circle motion".into(),
        (Some(Motion::Cone), _) => "spatial cone motion".into(),
        (Some(Motion::Mixed), _) => "mixed motion".into(),
        (None, Some(b)) => format!("body {}", b.describe()),
        (None, None) => "no samples".into(),
    }
}

fn verdict(e: &Experiment) -> String {
    let w = &e.result;
    let phases: Vec<String> = w
        .phase_deg
        .iter()
        .map(|p| format!("{:.2}", deg360(*p)))
        .collect();
    let label = if phases.len() == 1 {
        "2alpha = phi_1 - phi_2".to_string()
    } else {
        format!("phi_1 - phi_k (k = 2..{})", phases.len() + 1)
    };
    match (w.synchronized, w.stopped_words()) {
        (Some(true), _) => format!(
            "synchronized at {:.2} r/min, {label} = {} deg ({})",
            w.speed_rpm[0],
            phases.join(" / "),
            motion_words(e)
        ),
        (Some(false), Some(stopped)) => stopped,
        (Some(false), None) => format!(
            "NOT synchronized (speeds {} r/min, phase drift {:.1} deg over the window)",
            w.speed_rpm
                .iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(" / "),
            w.phase_drift_deg.first().copied().unwrap_or(0.0)
        ),
        (None, _) if w.speed_rpm.is_empty() => "no samples in the window".into(),
        (None, _) => format!("one rotor, at {:.2} r/min", w.speed_rpm[0]),
    }
}

/// What the second start-up says about the first.
fn start_dependence(s: &vibrosync::check::SimulatedCheck) -> String {
    match s.start_independent {
        Some(true) => format!(
            " A start-up from another initial phase ({}) ends in the same state.",
            s.startup_alt.label
        ),
        Some(false) => format!(
            " But a start-up from another initial phase ({}) ends {}: the final state depends on the start, so the coupling does not pull the rotors into one state.",
            s.startup_alt.label,
            verdict(&s.startup_alt)
        ),
        None if s.startup.result.speed_rpm.len() > 1 => format!(
            " A start-up from another initial phase ({}) does not synchronize either.",
            s.startup_alt.label
        ),
        None => String::new(),
    }
}

/// Text lines of the check: (question, answer), shared by the terminal and the HTML.
fn answers(f: &DesignFindings) -> Vec<(String, String)> {
    let s = &f.simulated;
    let mut v = Vec::new();
    let t = &f.theory;
    v.push((
        "Will it synchronize?".to_string(),
        format!(
            "{} Time domain (all motors on from t = 0): {}.{}",
            t.synchronize_text,
            verdict(&s.startup),
            start_dependence(s)
        ),
    ));
    let mut amp = String::new();
    for (k, a) in &s.startup.result.amplitudes {
        if k.ends_with("_m") && !k.ends_with(".z_m") {
            let _ = write!(amp, "{k} {:.3} mm, ", a * 1e3);
        }
    }
    v.push((
        "In which state?".to_string(),
        format!(
            "{} Amplitudes: {}.{}",
            t.state_text,
            amp.trim_end_matches(", "),
            vibrosync::measure::describe(s.startup.result.measured.as_ref())
        ),
    ));
    v.push((
        "How robust?".to_string(),
        format!(
            "{} Time to lock after start-up: {}.",
            t.robust_text,
            match s.time_to_lock_s {
                Some(x) => format!(
                    "{x:.1} s (phase within {} deg of its final value)",
                    s.lock_tolerance_deg
                ),
                None if s.start_independent == Some(false) => {
                    "none: the final phase depends on the start".into()
                }
                None if s.startup.result.synchronized == Some(true) => {
                    "none: the phase started at its final value".into()
                }
                None => "does not lock within the run".into(),
            }
        ),
    ));
    v.push(("Start-up and run-down?".into(), s.start_stop.describe()));
    for (e, th) in s.motor_failure.iter().zip(&t.failure_text) {
        v.push((
            format!("What if {}?", e.label),
            format!("{th} Time domain: {}.", verdict(e)),
        ));
    }
    // The exact verdict (full model, Floquet multipliers) beside each answer it backs.
    for e in &f.exact {
        if let Some(a) = v.iter_mut().find(|(q, _)| *q == e.question) {
            let _ = write!(
                a.1,
                " Exact (full model, Floquet multipliers, docs/stability.md): {}{}{}",
                e.text,
                if e.comparison.is_empty() {
                    String::new()
                } else {
                    format!("; {}", e.comparison)
                },
                if e.run_note.is_empty() {
                    ".".to_string()
                } else {
                    format!("; {}.", e.run_note)
                }
            );
        }
    }
    v.push(("What to change?".to_string(), t.change_text.clone()));
    v.push(("What was assumed?".to_string(), f.assumptions.join(" ")));
    v
}

fn deg360(a: f64) -> f64 {
    vibrosync::units::for_display_360(a, 2)
}

fn brief(s: &Option<vibrosync::design::StateBrief>) -> String {
    match s {
        Some(b) => {
            let phases: Vec<String> = b
                .phases_deg
                .iter()
                .map(|p| format!("{:.2}", deg360(*p)))
                .collect();
            let motion = match (b.motion, &b.body_motion) {
                (Some(m), _) => format!("{m:?}").to_lowercase(),
                (None, Some(d)) => d.replace(' ', "_"),
                (None, None) => "-".into(),
            };
            format!(
                "phases={}deg {:.2}rpm {motion}",
                phases.join("/"),
                b.speed_rpm
            )
        }
        None => "none".into(),
    }
}

fn sim_brief(e: &Experiment) -> String {
    match e.result.synchronized {
        Some(true) => format!(
            "synchronized 2alpha={:.2}deg {:.2}rpm",
            deg360(e.result.phase_deg[0]),
            e.result.speed_rpm[0]
        ),
        Some(false) => "not-synchronized".into(),
        None => "single-rotor".into(),
    }
}

/// The verdict box: one line per question, `PASS`/`WARN`/`FAIL`, the reason.
fn verdict_lines(f: &DesignFindings) -> Vec<String> {
    f.verdicts
        .iter()
        .map(|v| format!("{}  {} {}", v.grade.label(), v.question, v.reason))
        .collect()
}

/// What the exit status means, in words.
fn exit_words(code: i32) -> &'static str {
    match code {
        vibrosync::design::verdict::EXIT_PASS => "every verdict passes",
        vibrosync::design::verdict::EXIT_WARN => "warnings, no failure",
        _ => "the design fails a question",
    }
}

/// The compact form: one line per question, key=value, for CI logs.
fn compact(f: &DesignFindings) -> Vec<String> {
    let t = &f.theory;
    let s = &f.simulated;
    let mut v = vec![format!(
        "check {}: sync theory={} margin={} zeta={} | sim {}",
        f.scenario,
        if t.stable.is_some() { "yes" } else { "no" },
        t.margin.map_or("-".into(), |m| if m.is_finite() {
            format!("{m:.2}")
        } else {
            "inf".into()
        }),
        t.zeta.map_or("-".into(), |z| format!("{z:.3}")),
        sim_brief(&s.startup)
    )];
    if let Some(si) = s.start_independent {
        v[0].push_str(if si {
            " same-state-from-other-start=yes"
        } else {
            " same-state-from-other-start=NO"
        });
    }
    v.push(format!(
        "state theory {} | sim {}",
        brief(&t.stable),
        sim_brief(&s.startup)
    ));
    let slowest = t
        .eigenvalues
        .iter()
        .map(|e| e[0])
        .reduce(f64::max)
        .map_or("-".to_string(), |x| format!("{x:.3}/s"));
    let bounds: Vec<String> = t
        .boundaries
        .iter()
        .map(|b| {
            format!(
                "{}={}",
                b.parameter,
                b.nearest.map_or("none".into(), |x| format!("{x:.2}"))
            )
        })
        .collect();
    v.push(format!(
        "robust slowest_eig={slowest} boundary {} lock={}",
        bounds.join(" "),
        s.time_to_lock_s
            .map_or("never".into(), |x| format!("{x:.1}s"))
    ));
    for (k, e) in s.motor_failure.iter().enumerate() {
        v.push(format!(
            "fail {} theory {} | sim {}",
            e.label.split(' ').next().unwrap_or(""),
            brief(t.failure_states.get(k).unwrap_or(&None)),
            sim_brief(e)
        ));
    }
    v
}

fn img_tag(path: &Path, alt: &str) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let alt = escape_html(alt);
    Ok(format!(
        "<figure><img alt=\"{alt}\" src=\"data:image/png;base64,{}\"><figcaption>{alt}</figcaption></figure>",
        base64(&bytes)
    ))
}

/// Standard base64 (RFC 4648) of bytes.
pub fn base64(b: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(b.len().div_ceil(3) * 4);
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        s.push(T[(n >> 18) as usize & 63] as char);
        s.push(T[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

/// Text made safe for HTML, in element content and in quoted attribute values alike: `&`, `<`,
/// `>`, `"` and `'` as character references.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The stability numbers of the theory's stable state as an HTML table (only the header when
/// there is none): the Routh–Hurwitz terms of (26)/(29), the simplified coefficients
/// H0'..H3' of (28) and the eigenvalues of C (eq. 25).
fn robust_table(t: &vibrosync::design::TheoryFindings) -> String {
    let mut h = String::from("<table><tr><th>quantity</th><th>value</th></tr>");
    for (k, v) in t.routh_hurwitz.iter().chain(&t.h_simplified) {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td></tr>",
            escape_html(k),
            escape_html(&format!("{v:.4e}"))
        );
    }
    for (i, e) in t.eigenvalues.iter().enumerate() {
        let _ = write!(
            h,
            "<tr><td>eigenvalue {} of C</td><td>{}</td></tr>",
            i + 1,
            escape_html(&format!("{:.4} {:+.4} i", e[0], e[1]))
        );
    }
    h.push_str("</table>");
    h
}

/// Draws the report's pictures into `scratch` and returns them as HTML figures.
fn pictures(
    model: &vibrosync::Model,
    findings: &DesignFindings,
    runs: &vibrosync::check::CheckRuns,
    scratch: &Path,
) -> Result<String> {
    let mut figs = String::new();
    let d = scratch.join("scenario");
    crate::plot::simulation::simulation_panel(model, &runs.own, &d)?;
    figs.push_str(&img_tag(
        &d.join("simulation.png"),
        "The scenario's own schedule as written",
    )?);
    let (m0, r0) = &runs.startup;
    let w = findings.simulated.startup.result.window;
    crate::plot::simulation::orbit_figure(m0, r0, w, &scratch.join("orbits"))?;
    figs.push_str(&img_tag(
        &scratch.join("orbits.png"),
        "Orbits of the named points over one revolution (steady state after start-up)",
    )?);

    let d = scratch.join("startup");
    crate::plot::simulation::simulation_panel(m0, r0, &d)?;
    figs.push_str(&img_tag(
        &d.join("simulation.png"),
        "Start-up with all motors on",
    )?);
    for (k, (mk, rk)) in runs.failures.iter().enumerate() {
        let d = scratch.join(format!("failure-{k}"));
        crate::plot::simulation::simulation_panel(mk, rk, &d)?;
        figs.push_str(&img_tag(
            &d.join("simulation.png"),
            &format!("{} switched off", model.machine().motors()[k].name),
        )?);
    }
    let d = scratch.join("resonance");
    crate::output::create_dir_all(&d)?;
    crate::plot::simulation::passages_figure(model.name(), &runs.passages, &d, "resonance")?;
    if d.join("resonance.png").exists() {
        figs.push_str(&img_tag(
            &d.join("resonance.png"),
            "Start-up with all motors on (left) and run-down with all motors off, coasting from the start-up's final speed (right): the amplitude of each point against the driving speed through the body's resonances (docs/measured.md)",
        )?);
    }
    motor_curves(
        model,
        &findings.simulated.startup.result,
        &scratch.join("motors"),
    )?;
    figs.push_str(&img_tag(
        &scratch.join("motors.png"),
        "Each motor's steady torque against speed (eq. 18 for the induction motor) with its operating point after the start-up, the rotor's own losses and, where the motor has a nameplate, its rated torque",
    )?);
    Ok(figs)
}

/// The motors' operating points on their torque-speed curves: one panel per motor, the steady
/// torque from rest to the no-load speed, the rotor's losses (shaft damping and friction), the
/// mean torque and speed of the start-up's steady window, and the rated torque where known.
fn motor_curves(
    model: &vibrosync::Model,
    w: &vibrosync::analysis::WindowSummary,
    stem: &Path,
) -> Result<()> {
    use crate::plot::{draw_figure, Figure, Panel};
    use crate::plot::{Series, Style};
    let m = model.machine();
    let mut panels = vec![];
    for (k, motor) in m.motors().iter().enumerate() {
        let top = motor.params.no_load_speed();
        if !top.is_finite() || top <= 0.0 {
            continue;
        }
        let n = 400;
        let speeds: Vec<f64> = (0..=n).map(|j| top * j as f64 / n as f64).collect();
        let rpm: Vec<f64> = speeds.iter().map(|w| vibrosync::units::rpm(*w)).collect();
        let torque: Vec<f64> = speeds
            .iter()
            .map(|w| motor.params.steady_torque(*w))
            .collect();
        let rotors: Vec<_> = m.rotors().iter().filter(|r| r.motor == k).collect();
        let losses: Vec<f64> = speeds
            .iter()
            .map(|w| {
                rotors
                    .iter()
                    .map(|r| r.shaft_damping * w + r.friction(*w))
                    .sum()
            })
            .collect();
        let mut series = vec![
            Series {
                label: "steady torque".into(),
                x: rpm.clone(),
                y: torque,
                style: Style::Line,
            },
            Series {
                label: "rotor losses".into(),
                x: rpm.clone(),
                y: losses,
                style: Style::Dashed,
            },
        ];
        if let Some(r) = motor.rating() {
            series.push(Series {
                label: "rated torque".into(),
                x: vec![0.0, *rpm.last().unwrap_or(&0.0)],
                y: vec![r.torque, r.torque],
                style: Style::Dashed,
            });
        }
        let i = m.rotors().iter().position(|r| r.motor == k);
        if let (Some(i), Some(t)) = (i, w.torque_nm.get(k)) {
            if let Some(v) = w.speed_rpm.get(i) {
                series.push(Series {
                    label: "operating point".into(),
                    x: vec![v.abs()],
                    y: vec![*t],
                    style: Style::Points,
                });
            }
        }
        panels.push(Panel {
            title: format!("{} ({})", motor.name, motor.params.kind_name()),
            x_label: "speed (r/min)".into(),
            y_label: "torque (N m)".into(),
            series,
            ..Default::default()
        });
    }
    let columns = panels.len().clamp(1, 2);
    draw_figure(
        &Figure {
            title: "Motors: torque against speed, operating points after the start-up".into(),
            panels,
            columns,
            panel_size: (540, 340),
        },
        stem,
    )
}

/// The command.
/// The command; returns the exit status of the verdicts ([`vibrosync::design::verdict::exit_status`]).
pub fn run(args: &CheckArgs) -> Result<i32> {
    let (_spec, model) = crate::scenario_arg::load(args.scenario)?;
    // A bad --along is refused before the runs (its value is read from the scenario).
    for path in args.along {
        vibrosync::sweep::path::get_number(&model, path)
            .map_err(|e| anyhow::anyhow!("--along {path}: {e}"))?;
    }
    let (findings, runs) = vibrosync::design::full_check(&model, args.along)?;
    let qa = answers(&findings);
    if args.quiet {
        // The one-line verdict is printed once the report is written.
    } else if args.compact {
        for line in verdict_lines(&findings) {
            println!("{line}");
        }
        for line in compact(&findings) {
            println!("{line}");
        }
    } else {
        println!("design check of {}\n", model.name());
        println!(
            "Verdicts (exit status {}: {}):",
            findings.exit_status,
            exit_words(findings.exit_status)
        );
        for line in verdict_lines(&findings) {
            println!("  {line}");
        }
        println!();
        for (q, a) in &qa {
            if q == ASSUMED {
                print_assumed(&findings, &model, args.verbose);
            } else {
                println!("{q}\n  {a}\n");
            }
        }
    }
    // Pictures into a scratch folder inside DIR, embedded into the report, then removed (also
    // when drawing fails).
    let dir = RunDir::begin(args.out, "check")?;
    let scratch = dir.path().join(".check-pictures");
    crate::output::create_dir_all(&scratch)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    let figs = pictures(&model, &findings, &runs, &scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    let figs = figs?;
    let json = serde_json::to_string_pretty(&findings)?;
    let html = report_html(&model, &findings, &qa, &figs);
    write_atomic(&dir.path().join("report.html"), html.as_bytes())?;
    write_atomic(&dir.path().join("check.json"), json.as_bytes())?;
    dir.commit()?;
    if args.quiet {
        println!(
            "check {}: exit status {}: {}",
            findings.scenario,
            findings.exit_status,
            exit_words(findings.exit_status)
        );
    } else {
        println!("wrote {}", args.out.join("report.html").display());
    }
    Ok(findings.exit_status)
}

/// The command line that ran, for the report (arguments with spaces or quotes quoted).
fn command_line() -> String {
    std::env::args()
        .enumerate()
        .map(|(i, a)| {
            let a = if i == 0 { "vibrosync".to_string() } else { a };
            if a.is_empty() || a.chars().any(|c| c.is_whitespace() || "'\"$\\".contains(c)) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The current date and time in UTC, `YYYY-MM-DD HH:MM UTC` (civil-from-days, no time zone
/// database needed).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // H. Hinnant's days-to-civil algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60
    )
}

/// A number in engineering notation for the report: 4 significant digits, plain between 0.01
/// and 10^4, else a mantissa in [1, 1000) times a power of ten that is a multiple of 3 (HTML).
pub fn eng(v: f64) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            "—".into()
        } else if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    let sig = |x: f64| {
        let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
        let t = format!("{x:.digits$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    };
    if (0.01..1e4).contains(&a) {
        return sig(v);
    }
    let e3 = (a.log10() / 3.0).floor() as i32 * 3;
    let mant = v / 10f64.powi(e3);
    // Rounding can carry the mantissa to 1000.
    let (mant, e3) = if mant.abs() >= 999.95 {
        (mant / 1000.0, e3 + 3)
    } else {
        (mant, e3)
    };
    format!("{} × 10<sup>{e3}</sup>", sig(mant))
}

/// Escapes `text` for HTML and writes every number in exponent form (`1.496e4`) in
/// engineering notation ([`eng`]).
fn html_text(text: &str) -> String {
    let esc = escape_html(text);
    let b = esc.as_bytes();
    let mut out = String::with_capacity(esc.len());
    let mut i = 0;
    while i < b.len() {
        // A number starts at a digit (or a minus before one) not preceded by a word character.
        let start_ok =
            i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.');
        if start_ok
            && (b[i].is_ascii_digit()
                || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()))
        {
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_digit() || b[j] == b'.') {
                j += 1;
            }
            if j + 1 < b.len() && b[j] == b'e' {
                let mut k = j + 1;
                if k < b.len() && (b[k] == b'-' || b[k] == b'+') {
                    k += 1;
                }
                let digits = k;
                while k < b.len() && b[k].is_ascii_digit() {
                    k += 1;
                }
                let end_ok = k > digits && (k == b.len() || !b[k].is_ascii_alphanumeric());
                if end_ok {
                    if let Ok(v) = esc[i..k].parse::<f64>() {
                        out.push_str(&eng(v));
                        i = k;
                        continue;
                    }
                }
            }
            out.push_str(&esc[i..j]);
            i = j;
            continue;
        }
        let ch = esc[i..].chars().next().unwrap_or(' ');
        out.push(ch);
        i += ch.len_utf8();
    }
    out
}

/// The machine table: every resolved input with its value and unit and where it came from.
fn machine_table(model: &vibrosync::Model) -> String {
    let mut h = String::from(
        "<table class=\"machine\"><thead><tr><th>parameter</th><th>value</th><th>unit</th><th>from</th><th>note</th></tr></thead><tbody>",
    );
    for p in model.resolved() {
        let (value, note) = if p.value.is_nan() {
            (escape_html(&p.note), String::new())
        } else {
            (eng(p.value), html_text(&p.note))
        };
        let from = match p.source {
            vibrosync::model::Source::Scenario => "scenario",
            vibrosync::model::Source::Default => "default",
            vibrosync::model::Source::Derived => "derived",
            vibrosync::model::Source::Override => "override",
        };
        let _ = write!(
            h,
            "<tr class=\"{from}\"><td class=\"name\">{}</td><td class=\"value\">{value}</td><td class=\"unit\">{}</td><td class=\"from\">{from}</td><td class=\"note\">{note}</td></tr>",
            escape_html(&p.name),
            escape_html(&p.unit)
        );
    }
    h.push_str("</tbody></table>");
    let modes = model.machine().modes();
    if !modes.is_empty() {
        h.push_str("<table class=\"modes\"><thead><tr><th>body mode</th><th>natural frequency (Hz)</th><th>(r/min)</th><th>damping ratio</th><th>shape</th></tr></thead><tbody>");
        for (i, m) in modes.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"note\">{}</td></tr>",
                i + 1,
                eng(m.frequency_hz),
                eng(m.frequency_hz * 60.0),
                eng(m.damping_ratio),
                escape_html(&m.describe())
            );
        }
        h.push_str("</tbody></table>");
    }
    h
}

/// The whole report page.
fn report_html(
    model: &vibrosync::Model,
    findings: &DesignFindings,
    qa: &[(String, String)],
    figs: &str,
) -> String {
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><script>window.__errors=[];\
window.addEventListener('error',function(e){{window.__errors.push(String(e.message||e));}},true);\
(function(){{var ce=console.error;console.error=function(){{window.__errors.push(Array.prototype.join.call(arguments,' '));\
return ce.apply(console,arguments);}};}})();</script><title>vibrosync design check: {name}</title>\
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}}\
h2{{border-bottom:1px solid #ccc}}figure{{margin:1em 0}}img{{max-width:100%;border:1px solid #ddd}}\
table{{border-collapse:collapse;margin:0.5em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right;overflow-wrap:anywhere}}\
td.name,td.note,td.unit,td.from,td.question,td.reason,th{{text-align:left}}td.unit,td.from,td.value{{white-space:nowrap;overflow-wrap:normal}}.meta{{color:#555}}\
.verdicts td{{text-align:left;vertical-align:top}}.verdicts td.grade{{font-weight:bold;white-space:nowrap}}\
tr.pass td.grade{{color:#fff;background:#2e7d32}}tr.warn td.grade{{color:#000;background:#f9a825}}tr.fail td.grade{{color:#fff;background:#c62828}}\
#selfcheck{{display:none}}\
@media print{{body{{max-width:none;margin:0;padding:0;font-size:10pt}}h2{{break-after:avoid}}\
figure,tr{{break-inside:avoid}}img{{max-width:100%;height:auto}}table{{width:100%;font-size:8.5pt}}\
td,th{{padding:2px 4px}}a{{color:inherit}}}}\
@page{{size:A4;margin:14mm}}</style></head><body>\
<h1>Design check: {name}</h1><p>{desc}</p>\
<p class=\"meta\">vibrosync {version} · {date} · <code>{command}</code> · all numbers: <a href=\"check.json\">check.json</a></p>",
        name = escape_html(model.name()),
        desc = escape_html(model.machine().description()),
        version = env!("CARGO_PKG_VERSION"),
        date = utc_now(),
        command = escape_html(&command_line()),
    );
    html.push_str(&verdict_box(findings));
    html.push_str("<h2 id=\"machine\">The machine</h2><p>Every input as the check used it, with its unit and where it came from (the scenario, a documented default, derived from another input, or an override).</p>");
    html.push_str(&machine_table(model));
    for (q, a) in qa {
        let _ = write!(html, "<h2>{}</h2><p>{}</p>", escape_html(q), html_text(a));
        if q == "How robust?" && findings.theory.applies {
            html.push_str(&robust_table(&findings.theory));
        }
    }
    html.push_str("<h2>Pictures</h2>");
    html.push_str(figs);
    // Self-check of the page: every picture decoded (read by the browser test; not shown).
    html.push_str(
        "<p id=\"selfcheck\" hidden></p><script>window.addEventListener('load',function(){\
var imgs=Array.prototype.slice.call(document.images);\
var bad=imgs.filter(function(i){return !i.complete||i.naturalWidth===0;});\
var p=document.getElementById('selfcheck');\
p.setAttribute('data-images',imgs.length);p.setAttribute('data-broken',bad.length);\
p.setAttribute('data-errors',window.__errors.length);\
p.textContent=imgs.length+' pictures, '+bad.length+' missing, '+window.__errors.length+' script errors';});</script></body></html>",
    );
    html
}

/// The question whose answer starts with the parameters not from the scenario.
const ASSUMED: &str = "What was assumed?";

/// "What was assumed?" in the terminal: the theory's assumptions as in the report, the
/// parameters not from the scenario as a count line (check.json holds them,
/// `simulated.defaults`), or with `verbose` as a table.
fn print_assumed(f: &DesignFindings, model: &vibrosync::Model, verbose: bool) {
    let rest: Vec<&str> = f
        .assumptions
        .iter()
        .filter(|a| !a.starts_with("Not from the scenario:"))
        .map(String::as_str)
        .collect();
    println!("{ASSUMED}\n  {}", rest.join(" "));
    let defaults = crate::terminal::not_from_scenario(model.resolved());
    if verbose && !defaults.is_empty() {
        println!("  Not from the scenario (defaults/derived):");
        for row in crate::terminal::table(&defaults) {
            println!("    {row}");
        }
    } else if !defaults.is_empty() {
        println!(
            "  {}",
            crate::terminal::count_line(defaults.len(), "check.json `simulated.defaults`")
        );
    }
    println!();
}

/// The verdict box at the top of the report: one row per question.
fn verdict_box(f: &DesignFindings) -> String {
    let mut h = format!(
        "<section id=\"verdicts\" class=\"verdicts\"><h2>Verdict: {}</h2><table>",
        escape_html(exit_words(f.exit_status))
    );
    for v in &f.verdicts {
        let _ = write!(
            h,
            "<tr class=\"{g}\"><td class=\"grade\">{G}</td><td class=\"question\">{q}</td><td class=\"reason\">{r}</td></tr>",
            g = match v.grade {
                vibrosync::design::verdict::Grade::Pass => "pass",
                vibrosync::design::verdict::Grade::Warn => "warn",
                vibrosync::design::verdict::Grade::Fail => "fail",
            },
            G = v.grade.label(),
            q = escape_html(&v.question),
            r = escape_html(&v.reason)
        );
    }
    h.push_str("</table></section>");
    h
}

#[cfg(test)]
mod tests {
    #[test]
    fn escape_html_replaces_the_five_special_characters() {
        assert_eq!(
            super::escape_html(r#"<a href="x">Tom & Jerry's</a>"#),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/a&gt;"
        );
        // Already escaped text is escaped again (the ampersand), not passed through.
        assert_eq!(super::escape_html("&lt;"), "&amp;lt;");
        assert_eq!(
            super::escape_html("H0' = 7.0, 2alpha"),
            "H0&#39; = 7.0, 2alpha"
        );
        assert_eq!(super::escape_html(""), "");
    }

    #[test]
    fn the_stability_table_lists_every_number_with_escaped_names() {
        let t = vibrosync::design::TheoryFindings {
            routh_hurwitz: vec![("c1".into(), 98.1071), ("<c2>".into(), 2716.0)],
            h_simplified: vec![("H0'".into(), 7.0115)],
            eigenvalues: vec![[-7.2776, 0.0], [-42.67, 1.5]],
            ..Default::default()
        };
        assert_eq!(
            super::robust_table(&t),
            "<table><tr><th>quantity</th><th>value</th></tr>\
             <tr><td>c1</td><td>9.8107e1</td></tr>\
             <tr><td>&lt;c2&gt;</td><td>2.7160e3</td></tr>\
             <tr><td>H0&#39;</td><td>7.0115e0</td></tr>\
             <tr><td>eigenvalue 1 of C</td><td>-7.2776 +0.0000 i</td></tr>\
             <tr><td>eigenvalue 2 of C</td><td>-42.6700 +1.5000 i</td></tr></table>"
        );
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(super::base64(i.as_bytes()), o);
        }
    }
}
