//! Motion types from the computed response, for any machine: the path of a body point over one
//! revolution (circular, elliptic, straight-line with its direction, and how far it leaves the
//! x-y plane) and of the body as a whole (translating, rocking, or conical rocking about two
//! axes: the paper's "spatial cone"). One rule for the simulator's windows and the averaged
//! theory's steady states: both reduce the motion to the 3 x 3 covariance matrix of the point's
//! displacement, whose principal axes are the axes of its path (for a harmonic motion
//! u(t) = Re(U e^{i w t}) the covariance is Re(U U^H) / 2 and the semi-axes of the ellipse are
//! sqrt(2 lambda)). The paper's rule (2alpha near 0: circle, near 180 deg: cone) holds for its
//! geometry only.

use serde::Serialize;

/// The path of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionClass {
    /// No motion to speak of (largest semi-axis below [`STILL_M`]).
    Still,
    /// A circle: the second semi-axis at least [`CIRCLE_RATIO`] of the first, in a plane.
    Circular,
    /// An ellipse in a plane.
    Elliptic,
    /// A straight line: the second semi-axis below [`LINE_RATIO`] of the first.
    StraightLine,
}

impl MotionClass {
    /// The class in words.
    pub fn describe(self) -> &'static str {
        match self {
            MotionClass::Still => "still",
            MotionClass::Circular => "circular",
            MotionClass::Elliptic => "elliptic",
            MotionClass::StraightLine => "straight-line",
        }
    }
}

/// Below this largest semi-axis a point is still, m.
pub const STILL_M: f64 = 1e-9;
/// Semi-axis ratio b / a above which a planar path is a circle.
pub const CIRCLE_RATIO: f64 = 0.9;
/// Semi-axis ratio b / a below which a path is a straight line.
pub const LINE_RATIO: f64 = 0.05;
/// Tilt of a path from the x-y plane above which it is reported as out of plane, deg.
pub const TILT_DEG: f64 = 5.0;

/// The path of a point over a revolution.
#[derive(Debug, Clone, Serialize)]
pub struct PointMotion {
    /// Semi-axes a >= b >= c of the path, m.
    pub semi_axes_m: [f64; 3],
    /// Unit vector of the major axis in the body frame (sign: positive x, else y, else z).
    pub major_axis: [f64; 3],
    /// Direction of the major axis in the x-y plane, from x towards y, in (-90, 90] deg.
    pub direction_deg: f64,
    /// Normal of the path's plane (the minor axis), unit vector.
    pub normal: [f64; 3],
    /// Angle between the path and the x-y plane (the rotors' plane), deg: of the line for a
    /// straight line, of its plane otherwise. A harmonic path is always planar; a tilted one
    /// has a z component.
    pub tilt_deg: f64,
    /// The class of the path.
    pub class: MotionClass,
}

impl PointMotion {
    /// The path in words: `straight-line at 90.0 deg, 1.09 mm`.
    pub fn describe(&self) -> String {
        let a = self.semi_axes_m[0] * 1e3;
        let tilt = if self.class != MotionClass::Still && self.tilt_deg > TILT_DEG {
            format!(", {:.1} deg out of the x-y plane", self.tilt_deg)
        } else {
            String::new()
        };
        let shape = match self.class {
            MotionClass::Still => "still".into(),
            MotionClass::StraightLine => {
                format!("straight-line at {:.1} deg, {a:.3} mm", self.direction_deg)
            }
            MotionClass::Circular => format!("circular, {a:.3} mm"),
            c => format!(
                "{}, {a:.3} x {:.3} mm, major axis at {:.1} deg",
                c.describe(),
                self.semi_axes_m[1] * 1e3,
                self.direction_deg
            ),
        };
        shape + &tilt
    }
}

/// The path of a point from the covariance matrix of its displacement (mean removed).
pub fn from_covariance(cov: &[[f64; 3]; 3]) -> PointMotion {
    let (values, vectors) = crate::linalg::symmetric_eigen(cov.as_flattened(), 3);
    // Ascending eigenvalues: the major axis is the last.
    let axis = |c: usize| [vectors[c], vectors[3 + c], vectors[6 + c]];
    let semi = |v: f64| (2.0 * v.max(0.0)).sqrt();
    classify(
        [semi(values[2]), semi(values[1]), semi(values[0])],
        axis(2),
        axis(0),
    )
}

