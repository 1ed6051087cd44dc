//! Per-supercell statistics, the clustered grid, and the topometric point cloud.
//!
//! For every label `0..L` of a label raster over an `(H, W, F)` feature grid:
//! size, centroid (in cell coordinates, the mean of the cell centres `(ix + 0.5,
//! iy + 0.5)`), mean and population variance of each feature, bounding box, and the
//! labels it touches (4-neighbour adjacency). Cells labelled `-1` are ignored.
//!
//! The **clustered grid** gives every cell its supercell's mean (the paper's "each cell
//! reads its supercell's statistics"); the **point cloud** keeps one point per supercell
//! (its centroid and statistics) and forgets the shape; [`PointCloud::nearest`] finds the
//! supercell point closest to many query points through a uniform bucket grid.

use super::SupercellError;
use crate::far_scale::{FAR, FAR_INVERSE, SquaredDistance};

/// Statistics of every supercell of a segmentation.
///
/// # Example
/// ```
/// use sogm_core::supercell::SupercellStats;
/// // a 2 x 2 grid of two features, the left column label 0, the right label 1
/// let labels = [0, 1, 0, 1];
/// let features = [0.1, 0.2, 0.9, 0.8, 0.3, 0.2, 0.7, 0.8];
/// let s = SupercellStats::compute(&labels, 2, 2, &features, 2)?;
/// assert_eq!((s.n_labels, s.n_features, s.size.as_slice()), (2, 2, &[2, 2][..]));
/// assert!((s.mean[0] - 0.2).abs() < 1e-12 && (s.mean[3] - 0.8).abs() < 1e-12); // (L, F)
/// assert_eq!(s.bbox[1], [1, 0, 1, 1]);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SupercellStats {
    /// Number of supercells `L`.
    pub n_labels: usize,
    /// Features per cell `F`.
    pub n_features: usize,
    /// Cells per supercell, `(L,)`.
    pub size: Vec<usize>,
    /// Centroids `(x, y)` in cell units (cell centres at `+0.5`), `(L, 2)`.
    pub centroid: Vec<[f64; 2]>,
    /// Mean feature vectors, `(L, F)` row-major.
    pub mean: Vec<f64>,
    /// Population variances of the features, `(L, F)` row-major.
    pub var: Vec<f64>,
    /// Bounding boxes `[ix_min, iy_min, ix_max, iy_max]` (inclusive), `(L, 4)`.
    pub bbox: Vec<[usize; 4]>,
    /// Sorted labels of the 4-adjacent supercells of each supercell.
    pub adjacency: Vec<Vec<usize>>,
}

pub(crate) fn check_labels(
    labels: &[i32],
    h: usize,
    w: usize,
    features: &[f64],
    c: usize,
) -> Result<usize, SupercellError> {
    if h == 0 || w == 0 || c == 0 {
        return Err(SupercellError::InvalidArgument {
            argument: "features",
            expected: "an (H, W, F) grid with H, W, F >= 1".into(),
            got: format!("({h}, {w}, {c})"),
        });
    }
    if labels.len() != h * w {
        return Err(SupercellError::LengthMismatch {
            argument: "labels",
            expected: h * w,
            got: labels.len(),
        });
    }
    if features.len() != h * w * c {
        return Err(SupercellError::LengthMismatch {
            argument: "features",
            expected: h * w * c,
            got: features.len(),
        });
    }
    if let Some(i) = labels.iter().position(|&l| l < -1) {
        return Err(SupercellError::InvalidArgument {
            argument: "labels",
            expected: "labels >= 0, or -1 for cells outside every supercell".into(),
            got: format!("{} at flat index {i}", labels[i]),
        });
    }
    if let Some(i) = features.iter().position(|v| !v.is_finite()) {
        return Err(SupercellError::NonFinite {
            argument: "features",
            index: i,
        });
    }
    Ok(labels
        .iter()
        .copied()
        .max()
        .map_or(0, |m| (m + 1).max(0) as usize))
}

