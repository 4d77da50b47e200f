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
    // Up to SMALL_EIG on the stack (Hessenberg QR, `small_eigenvalues`); larger ones by
    // nalgebra's Schur decomposition. A QR iteration that does not converge goes to nalgebra.
    let small = match n {
        0..=4 => small_eigenvalues::<4>(a, n),
        5..=8 => small_eigenvalues::<8>(a, n),
        9..=SMALL_EIG => small_eigenvalues::<SMALL_EIG>(a, n),
        _ => None,
    };
    let mut ev: Vec<(f64, f64)> = match small {
        Some(v) => v,
        None => nalgebra::DMatrix::from_row_slice(n, n, a)
            .complex_eigenvalues()
            .iter()
            .map(|z| (z.re, z.im))
            .collect(),
    };
    ev.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
    ev
}

/// An eigenvector of the real n x n matrix `a` (row-major) for its eigenvalue `mu` = (re, im),
/// by inverse iteration: three solves of (A - mu' I) v = v with mu' a hair (1e-10 relative)
/// off mu, so that the complex LU (nalgebra's, with partial pivoting) is not exactly singular.
/// Normalized to unit Euclidean norm with its largest component real and positive; `None` when
/// the iteration breaks down (a non-finite solve).
pub fn eigenvector(a: &[f64], n: usize, mu: (f64, f64)) -> Option<Vec<(f64, f64)>> {
    use nalgebra::Complex;
    let shift =
        Complex::new(mu.0, mu.1) + Complex::new(1.0, 0.7) * 1e-10 * (1.0 + mu.0.hypot(mu.1));
    let m = nalgebra::DMatrix::from_fn(n, n, |r, c| {
        Complex::new(a[r * n + c], 0.0)
            - if r == c {
                shift
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let lu = m.lu();
    let mut v = nalgebra::DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.0));
    for _ in 0..3 {
        v = lu.solve(&v)?;
        let norm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        v /= Complex::new(norm, 0.0);
    }
    let big = v
        .iter()
        .copied()
        .max_by(|x, y| x.norm_sqr().total_cmp(&y.norm_sqr()))?;
    let rot = big.conj() / big.norm();
    Some(
        v.iter()
            .map(|z| (z * rot).re)
            .zip(v.iter().map(|z| (z * rot).im))
            .collect(),
    )
}

/// Largest matrix of [`small_eigenvalues`].
const SMALL_EIG: usize = 16;

/// Eigenvalues of a real n x n matrix (n <= `M` <= [`SMALL_EIG`]) in `M` x `M` arrays on the
/// stack (no heap allocation but the result): reduction
/// to upper Hessenberg form by stabilized elementary similarity transformations (Gaussian
/// elimination with partial pivoting), then the Francis double-shift QR iteration with
/// deflation on small subdiagonal elements and exceptional shifts after 10 and 20 iterations
/// (the EISPACK `elmhes` and `hqr` algorithms). None when an eigenvalue takes more than 30
/// iterations.
// Dense matrix code: the loops index rows and columns of the same array.
#[allow(clippy::needless_range_loop)]
fn small_eigenvalues<const M: usize>(a_in: &[f64], n: usize) -> Option<Vec<(f64, f64)>> {
    let mut a = [[0.0f64; M]; M];
    for r in 0..n {
        a[r][..n].copy_from_slice(&a_in[r * n..r * n + n]);
    }
    // elmhes.
    for m in 1..n.saturating_sub(1) {
        let (mut x, mut i) = (0.0f64, m);
        for j in m..n {
            if a[j][m - 1].abs() > x.abs() {
                x = a[j][m - 1];
                i = j;
            }
        }
        if i != m {
            a.swap(i, m);
            for row in a.iter_mut().take(n) {
                row.swap(i, m);
            }
        }
        if x != 0.0 {
            for i in m + 1..n {
                let mut y = a[i][m - 1];
                if y != 0.0 {
                    y /= x;
                    a[i][m - 1] = y;
                    for j in m..n {
                        a[i][j] -= y * a[m][j];
                    }
                    for j in 0..n {
                        a[j][m] += y * a[j][i];
                    }
                }
            }
        }
    }
    for r in 2..n {
        for c in 0..r - 1 {
            a[r][c] = 0.0;
        }
    }
    // hqr.
    let mut wr = [0.0f64; M];
    let mut wi = [0.0f64; M];
    let mut anorm = 0.0f64;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            anorm += a[i][j].abs();
        }
    }
    let mut nn = n as isize - 1;
    let mut t = 0.0f64;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let nu = nn as usize;
            let mut l = nu;
            while l >= 1 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[nu][nu];
            if l == nu {
                wr[nu] = x + t;
                wi[nu] = 0.0;
                nn -= 1;
            } else {
                let mut y = a[nu - 1][nu - 1];
                let mut w = a[nu][nu - 1] * a[nu - 1][nu];
                if l == nu - 1 {
                    let p = 0.5 * (y - x);
                    let q = p * p + w;
                    let z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        let z = p + z.copysign(p);
                        wr[nu - 1] = x + z;
                        wr[nu] = if z != 0.0 { x - w / z } else { x + z };
                        wi[nu - 1] = 0.0;
                        wi[nu] = 0.0;
                    } else {
                        wr[nu - 1] = x + p;
                        wr[nu] = x + p;
                        wi[nu - 1] = -z;
                        wi[nu] = z;
                    }
                    nn -= 2;
                } else {
                    if its == 30 {
                        return None;
                    }
                    if its == 10 || its == 20 {
                        t += x;
                        for i in 0..=nu {
                            a[i][i] -= x;
                        }
                        let s = a[nu][nu - 1].abs() + a[nu - 1][nu - 2].abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    let (mut p, mut q, mut r);
                    let mut m = nu - 2;
                    loop {
                        let z = a[m][m];
                        let rr = x - z;
                        let ss = y - z;
                        p = (rr * ss - w) / a[m + 1][m] + a[m][m + 1];
                        q = a[m + 1][m + 1] - z - rr - ss;
                        r = a[m + 2][m + 1];
                        let s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in m + 2..=nu {
                        a[i][i - 2] = 0.0;
                        if i != m + 2 {
                            a[i][i - 3] = 0.0;
                        }
                    }
                    for k in m..nu {
                        if k != m {
                            p = a[k][k - 1];
                            q = a[k + 1][k - 1];
                            r = if k != nu - 1 { a[k + 2][k - 1] } else { 0.0 };
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        let s = (p * p + q * q + r * r).sqrt().copysign(p);
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a[k][k - 1] = -a[k][k - 1];
                                }
                            } else {
                                a[k][k - 1] = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            let z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nu {
                                let mut pp = a[k][j] + q * a[k + 1][j];
                                if k != nu - 1 {
                                    pp += r * a[k + 2][j];
                                    a[k + 2][j] -= pp * z;
                                }
                                a[k + 1][j] -= pp * y;
                                a[k][j] -= pp * x;
                            }
                            let mmin = nu.min(k + 3);
                            for i in l..=mmin {
                                let mut pp = x * a[i][k] + y * a[i][k + 1];
                                if k != nu - 1 {
                                    pp += z * a[i][k + 2];
                                    a[i][k + 2] -= pp * r;
                                }
                                a[i][k + 1] -= pp * q;
                                a[i][k] -= pp;
                            }
                        }
                    }
                }
            }
            if (l as isize) >= nn - 1 {
                break;
            }
        }
    }
    let out: Vec<(f64, f64)> = (0..n).map(|i| (wr[i], wi[i])).collect();
    out.iter()
        .all(|z| z.0.is_finite() && z.1.is_finite())
        .then_some(out)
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

    /// The stack QR iteration against nalgebra's Schur decomposition on random matrices of
    /// every size it takes (seeded), with real, complex and repeated eigenvalues.
    #[test]
    fn small_eigenvalues_equal_the_schur_decomposition() {
        let mut state = 0x9E37_79B9_u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let sorted = |mut v: Vec<(f64, f64)>| {
            v.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
            v
        };
        let mut cases: Vec<(usize, Vec<f64>)> = vec![];
        for n in 1..=SMALL_EIG {
            for _ in 0..20 {
                cases.push((
                    n,
                    (0..n * n)
                        .map(|_| rnd() * 10f64.powf(2.0 * rnd()))
                        .collect(),
                ));
            }
            // Repeated eigenvalues: the identity, and a symmetric matrix with a double one.
            let mut id = vec![0.0; n * n];
            for i in 0..n {
                id[i * n + i] = 2.0;
            }
            cases.push((n, id));
        }
        // A rotation (a complex pair on the unit circle) and the averaged theory's shape:
        // [[a, b, c], [d, e, f], [w, -w, 0]].
        cases.push((2, vec![0.0, -1.0, 1.0, 0.0]));
        cases.push((3, vec![-3.0, 1.0, 0.5, 2.0, -4.0, 0.1, 90.0, -90.0, 0.0]));
        for (n, a) in cases {
            let mine = sorted(small_eigenvalues::<SMALL_EIG>(&a, n).expect("converges"));
            if n <= 8 {
                // The array size changes nothing but the storage.
                let tight = match n {
                    0..=4 => small_eigenvalues::<4>(&a, n),
                    _ => small_eigenvalues::<8>(&a, n),
                };
                assert_eq!(sorted(tight.expect("converges")), mine);
            }
            let reference = sorted(
                nalgebra::DMatrix::from_row_slice(n, n, &a)
                    .complex_eigenvalues()
                    .iter()
                    .map(|z| (z.re, z.im))
                    .collect(),
            );
            let norm: f64 = a.iter().map(|v| v.abs()).sum::<f64>().max(1e-300);
            for (x, y) in mine.iter().zip(&reference) {
                assert!(
                    (x.0 - y.0).abs() < 1e-9 * norm && (x.1 - y.1).abs() < 1e-9 * norm,
                    "n = {n}: {mine:?} against {reference:?}"
                );
            }
        }
    }
}