/// A unit vector with the sign convention of [`PointMotion::major_axis`] and
/// [`PointMotion::normal`]: its first component of magnitude above 1e-12 is positive.
fn signed(v: [f64; 3]) -> [f64; 3] {
    let first = v.iter().copied().find(|c| c.abs() > 1e-12).unwrap_or(1.0);
    if first < 0.0 {
        v.map(|c| -c)
    } else {
        v
    }
}

/// The path from its semi-axes (a >= b >= c), major axis and normal.
fn classify(semi_axes_m: [f64; 3], major: [f64; 3], normal: [f64; 3]) -> PointMotion {
    let major_axis = signed(major);
    let normal = signed(normal);
    let mut direction_deg = major_axis[1].atan2(major_axis[0]).to_degrees();
    if direction_deg <= -90.0 {
        direction_deg += 180.0;
    } else if direction_deg > 90.0 {
        direction_deg -= 180.0;
    }
    let [a, b, _] = semi_axes_m;
    let class = if a.is_nan() || a < STILL_M {
        MotionClass::Still
    } else if b < LINE_RATIO * a {
        MotionClass::StraightLine
    } else if b >= CIRCLE_RATIO * a {
        MotionClass::Circular
    } else {
        MotionClass::Elliptic
    };
    let tilt_deg = if class == MotionClass::StraightLine {
        major_axis[2].abs().min(1.0).asin().to_degrees()
    } else {
        normal[2].abs().min(1.0).acos().to_degrees()
    };
    PointMotion {
        semi_axes_m,
        major_axis,
        direction_deg,
        normal,
        tilt_deg,
        class,
    }
}

/// The path of a point moving harmonically, u(t) = Re(U e^{i w t}), from its complex amplitude
/// U = (re, im) per axis: covariance Re(U U^H) / 2.
///
/// With a = Re U and b = Im U the covariance (a a^T + b b^T) / 2 has rank two, and its nonzero
/// eigenpairs lie in span{a, b}: v = x a + y b with (x, y) an eigenvector of half the Gram
/// matrix [[a.a, a.b], [a.b, b.b]], eigenvalues (a.a + b.b +- sqrt((a.a - b.b)^2 + 4 (a.b)^2)) / 4,
/// and the normal is a x b. That closed form is used; a path with |a x b| at round-off of
/// |a|^2 + |b|^2 (a line, or at rest) goes to [`from_covariance`], whose eigenvectors span the
/// degenerate directions.
pub fn from_harmonic(u: &[(f64, f64); 3]) -> PointMotion {
    let a = [u[0].0, u[1].0, u[2].0];
    let b = [u[0].1, u[1].1, u[2].1];
    let dot = |x: &[f64; 3], y: &[f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let (g11, g12, g22) = (dot(&a, &a), dot(&a, &b), dot(&b, &b));
    let n = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let nn = dot(&n, &n).sqrt();
    let scale = g11 + g22;
    if !(scale.is_finite() && scale > 0.0 && nn > 1e-6 * scale) {
        let mut cov = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                cov[r][c] = 0.5 * (u[r].0 * u[c].0 + u[r].1 * u[c].1);
            }
        }
        return from_covariance(&cov);
    }
    let root = ((g11 - g22) * (g11 - g22) + 4.0 * g12 * g12).sqrt();
    let (l1, l2) = (0.25 * (scale + root), 0.25 * (scale - root));
    // Eigenvector of the Gram matrix for 2 l1: the better conditioned of its two forms.
    let (x, y) = if g11 >= g22 {
        (2.0 * l1 - g22, g12)
    } else {
        (g12, 2.0 * l1 - g11)
    };
    let mut v = [
        x * a[0] + y * b[0],
        x * a[1] + y * b[1],
        x * a[2] + y * b[2],
    ];
    let mut vn = dot(&v, &v).sqrt();
    if vn <= 1e-9 * scale {
        // A circle: every direction in its plane is a major axis; a, the position at t = 0.
        v = a;
        vn = g11.sqrt();
        if vn <= 0.0 {
            v = b;
            vn = g22.sqrt();
        }
    }
    let semi = |l: f64| (2.0 * l.max(0.0)).sqrt();
    classify(
        [semi(l1), semi(l2), 0.0],
        v.map(|c| c / vn),
        n.map(|c| c / nn),
    )
}

