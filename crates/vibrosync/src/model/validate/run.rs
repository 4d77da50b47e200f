//! Validation of the run's duration and output sampling, and of gravity.

use super::{src, Checker};
use crate::model::{
    Limits, Motor, Source, DEFAULT_MAX_MEMORY_MB, DEFAULT_MAX_SECONDS, DEFAULT_SAMPLE_RATE,
    MAX_GRAVITY,
};
use crate::spec::Spec;

/// The most samples a run may have (`duration * sample_rate`): far beyond any run (a year at
/// 1 MHz is 3e13), well within the whole numbers f64 counts exactly (2^53 = 9.0e15).
pub const MAX_SAMPLES: f64 = 1e15;

/// `duration` and `sample_rate`; returns the sample rate (default applied).
pub(super) fn duration_and_sampling(c: &mut Checker, spec: &Spec) -> f64 {
    c.positive("duration", spec.duration);
    c.note("duration", spec.duration, "s", Source::Scenario, "");
    let sample_rate = spec.sample_rate.unwrap_or(DEFAULT_SAMPLE_RATE);
    c.positive("sample_rate", sample_rate);
    c.note(
        "sample_rate",
        sample_rate,
        "Hz",
        src(spec.sample_rate.is_some()),
        "",
    );
    // No memory limit on duration * sample_rate here: a streamed run keeps no samples; the
    // runs that keep every sample refuse more than simulate::MAX_IN_MEMORY_SAMPLES when they
    // start. But the sample index must be a whole number that f64 and usize hold exactly.
    let n = spec.duration * sample_rate;
    if spec.duration > 0.0 && sample_rate > 0.0 && n > MAX_SAMPLES {
        c.err(
            "sample_rate",
            sample_rate,
            format!(
                "must keep duration * sample_rate at most {MAX_SAMPLES:e} samples (the sample times are counted in whole samples; here {} s * {sample_rate:.4e} Hz = {n:.4e})",
                spec.duration
            ),
        );
    }
    sample_rate
}

/// The `[limits]` table (docs/limits.md).
pub(super) fn limits(c: &mut Checker, spec: &Spec) -> Limits {
    let l = spec.limits.clone().unwrap_or_default();
    let max_seconds = l.max_seconds.unwrap_or(DEFAULT_MAX_SECONDS);
    c.positive("limits.max_seconds", max_seconds);
    c.note(
        "limits.max_seconds",
        max_seconds,
        "s",
        src(l.max_seconds.is_some()),
        "budget of a run's estimated computing time",
    );
    let max_memory_mb = l.max_memory_mb.unwrap_or(DEFAULT_MAX_MEMORY_MB);
    c.positive("limits.max_memory_mb", max_memory_mb);
    c.note(
        "limits.max_memory_mb",
        max_memory_mb,
        "MB",
        src(l.max_memory_mb.is_some()),
        "budget of a run's estimated sample memory",
    );
    Limits {
        allow_long: l.allow_long.unwrap_or(false),
        max_seconds,
        max_memory_mb,
        any_gravity: l.any_gravity.unwrap_or(false),
    }
}

/// `gravity` (along -y, 0 = off); returns it. Beyond [`MAX_GRAVITY`] only with
/// `limits.any_gravity = true`: the model is meant for machines on Earth, and a gravity of, say,
/// 1e12 m/s^2 is a typo, not a machine.
pub(super) fn gravity(c: &mut Checker, spec: &Spec, limits: &Limits) -> f64 {
    let gravity = spec.gravity.unwrap_or(0.0);
    c.non_negative("gravity", gravity);
    if gravity.is_finite() && gravity > MAX_GRAVITY && !limits.any_gravity {
        c.err(
            "gravity",
            gravity,
            format!(
                "must be <= {MAX_GRAVITY} m/s^2 (twice Earth's); set limits.any_gravity = true \
                 for a machine under another gravity"
            ),
        );
    }
    c.note(
        "gravity",
        gravity,
        "m/s^2",
        src(spec.gravity.is_some()),
        "along -y; 0 = off",
    );
    gravity
}

/// The output must resolve a revolution of the fastest motor.
pub(super) fn sampling_resolves_motors(c: &mut Checker, sample_rate: f64, motors: &[Motor]) {
    // The output must resolve a revolution: at least 20 samples per revolution at the
    // fastest no-load speed (an induction motor's synchronous speed). A motor whose own fields
    // are already refused is left out (its speed means nothing); for the others a no-load
    // speed that overflows (valid but huge inputs: `frequency = 1e308`) counts as infinite and
    // fails the rule. The rule is tested as sample_rate / 20 >= f_rev, which cannot overflow; above 1e12 Hz
    // the message prints the frequency in exponent form.
    if let Some((name, f_rev, speed)) = motors
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let own = format!("motor[{i}].");
            !c.errors.iter().any(|e| e.path.starts_with(&own))
        })
        .map(|(_, m)| {
            let f = m.params.no_load_speed() / (2.0 * std::f64::consts::PI);
            (
                m.name.clone(),
                if f.is_nan() { f64::INFINITY } else { f },
                m.params.no_load_speed_name(),
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        if sample_rate.is_finite() && sample_rate > 0.0 && sample_rate / 20.0 < f_rev {
            c.err(
                "sample_rate",
                sample_rate,
                if f_rev < 1e12 {
                    format!(
                        "must be >= 20 samples per revolution at the fastest {speed} ({:.1} Hz for motor \"{name}\" at {:.0} r/min)",
                        20.0 * f_rev,
                        60.0 * f_rev
                    )
                } else {
                    format!(
                        "must be >= 20 samples per revolution at the fastest {speed} ({:.3e} Hz for motor \"{name}\" at {:.3e} r/min)",
                        20.0 * f_rev,
                        60.0 * f_rev
                    )
                },
            );
        }
    }
}
