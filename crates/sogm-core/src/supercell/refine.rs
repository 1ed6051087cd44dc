//! Variance-driven refinement of supercells, in the spirit of the paper's "supercells
//! whose cell probabilities do not contradict each other".
//!
//! Two optional steps, in this order:
//!
//! 1. **Split.** A supercell whose population variance exceeds `split_variance` in any
//!    feature is split in two by 2-means on its features
//!    ([`kmeans`](crate::kmeans::kmeans), initialised at its cells with the smallest and
//!    largest value of its highest-variance feature; Lloyd iterations until stable, at
//!    most 20; values whose squared distances or sums overflow are compared and averaged
//!    correctly). Each 4-connected piece of the two halves becomes a supercell.
//!    Splitting repeats, at most `max_rounds` times, until no supercell exceeds the
//!    threshold or none can be split.
//! 2. **Merge.** Over the region adjacency graph, adjacent supercells whose mean feature
//!    vectors differ by less than `merge_difference` (largest absolute difference over the
//!    features) are merged. Edges are visited in increasing order of difference (ties by
//!    label), with the merged means (size-weighted, correct for means whose weighted
//!    sums overflow) recomputed after every merge, in repeated passes until a pass
//!    merges nothing.
//!
//! The result is renumbered `0..L` in raster order; it is deterministic.

use super::SupercellError;
use super::stats::{SupercellStats, check_labels};
use crate::far_scale::{FAR, FAR_INVERSE};

/// Settings of [`refine`].
///
/// # Example
/// ```
/// use sogm_core::supercell::refine::{refine, RefineParams};
/// // four supercells: two near 0 and two near 5; merging joins each pair
/// let mut labels = vec![0, 1, 2, 3];
/// let features = [0.0, 0.1, 5.0, 5.1];
/// let p = RefineParams { merge_difference: Some(0.5), ..Default::default() };
/// assert_eq!(refine(&mut labels, 1, 4, &features, 1, &p)?, 2);
/// assert_eq!(labels, [0, 0, 1, 1]);
/// assert_eq!(RefineParams::default().max_rounds, 8);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Split supercells with a feature variance above this (None: no splitting).
    pub split_variance: Option<f64>,
    /// Merge adjacent supercells whose means differ by less than this (None: no merging).
    pub merge_difference: Option<f64>,
    /// Most splitting rounds.
    pub max_rounds: usize,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            split_variance: None,
            merge_difference: None,
            max_rounds: 8,
        }
    }
}

fn relabel_components(labels: &mut [i32], h: usize, w: usize) -> usize {
    super::connectivity::enforce_connectivity(labels, h, w, 0, usize::MAX)
}

/// The cells of every label, grouped: label `l`'s cells are
/// `cells[start[l]..start[l + 1]]`, in increasing order.
struct CellsByLabel {
    start: Vec<usize>,
    cells: Vec<usize>,
}

/// Groups the cells of `labels` (`-1`: none) by label, given every label's size.
fn cells_by_label(labels: &[i32], size: &[usize]) -> CellsByLabel {
    let mut start = Vec::with_capacity(size.len() + 1);
    start.push(0);
    for &s in size {
        start.push(start.last().copied().unwrap_or(0) + s);
    }
    let mut fill = start.clone();
    let mut cells = vec![0; start.last().copied().unwrap_or(0)];
    for (i, &l) in labels.iter().enumerate() {
        if l >= 0 {
            let slot = &mut fill[l as usize];
            cells[*slot] = i;
            *slot += 1;
        }
    }
    CellsByLabel { start, cells }
}

