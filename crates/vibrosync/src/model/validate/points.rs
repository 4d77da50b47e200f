//! Validation of the named body points (`[[point]]`).

use super::Checker;
use crate::model::BodyPoint;
use crate::spec::Spec;
/// Every point: finite position, a name usable as a column header, unique.
pub(super) fn points(c: &mut Checker, spec: &Spec) -> Vec<BodyPoint> {
    let mut points = Vec::new();
    for (i, pt) in spec.points.iter().enumerate() {
        for (k, v) in pt.position.iter().enumerate() {
            c.finite(&format!("point[{i}].position[{k}]"), *v);
        }
        if pt.name.trim().is_empty() || pt.name.contains([',', '"', ' ']) {
            c.err(
                format!("point[{i}].name"),
                format!("\"{}\"", pt.name),
                "must be non-empty without spaces, commas or quotes",
            );
        } else if super::has_whitespace_or_control(&pt.name) {
            c.err(
                format!("point[{i}].name"),
                format!("{:?}", pt.name),
                "must not contain whitespace or control characters (it names output columns)",
            );
        }
        if spec.points[..i].iter().any(|o| o.name == pt.name) {
            c.err(
                format!("point[{i}].name"),
                format!("\"{}\"", pt.name),
                "must be unique among points",
            );
        }
        points.push(BodyPoint {
            name: pt.name.clone(),
            position: pt.position,
        });
    }
    points
}
