//! Quality of a segmentation against a ground-truth label raster.
//!
//! All functions take `(H, W)` row-major rasters; cells whose segment label is `-1` are
//! left out of every sum. With `N` the number of cells counted:
//!
//! - **Achievable segmentation accuracy** `ASA = sum_s max_g |s ∩ g| / N`: the accuracy
//!   of the best labelling that is constant on each supercell.
//! - **Undersegmentation error** (Neubert & Protzel 2012)
//!   `UE = sum_g sum_{s ∩ g ≠ ∅} min(|s ∩ g|, |s \ g|) / N`.
//! - **Boundary recall** with tolerance `t` cells: the fraction of ground-truth boundary
//!   cells with a segment boundary cell within Chebyshev distance `t`. A boundary cell has
//!   a 4-neighbour of another label.
//! - **Explained variation** (Moore et al. 2008)
//!   `EV = sum_s |s| |mu_s - mu|^2 / sum_i |x_i - mu|^2` over the features.
//! - **Compactness** (Schick et al. 2012) `CO = sum_s |s| / N * 4 pi A_s / P_s^2`, with
//!   the area `A_s` in cells and the perimeter `P_s` in cell edges.

use super::SupercellError;
use super::stats::{SupercellStats, check_labels};

fn check_pair(seg: &[i32], truth: &[i32], h: usize, w: usize) -> Result<(), SupercellError> {
    for (argument, v) in [("labels", seg), ("truth", truth)] {
        if v.len() != h * w {
            return Err(SupercellError::LengthMismatch {
                argument,
                expected: h * w,
                got: v.len(),
            });
        }
    }
    if let Some(i) = truth.iter().position(|&t| t < 0) {
        return Err(SupercellError::InvalidArgument {
            argument: "truth",
            expected: "non-negative ground-truth labels".into(),
            got: format!("{} at flat index {i}", truth[i]),
        });
    }
    Ok(())
}

/// `(segment, truth) -> count` of cells, with the sizes of both.
fn overlaps(seg: &[i32], truth: &[i32]) -> (std::collections::HashMap<(i32, i32), usize>, usize) {
    let mut m = std::collections::HashMap::new();
    let mut n = 0;
    for (&s, &t) in seg.iter().zip(truth) {
        if s >= 0 {
            *m.entry((s, t)).or_insert(0) += 1;
            n += 1;
        }
    }
    (m, n)
}

/// Achievable segmentation accuracy.
///
/// # Example
/// ```
/// use sogm_core::supercell::metrics::achievable_segmentation_accuracy as asa;
/// assert_eq!(asa(&[0, 0, 1, 1], &[0, 1, 1, 1], 1, 4)?, 0.75);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn achievable_segmentation_accuracy(
    seg: &[i32],
    truth: &[i32],
    h: usize,
    w: usize,
) -> Result<f64, SupercellError> {
    check_pair(seg, truth, h, w)?;
    let (m, n) = overlaps(seg, truth);
    let mut best: std::collections::HashMap<i32, usize> = std::collections::HashMap::new();
    for (&(s, _), &c) in &m {
        let b = best.entry(s).or_insert(0);
        *b = (*b).max(c);
    }
    Ok(best.values().sum::<usize>() as f64 / n.max(1) as f64)
}

/// Undersegmentation error (Neubert & Protzel).
///
/// # Errors
/// `labels` or `truth` not of `h * w` labels, a negative ground-truth label.
///
/// # Example
/// ```
/// use sogm_core::supercell::metrics::undersegmentation_error as ue;
/// // Segment 0 straddles the truth's boundary by one cell of two: it leaks 1 cell each way.
/// assert_eq!(ue(&[0, 0, 1, 1], &[0, 1, 1, 1], 1, 4)?, 0.5);
/// assert_eq!(ue(&[0, 1, 1, 1], &[0, 1, 1, 1], 1, 4)?, 0.0);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn undersegmentation_error(
    seg: &[i32],
    truth: &[i32],
    h: usize,
    w: usize,
) -> Result<f64, SupercellError> {
    check_pair(seg, truth, h, w)?;
    let (m, n) = overlaps(seg, truth);
    let mut size: std::collections::HashMap<i32, usize> = std::collections::HashMap::new();
    for (&(s, _), &c) in &m {
        *size.entry(s).or_insert(0) += c;
    }
    let total: usize = m.iter().map(|(&(s, _), &c)| c.min(size[&s] - c)).sum();
    Ok(total as f64 / n.max(1) as f64)
}

fn boundary_cells(l: &[i32], h: usize, w: usize) -> Vec<bool> {
    let mut b = vec![false; h * w];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if (x + 1 < w && l[i + 1] != l[i]) || (y + 1 < h && l[i + w] != l[i]) {
                b[i] = true;
            }
            if (x > 0 && l[i - 1] != l[i]) || (y > 0 && l[i - w] != l[i]) {
                b[i] = true;
            }
        }
    }
    b
}