/// Refines a segmentation (see the [module docs](self)); returns the number of labels.
///
/// # Errors
/// Mismatched sizes, non-finite features, negative or non-finite thresholds.
///
/// # Example
/// ```
/// use sogm_core::supercell::refine::{refine, RefineParams};
/// // One supercell over two flat halves: the split separates them.
/// let mut labels = vec![0; 8];
/// let features = [0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0];
/// let p = RefineParams { split_variance: Some(1.0), ..Default::default() };
/// assert_eq!(refine(&mut labels, 1, 8, &features, 1, &p)?, 2);
/// assert_eq!(labels, vec![0, 0, 0, 0, 1, 1, 1, 1]);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn refine(
    labels: &mut [i32],
    h: usize,
    w: usize,
    features: &[f64],
    c: usize,
    p: &RefineParams,
) -> Result<usize, SupercellError> {
    check_labels(labels, h, w, features, c)?;
    for (argument, v) in [
        ("split_variance", p.split_variance),
        ("merge_difference", p.merge_difference),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v >= 0.0)
        {
            return Err(SupercellError::InvalidArgument {
                argument,
                expected: "a finite threshold >= 0".into(),
                got: format!("{v}"),
            });
        }
    }
    let mut n = relabel_components(labels, h, w);
    if let Some(limit) = p.split_variance {
        for _ in 0..p.max_rounds {
            let stats = SupercellStats::compute(labels, h, w, features, c)?;
            let mut next = n as i32;
            let mut split_any = false;
            // The cells of every supercell, in increasing order, gathered once per round
            // (a scan of the whole grid per split supercell would be quadratic).
            let members = cells_by_label(labels, &stats.size);
            for l in 0..stats.n_labels {
                let var = &stats.var[l * c..(l + 1) * c];
                let (kmax, vmax) =
                    var.iter()
                        .enumerate()
                        .fold(
                            (0, f64::NEG_INFINITY),
                            |a, (k, &v)| if v > a.1 { (k, v) } else { a },
                        );
                if vmax <= limit || stats.size[l] < 2 {
                    continue;
                }
                let cells = &members.cells[members.start[l]..members.start[l + 1]];
                let (mut lo, mut hi) = (cells[0], cells[0]);
                for &i in cells {
                    if features[i * c + kmax] < features[lo * c + kmax] {
                        lo = i;
                    }
                    if features[i * c + kmax] > features[hi * c + kmax] {
                        hi = i;
                    }
                }
                // 2-means from those two cells, by the core's k-means: it compares and
                // averages values whose squared distances or sums overflow correctly.
                let data: Vec<f64> = cells
                    .iter()
                    .flat_map(|&i| features[i * c..(i + 1) * c].iter().copied())
                    .collect();
                let init = [
                    &features[lo * c..(lo + 1) * c],
                    &features[hi * c..(hi + 1) * c],
                ]
                .concat();
                let Ok(two) = crate::kmeans::kmeans(&data, c, &init, 20, 0.0) else {
                    continue; // not reached: the features are finite and the cells many
                };
                let side: Vec<bool> = two.labels.iter().map(|&k| k == 1).collect();
                if side.iter().all(|&s| s) || side.iter().all(|&s| !s) {
                    continue;
                }
                for (j, &i) in cells.iter().enumerate() {
                    if side[j] {
                        labels[i] = next;
                    }
                }
                next += 1;
                split_any = true;
            }
            n = relabel_components(labels, h, w);
            if !split_any {
                break;
            }
        }
    }
    if let Some(limit) = p.merge_difference {
        loop {
            let stats = SupercellStats::compute(labels, h, w, features, c)?;
            let mut parent: Vec<usize> = (0..stats.n_labels).collect();
            let mut size: Vec<f64> = stats.size.iter().map(|&s| s as f64).collect();
            let mut mean = stats.mean.clone();
            fn root(parent: &mut [usize], mut a: usize) -> usize {
                while parent[a] != a {
                    parent[a] = parent[parent[a]];
                    a = parent[a];
                }
                a
            }
            let diff = |mean: &[f64], a: usize, b: usize| -> f64 {
                (0..c)
                    .map(|k| (mean[a * c + k] - mean[b * c + k]).abs())
                    .fold(0.0, f64::max)
            };
            let mut edges: Vec<(f64, usize, usize)> = Vec::new();
            for a in 0..stats.n_labels {
                for &b in &stats.adjacency[a] {
                    if a < b {
                        edges.push((diff(&mean, a, b), a, b));
                    }
                }
            }
            edges.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
            let mut merged = false;
            for &(_, a, b) in &edges {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                if ra == rb || diff(&mean, ra, rb) >= limit {
                    continue;
                }
                let (keep, gone) = if ra < rb { (ra, rb) } else { (rb, ra) };
                let total = size[keep] + size[gone];
                for k in 0..c {
                    let (a, b) = (mean[keep * c + k], mean[gone * c + k]);
                    let merged = (a * size[keep] + b * size[gone]) / total;
                    // Means so large that their weighted sum overflows: the same sum on
                    // the means scaled by 2^-600 (exact), so that the merged mean stays
                    // between them and later edges see it, not infinity.
                    mean[keep * c + k] = if merged.is_finite() {
                        merged
                    } else {
                        (a * FAR * size[keep] + b * FAR * size[gone]) / total * FAR_INVERSE
                    };
                }
                size[keep] = total;
                parent[gone] = keep;
                merged = true;
            }
            if !merged {
                break;
            }
            for l in labels.iter_mut() {
                if *l >= 0 {
                    *l = root(&mut parent, *l as usize) as i32;
                }
            }
            n = relabel_components(labels, h, w);
        }
    }
    Ok(n)
}
