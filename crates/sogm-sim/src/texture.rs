//! Table-top texture that the classifiers misread, persistently.
//!
//! Real SOGMs are not noisy only because each reading is: a stain, a strip of tape, a
//! cable or a patch of glare fools the detectors *every time* they look at it, so
//! observing a cell again does not average the error away. A [`SurfaceTexture`] lays a
//! seeded pattern of square patches over the table top (a fixed fraction of the squares
//! of a lattice of side `patch_size`). On a patch
//!
//! - the camera's anomaly detector fires with `anomaly_rate` instead of the false-positive
//!   rate, and
//! - a laser return reads `range_bias` metres short, which lifts its end point above the
//!   table plane (the obstacle classifier fires) and pulls it towards the robot.
//!
//! The ground truth is unchanged: a patch is table. Patches smaller than a supercell are
//! what supercell clustering removes and what a cell-wise reading of the map keeps.
//! `fraction = 0` (the default) turns the texture off.

use crate::SimError;

/// Seeded square patches on the table top that the detectors misread.
///
/// # Example
/// ```
/// use sogm_sim::texture::SurfaceTexture;
/// let t = SurfaceTexture { fraction: 0.25, seed: 3, ..SurfaceTexture::default() };
/// t.validate().unwrap();
/// // The layout is a pure function of the seed and the position.
/// assert_eq!(t.is_patch(0.123, -0.4), t.is_patch(0.123, -0.4));
/// assert!(!SurfaceTexture::default().is_patch(0.123, -0.4)); // off by default
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceTexture {
    /// Fraction of the lattice squares that are patches, in `[0, 1]` (0: no texture).
    pub fraction: f64,
    /// Side of a patch in metres (0.04).
    pub patch_size: f64,
    /// Probability that the anomaly detector fires on a patch (0.8).
    pub anomaly_rate: f64,
    /// How much shorter a laser return off a patch reads, in metres (0.03).
    pub range_bias: f64,
    /// Seed of the patch layout.
    pub seed: u64,
}

impl Default for SurfaceTexture {
    fn default() -> Self {
        Self {
            fraction: 0.0,
            patch_size: 0.04,
            anomaly_rate: 0.8,
            range_bias: 0.03,
            seed: 0,
        }
    }
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl SurfaceTexture {
    /// Checks the parameters.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::texture::SurfaceTexture;
    /// assert!(SurfaceTexture { fraction: 0.12, ..Default::default() }.validate().is_ok());
    /// let err = SurfaceTexture { fraction: 1.5, ..Default::default() }.validate().expect_err("no fraction");
    /// assert!(err.to_string().contains("texture.fraction")); // the parameter, by name
    /// ```
    pub fn validate(&self) -> Result<(), SimError> {
        let checks = [
            (
                "texture.fraction",
                self.fraction,
                (0.0..=1.0).contains(&self.fraction),
                "a fraction of the table top in [0, 1]",
            ),
            (
                "texture.patch_size",
                self.patch_size,
                self.patch_size.is_finite() && self.patch_size > 0.0,
                "a finite patch side > 0 m",
            ),
            (
                "texture.anomaly_rate",
                self.anomaly_rate,
                (0.0..=1.0).contains(&self.anomaly_rate),
                "a probability in [0, 1]",
            ),
            (
                "texture.range_bias",
                self.range_bias,
                self.range_bias.is_finite() && self.range_bias >= 0.0,
                "a finite range bias >= 0 m",
            ),
        ];
        // The first parameter out of range, by name.
        match checks.into_iter().find(|check| !check.2) {
            None => Ok(()),
            Some((argument, value, _, expected)) => Err(SimError::InvalidArgument {
                argument,
                expected: expected.into(),
                got: format!("{value}"),
            }),
        }
    }

    /// Whether the table-top point `(x, y)` lies on a patch.
    ///
    /// # Example
    /// ```
    /// use sogm_sim::texture::SurfaceTexture;
    /// let t = SurfaceTexture { fraction: 0.12, seed: 1, ..Default::default() };
    /// // about 12 % of the table top, in 4 cm squares: a point and its square agree
    /// let n = 200;
    /// let hits = (0..n * n).filter(|i| t.is_patch((i % n) as f64 * 0.01, (i / n) as f64 * 0.01)).count();
    /// assert!((0.06..0.18).contains(&(hits as f64 / (n * n) as f64)));
    /// assert_eq!(t.is_patch(0.081, 0.121), t.is_patch(0.119, 0.159)); // the same 4 cm square
    /// ```
    pub fn is_patch(&self, x: f64, y: f64) -> bool {
        if self.fraction <= 0.0 {
            return false;
        }
        let ix = (x / self.patch_size).floor() as i64 as u64;
        let iy = (y / self.patch_size).floor() as i64 as u64;
        let h = mix(mix(mix(self.seed ^ 0x7e47_0e5e_ed00_0000) ^ ix) ^ iy.rotate_left(32));
        // The top 53 bits as a uniform number in [0, 1).
        ((h >> 11) as f64) * (1.0 / (1u64 << 53) as f64) < self.fraction
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_covered_fraction_is_the_asked_one() {
        let t = SurfaceTexture {
            fraction: 0.2,
            patch_size: 0.01,
            seed: 9,
            ..SurfaceTexture::default()
        };
        let n = 200;
        let mut hits = 0;
        for i in 0..n {
            for j in 0..n {
                hits += usize::from(t.is_patch(i as f64 * 0.01 + 0.005, j as f64 * 0.01 + 0.005));
            }
        }
        let f = hits as f64 / (n * n) as f64;
        assert!((f - 0.2).abs() < 0.01, "{f}");
    }

    #[test]
    fn a_patch_is_a_whole_lattice_square_and_seeds_differ() {
        let t = SurfaceTexture {
            fraction: 0.5,
            seed: 1,
            ..SurfaceTexture::default()
        };
        let s = t.patch_size;
        for i in -20..20 {
            let (x, y) = (i as f64 * s, 7.2 * s);
            let inside = t.is_patch(x + 0.1 * s, y);
            assert_eq!(inside, t.is_patch(x + 0.9 * s, y + 0.5 * s));
        }
        let other = SurfaceTexture {
            seed: 2,
            ..t.clone()
        };
        let differ = (0..100).any(|i| {
            let x = i as f64 * s + 0.5 * s;
            t.is_patch(x, 0.0) != other.is_patch(x, 0.0)
        });
        assert!(differ);
    }

    #[test]
    fn bad_parameters_are_refused() {
        for bad in [
            SurfaceTexture {
                fraction: 1.5,
                ..SurfaceTexture::default()
            },
            SurfaceTexture {
                patch_size: 0.0,
                ..SurfaceTexture::default()
            },
            SurfaceTexture {
                anomaly_rate: -0.1,
                ..SurfaceTexture::default()
            },
            SurfaceTexture {
                range_bias: f64::NAN,
                ..SurfaceTexture::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
