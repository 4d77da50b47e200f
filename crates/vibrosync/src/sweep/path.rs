//! Parameter paths: setting one scenario input, named as in the scenario TOML, on the
//! [`toml::Value`] of a [`crate::Spec`].
//!
//! Going through the TOML value (serialize, set, deserialize) means that every point of a sweep
//! passes the scenario's own parsing and validation, exactly like a hand-written file.
//!
//! Plain paths follow the scenario format: `duration`, `body.stiffness.x`, `rotor[1].mass`,
//! `rotor[0].position[2]`, `motor[0].voltage_rms`, or a motor by name, `motor.motor2.voltage_rms`.
//! Derived paths are the inputs engineers think in:
//!
//! - `r_psi`: `rotor[0].axial_r_psi` = +v and `rotor[1].axial_r_psi` = -v (the rotors sit on
//!   opposite sides of the centre of mass, l0 = r_psi l_psi, eq. (14));
//! - `eta`: `rotor[1].mass` = v * `rotor[0].mass` (eta = m2 / m1, eq. (14));
//! - `radius`: the eccentric radius r of every rotor;
//! - `spacing`: the distance along x between `rotor[0]` and `rotor[1]`, their midpoint and order
//!   along x kept (both exciters move symmetrically, e.g. Blekhman's planar spacing 2l).

use toml::Value;

/// The derived (non-scenario) parameter names.
pub const DERIVED: &[&str] = &["r_psi", "eta", "radius", "spacing"];

/// One step of a parsed path.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// True when `path` is one of the derived inputs.
pub fn is_derived(path: &str) -> bool {
    DERIVED.contains(&path)
}

/// Parses `a.b[2].c` into steps. `motor.<name>.x` is resolved later against the value.
fn parse(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    if path.is_empty() {
        return Err("is empty".into());
    }
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(k) => (&part[..k], &part[k..]),
            None => (part, ""),
        };
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!(
                "segment '{part}' must be a name (letters, digits, _ or -) with optional [index]"
            ));
        }
        steps.push(Step::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("segment '{part}' has an unclosed '['"))?;
            let idx: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("segment '{part}': index must be a whole number >= 0"))?;
            steps.push(Step::Index(idx));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("segment '{part}' has text after ']'"));
            }
        }
    }
    Ok(steps)
}