/// The path of a point from samples of its displacement (one or more whole revolutions).
pub fn from_samples(samples: &[[f64; 3]]) -> PointMotion {
    let n = samples.len().max(1) as f64;
    let mut mean = [0.0; 3];
    for s in samples {
        for k in 0..3 {
            mean[k] += s[k] / n;
        }
    }
    let mut cov = [[0.0; 3]; 3];
    for s in samples {
        for r in 0..3 {
            for c in 0..3 {
                cov[r][c] += (s[r] - mean[r]) * (s[c] - mean[c]) / n;
            }
        }
    }
    from_covariance(&cov)
}

/// The body's motion as a whole.
#[derive(Debug, Clone, Serialize)]
pub struct BodyMotion {
    /// The path of G.
    pub centre: PointMotion,
    /// Rotation amplitude times the radius of gyration, per active rotation DOF (name, m): what
    /// the rotation adds at the body's typical extent.
    pub rocking_m: Vec<(String, f64)>,
    /// The rotations that dominate, when the largest contribution exceeds [`ROCKING_RATIO`]
    /// times G's largest semi-axis: the body rocks about them (those within a factor 2 of the
    /// largest; two or more: a conical rocking). Empty: the body translates.
    pub rocking_about: Vec<String>,
}

/// Rotation contribution over G's motion above which the body "rocks".
pub const ROCKING_RATIO: f64 = 3.0;

impl BodyMotion {
    /// The body's motion in words: `rocking about theta` or G's path.
    pub fn describe(&self) -> String {
        match self.rocking_about.as_slice() {
            [] => format!("translating: G {}", self.centre.describe()),
            [d] => format!("rocking about {d} (G {})", self.centre.describe()),
            many => format!(
                "conical rocking about {} (G {})",
                many.join(" and "),
                self.centre.describe()
            ),
        }
    }
}

