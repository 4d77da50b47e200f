//! Units, angles and number formatting: the bottom layer of the library, used by every other
//! module (model, theory, analysis, the front ends) and depending on none of them.

/// Radians to degrees.
pub fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// Wraps an angle in degrees to [0, 360).
pub fn wrap_360(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// An angle in [0, 360) for printing with `decimals` decimals: values that would print as 360
/// print as 0.
pub fn for_display_360(a: f64, decimals: i32) -> f64 {
    let w = wrap_360(a);
    if w >= 360.0 - 0.5 * 10f64.powi(-decimals) {
        0.0
    } else {
        w
    }
}

/// Wraps an angle in degrees to (-180, 180].
pub fn wrap_pm180(a: f64) -> f64 {
    let w = wrap_360(a);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Angular speed in rad/s to r/min.
pub fn rpm(w: f64) -> f64 {
    w * 60.0 / (2.0 * std::f64::consts::PI)
}

/// A number in the shortest readable form (scientific notation for very small or large values).
pub fn fmt_num(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:e}")
    } else {
        format!("{}", (v * 1e9).round() / 1e9)
    }
}

/// A number with `digits` significant digits for reading (trailing zeros dropped; scientific
/// notation below 1e-4 and from 1e6): `fmt_sig(6.482251087, 6)` is `6.48225`.
pub fn fmt_sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return fmt_num(v);
    }
    let digits = digits.max(1);
    let e = v.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let dec = (digits as i32 - 1 - e).max(0) as usize;
        let s = format!("{v:.dec$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{:.*e}", digits - 1, v)
    }
}

/// JSON form of a number that may be infinite (docs/outputs.md): finite values as numbers,
/// `+inf` and `-inf` as the strings `"inf"` and `"-inf"` (JSON has no infinity, and `null` would
/// read as "missing"), NaN as `null`. Use with `#[serde(serialize_with = "...")]`.
pub fn serialize_extended<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else if v.is_nan() {
        s.serialize_none()
    } else if *v > 0.0 {
        s.serialize_str("inf")
    } else {
        s.serialize_str("-inf")
    }
}

/// Whether a number is undefined (NaN): for `#[serde(skip_serializing_if = "...")]`, so that an
/// undefined number is left out of the JSON rather than written as `null`.
pub fn undefined(v: &f64) -> bool {
    v.is_nan()
}

/// [`serialize_extended`] for an optional number (`None` as `null`).
pub fn serialize_extended_opt<S: serde::Serializer>(
    v: &Option<f64>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => serialize_extended(v, s),
        None => s.serialize_none(),
    }
}

/// A complex number `[re, im]` as the JSON object `{"re": .., "im": ..}` (a Floquet
/// multiplier: no unit). Use with `#[serde(serialize_with = "...")]`.
pub fn serialize_complex<S: serde::Serializer>(v: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
    complex_object(v, "re", "im", s)
}

/// A complex rate `[re, im]` in 1/s as `{"re_per_s": .., "im_per_s": ..}` (an eigenvalue or
/// exponent).
pub fn serialize_rate<S: serde::Serializer>(v: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
    complex_object(v, "re_per_s", "im_per_s", s)
}

/// [`serialize_rate`] for an optional value (`None` as `null`).
pub fn serialize_rate_opt<S: serde::Serializer>(
    v: &Option<[f64; 2]>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => serialize_rate(v, s),
        None => s.serialize_none(),
    }
}

/// [`serialize_rate`] for a list.
pub fn serialize_rates<S: serde::Serializer>(v: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    struct Rate<'a>(&'a [f64; 2]);
    impl serde::Serialize for Rate<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            serialize_rate(self.0, s)
        }
    }
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        seq.serialize_element(&Rate(x))?;
    }
    seq.end()
}

fn complex_object<S: serde::Serializer>(
    v: &[f64; 2],
    re: &'static str,
    im: &'static str,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    struct N(f64);
    impl serde::Serialize for N {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            serialize_extended(&self.0, s)
        }
    }
    let mut m = s.serialize_map(Some(2))?;
    m.serialize_entry(re, &N(v[0]))?;
    m.serialize_entry(im, &N(v[1]))?;
    m.end()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping() {
        assert_eq!(wrap_360(-10.0), 350.0);
        assert_eq!(wrap_360(720.0), 0.0);
        assert_eq!(wrap_pm180(190.0), -170.0);
        assert_eq!(wrap_pm180(180.0), 180.0);
        assert_eq!(wrap_pm180(-180.0), 180.0);
        assert_eq!(for_display_360(359.9999, 2), 0.0);
        assert_eq!(for_display_360(359.99, 2), 359.99);
        assert_eq!(for_display_360(-0.001, 1), 0.0);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(fmt_sig(6.482251087, 6), "6.48225");
        assert_eq!(fmt_sig(4.973591972, 4), "4.974");
        assert_eq!(fmt_sig(239.9998881, 6), "240");
        assert_eq!(fmt_sig(1440.0, 6), "1440");
        assert_eq!(fmt_sig(0.600367081, 6), "0.600367");
        assert_eq!(fmt_sig(-2.5e-7, 3), "-2.50e-7");
        assert_eq!(fmt_sig(3.2e8, 2), "3.2e8");
        assert_eq!(fmt_sig(0.0, 6), "0");
    }

    #[test]
    fn complex_numbers_are_labelled_objects() {
        #[derive(serde::Serialize)]
        struct T {
            #[serde(serialize_with = "serialize_complex")]
            mu: [f64; 2],
            #[serde(serialize_with = "serialize_rates")]
            l: Vec<[f64; 2]>,
            #[serde(serialize_with = "serialize_rate_opt")]
            o: Option<[f64; 2]>,
        }
        let t = T {
            mu: [0.5, -0.25],
            l: vec![[-1.0, 2.0], [f64::NEG_INFINITY, 0.0]],
            o: None,
        };
        assert_eq!(
            serde_json::to_string(&t).unwrap(),
            r#"{"mu":{"re":0.5,"im":-0.25},"l":[{"re_per_s":-1.0,"im_per_s":2.0},{"re_per_s":"-inf","im_per_s":0.0}],"o":null}"#
        );
    }

    #[test]
    fn speed_and_number_formatting() {
        assert!((rpm(2.0 * std::f64::consts::PI) - 60.0).abs() < 1e-12);
        assert_eq!(deg(std::f64::consts::PI), 180.0);
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(230.0), "230");
        assert_eq!(fmt_num(0.1 + 0.2), "0.3");
        assert_eq!(fmt_num(2.5e-4), "2.5e-4");
        assert_eq!(fmt_num(1.6e6), "1.6e6");
    }
}
