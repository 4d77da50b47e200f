//! Small dense linear algebra for the stability analysis: 2x2 and 3x3 matrices, the
//! characteristic polynomial of a 3x3 matrix, and the roots of a monic cubic.

/// A complex number as (re, im).
pub type Complex = (f64, f64);

/// Inverse of a 2x2 matrix; `None` when it is singular.
pub fn inverse2(a: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ])
}

/// Product of two 3x3 matrices.
pub fn mul3(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Determinant of a 3x3 matrix.
pub fn det3(a: &[[f64; 3]; 3]) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

/// Coefficients (c1, c2, c3) of det(lambda I - C) = lambda^3 + c1 lambda^2 + c2 lambda + c3,
/// from the invariants of C: c1 = -tr C, c2 = sum of the principal 2x2 minors, c3 = -det C.
pub fn char_poly3(c: &[[f64; 3]; 3]) -> [f64; 3] {
    let tr = c[0][0] + c[1][1] + c[2][2];
    let minors = (c[0][0] * c[1][1] - c[0][1] * c[1][0])
        + (c[0][0] * c[2][2] - c[0][2] * c[2][0])
        + (c[1][1] * c[2][2] - c[1][2] * c[2][1]);
    [-tr, minors, -det3(c)]
}

/// The three roots of lambda^3 + c1 lambda^2 + c2 lambda + c3 = 0: one real root by bisection
/// on a bracket from the Cauchy bound, polished by Newton steps, then the quadratic factor.
pub fn cubic_roots(c: [f64; 3]) -> [Complex; 3] {
    let p = |x: f64| ((x + c[0]) * x + c[1]) * x + c[2];
    let dp = |x: f64| (3.0 * x + 2.0 * c[0]) * x + c[1];
    let bound = 1.0 + c.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if p(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let mut r = 0.5 * (lo + hi);
    for _ in 0..3 {
        let d = dp(r);
        if d != 0.0 {
            let next = r - p(r) / d;
            if next.is_finite() && p(next).abs() < p(r).abs() {
                r = next;
            }
        }
    }
    // lambda^3 + c1 lambda^2 + c2 lambda + c3 = (lambda - r)(lambda^2 + b lambda + q)
    let b = c[0] + r;
    let q = c[1] + r * b;
    let disc = b * b - 4.0 * q;
    if disc >= 0.0 {
        let s = disc.sqrt();
        // Numerically stable pair.
        let t = -0.5 * (b + b.signum() * s);
        let (x1, x2) = if t != 0.0 {
            (t, q / t)
        } else {
            (0.5 * s, -0.5 * s)
        };
        [(r, 0.0), (x1.max(x2), 0.0), (x1.min(x2), 0.0)]
    } else {
        let s = (-disc).sqrt();
        [(r, 0.0), (-0.5 * b, 0.5 * s), (-0.5 * b, -0.5 * s)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_roots_of_known_polynomials() {
        // (x + 1)(x + 2)(x + 3) = x^3 + 6x^2 + 11x + 6
        let mut r: Vec<f64> = cubic_roots([6.0, 11.0, 6.0]).iter().map(|z| z.0).collect();
        r.sort_by(f64::total_cmp);
        for (a, b) in r.iter().zip([-3.0, -2.0, -1.0]) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
        // (x - 2)(x^2 + 2x + 5): roots 2, -1 +- 2i
        let z = cubic_roots([0.0, 1.0, -10.0]);
        assert!((z[0].0 - 2.0).abs() < 1e-12);
        assert!((z[1].0 + 1.0).abs() < 1e-12 && (z[1].1.abs() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn char_poly_of_a_triangular_matrix() {
        let c = [[1.0, 5.0, -2.0], [0.0, -3.0, 7.0], [0.0, 0.0, 4.0]];
        // (x - 1)(x + 3)(x - 4) = x^3 - 2x^2 - 11x + 12
        assert_eq!(char_poly3(&c), [-2.0, -11.0, 12.0]);
    }
}