impl SupercellStats {
    /// Computes the statistics of `labels` (`(H, W)`) over `features` (`(H, W, F)`).
    ///
    /// # Errors
    /// Mismatched sizes, labels below `-1`, non-finite features.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::SupercellStats;
    /// let labels = [0, 0, 1, 1];
    /// let features = [1.0, 3.0, 10.0, 10.0];
    /// let s = SupercellStats::compute(&labels, 1, 4, &features, 1)?;
    /// assert_eq!((s.size.clone(), s.mean.clone(), s.var.clone()), (vec![2, 2], vec![2.0, 10.0], vec![1.0, 0.0]));
    /// assert_eq!(s.centroid[1], [3.0, 0.5]);
    /// assert_eq!(s.adjacency, vec![vec![1], vec![0]]);
    /// # Ok::<(), sogm_core::supercell::SupercellError>(())
    /// ```
    pub fn compute(
        labels: &[i32],
        h: usize,
        w: usize,
        features: &[f64],
        c: usize,
    ) -> Result<Self, SupercellError> {
        let l_n = check_labels(labels, h, w, features, c)?;
        let mut size = vec![0usize; l_n];
        let mut sx = vec![0.0; l_n];
        let mut sy = vec![0.0; l_n];
        let mut mean = vec![0.0; l_n * c];
        let mut bbox = vec![[usize::MAX, usize::MAX, 0, 0]; l_n];
        let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); l_n];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let l = labels[i];
                if l < 0 {
                    continue;
                }
                let l = l as usize;
                size[l] += 1;
                sx[l] += x as f64 + 0.5;
                sy[l] += y as f64 + 0.5;
                for k in 0..c {
                    mean[l * c + k] += features[i * c + k];
                }
                let b = &mut bbox[l];
                b[0] = b[0].min(x);
                b[1] = b[1].min(y);
                b[2] = b[2].max(x);
                b[3] = b[3].max(y);
                for j in [(x + 1 < w).then(|| i + 1), (y + 1 < h).then(|| i + w)]
                    .into_iter()
                    .flatten()
                {
                    let o = labels[j];
                    if o >= 0 && o as usize != l {
                        adjacency[l].push(o as usize);
                        adjacency[o as usize].push(l);
                    }
                }
            }
        }
        // Features so large that a sum overflows: that sum again on the values scaled by
        // 2^-600 (exact), so that the mean stays within its values.
        let mean_scaled =
            rescale_overflowed_sums(labels, c, &mut mean, |i, k| features[i * c + k] * FAR);
        for (l, &n) in size.iter().enumerate() {
            if n > 0 {
                for k in 0..c {
                    let m = &mut mean[l * c + k];
                    *m /= n as f64;
                    if mean_scaled.as_ref().is_some_and(|a| a[l * c + k]) {
                        *m *= FAR_INVERSE;
                    }
                }
            }
        }
        // Two-pass variance (numerically stable).
        let mut var = vec![0.0; l_n * c];
        for (i, &l) in labels.iter().enumerate() {
            if l < 0 {
                continue;
            }
            let l = l as usize;
            for k in 0..c {
                let d = features[i * c + k] - mean[l * c + k];
                var[l * c + k] += d * d;
            }
        }
        // Deviations whose squares overflow: their sum again on the deviations scaled by
        // 2^-600, so that a variance within the range of f64 comes out finite.
        let var_scaled = rescale_overflowed_sums(labels, c, &mut var, |i, k| {
            let l = labels[i] as usize;
            let d = (features[i * c + k] - mean[l * c + k]) * FAR;
            d * d
        });
        let centroid = (0..l_n)
            .map(|l| {
                if size[l] > 0 {
                    let n = size[l] as f64;
                    for k in 0..c {
                        let v = &mut var[l * c + k];
                        *v /= n;
                        if var_scaled.as_ref().is_some_and(|a| a[l * c + k]) {
                            *v = *v * FAR_INVERSE * FAR_INVERSE;
                        }
                    }
                    [sx[l] / n, sy[l] / n]
                } else {
                    [f64::NAN, f64::NAN]
                }
            })
            .collect();
        for a in adjacency.iter_mut() {
            a.sort_unstable();
            a.dedup();
        }
        for b in bbox.iter_mut() {
            if b[0] == usize::MAX {
                *b = [0, 0, 0, 0];
            }
        }
        Ok(Self {
            n_labels: l_n,
            n_features: c,
            size,
            centroid,
            mean,
            var,
            bbox,
            adjacency,
        })
    }

    /// The clustered grid `(H, W, F)`: every cell carries its supercell's mean; cells
    /// labelled `-1` get `fill`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::SupercellStats;
    /// let labels = [0, 0, 1, -1];
    /// let s = SupercellStats::compute(&labels, 1, 4, &[1.0, 3.0, 10.0, 7.0], 1)?;
    /// assert_eq!(s.clustered(&labels, -1.0), vec![2.0, 2.0, 10.0, -1.0]);
    /// # Ok::<(), sogm_core::supercell::SupercellError>(())
    /// ```
    pub fn clustered(&self, labels: &[i32], fill: f64) -> Vec<f64> {
        let c = self.n_features;
        let mut out = Vec::with_capacity(labels.len() * c);
        for &l in labels {
            if l < 0 || l as usize >= self.n_labels {
                out.extend(std::iter::repeat_n(fill, c));
            } else {
                out.extend_from_slice(&self.mean[l as usize * c..(l as usize + 1) * c]);
            }
        }
        out
    }

    /// The topometric point cloud: one point per (non-empty) supercell at its centroid.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::SupercellStats;
    /// // Two supercells of a 1 x 4 strip; centroids in cell units (cell centres at +0.5).
    /// let s = SupercellStats::compute(&[0, 0, 1, 1], 1, 4, &[0.0; 4], 1)?;
    /// let cloud = s.point_cloud();
    /// assert_eq!(cloud.points(), &[[1.0, 0.5], [3.0, 0.5]]);
    /// let i = cloud.nearest([2.2, 0.0]).unwrap();
    /// assert_eq!(cloud.labels()[i], 1); // nearer to the second centroid, whatever the shapes
    /// # Ok::<(), sogm_core::supercell::SupercellError>(())
    /// ```
    pub fn point_cloud(&self) -> PointCloud {
        let labels: Vec<usize> = (0..self.n_labels).filter(|&l| self.size[l] > 0).collect();
        let points: Vec<[f64; 2]> = labels.iter().map(|&l| self.centroid[l]).collect();
        PointCloud::new(points, labels)
    }
}