/// The body's motion from G's path and, per rotation DOF, its amplitude times its radius of
/// gyration.
pub fn body_motion(centre: PointMotion, rocking_m: Vec<(String, f64)>) -> BodyMotion {
    let top = rocking_m.iter().map(|r| r.1).fold(0.0, f64::max);
    let rocking_about = if top > ROCKING_RATIO * centre.semi_axes_m[0] && top >= STILL_M {
        rocking_m
            .iter()
            .filter(|(_, v)| *v >= 0.5 * top)
            .map(|(n, _)| n.clone())
            .collect()
    } else {
        vec![]
    };
    BodyMotion {
        centre,
        rocking_m,
        rocking_about,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_paths_are_classified_by_their_axes() {
        // Circle in x-y: U = (1, -i, 0) mm.
        let c = from_harmonic(&[(1e-3, 0.0), (0.0, -1e-3), (0.0, 0.0)]);
        assert_eq!(c.class, MotionClass::Circular);
        assert!((c.semi_axes_m[0] - 1e-3).abs() < 1e-15);
        // Line at 30 deg: U = (cos 30, sin 30, 0) e^{i 0.4}.
        let (s, co) = 30f64.to_radians().sin_cos();
        let ph = (0.4f64.cos(), 0.4f64.sin());
        let l = from_harmonic(&[(co * ph.0, co * ph.1), (s * ph.0, s * ph.1), (0.0, 0.0)]);
        assert_eq!(l.class, MotionClass::StraightLine);
        assert!((l.direction_deg - 30.0).abs() < 1e-9, "{}", l.direction_deg);
        assert!((l.semi_axes_m[0] - 1.0).abs() < 1e-12);
        // Ellipse 2:1 with the major axis along y.
        let e = from_harmonic(&[(1.0, 0.0), (0.0, 2.0), (0.0, 0.0)]);
        assert_eq!(e.class, MotionClass::Elliptic);
        assert!((e.direction_deg - 90.0).abs() < 1e-9);
        assert!((e.semi_axes_m[1] - 1.0).abs() < 1e-12);
        // A harmonic path is planar: an ellipse tilted out of the x-y plane about x by 45 deg.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let t = from_harmonic(&[(1.0, 0.0), (0.0, h), (0.0, h)]);
        assert_eq!(t.class, MotionClass::Circular);
        assert!((t.tilt_deg - 45.0).abs() < 1e-9, "{}", t.tilt_deg);
        assert!(t.semi_axes_m[2] < 1e-12);
        // An axial line is a line, 90 deg out of the plane.
        let z = from_harmonic(&[(0.0, 0.0), (0.0, 0.0), (1e-3, 0.0)]);
        assert_eq!(z.class, MotionClass::StraightLine);
        assert!((z.tilt_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn samples_of_a_harmonic_path_give_the_same_axes() {
        let u = [(1e-3, 2e-4), (-3e-4, 6e-4), (0.0, 0.0)];
        let samples: Vec<[f64; 3]> = (0..1000)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / 1000.0;
                let (s, c) = t.sin_cos();
                [0, 1, 2].map(|a| u[a].0 * c - u[a].1 * s)
            })
            .collect();
        let a = from_samples(&samples);
        let b = from_harmonic(&u);
        for k in 0..2 {
            assert!((a.semi_axes_m[k] - b.semi_axes_m[k]).abs() < 1e-12);
        }
        assert!((a.direction_deg - b.direction_deg).abs() < 1e-6);
    }

    /// The closed form of [`from_harmonic`] against the covariance eigen-decomposition it
    /// replaces, on ellipses of every shape and orientation (a seeded generator), circles and
    /// lines: the same semi-axes, class, direction, tilt and axes.
    #[test]
    fn the_closed_form_ellipse_equals_the_covariance_eigen_decomposition() {
        let mut state = 0x1234_5678_u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut cases: Vec<[(f64, f64); 3]> = (0..300)
            .map(|k| {
                let z = if k % 3 == 0 { 0.0 } else { 1.0 };
                [(rnd(), rnd()), (rnd(), rnd()), (z * rnd(), z * rnd())]
            })
            .collect();
        cases.push([(1.0, 0.0), (0.0, 1.0), (0.0, 0.0)]); // circle
        cases.push([(0.0, 1.0), (-1.0, 0.0), (0.0, 0.0)]); // circle, other sense
        cases.push([(1.0, 2.0), (0.5, 1.0), (0.0, 0.0)]); // line
        cases.push([(0.0, 0.0); 3]); // at rest
        for u in cases {
            let mut cov = [[0.0; 3]; 3];
            for r in 0..3 {
                for c in 0..3 {
                    cov[r][c] = 0.5 * (u[r].0 * u[c].0 + u[r].1 * u[c].1);
                }
            }
            let (h, e) = (from_harmonic(&u), from_covariance(&cov));
            assert_eq!(h.class, e.class, "{u:?}");
            for k in 0..2 {
                assert!(
                    (h.semi_axes_m[k] - e.semi_axes_m[k]).abs() < 1e-9,
                    "{u:?} {h:?} {e:?}"
                );
            }
            // The third is 0 (a harmonic path is planar); the eigen-decomposition gives the
            // square root of its round-off, about 1e-8 of the major axis.
            assert!(h.semi_axes_m[2] == 0.0 || e.class == MotionClass::Still);
            assert!(e.semi_axes_m[2] < 1e-7 * e.semi_axes_m[0].max(1e-300));
            assert!((h.tilt_deg - e.tilt_deg).abs() < 1e-6, "{u:?}");
            let ratio = e.semi_axes_m[1] / e.semi_axes_m[0].max(1e-300);
            if e.class != MotionClass::Still && ratio < 0.999 {
                // The major axis is defined (not a circle): the same direction and vector.
                let dd = (h.direction_deg - e.direction_deg).rem_euclid(180.0);
                assert!(dd.min(180.0 - dd) < 1e-6, "{u:?}: {h:?} {e:?}");
                for k in 0..3 {
                    assert!(
                        (h.major_axis[k] - e.major_axis[k]).abs() < 1e-6,
                        "{u:?} {h:?} {e:?}"
                    );
                }
            }
            if e.semi_axes_m[1] > 1e-6 * e.semi_axes_m[0] {
                // A planar path: the same normal, sign convention included.
                for k in 0..3 {
                    assert!(
                        (h.normal[k] - e.normal[k]).abs() < 1e-6,
                        "{u:?}: {h:?} {e:?}"
                    );
                }
            }
        }
    }
}
