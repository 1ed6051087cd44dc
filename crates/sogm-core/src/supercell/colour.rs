//! sRGB to CIELAB, for segmenting colour images as SLIC's authors (and scikit-image)
//! do.
//!
//! The sRGB values in `[0, 1]` are linearised (`((v + 0.055) / 1.055)^2.4` above
//! `0.04045`, else `v / 12.92`), taken to CIE XYZ with the sRGB matrix of scikit-image's
//! `rgb2xyz`, divided by the D65 white point of the 2° observer (0.95047, 1, 1.08883),
//! and mapped to `L = 116 f(Y) - 16`, `a = 500 (f(X) - f(Y))`, `b = 200 (f(Y) - f(Z))`
//! with `f(t) = t^(1/3)` above `0.008856`, else `7.787 t + 16 / 116`: the constants of
//! scikit-image's `rgb2lab`, so the two agree to rounding.

/// sRGB to CIE XYZ (rows X, Y, Z).
const XYZ_FROM_RGB: [[f64; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];

/// The D65 white point, 2° observer.
const WHITE: [f64; 3] = [0.95047, 1.0, 1.08883];

/// One sRGB colour (`[0, 1]` per channel) in CIELAB.
///
/// # Example
/// ```
/// use sogm_core::supercell::colour::srgb_to_lab;
/// let [l, a, b] = srgb_to_lab([1.0, 1.0, 1.0]);
/// assert!((l - 100.0).abs() < 1e-3 && a.abs() < 1e-2 && b.abs() < 1e-2);
/// assert_eq!(srgb_to_lab([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
/// ```
pub fn srgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let linear = rgb.map(|v| {
        if v > 0.04045 {
            ((v + 0.055) / 1.055).powf(2.4)
        } else {
            v / 12.92
        }
    });
    let f = |row: usize| {
        let m = &XYZ_FROM_RGB[row];
        let t = (linear[0] * m[0] + linear[1] * m[1] + linear[2] * m[2]) / WHITE[row];
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(0), f(1), f(2));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// Converts every colour of an `(N, 3)` row-major array in place.
///
/// # Example
/// ```
/// use sogm_core::supercell::colour::rgb_image_to_lab;
/// let mut img = vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0]; // red, blue
/// rgb_image_to_lab(&mut img);
/// assert!(img[1] > 50.0 && img[5] < -50.0); // red has a > 0, blue b < 0
/// ```
pub fn rgb_image_to_lab(image: &mut [f64]) {
    for px in image.chunks_exact_mut(3) {
        let lab = srgb_to_lab([px[0], px[1], px[2]]);
        px.copy_from_slice(&lab);
    }
}