/// Sets a plain (scenario) path to a TOML value. Missing tables on the way are created, so
/// optional sections (`body.damping_ratio`) can be set; array elements must exist.
pub fn set_value(root: &mut Value, path: &str, v: Value) -> Result<(), String> {
    let mut steps = parse(path)?;
    // `motor.<name>.field` -> `motor[k].field`.
    if steps.len() >= 3 {
        if let (Step::Key(a), Step::Key(name)) = (&steps[0], &steps[1]) {
            if a == "motor" {
                let k = root
                    .get("motor")
                    .and_then(Value::as_array)
                    .and_then(|ms| {
                        ms.iter()
                            .position(|m| m.get("name").and_then(Value::as_str) == Some(name))
                    })
                    .ok_or_else(|| format!("the scenario has no motor named '{name}'"))?;
                steps[1] = Step::Index(k);
            }
        }
    }
    let mut cur = root;
    for (n, step) in steps.iter().enumerate() {
        let last = n + 1 == steps.len();
        match step {
            Step::Key(k) => {
                let table = cur.as_table_mut().ok_or_else(|| {
                    format!("'{k}' is looked up in something that is not a table")
                })?;
                if last {
                    let v = match table.get(k) {
                        Some(old) => coerce(old, v)?,
                        // Unknown type: a whole number goes in as an integer, which integer
                        // fields need and float fields accept.
                        None => match v {
                            Value::Float(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => {
                                Value::Integer(f as i64)
                            }
                            v => v,
                        },
                    };
                    table.insert(k.clone(), v);
                    return Ok(());
                }
                let next_is_index = matches!(steps[n + 1], Step::Index(_));
                if !table.contains_key(k) {
                    if next_is_index {
                        return Err(format!("'{k}' is not in the scenario (no such list)"));
                    }
                    table.insert(k.clone(), Value::Table(Default::default()));
                }
                cur = table
                    .get_mut(k)
                    .ok_or_else(|| format!("'{k}' is not in the scenario"))?;
            }
            Step::Index(i) => {
                let arr = cur
                    .as_array_mut()
                    .ok_or_else(|| format!("[{i}] is applied to something that is not a list"))?;
                let len = arr.len();
                let slot = arr.get_mut(*i).ok_or_else(|| {
                    format!("index [{i}] is out of range (the list has {len} entries)")
                })?;
                if last {
                    *slot = coerce(slot, v)?;
                    return Ok(());
                }
                cur = slot;
            }
        }
    }
    Ok(())
}

/// Keeps integer fields integers: a float that is a whole number replaces an integer.
fn coerce(old: &Value, v: Value) -> Result<Value, String> {
    match (old, &v) {
        (Value::Integer(_), Value::Float(f)) => {
            if f.fract() == 0.0 && f.abs() < 9.0e15 {
                Ok(Value::Integer(*f as i64))
            } else {
                Err(format!("must be a whole number, got {f}"))
            }
        }
        _ => Ok(v),
    }
}

fn get_f64(root: &Value, path: &str) -> Result<f64, String> {
    let mut cur = root;
    for step in parse(path)? {
        cur = match step {
            Step::Key(k) => cur.get(&k),
            Step::Index(i) => cur.get(i),
        }
        .ok_or_else(|| format!("needs {path}, which the scenario does not give"))?;
    }
    match cur {
        Value::Float(f) => Ok(*f),
        Value::Integer(i) => Ok(*i as f64),
        _ => Err(format!("needs {path} to be a number")),
    }
}

/// The present value of a parameter (plain or derived) for a model: plain paths are read from
/// the scenario as written (a value the scenario leaves to a default is refused with the path),
/// derived ones from the validated machine: `r_psi` = z_1 / l_psi, `eta` = m_2 / m_1, `radius`
/// of `rotor[0]`, `spacing` = |x_2 - x_1|.
pub fn get_number(model: &crate::model::Model, path: &str) -> Result<f64, String> {
    let rotors = model.machine().rotors();
    let two = || {
        if rotors.len() < 2 {
            Err("needs two rotors (rotor[0] and rotor[1])".to_string())
        } else {
            Ok(())
        }
    };
    match path {
        "r_psi" => {
            two()?;
            Ok(rotors[0].position[2] / model.machine().l_psi())
        }
        "eta" => {
            two()?;
            Ok(rotors[1].mass / rotors[0].mass)
        }
        "radius" => rotors
            .first()
            .map(|r| r.radius)
            .ok_or_else(|| "needs at least one rotor".to_string()),
        "spacing" => {
            two()?;
            Ok((rotors[1].position[0] - rotors[0].position[0]).abs())
        }
        _ => {
            let root = Value::try_from(model.spec()).map_err(|e| e.to_string())?;
            get_f64(&root, path)
        }
    }
}

fn rotor_count(root: &Value) -> usize {
    root.get("rotor")
        .and_then(Value::as_array)
        .map_or(0, |a| a.len())
}

/// Sets a parameter (plain or derived) to a number.
pub fn set_number(root: &mut Value, path: &str, v: f64) -> Result<(), String> {
    match path {
        "r_psi" => {
            if rotor_count(root) < 2 {
                return Err("needs two rotors (rotor[0] and rotor[1])".into());
            }
            for (i, s) in [(0, 1.0), (1, -1.0)] {
                // axial_r_psi replaces an explicit axial position.
                if let Some(a) = root
                    .get_mut("rotor")
                    .and_then(|r| r.get_mut(i))
                    .and_then(|r| r.get_mut("position"))
                    .and_then(Value::as_array_mut)
                {
                    if a.len() == 3 {
                        a[2] = Value::Float(0.0);
                    }
                }
                set_value(
                    root,
                    &format!("rotor[{i}].axial_r_psi"),
                    Value::Float(s * v),
                )?;
            }
            Ok(())
        }
        "eta" => {
            if rotor_count(root) < 2 {
                return Err("needs two rotors (rotor[0] and rotor[1])".into());
            }
            let m1 = get_f64(root, "rotor[0].mass")?;
            set_value(root, "rotor[1].mass", Value::Float(v * m1))
        }
        "radius" => {
            let n = rotor_count(root);
            if n == 0 {
                return Err("needs at least one rotor".into());
            }
            for i in 0..n {
                set_value(root, &format!("rotor[{i}].radius"), Value::Float(v))?;
            }
            Ok(())
        }
        "spacing" => {
            if rotor_count(root) < 2 {
                return Err("needs two rotors (rotor[0] and rotor[1])".into());
            }
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("must be a distance >= 0, got {v}"));
            }
            let x0 = get_f64(root, "rotor[0].position[0]")?;
            let x1 = get_f64(root, "rotor[1].position[0]")?;
            let (mid, s) = (0.5 * (x0 + x1), if x0 <= x1 { 0.5 } else { -0.5 });
            set_value(root, "rotor[0].position[0]", Value::Float(mid - s * v))?;
            set_value(root, "rotor[1].position[0]", Value::Float(mid + s * v))
        }
        _ => set_value(root, path, Value::Float(v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x(v: &Value, i: usize) -> f64 {
        get_f64(v, &format!("rotor[{i}].position[0]")).unwrap()
    }

    #[test]
    fn spacing_keeps_midpoint_and_order() {
        let spec = crate::scenarios::builtin("planar-corotating").unwrap();
        let mut v = Value::try_from(&spec).unwrap();
        // Exciters at x = -0.25 and +0.25 m: a spacing of 1 m puts them at -0.5 and +0.5 m.
        set_number(&mut v, "spacing", 1.0).unwrap();
        assert_eq!((x(&v, 0), x(&v, 1)), (-0.5, 0.5));
        // Off-centre and in reverse order: the midpoint 0.2 m and the order stay.
        set_value(&mut v, "rotor[0].position[0]", Value::Float(0.5)).unwrap();
        set_value(&mut v, "rotor[1].position[0]", Value::Float(-0.1)).unwrap();
        set_number(&mut v, "spacing", 0.2).unwrap();
        assert!((x(&v, 0) - 0.3).abs() < 1e-12 && (x(&v, 1) - 0.1).abs() < 1e-12);
        let e = set_number(&mut v, "spacing", -1.0).unwrap_err();
        assert!(e.contains(">= 0"), "{e}");
    }
}
