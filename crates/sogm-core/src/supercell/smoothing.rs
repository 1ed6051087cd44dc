//! Gaussian smoothing of a multi-channel grid, the optional first step of SLIC.
//!
//! Each channel is convolved with a sampled Gaussian along y, then along x (the filter is
//! separable). As in scipy's `gaussian_filter` (which scikit-image's `slic(sigma=...)`
//! uses): the kernel is truncated at `4 sigma` (radius `floor(4 sigma + 0.5)` cells),
//! sampled at the integers and normalised to sum 1, and the grid is extended beyond its
//! border by mirroring about the border (`d c b a | a b c d | d c b a`, scipy's
//! `"reflect"`), so a constant grid stays constant.

use super::SupercellError;

/// Truncation of the Gaussian kernel, in standard deviations.
pub const TRUNCATE: f64 = 4.0;

/// Largest kernel radius in cells (a width of about 250 000 cells): wider kernels are
/// refused rather than allocated.
pub const MAX_RADIUS: usize = 1 << 20;

/// The normalised kernel `exp(-x^2 / (2 sigma^2))`, `x = -r..=r`, `r = floor(4 sigma +
/// 0.5)`; `[1.0]` for `sigma = 0`.
///
/// # Example
/// ```
/// use sogm_core::supercell::smoothing::gaussian_kernel;
/// let k = gaussian_kernel(1.0);
/// assert_eq!(k.len(), 9);
/// assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-15);
/// assert_eq!(gaussian_kernel(0.0), vec![1.0]);
/// ```
pub fn gaussian_kernel(sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let radius = (TRUNCATE * sigma + 0.5) as i64;
    let k: Vec<f64> = (-radius..=radius)
        .map(|x| (-0.5 / (sigma * sigma) * (x * x) as f64).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    k.into_iter().map(|v| v / sum).collect()
}

/// The taps `(offset, weight)` of `kernel` on an axis of length `n`: the kernel itself,
/// or, when it is wider than the mirrored period `2 n`, folded onto that period (the
/// extension repeats every `2 n` cells), so that the work stays `O(n)` per cell.
fn taps(kernel: &[f64], n: usize) -> Vec<(i64, f64)> {
    let r = (kernel.len() / 2) as i64;
    let period = 2 * n as i64;
    if (kernel.len() as i64) <= period {
        return kernel
            .iter()
            .enumerate()
            .map(|(t, &k)| (t as i64 - r, k))
            .collect();
    }
    let mut folded = vec![0.0; period as usize];
    for (t, &k) in kernel.iter().enumerate() {
        folded[(t as i64 - r).rem_euclid(period) as usize] += k;
    }
    folded
        .into_iter()
        .enumerate()
        .map(|(u, k)| (u as i64, k))
        .collect()
}

/// Index `i` of an axis of length `n` extended by mirroring about its borders.
#[inline]
fn reflect(i: i64, n: i64) -> usize {
    let m = i.rem_euclid(2 * n);
    (if m >= n { 2 * n - 1 - m } else { m }) as usize
}

/// Smooths an `(H, W, C)` row-major grid in place with Gaussians of `sigma = [sigma_y,
/// sigma_x]` cells (see the [module docs](self)); a zero width leaves that axis alone.
///
/// # Errors
/// Sizes that do not match, or widths that are negative or not finite.
///
/// # Example
/// ```
/// use sogm_core::supercell::smoothing::gaussian_filter;
/// // A single bright cell spreads into its neighbours; the total is kept.
/// let mut g = vec![0.0; 7 * 7];
/// g[3 * 7 + 3] = 1.0;
/// gaussian_filter(&mut g, 7, 7, 1, [1.0, 1.0])?;
/// assert!(g[3 * 7 + 3] < 0.2 && g[3 * 7 + 4] > 0.05);
/// assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-3);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn gaussian_filter(
    grid: &mut [f64],
    h: usize,
    w: usize,
    c: usize,
    sigma: [f64; 2],
) -> Result<(), SupercellError> {
    if grid.len() != h * w * c {
        return Err(SupercellError::LengthMismatch {
            argument: "image",
            expected: h * w * c,
            got: grid.len(),
        });
    }
    if let Some(s) = sigma
        .iter()
        .find(|s| !(s.is_finite() && **s >= 0.0 && TRUNCATE * **s + 0.5 < MAX_RADIUS as f64))
    {
        return Err(SupercellError::InvalidArgument {
            argument: "sigma",
            expected: format!(
                "finite widths >= 0 and below {} cells",
                (MAX_RADIUS as f64 - 0.5) / TRUNCATE
            ),
            got: format!("{s}"),
        });
    }
    if grid.is_empty() {
        return Ok(()); // nothing to smooth (and no row to walk)
    }
    // Along y: rows of the row-major grid are contiguous runs of `w c` values.
    if sigma[0] > 0.0 {
        let taps = taps(&gaussian_kernel(sigma[0]), h);
        let row = w * c;
        let source = grid.to_vec();
        for (y, out) in grid.chunks_exact_mut(row).enumerate() {
            out.fill(0.0);
            for &(offset, k) in &taps {
                let yy = reflect(y as i64 + offset, h as i64);
                for (o, v) in out.iter_mut().zip(&source[yy * row..(yy + 1) * row]) {
                    *o += k * v;
                }
            }
        }
    }
    // Along x, one row at a time.
    if sigma[1] > 0.0 {
        let taps = taps(&gaussian_kernel(sigma[1]), w);
        let mut source = vec![0.0; w * c];
        for out in grid.chunks_exact_mut(w * c) {
            source.copy_from_slice(out);
            out.fill(0.0);
            for x in 0..w {
                let o = &mut out[x * c..(x + 1) * c];
                for &(offset, k) in &taps {
                    let xx = reflect(x as i64 + offset, w as i64);
                    for (o, v) in o.iter_mut().zip(&source[xx * c..(xx + 1) * c]) {
                        *o += k * v;
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_repeats_the_border_cell_then_walks_back() {
        let idx: Vec<usize> = (-4..8).map(|i| reflect(i, 4)).collect();
        assert_eq!(idx, vec![3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0]);
        // Narrower than the kernel: the mirror is applied again.
        assert_eq!(
            (-3..4).map(|i| reflect(i, 2)).collect::<Vec<_>>(),
            vec![1, 1, 0, 0, 1, 1, 0]
        );
    }

    #[test]
    fn a_constant_grid_stays_constant_and_the_filter_is_separable() {
        let (h, w, c) = (5, 9, 2);
        let mut g = vec![0.7; h * w * c];
        gaussian_filter(&mut g, h, w, c, [2.5, 1.5]).expect("filter");
        assert!(g.iter().all(|v| (v - 0.7).abs() < 1e-14));
        // y then x equals x then y (up to rounding), and each channel is on its own.
        let grid: Vec<f64> = (0..h * w * c).map(|i| ((i * 37) % 11) as f64).collect();
        let (mut both, mut xy) = (grid.clone(), grid.clone());
        gaussian_filter(&mut both, h, w, c, [1.0, 2.0]).expect("filter");
        gaussian_filter(&mut xy, h, w, c, [0.0, 2.0]).expect("x");
        gaussian_filter(&mut xy, h, w, c, [1.0, 0.0]).expect("y");
        assert!(both.iter().zip(&xy).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(gaussian_filter(&mut xy, h, w, c, [-1.0, 0.0]).is_err());
        assert!(gaussian_filter(&mut xy, h, w, c, [0.0, 1e9]).is_err()); // not allocated
        // A kernel far wider than the grid, folded onto the mirrored period: the same
        // result as the kernel itself.
        let wide = gaussian_kernel(30.0);
        let direct = |i: i64, n: i64, src: &[f64]| -> f64 {
            let r = (wide.len() / 2) as i64;
            (0..wide.len())
                .map(|t| wide[t] * src[reflect(i + t as i64 - r, n)])
                .sum()
        };
        let line: Vec<f64> = (0..7).map(|i| (i * i) as f64).collect();
        let mut smoothed = line.clone();
        gaussian_filter(&mut smoothed, 1, 7, 1, [0.0, 30.0]).expect("filter");
        for (i, v) in smoothed.iter().enumerate() {
            assert!((v - direct(i as i64, 7, &line)).abs() < 1e-12);
        }
        assert!(gaussian_filter(&mut xy[1..], h, w, c, [1.0, 0.0]).is_err());
        // Empty grids of every kind are left alone.
        for (h, w, c) in [(0, 4, 2), (4, 0, 2), (4, 4, 0)] {
            gaussian_filter(&mut [], h, w, c, [1.0, 1.0]).expect("empty");
        }
    }
}
