//! Validation of the `[analysis]` section: steady windows and the synchronization thresholds.

use super::{src, Checker};
use crate::model::{AnalysisOptions, Source, DEFAULT_MAX_DRIFT_DEG, DEFAULT_MAX_SPREAD_DEG};
use crate::spec::Spec;
/// Window length and thresholds; the window must hold at least 20 samples.
pub(super) fn analysis(c: &mut Checker, spec: &Spec, sample_rate: f64) -> AnalysisOptions {
    let a = spec.analysis.clone().unwrap_or_default();
    match a.window {
        Some(w) => {
            c.positive("analysis.window", w);
            if w.is_finite() && w > 0.0 && sample_rate.is_finite() && w * sample_rate < 20.0 {
                c.err(
                    "analysis.window",
                    w,
                    format!(
                        "must hold at least 20 samples at sample_rate = {sample_rate} Hz (>= {} s)",
                        20.0 / sample_rate
                    ),
                );
            }
            c.note("analysis.window", w, "s", Source::Scenario, "");
        }
        None => c.note(
            "analysis.window",
            f64::NAN,
            "s",
            Source::Default,
            "4 s, or half of an interval shorter than 8 s",
        ),
    }
    let max_drift_deg = a.max_drift_deg.unwrap_or(DEFAULT_MAX_DRIFT_DEG);
    c.positive("analysis.max_drift_deg", max_drift_deg);
    c.note(
        "analysis.max_drift_deg",
        max_drift_deg,
        "deg",
        src(a.max_drift_deg.is_some()),
        "",
    );
    let max_spread_deg = a.max_spread_deg.unwrap_or(DEFAULT_MAX_SPREAD_DEG);
    c.positive("analysis.max_spread_deg", max_spread_deg);
    c.note(
        "analysis.max_spread_deg",
        max_spread_deg,
        "deg",
        src(a.max_spread_deg.is_some()),
        "",
    );
    AnalysisOptions {
        window: a.window,
        max_drift_deg,
        max_spread_deg,
    }
}
