//! Validation of the `[body]` section: mass, degrees of freedom, inertias, stiffness and damping.

use super::{src, Checker};
use crate::model::{Body, Dof, Source};
use crate::spec::{BodySpec, PerDof};
/// The body: mass, active DOFs, inertias, stiffness and damping (coefficients or ratios).
pub(super) fn body(c: &mut Checker, b: &BodySpec) -> Body {
    c.positive("body.mass", b.mass);
    c.note(
        "body.mass",
        b.mass,
        "kg",
        Source::Scenario,
        "M, eccentric masses included",
    );
    let dof_names = b
        .dofs
        .clone()
        .unwrap_or_else(|| Dof::ALL.iter().map(|d| d.name().to_string()).collect());
    let mut dofs = Vec::new();
    for (i, name) in dof_names.iter().enumerate() {
        let d = match name.as_str() {
            "x" => Some(Dof::X),
            "y" => Some(Dof::Y),
            "psi" => Some(Dof::Psi),
            "theta" => Some(Dof::Theta),
            "z" | "phi" | "rz" => {
                c.err(
                    format!("body.dofs[{i}]"),
                    format!("\"{name}\""),
                    "is not supported (supported: x, y, psi, theta; the paper fixes z and the rotation about z)",
                );
                None
            }
            _ => {
                c.err(
                    format!("body.dofs[{i}]"),
                    format!("\"{name}\""),
                    "must be one of x, y, psi, theta",
                );
                None
            }
        };
        if let Some(d) = d {
            if dofs.contains(&d) {
                c.err(
                    format!("body.dofs[{i}]"),
                    format!("\"{name}\""),
                    "is listed twice",
                );
            } else {
                dofs.push(d);
            }
        }
    }
    dofs.sort_by_key(|d| d.index());
    c.note(
        "body.dofs",
        dofs.len() as f64,
        "",
        src(b.dofs.is_some()),
        &dofs.iter().map(|d| d.name()).collect::<Vec<_>>().join(", "),
    );
    let mut inertia = [0.0; 2];
    for (k, (name, v)) in [("psi", b.inertia.psi), ("theta", b.inertia.theta)]
        .into_iter()
        .enumerate()
    {
        let d = if k == 0 { Dof::Psi } else { Dof::Theta };
        match v {
            Some(v) => {
                c.positive(&format!("body.inertia.{name}"), v);
                inertia[k] = v;
                c.note(
                    &format!("body.inertia.{name}"),
                    v,
                    "kg m^2",
                    Source::Scenario,
                    "eccentric masses at their centres included",
                );
            }
            None if dofs.contains(&d) => {
                c.err(
                    format!("body.inertia.{name}"),
                    "missing",
                    format!("is required when '{name}' is an active degree of freedom"),
                );
            }
            None => {}
        }
    }
    let get = |p: &PerDof, d: Dof| match d {
        Dof::X => p.x,
        Dof::Y => p.y,
        Dof::Psi => p.psi,
        Dof::Theta => p.theta,
    };
    let mut stiffness = [0.0; 4];
    let mut damping = [0.0; 4];
    for d in Dof::ALL {
        let active = dofs.contains(&d);
        let unit_k = if d.index() < 2 { "N/m" } else { "N m/rad" };
        let unit_f = if d.index() < 2 { "N s/m" } else { "N m s/rad" };
        match get(&b.stiffness, d) {
            Some(k) => {
                c.non_negative(&format!("body.stiffness.{}", d.name()), k);
                stiffness[d.index()] = k;
                if active {
                    c.note(
                        &format!("body.stiffness.{}", d.name()),
                        k,
                        unit_k,
                        Source::Scenario,
                        "",
                    );
                }
            }
            None if active => c.err(
                format!("body.stiffness.{}", d.name()),
                "missing",
                "is required for an active degree of freedom",
            ),
            None => {}
        }
        let coef = b.damping.as_ref().and_then(|p| get(p, d));
        let ratio = b.damping_ratio.as_ref().and_then(|p| get(p, d));
        match (coef, ratio) {
            (Some(f), Some(z)) => c.err(
                format!("body.damping_ratio.{}", d.name()),
                format!("{z} (and body.damping.{} = {f})", d.name()),
                format!(
                    "give either body.damping.{0} or body.damping_ratio.{0}, not both",
                    d.name()
                ),
            ),
            (Some(f), None) => {
                c.non_negative(&format!("body.damping.{}", d.name()), f);
                damping[d.index()] = f;
                if active {
                    c.note(
                        &format!("body.damping.{}", d.name()),
                        f,
                        unit_f,
                        Source::Scenario,
                        "",
                    );
                }
            }
            (None, Some(z)) => {
                c.non_negative(&format!("body.damping_ratio.{}", d.name()), z);
                let inert = match d {
                    Dof::X | Dof::Y => b.mass,
                    Dof::Psi => inertia[0],
                    Dof::Theta => inertia[1],
                };
                let f = 2.0 * z * (inert * stiffness[d.index()]).sqrt();
                damping[d.index()] = f;
                if active {
                    c.note(
                        &format!("body.damping.{}", d.name()),
                        f,
                        unit_f,
                        Source::Derived,
                        &format!("from damping_ratio {z}: f = 2 xi sqrt(inertia k)"),
                    );
                }
            }
            (None, None) => {
                if active {
                    c.note(
                        &format!("body.damping.{}", d.name()),
                        0.0,
                        unit_f,
                        Source::Default,
                        "no damping given",
                    );
                }
            }
        }
    }
    Body {
        dofs,
        mass: b.mass,
        inertia,
        stiffness,
        damping,
    }
}