/// Boundary recall with a tolerance of `tol` cells.
///
/// # Errors
/// `labels` or `truth` not of `h * w` labels, a negative ground-truth label.
///
/// # Example
/// ```
/// use sogm_core::supercell::metrics::boundary_recall;
/// // The truth's boundary cells are 0 and 1, the segmentation's 1 and 2.
/// let (seg, truth) = ([0, 0, 1, 1], [0, 1, 1, 1]);
/// assert_eq!(boundary_recall(&seg, &truth, 1, 4, 0)?, 0.5);
/// assert_eq!(boundary_recall(&seg, &truth, 1, 4, 1)?, 1.0);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn boundary_recall(
    seg: &[i32],
    truth: &[i32],
    h: usize,
    w: usize,
    tol: usize,
) -> Result<f64, SupercellError> {
    check_pair(seg, truth, h, w)?;
    let sb = boundary_cells(seg, h, w);
    let tb = boundary_cells(truth, h, w);
    // Dilate the segment boundaries by `tol` (separable max filter, Chebyshev distance).
    let mut rows = vec![false; h * w];
    for y in 0..h {
        let mut last: Option<usize> = None;
        let mut next_at = vec![usize::MAX; w];
        let mut nxt: Option<usize> = None;
        for x in (0..w).rev() {
            if sb[y * w + x] {
                nxt = Some(x);
            }
            next_at[x] = nxt.unwrap_or(usize::MAX);
        }
        for x in 0..w {
            if sb[y * w + x] {
                last = Some(x);
            }
            let near_left = last.is_some_and(|l| x - l <= tol);
            let near_right = next_at[x] != usize::MAX && next_at[x] - x <= tol;
            rows[y * w + x] = near_left || near_right;
        }
    }
    let mut hits = 0usize;
    let mut total = 0usize;
    for y in 0..h {
        for x in 0..w {
            if !tb[y * w + x] {
                continue;
            }
            total += 1;
            let (y0, y1) = (y.saturating_sub(tol), (y + tol).min(h - 1));
            if (y0..=y1).any(|yy| rows[yy * w + x]) {
                hits += 1;
            }
        }
    }
    Ok(if total == 0 {
        1.0
    } else {
        hits as f64 / total as f64
    })
}

/// Explained variation of `features` (`(H, W, F)`, `F = c`) by the segmentation.
///
/// # Errors
/// `labels` or `features` of the wrong length, labels below -1, non-finite features.
///
/// # Example
/// ```
/// use sogm_core::supercell::metrics::explained_variation as ev;
/// let seg = [0, 0, 1, 1];
/// assert_eq!(ev(&seg, 1, 4, &[0.0, 0.0, 2.0, 2.0], 1)?, 1.0); // the segments are the variation
/// assert_eq!(ev(&seg, 1, 4, &[0.0, 2.0, 0.0, 2.0], 1)?, 0.0); // they explain none of it
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn explained_variation(
    seg: &[i32],
    h: usize,
    w: usize,
    features: &[f64],
    c: usize,
) -> Result<f64, SupercellError> {
    let stats = SupercellStats::compute(seg, h, w, features, c)?;
    let mut mu = vec![0.0; c];
    let mut n = 0.0;
    for (i, &l) in seg.iter().enumerate() {
        if l >= 0 {
            n += 1.0;
            for k in 0..c {
                mu[k] += features[i * c + k];
            }
        }
    }
    mu.iter_mut().for_each(|m| *m /= n);
    let mut total = 0.0;
    for (i, &l) in seg.iter().enumerate() {
        if l >= 0 {
            total += (0..c)
                .map(|k| (features[i * c + k] - mu[k]).powi(2))
                .sum::<f64>();
        }
    }
    let explained: f64 = (0..stats.n_labels)
        .map(|l| {
            stats.size[l] as f64
                * (0..c)
                    .map(|k| (stats.mean[l * c + k] - mu[k]).powi(2))
                    .sum::<f64>()
        })
        .sum();
    Ok(if total > 0.0 { explained / total } else { 1.0 })
}

/// Compactness (Schick et al.).
///
/// # Errors
/// `labels` not of `h * w` labels, or labels below -1.
///
/// # Example
/// ```
/// use sogm_core::supercell::metrics::compactness;
/// // One 2 x 2 square: area 4, perimeter 8, so 4 pi 4 / 64 = pi / 4.
/// let co = compactness(&[0, 0, 0, 0], 2, 2)?;
/// assert!((co - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
/// assert!(compactness(&[0, 1, 0, 1], 2, 2)? < co); // two 1 x 2 strips
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn compactness(seg: &[i32], h: usize, w: usize) -> Result<f64, SupercellError> {
    let l_n = check_labels(seg, h, w, &vec![0.0; h * w], 1)?;
    let mut area = vec![0usize; l_n];
    let mut perimeter = vec![0usize; l_n];
    let mut n = 0usize;
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let l = seg[i];
            if l < 0 {
                continue;
            }
            n += 1;
            area[l as usize] += 1;
            let edges = [
                x == 0 || seg[i - 1] != l,
                x + 1 == w || seg[i + 1] != l,
                y == 0 || seg[i - w] != l,
                y + 1 == h || seg[i + w] != l,
            ];
            perimeter[l as usize] += edges.iter().filter(|&&e| e).count();
        }
    }
    Ok((0..l_n)
        .filter(|&l| area[l] > 0)
        .map(|l| {
            let a = area[l] as f64;
            let p = perimeter[l] as f64;
            a / n as f64 * 4.0 * std::f64::consts::PI * a / (p * p)
        })
        .sum())
}
