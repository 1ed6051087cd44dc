//! Paths through a grid: the steps of a planned trajectory, in order.
//!
//! A path is a polyline in world coordinates. [`traverse_path`] walks each segment with the
//! exact cell traversal ([`crate::grid::CellTraversal`]) and lists the
//! cells in the order the path enters them; a cell is listed again only when the path
//! leaves it and comes back (consecutive repeats, for example at a joint of two segments,
//! are dropped). Each step carries its distance along the path: the distance from the
//! start to the projection of the cell centre onto the segment that entered the cell.
//!
//! The observation of a step is read by the caller from one of the paper's sources (the
//! cell's own probabilities, its supercell's statistics, or the nearest supercell point);
//! its true class from a class raster with [`classes_at`].

use crate::grid::{CellTraversal, GridError, GridGeometry};

/// The steps of a path: cells in order and their distance along the path.
///
/// # Example
/// ```
/// use sogm_core::grid::GridGeometry;
/// use sogm_core::path::traverse_path;
/// let g = GridGeometry::new(20, 20, 0.05, [0.0, 0.0])?; // 1 m square at 5 cm
/// let steps = traverse_path(&g, &[[0.025, 0.025], [0.525, 0.025]])?;
/// assert_eq!(steps.cells.len(), steps.distance.len());
/// assert_eq!((steps.cells[0], *steps.cells.last().unwrap()), ((0, 0), (10, 0)));
/// assert!(steps.distance.windows(2).all(|d| d[1] > d[0])); // each cell once, in order
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PathSteps {
    /// `(ix, iy)` of each step.
    pub cells: Vec<(usize, usize)>,
    /// Distance along the path of each step, in metres.
    pub distance: Vec<f64>,
}

/// Lists the cells a polyline passes, in order (see the [module docs](self)).
///
/// # Errors
/// Fewer than one point, non-finite coordinates, or a point outside the map
/// ([`GridError::PointOutsideMap`], naming the first such point).
///
/// # Example
/// ```
/// use sogm_core::grid::GridGeometry;
/// use sogm_core::path::traverse_path;
/// let g = GridGeometry::new(10, 10, 1.0, [0.0, 0.0])?;
/// let steps = traverse_path(&g, &[[0.5, 0.5], [3.5, 0.5], [3.5, 2.5]])?;
/// assert_eq!(steps.cells, vec![(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2)]);
/// assert_eq!(steps.distance, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn traverse_path(g: &GridGeometry, points: &[[f64; 2]]) -> Result<PathSteps, GridError> {
    if points.is_empty() {
        return Err(GridError::InvalidArgument {
            argument: "path",
            expected: "at least one point".into(),
            got: "none".into(),
        });
    }
    for (i, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(GridError::NonFinite {
                argument: "path",
                index: i,
            });
        }
        if g.world_to_cell(p[0], p[1]).is_none() {
            return Err(GridError::PointOutsideMap {
                index: i,
                x: p[0],
                y: p[1],
                geometry: g.to_string(),
            });
        }
    }
    let mut cells: Vec<(usize, usize)> = Vec::new();
    let mut distance = Vec::new();
    let mut travelled = 0.0;
    let segments: Vec<([f64; 2], [f64; 2])> = if points.len() == 1 {
        vec![(points[0], points[0])]
    } else {
        points.windows(2).map(|w| (w[0], w[1])).collect()
    };
    for (a, b) in segments {
        let (d0, d1) = (b[0] - a[0], b[1] - a[1]);
        let len = (d0 * d0 + d1 * d1).sqrt();
        let start = g.to_grid_coords(a[0], a[1]);
        let end = g.to_grid_coords(b[0], b[1]);
        for (ix, iy) in CellTraversal::new(start, end) {
            // A convex map holds the whole segment: both ends are inside.
            let cell = (ix as usize, iy as usize);
            if cells.last() == Some(&cell) {
                continue;
            }
            let c = g.cell_center(ix, iy);
            let along = if len > 0.0 {
                (((c[0] - a[0]) * d0 + (c[1] - a[1]) * d1) / len).clamp(0.0, len)
            } else {
                0.0
            };
            cells.push(cell);
            distance.push(travelled + along);
        }
        travelled += len;
    }
    Ok(PathSteps { cells, distance })
}

/// The class of each cell from a class raster `(H, W)` row-major.
///
/// # Errors
/// A raster of the wrong size.
///
/// # Example
/// ```
/// use sogm_core::grid::GridGeometry;
/// use sogm_core::path::classes_at;
/// let g = GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?;
/// let truth = [0, 0, 1, 2, 2, 1]; // row 0, then row 1
/// assert_eq!(classes_at(&g, &truth, &[(2, 0), (0, 1)])?, vec![1, 2]);
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn classes_at(
    g: &GridGeometry,
    raster: &[i64],
    cells: &[(usize, usize)],
) -> Result<Vec<i64>, GridError> {
    if raster.len() != g.n_cells() {
        return Err(GridError::LengthMismatch {
            argument: "truth",
            expected: g.n_cells(),
            got: raster.len(),
        });
    }
    Ok(cells
        .iter()
        .map(|&(ix, iy)| raster[iy * g.width + ix])
        .collect())
}
