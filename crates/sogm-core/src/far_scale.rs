//! Squared distances that keep their order beyond overflow.
//!
//! A squared Euclidean distance overflows to infinity once a coordinate difference passes
//! about 1.3e154; then every such candidate is "infinitely" far and a nearest-point or
//! k-means decision falls to the lowest index, whatever the distances. [`SquaredDistance`]
//! keeps the plain sum of squares, and only where that overflows, the same sum on
//! coordinates multiplied by [`FAR`] = 2^-600 (exact for such large values, and
//! order-preserving). Distances of ordinary size are exactly the plain sums, to the bit.

use std::cmp::Ordering;

/// The scale of coordinates whose squared distance overflows, 2^-600: coordinates up to
/// `f64::MAX` become at most 2^424, whose squares stay finite.
pub(crate) const FAR: f64 = 2.409_919_865_102_884e-181;

/// The inverse of [`FAR`], 2^600, to bring scaled results back.
pub(crate) const FAR_INVERSE: f64 = 4.149_515_568_880_993e180;

/// A squared distance: the plain sum of squared differences and, where that is infinite,
/// the sum for the coordinates scaled by [`FAR`] (else 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SquaredDistance {
    /// `sum (a - b)^2`, possibly infinite.
    plain: f64,
    /// `sum (a FAR - b FAR)^2` when `plain` is infinite, else 0.
    scaled: f64,
}

impl SquaredDistance {
    /// The squared distance between `a` and `b` (finite coordinates).
    #[inline]
    pub(crate) fn between(a: &[f64], b: &[f64]) -> Self {
        let plain: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
        let scaled = if plain.is_finite() {
            0.0
        } else {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x * FAR - y * FAR) * (x * FAR - y * FAR))
                .sum()
        };
        Self { plain, scaled }
    }

    /// The order of the distances (a finite plain sum is below every overflowed one).
    #[inline]
    pub(crate) fn cmp(&self, other: &Self) -> Ordering {
        self.plain
            .total_cmp(&other.plain)
            .then(self.scaled.total_cmp(&other.scaled))
    }

    /// Whether this distance is below `bound^2` (`bound` >= 0).
    #[inline]
    pub(crate) fn is_below_square_of(&self, bound: f64) -> bool {
        if self.plain.is_finite() {
            self.plain < bound * bound
        } else {
            self.scaled < (bound * FAR) * (bound * FAR)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_constants_are_the_powers_of_two_they_claim() {
        assert_eq!(FAR, 2f64.powi(-600));
        assert_eq!(FAR_INVERSE, 2f64.powi(600));
        // The largest possible difference, scaled, squares finitely in 2^60 terms.
        let d = 2.0 * (f64::MAX * FAR);
        assert!((2f64.powi(60) * d * d).is_finite());
    }

    #[test]
    fn distances_keep_their_order_beyond_overflow() {
        let far = 1e300;
        let near = SquaredDistance::between(&[far, 0.0], &[0.0, -4.0]);
        let farther = SquaredDistance::between(&[far, 0.0], &[0.0, far]);
        let small = SquaredDistance::between(&[1.0, 2.0], &[4.0, 6.0]);
        assert_eq!((small.plain, small.scaled), (25.0, 0.0));
        assert!(near.plain.is_infinite() && farther.plain.is_infinite());
        assert_eq!(near.cmp(&farther), Ordering::Less);
        assert_eq!(small.cmp(&near), Ordering::Less);
        assert_eq!(near.cmp(&near), Ordering::Equal);
        assert!(near.is_below_square_of(1.1 * far) && !near.is_below_square_of(0.9 * far));
        assert!(small.is_below_square_of(5.5) && !small.is_below_square_of(5.0));
        assert!(small.is_below_square_of(f64::MAX));
    }
}