/// Sums `term(i, k)` over the cells `i` of every label again for the entries of `sums`
/// (`(L, F)`) that overflowed, in place; returns which entries were summed again, or
/// `None` (and allocates nothing) when no sum overflowed, the ordinary case.
fn rescale_overflowed_sums(
    labels: &[i32],
    c: usize,
    sums: &mut [f64],
    term: impl Fn(usize, usize) -> f64,
) -> Option<Vec<bool>> {
    if sums.iter().all(|s| s.is_finite()) {
        return None;
    }
    let again: Vec<bool> = sums.iter().map(|s| !s.is_finite()).collect();
    for (e, s) in sums.iter_mut().enumerate() {
        if again[e] {
            *s = 0.0;
        }
    }
    for (i, &l) in labels.iter().enumerate() {
        if l < 0 {
            continue;
        }
        for k in 0..c {
            let e = l as usize * c + k;
            if again[e] {
                sums[e] += term(i, k);
            }
        }
    }
    Some(again)
}

/// Points with a label each and a bucket grid for nearest-point queries.
///
/// # Example
/// ```
/// use sogm_core::supercell::SupercellStats;
/// let labels = [0, 0, 1, 1];
/// let s = SupercellStats::compute(&labels, 1, 4, &[0.1, 0.1, 0.9, 0.9], 1)?;
/// let cloud = s.point_cloud(); // one point per supercell, at its centroid
/// assert_eq!(cloud.points(), [[1.0, 0.5], [3.0, 0.5]]);
/// let i = cloud.nearest([2.6, 0.5]).unwrap();
/// assert_eq!(cloud.labels()[i], 1);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PointCloud {
    points: Vec<[f64; 2]>,
    labels: Vec<usize>,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
}

impl PointCloud {
    /// Builds the cloud and its bucket grid (about one point per bucket); `labels[i]` is
    /// the label of `points[i]`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::PointCloud;
    /// let cloud = PointCloud::new(vec![[0.0, 0.0], [5.0, 5.0], [9.0, 1.0]], vec![7, 8, 9]);
    /// assert_eq!(cloud.nearest([8.0, 0.0]), Some(2));
    /// assert_eq!(PointCloud::new(vec![], vec![]).nearest([0.0, 0.0]), None);
    /// ```
    pub fn new(points: Vec<[f64; 2]>, labels: Vec<usize>) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &points {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        if points.is_empty() {
            lo = [0.0; 2];
            hi = [1.0; 2];
        }
        let extent = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
        // About one point per bucket, also when the points lie on a line (then the area
        // says nothing: one bucket per point along the longer side).
        let n = points.len().max(1) as f64;
        let longer = extent[0].max(extent[1]);
        let cell = ((extent[0] * extent[1]) / n)
            .sqrt()
            .max(longer / n)
            .max(longer / 4096.0)
            .max(1e-9);
        let nx = ((extent[0] / cell).floor() as usize + 1).min(4096);
        let ny = ((extent[1] / cell).floor() as usize + 1).min(4096);
        let mut buckets = vec![Vec::new(); nx * ny];
        for (i, p) in points.iter().enumerate() {
            let bx = (((p[0] - lo[0]) / cell) as usize).min(nx - 1);
            let by = (((p[1] - lo[1]) / cell) as usize).min(ny - 1);
            buckets[by * nx + bx].push(i as u32);
        }
        Self {
            points,
            labels,
            origin: lo,
            cell,
            nx,
            ny,
            buckets,
        }
    }

