//! Validation of the `[body]` section: mass, degrees of freedom, inertias, stiffness and damping.

use super::{src, Checker};
use crate::model::{Body, Dof, Source, Support};
use crate::spec::{BodySpec, PerDof, SupportSpec};
/// The body: mass, active DOFs, inertias, stiffness and damping (coefficients or ratios), and
/// the support elements.
pub(super) fn body(c: &mut Checker, b: &BodySpec, support_specs: &[SupportSpec]) -> Body {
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
        let d = match Dof::ALL.iter().find(|d| d.name() == name.as_str()) {
            Some(d) => Some(*d),
            None if name == "phi" || name == "gamma" => {
                c.err(
                    format!("body.dofs[{i}]"),
                    format!("\"{name}\""),
                    "is not a body DOF name: the rotation about z is 'rz' (phi is the rotors' angle)",
                );
                None
            }
            None => {
                c.err(
                    format!("body.dofs[{i}]"),
                    format!("\"{name}\""),
                    "must be one of x, y, z, psi, theta, rz",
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
        f64::NAN,
        "",
        src(b.dofs.is_some()),
        &dofs.iter().map(|d| d.name()).collect::<Vec<_>>().join(", "),
    );
    let mut inertia = [0.0; 3];
    let moments = [
        (
            "psi",
            b.inertia.psi,
            Dof::Psi,
            "eccentric masses at their centres included",
        ),
        (
            "theta",
            b.inertia.theta,
            Dof::Theta,
            "eccentric masses at their centres included",
        ),
        (
            "rz",
            b.inertia.rz,
            Dof::Rz,
            "eccentric masses at their centres and the rotors' J_0 included",
        ),
    ];
    for (k, (name, v, d, what)) in moments.into_iter().enumerate() {
        match v {
            Some(v) => {
                c.positive(&format!("body.inertia.{name}"), v);
                inertia[k] = v;
                c.note(
                    &format!("body.inertia.{name}"),
                    v,
                    "kg m^2",
                    Source::Scenario,
                    what,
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
    let mut products = [0.0; 3];
    for (k, (name, v)) in [
        ("xy", b.inertia.xy),
        ("xz", b.inertia.xz),
        ("yz", b.inertia.yz),
    ]
    .into_iter()
    .enumerate()
    {
        if let Some(v) = v {
            if c.finite(&format!("body.inertia.{name}"), v) {
                products[k] = v;
            }
        }
    }
    let supports = supports(c, support_specs);
    let get = |p: &PerDof, d: Dof| match d {
        Dof::X => p.x,
        Dof::Y => p.y,
        Dof::Z => p.z,
        Dof::Psi => p.psi,
        Dof::Theta => p.theta,
        Dof::Rz => p.rz,
    };
    let mut stiffness = [0.0; 6];
    let mut damping = [0.0; 6];
    for d in Dof::ALL {
        let active = dofs.contains(&d);
        let unit_k = d.stiffness_unit();
        let unit_f = d.damping_unit();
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
            None if active && supports.is_empty() => c.err(
                format!("body.stiffness.{}", d.name()),
                "missing",
                "is required for an active degree of freedom (or give [[support]] elements)",
            ),
            None if active => c.note(
                &format!("body.stiffness.{}", d.name()),
                0.0,
                unit_k,
                Source::Default,
                "no per-DOF spring: the [[support]] elements only",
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
                    Dof::X | Dof::Y | Dof::Z => b.mass,
                    Dof::Psi => inertia[0],
                    Dof::Theta => inertia[1],
                    Dof::Rz => inertia[2],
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
        products,
        stiffness,
        damping,
        supports,
    }
}

/// The `[[support]]` elements: position, stiffness and damping along and about the axes.
fn supports(c: &mut Checker, specs: &[SupportSpec]) -> Vec<Support> {
    let mut out = Vec::with_capacity(specs.len());
    for (k, s) in specs.iter().enumerate() {
        let p = |f: &str| format!("support[{k}].{f}");
        let name = s.name.clone().unwrap_or_else(|| format!("support[{k}]"));
        for (j, v) in s.position.iter().enumerate() {
            c.finite(&p(&format!("position[{j}]")), *v);
        }
        let mut triple = |field: &str, v: Option<[f64; 3]>, unit: &str| -> [f64; 3] {
            let v = v.unwrap_or([0.0; 3]);
            for (j, x) in v.iter().enumerate() {
                c.non_negative(&p(&format!("{field}[{j}]")), *x);
            }
            let _ = unit;
            v
        };
        let stiffness = triple("stiffness", Some(s.stiffness), "N/m");
        let damping = triple("damping", s.damping, "N s/m");
        let rotational_stiffness =
            triple("rotational_stiffness", s.rotational_stiffness, "N m/rad");
        let rotational_damping = triple("rotational_damping", s.rotational_damping, "N m s/rad");
        for (j, axis) in ["x", "y", "z"].iter().enumerate() {
            c.note(
                &p(&format!("stiffness.{axis}")),
                stiffness[j],
                "N/m",
                Source::Scenario,
                &format!(
                    "at ({}, {}, {}) m",
                    s.position[0], s.position[1], s.position[2]
                ),
            );
            c.note(
                &p(&format!("damping.{axis}")),
                damping[j],
                "N s/m",
                src(s.damping.is_some()),
                "",
            );
        }
        out.push(Support {
            name,
            position: s.position,
            stiffness,
            damping,
            rotational_stiffness,
            rotational_damping,
        });
    }
    out
}
