//! Connectivity enforcement: every label one 4-connected piece of bounded size.
//!
//! Cells are visited in raster order; each unvisited cell grows a piece by breadth-first
//! search over 4-neighbours of the same original label, stopping at `max_size` cells.
//! A piece smaller than `min_size` joins the neighbouring piece it shares the most
//! border with (among pieces already final), otherwise it becomes a label of its own.
//! Masked cells (label `-1`) are left alone. Labels are renumbered `0..L` in raster
//! order of their first cell.

/// Enforces connectivity in place and returns the number of labels.
///
/// # Example
/// ```
/// use sogm_core::supercell::connectivity::enforce_connectivity;
/// // Label 0 in two pieces, and a one-cell piece of label 1.
/// let mut l = vec![0, 1, 0, 0, 0, 0];
/// let n = enforce_connectivity(&mut l, 2, 3, 2, 10);
/// assert_eq!(n, 1); // the single cell joined its neighbour
/// assert!(l.iter().all(|&v| v == 0));
/// ```
pub fn enforce_connectivity(
    labels: &mut [i32],
    h: usize,
    w: usize,
    min_size: usize,
    max_size: usize,
) -> usize {
    let n = h * w;
    let mut out = vec![-1i32; n];
    let mut piece: Vec<usize> = Vec::new();
    let mut piece_x: Vec<usize> = Vec::new();
    let mut next = 0i32;
    let neighbours = |i: usize| {
        let (y, x) = (i / w, i % w);
        let mut v = [usize::MAX; 4];
        if x > 0 {
            v[0] = i - 1;
        }
        if x + 1 < w {
            v[1] = i + 1;
        }
        if y > 0 {
            v[2] = i - w;
        }
        if y + 1 < h {
            v[3] = i + w;
        }
        v
    };
    for start in 0..n {
        if labels[start] < 0 || out[start] >= 0 {
            continue;
        }
        let original = labels[start];
        piece.clear();
        piece_x.clear();
        out[start] = next;
        piece.push(start);
        piece_x.push(start % w);
        // Breadth-first: `piece` is the queue too; columns travel with the cells so that
        // no division is needed per cell.
        let mut head = 0;
        'grow: while head < piece.len() {
            let (i, x) = (piece[head], piece_x[head]);
            head += 1;
            let candidates = [
                (x > 0).then(|| (i - 1, x - 1)),
                (x + 1 < w).then(|| (i + 1, x + 1)),
                (i >= w).then(|| (i - w, x)),
                (i + w < n).then(|| (i + w, x)),
            ];
            for (j, xj) in candidates.into_iter().flatten() {
                if out[j] >= 0 || labels[j] != original {
                    continue;
                }
                if piece.len() >= max_size {
                    break 'grow;
                }
                out[j] = next;
                piece.push(j);
                piece_x.push(xj);
            }
        }
        if piece.len() < min_size {
            // Join the final neighbour piece with the longest shared border.
            if let Some(target) = longest_border(&piece, &out, next, &neighbours) {
                for &i in &piece {
                    out[i] = target;
                }
                continue;
            }
        }
        next += 1;
    }
    // Pieces that stayed below the minimum because nothing was final next to them yet
    // (the first pieces in raster order) join a neighbour now.
    let mut sizes = vec![0usize; next.max(0) as usize];
    for &l in out.iter().filter(|&&l| l >= 0) {
        sizes[l as usize] += 1;
    }
    // The cells of every small piece, gathered in one pass (not one pass per piece).
    let is_small: Vec<bool> = sizes.iter().map(|&s| s > 0 && s < min_size).collect();
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); sizes.len()];
    if is_small.iter().any(|&s| s) {
        for (i, &l) in out.iter().enumerate() {
            if l >= 0 && is_small[l as usize] {
                cells[l as usize].push(i);
            }
        }
    }
    for small in 0..sizes.len() {
        if !is_small[small] || sizes[small] == 0 || sizes[small] >= min_size {
            continue;
        }
        if let Some(target) = longest_border(&cells[small], &out, small as i32, &neighbours) {
            let moved = std::mem::take(&mut cells[small]);
            for &i in &moved {
                out[i] = target;
            }
            sizes[target as usize] += sizes[small];
            sizes[small] = 0;
            // A small target may still be processed later: it now owns these cells too.
            cells[target as usize].extend(moved);
        }
    }
    labels.copy_from_slice(&out);
    super::slic::compact_labels(labels)
}

/// The label of the piece (other than `own`, among final ones) that shares the most
/// 4-neighbour border with `cells`; ties go to the lower label.
fn longest_border(
    cells: &[usize],
    out: &[i32],
    own: i32,
    neighbours: &impl Fn(usize) -> [usize; 4],
) -> Option<i32> {
    let mut border: Vec<(i32, usize)> = Vec::new();
    for &i in cells {
        for j in neighbours(i) {
            if j == usize::MAX {
                continue;
            }
            let l = out[j];
            if l >= 0 && l != own {
                match border.iter_mut().find(|b| b.0 == l) {
                    Some(b) => b.1 += 1,
                    None => border.push((l, 1)),
                }
            }
        }
    }
    border
        .iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|&(l, _)| l)
}
