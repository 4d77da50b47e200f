//! Helpers shared by the integration tests (each test file uses some of them).
#![allow(dead_code)]

/// Deterministic pseudo-random numbers in [-1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next number.
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The pairs of two lists that must have the same length (a shorter list would silently cut
/// the comparison): asserts the lengths, then zips.
pub fn zip_eq<'a, A, B>(a: &'a [A], b: &'a [B]) -> impl Iterator<Item = (&'a A, &'a B)> {
    assert_eq!(
        a.len(),
        b.len(),
        "the two lists to compare differ in length"
    );
    a.iter().zip(b)
}
