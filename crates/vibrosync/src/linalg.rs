//! Small dense linear algebra for the body's matrices (at most 6 x 6) and the averaged
//! theory's Jacobians: Cholesky factorization, the symmetric eigenproblem (cyclic Jacobi), the
//! generalized symmetric eigenproblem K v = lambda M v, and the eigenvalues of a general real
//! matrix. Matrices are row-major `&[f64]` of n x n entries.

/// The Cholesky factor L (row-major, lower triangle; A = L L^T) of a symmetric matrix, or `None`
/// when it is not positive definite (a pivot <= `tol` times the largest diagonal entry).
pub fn cholesky(a: &[f64], n: usize, tol: f64) -> Option<Vec<f64>> {
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return None;
    }
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        if d.is_nan() || d <= tol * scale {
            return None;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    Some(l)
}

/// Eigenvalues (ascending) and eigenvectors (columns of a row-major matrix) of a symmetric
/// matrix, by the cyclic Jacobi method (exact to rounding for the sizes used here).
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum();
        let diag: f64 = (0..n).map(|i| a[i * n + i] * a[i * n + i]).sum();
        if off <= 1e-30 * diag || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a[i * n + i].total_cmp(&a[j * n + j]));
    let values = order.iter().map(|&i| a[i * n + i]).collect();
    let mut vectors = vec![0.0; n * n];
    for (c, &i) in order.iter().enumerate() {
        for r in 0..n {
            vectors[r * n + c] = v[r * n + i];
        }
    }
    (values, vectors)
}

/// The generalized symmetric eigenproblem K v = lambda M v with M positive definite:
/// eigenvalues ascending and M-orthonormal eigenvectors (columns), or `None` when M is not
/// positive definite. Solved as L^-1 K L^-T u = lambda u with M = L L^T, v = L^-T u.
pub fn generalized_eigen(k: &[f64], m: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let l = cholesky(m, n, 1e-14)?;
    // X = L^-1 K (forward substitution per column), then A = X L^-T = L^-1 (L^-1 K)^T.
    let lsolve = |b: &[f64]| -> Vec<f64> {
        let mut x = vec![0.0; n * n];
        for c in 0..n {
            for r in 0..n {
                let mut s = b[r * n + c];
                for k2 in 0..r {
                    s -= l[r * n + k2] * x[k2 * n + c];
                }
                x[r * n + c] = s / l[r * n + r];
            }
        }
        x
    };
    let x = lsolve(k);
    let xt: Vec<f64> = (0..n * n).map(|i| x[(i % n) * n + i / n]).collect();
    let mut a = lsolve(&xt);
    for r in 0..n {
        for c in 0..r {
            let v = 0.5 * (a[r * n + c] + a[c * n + r]);
            a[r * n + c] = v;
            a[c * n + r] = v;
        }
    }
    let (values, u) = symmetric_eigen(&a, n);
    // v = L^-T u (back substitution per column).
    let mut v = vec![0.0; n * n];
    for c in 0..n {
        for r in (0..n).rev() {
            let mut s = u[r * n + c];
            for k2 in r + 1..n {
                s -= l[k2 * n + r] * v[k2 * n + c];
            }
            v[r * n + c] = s / l[r * n + r];
        }
    }
    Some((values, v))
}

/// Eigenvalues (re, im) of a general real n x n matrix, sorted by decreasing real part.
pub fn eigenvalues(a: &[f64], n: usize) -> Vec<(f64, f64)> {
    if n == 0 {
        return vec![];
    }
    if a.iter().any(|v| !v.is_finite()) {
        return vec![(f64::NAN, f64::NAN); n];
    }
    let m = nalgebra::DMatrix::from_row_slice(n, n, a);
    let mut ev: Vec<(f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    ev.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
    ev
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generalized_eigen_of_a_two_mass_chain() {
        // m = diag(1, 2), k = [[3, -1], [-1, 1]]: det(K - l M) = 2 l^2 - 7 l + 2 = 0.
        let (l, v) = generalized_eigen(&[3.0, -1.0, -1.0, 1.0], &[1.0, 0.0, 0.0, 2.0], 2).unwrap();
        let d = (49.0f64 - 16.0).sqrt();
        assert!((l[0] - (7.0 - d) / 4.0).abs() < 1e-13);
        assert!((l[1] - (7.0 + d) / 4.0).abs() < 1e-13);
        // M-orthonormal.
        let dot = v[0] * v[1] + 2.0 * v[2] * v[3];
        assert!(dot.abs() < 1e-13);
        assert!((v[0] * v[0] + 2.0 * v[2] * v[2] - 1.0).abs() < 1e-13);
    }

    #[test]
    fn cholesky_refuses_an_indefinite_matrix() {
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2, 1e-14).is_none());
        assert!(cholesky(&[4.0, 2.0, 2.0, 3.0], 2, 1e-14).is_some());
    }

    #[test]
    fn eigenvalues_of_a_rotation_generator() {
        let ev = eigenvalues(&[-1.0, 2.0, -2.0, -1.0], 2);
        assert!((ev[0].0 + 1.0).abs() < 1e-12 && (ev[0].1.abs() - 2.0).abs() < 1e-12);
    }
}
