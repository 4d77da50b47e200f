//! Sine and cosine of one argument together, for the right-hand side's rotor angles.
//!
//! The argument is reduced by pi/2 in two parts (Cody–Waite, with fdlibm's split of pi/2:
//! a 33-bit head so that k * head is exact for |k| < 2^20) and the two fdlibm kernels
//! (`__kernel_sin`, `__kernel_cos`, minimax polynomials on [-pi/4, pi/4], error below one
//! ulp) are evaluated on the reduced argument. Valid, to within a few 1e-16 absolute, for
//! |x| < 1e6 rad (a rotor at 100 rad/s reaches that after about 3 hours); beyond that the
//! library's `sin_cos` is used. A test compares it with `f64::sin_cos` over that range.
//!
//! Why: a right-hand side evaluation needs one sine and cosine per rotor, and the C library's
//! `sincos` (with its full-range reduction) was a fifth of the cost of an evaluation.

/// 2 / pi.
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// First 33 bits of pi/2 (fdlibm `pio2_1`).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
/// pi/2 - PIO2_1 (fdlibm `pio2_1t`).
const PIO2_1T: f64 = 6.077_100_506_506_192e-11;
/// 1.5 * 2^52: adding and subtracting it rounds to an integer (ties to even).
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// Largest |x| handled by the two-part reduction.
const LIMIT: f64 = 1e6;

// fdlibm __kernel_sin.
const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_007e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
// fdlibm __kernel_cos.
const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= LIMIT {
        return x.sin_cos();
    }
    // Round to the nearest integer by the 1.5 * 2^52 shift (exact for |x 2/pi| < 2^51; no
    // call to the software `round` of targets without SSE4.1).
    let k = (x * TWO_OVER_PI + SHIFT) - SHIFT;
    let r = (x - k * PIO2_1) - k * PIO2_1T;
    let z = r * r;
    let sin = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    // 1 - z/2 + z^2 p(z), arranged as in __kernel_cos for accuracy near |r| = pi/4.
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let p = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let cos = w + (((1.0 - w) - hz) + p);
    match (k as i64) & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_the_library_over_the_whole_range() {
        // Deterministic sweep: small arguments, quadrant edges, and a pseudo-random spread up
        // to the limit (a rotor at 100 rad/s for 10^4 s).
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        };
        for i in -2000..=2000 {
            check(i as f64 * 1e-3);
            check(i as f64 * std::f64::consts::FRAC_PI_4);
        }
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            check((2.0 * u - 1.0) * 0.999 * LIMIT);
        }
        assert!(worst < 1e-15, "largest difference {worst:e}");
        // Beyond the limit and for non-finite input it is the library's.
        assert_eq!(sin_cos(3e7), 3e7f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert!(sin_cos(f64::INFINITY).1.is_nan());
    }
}