    /// The points.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::PointCloud;
    /// let cloud = PointCloud::new(vec![[0.0, 0.0], [2.0, 1.0]], vec![4, 9]);
    /// assert_eq!(cloud.points(), [[0.0, 0.0], [2.0, 1.0]]);
    /// ```
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// The label of every point.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::PointCloud;
    /// let cloud = PointCloud::new(vec![[0.0, 0.0], [2.0, 1.0]], vec![4, 9]);
    /// assert_eq!(cloud.labels(), [4, 9]);
    /// ```
    pub fn labels(&self) -> &[usize] {
        &self.labels
    }

    /// Index (into [`points`](Self::points)) of the point nearest to `q` (lowest index on
    /// ties), or `None` for an empty cloud. Searches rings of buckets outwards until no
    /// closer point can remain. Coordinates so large that a squared distance would
    /// overflow (beyond about 1e154) are compared after an exact scaling by 2^-600.
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::PointCloud;
    /// // a brute-force check on a few hundred points
    /// let points: Vec<[f64; 2]> = (0..300).map(|i| [((i * 37) % 101) as f64, ((i * 53) % 97) as f64 * 0.5]).collect();
    /// let cloud = PointCloud::new(points.clone(), (0..300).collect());
    /// let q = [33.3, 12.1];
    /// let d = |p: &[f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    /// let best = (0..300).min_by(|&a, &b| d(&points[a]).total_cmp(&d(&points[b]))).unwrap();
    /// assert_eq!(d(&points[cloud.nearest(q).unwrap()]), d(&points[best]));
    /// ```
    pub fn nearest(&self, q: [f64; 2]) -> Option<usize> {
        if self.points.is_empty() {
            return None;
        }
        let bx = ((q[0] - self.origin[0]) / self.cell).floor();
        let by = ((q[1] - self.origin[1]) / self.cell).floor();
        let clamp = |v: f64, n: usize| v.clamp(0.0, (n - 1) as f64) as i64;
        let (cx, cy) = (clamp(bx, self.nx), clamp(by, self.ny));
        let mut best: Option<(SquaredDistance, usize)> = None;
        let max_ring = self.nx.max(self.ny) as i64;
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        for r in 0..=max_ring {
            // The ring's buckets inside the grid: its top and bottom rows whole, the two
            // side columns between them.
            for yy in (cy - r).max(0)..=(cy + r).min(ny - 1) {
                let whole_row = (yy - cy).abs() == r;
                let columns = if whole_row {
                    ((cx - r).max(0)..=(cx + r).min(nx - 1)).step_by(1)
                } else {
                    // Only cx - r and cx + r (one of them when r = 0 cannot happen here).
                    let lo = cx - r;
                    let step = (2 * r) as usize;
                    (lo..=cx + r).step_by(step.max(1))
                };
                for xx in columns {
                    if xx < 0 || xx >= nx {
                        continue;
                    }
                    for &i in &self.buckets[yy as usize * self.nx + xx as usize] {
                        let p = self.points[i as usize];
                        let d = SquaredDistance::between(&p, &q);
                        let better = match best {
                            None => true,
                            Some((bd, bi)) => d.cmp(&bd).then((i as usize).cmp(&bi)).is_lt(),
                        };
                        if better {
                            best = Some((d, i as usize));
                        }
                    }
                }
            }
            // Points not yet seen lie in rings beyond r: at least r buckets from q (q lies
            // in, or projects onto, the centre bucket), less the rounding of the bucket
            // indices (far below a millionth of a bucket). Only a point strictly nearer
            // than that ends the search: one as near could be a tie of lower index.
            if let Some((bd, _)) = best {
                let bound = (r as f64 - 1e-6).max(0.0) * self.cell;
                if bd.is_below_square_of(bound) {
                    break;
                }
            }
        }
        best.map(|b| b.1)
    }
}
