//! Connectivity enforcement: every label one 4-connected piece of bounded size.
//!
//! Cells are visited in raster order; each unvisited cell grows a piece by breadth-first
//! search over 4-neighbours of the same original label, stopping at `max_size` cells.
//! A piece smaller than `min_size` joins the neighbouring piece it shares the most
//! border with (among pieces already final), otherwise it becomes a label of its own.
//! Masked cells (negative labels) become `-1`. Labels are renumbered `0..L` in raster
//! order of their first cell.
//!
//! The breadth-first search is only needed where a piece can reach `max_size`: the
//! 4-connected components of equal labels are found first, by union-find over the runs
//! of equal labels along each row (their ends found 64 columns at a time as bit masks;
//! the pairs of runs to join found by one merge of two rows' runs, without a branch on
//! their labels). A component no larger than `max_size` becomes its piece in one step
//! (a search from its first cell would take exactly its cells), so the result is the
//! same either way; larger components are grown cell by cell as described.
//!
//! Where every component fits under `max_size` (the usual case after SLIC), everything
//! is decided per component, in component order (that of first cells): the grid holds
//! each cell's component index, a piece is named by the index of the component that
//! made it (which orders pieces as the numbering does), and a small component `k` sees
//! exactly the pieces final before it as the labels below `k`; the grid is written row
//! by row and each small component decided as soon as its neighbours are written. A
//! single-cell component (most small ones, SLIC's noise) takes the most common of its
//! four neighbours without a branch on their labels. One last pass renumbers the cells.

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
    let components = Components::of(labels, h, w);
    if components.size.iter().all(|&s| s <= max_size) {
        whole_components(labels, &components, min_size)
    } else {
        // From here on, `labels` holds the component of every unmasked cell.
        let names: Vec<i32> = (0..components.size.len() as i32).collect();
        components.write_rows(labels, 0..h, &names);
        pieces_by_search(labels, &components, min_size, max_size)
    }
}

/// The general path of [`enforce_connectivity`]: some component is larger than
/// `max_size`, so pieces are grown cell by cell in raster order; `labels` holds the
/// component of every cell (equal components are equal labels and connected).
fn pieces_by_search(
    labels: &mut [i32],
    components: &Components,
    min_size: usize,
    max_size: usize,
) -> usize {
    let Raster { w, n, .. } = components.raster;
    let h = n.checked_div(w).unwrap_or(0);
    let mut out = vec![-1i32; n];
    let mut piece: Vec<usize> = Vec::new();
    let mut piece_x: Vec<usize> = Vec::new();
    let mut border: Vec<i32> = Vec::new();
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
    // Per label: its cells, its first cell (raster order), and for the labels that were
    // below the minimum size when made, their cells (the others never need them).
    let mut pieces = Pieces::default();
    let mut taken = vec![false; components.size.len()];
    let mut whole = Whole {
        components,
        out: &mut out,
        pieces: &mut pieces,
        border: &mut border,
        next: &mut next,
        min_size,
    };
    for (r, run) in components.runs.iter().enumerate() {
        let k = components.component_of_run[r] as usize;
        if components.size[k] <= max_size {
            // A component this small is taken whole at its first run (a search from its
            // first cell would take exactly its cells).
            if !taken[k] {
                taken[k] = true;
                whole.take(k);
            }
            continue;
        }
        let (out, pieces, next) = (&mut *whole.out, &mut *whole.pieces, &mut *whole.next);
        for start in run.start as usize..run.end as usize {
            if out[start] >= 0 {
                continue;
            }
            let original = labels[start];
            piece.clear();
            piece_x.clear();
            out[start] = *next;
            piece.push(start);
            piece_x.push(start % w);
            // Breadth-first: `piece` is the queue too; columns travel with the cells so
            // that no division is needed per cell.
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
                    out[j] = *next;
                    piece.push(j);
                    piece_x.push(xj);
                }
            }
            if piece.len() < min_size {
                if let Some(target) = longest_border(&piece, out, *next, &neighbours) {
                    for &i in &piece {
                        out[i] = target;
                    }
                    pieces.join(target, piece.len(), piece.iter().copied());
                    continue;
                }
                pieces.push(piece.len(), start, Some(piece.iter().copied()));
            } else {
                pieces.push(piece.len(), start, None::<std::iter::Empty<usize>>);
            }
            *next += 1;
        }
    }
    // Pieces that stayed below the minimum because nothing was final next to them yet
    // (the first pieces in raster order) join a neighbour now, in label order.
    let Pieces {
        mut sizes,
        mut first,
        mut cells,
    } = pieces;
    for small in 0..sizes.len() {
        let Some(own) = cells[small].take() else {
            continue;
        };
        if sizes[small] == 0 || sizes[small] >= min_size {
            continue;
        }
        if let Some(target) = longest_border(&own, &out, small as i32, &neighbours) {
            let t = target as usize;
            for &i in &own {
                out[i] = target;
            }
            sizes[t] += sizes[small];
            sizes[small] = 0;
            first[t] = first[t].min(first[small]);
            // A small target may still be processed later: it now owns these cells too.
            if let Some(c) = &mut cells[t] {
                c.extend(own);
            }
        }
    }
    // Labels renumbered 0..L in raster order of their first cell (only the late joins
    // above can move a first cell, or leave a label empty).
    labels.copy_from_slice(&out);
    let (renamed, n_labels) = renaming_by_first_cell(&sizes, &first);
    rename(labels, &renamed);
    n_labels
}

/// Takes components whole in [`pieces_by_search`]: the components, the labels written
/// so far and the pieces they make.
struct Whole<'a> {
    components: &'a Components,
    out: &'a mut Vec<i32>,
    pieces: &'a mut Pieces,
    border: &'a mut Vec<i32>,
    next: &'a mut i32,
    min_size: usize,
}

impl Whole<'_> {
    /// Component `k` (no larger than the maximum size) as one piece: a label of its
    /// own, or, below the minimum size, joined to the final neighbour it shares the most
    /// border with where there is one.
    fn take(&mut self, k: usize) {
        let c = self.components;
        let size = c.size[k];
        let first = c.runs[c.first_run[k] as usize].start as usize;
        let fill = |out: &mut [i32], label: i32| {
            for run in c.runs_of(k) {
                out[run.start as usize..run.end as usize].fill(label);
            }
        };
        let cells = || {
            c.runs_of(k)
                .flat_map(|run| run.start as usize..run.end as usize)
        };
        if size < self.min_size {
            // Its cells are still unassigned (-1), which the border count skips as it
            // skips the piece's own label: written once, with the final label.
            let own = *self.next;
            if let Some(target) = longest_border_of_runs(
                c.runs_of(k),
                self.out,
                |l| (l >= 0) & (l != own),
                c.raster,
                self.border,
            ) {
                fill(self.out, target);
                self.pieces.join(target, size, cells());
                return;
            }
            self.pieces.push(size, first, Some(cells()));
        } else {
            self.pieces
                .push(size, first, None::<std::iter::Empty<usize>>);
        }
        fill(self.out, *self.next);
        *self.next += 1;
    }
}

/// The pieces made so far, by label: cells, first cell, and the cells of those that were
/// below the minimum size when made.
#[derive(Default)]
struct Pieces {
    sizes: Vec<usize>,
    first: Vec<usize>,
    cells: Vec<Option<Vec<usize>>>,
}

impl Pieces {
    /// A new label of `size` cells from `first`, with its cells where it is small.
    fn push(&mut self, size: usize, first: usize, small: Option<impl Iterator<Item = usize>>) {
        self.sizes.push(size);
        self.first.push(first);
        self.cells.push(small.map(|c| c.collect()));
    }

    /// A piece of `size` cells joined label `target` (made before it, so its first cell
    /// stays).
    fn join(&mut self, target: i32, size: usize, cells: impl Iterator<Item = usize>) {
        let t = target as usize;
        self.sizes[t] += size;
        if let Some(c) = &mut self.cells[t] {
            c.extend(cells);
        }
    }
}

/// The label of the piece (other than `own`, among final ones) that shares the most
/// 4-neighbour border with `cells`; ties go to the lower label.
fn longest_border(
    cells: &[usize],
    out: &[i32],
    own: i32,
    neighbours: &impl Fn(usize) -> [usize; 4],
) -> Option<i32> {
    let mut border: Vec<i32> = Vec::new();
    for &i in cells {
        for j in neighbours(i) {
            if j != usize::MAX && out[j] >= 0 && out[j] != own {
                border.push(out[j]);
            }
        }
    }
    most_common(&mut border)
}

/// [`enforce_connectivity`] where every component fits under the maximum size (the
/// usual case after SLIC): each component is one piece, decided in component order.
///
/// Where nothing is masked and the first component is not small, every small component
/// has an earlier neighbour (the cell left of its first cell, or above it), so the
/// pieces are exactly the components at or above `min_size`, and their labels are known
/// before the sweep: [`labelled_pieces`]. Otherwise pieces are named by the component
/// that made it and renumbered afterwards: [`named_pieces`].
fn whole_components(labels: &mut [i32], c: &Components, min_size: usize) -> usize {
    let first_is_large = c.size.first().is_some_and(|&s| s >= min_size);
    if c.unmasked == labels.len()
        && first_is_large
        && let Some(n_labels) = labelled_pieces(labels, c, min_size)
    {
        return n_labels;
    }
    named_pieces(labels, c, min_size)
}

/// Writes the grid row by row, `names[k]` in every cell of component `k`, and decides
/// every component below `min_size` in component order as soon as the row below its last
/// is written: it joins the piece it shares the most border with among the cells whose
/// name is below `earlier[k]` (those of earlier pieces), ties to the lower name, and its
/// cells take that name. `decided(k, target)` follows every decision (`None`: nothing
/// earlier next to it, the cells keep their names); it returns whether to go on.
///
/// The rows a decision reads were just written (still in cache). Single-cell components
/// (most small ones, SLIC's noise) take the most common of their four neighbours without
/// a branch on their labels. Returns whether every decision was followed.
fn sweep(
    labels: &mut [i32],
    c: &Components,
    min_size: usize,
    names: &[i32],
    earlier: impl Fn(usize) -> i32,
    mut decided: impl FnMut(usize, Option<i32>) -> bool,
) -> bool {
    let mut border: Vec<i32> = Vec::new();
    let Raster { w, n, .. } = c.raster;
    // The start of the row of component k's first cell (first cells come in raster
    // order).
    let mut row_start = 0;
    let h = c.row_first_run.len() - 1;
    let mut pending = (0..c.size.len())
        .filter(|&k| c.size[k] < min_size)
        .peekable();
    for y in 0..h {
        c.write_rows(labels, y..y + 1, names);
        // The small components whose neighbours are all written now (down to the row
        // below their last), in order.
        while let Some(&k) = pending.peek() {
            // Its last run is in a row above `y`, or `y` is the last row.
            let last = c.runs[c.last_run[k] as usize].start as usize;
            if last >= y * w && y + 1 < h {
                break;
            }
            pending.next();
            let at = c.runs[c.first_run[k] as usize].start as usize;
            while row_start + w <= at {
                row_start += w;
            }
            let below = earlier(k);
            let single = c.size[k] == 1;
            let target = if single {
                let x = at - row_start;
                let neighbours = [
                    if x > 0 { labels[at - 1] } else { -1 },
                    if x + 1 < w { labels[at + 1] } else { -1 },
                    if at >= w { labels[at - w] } else { -1 },
                    if at + w < n { labels[at + w] } else { -1 },
                ];
                most_common_below(neighbours, below)
            } else {
                // Negative labels are above `below` as unsigned numbers.
                let counts = |l: i32| (l as u32) < below as u32;
                longest_border_of_runs(c.runs_of(k), labels, counts, c.raster, &mut border)
            };
            if let Some(target) = target {
                if single {
                    labels[at] = target;
                } else {
                    for run in c.runs_of(k) {
                        labels[run.start as usize..run.end as usize].fill(target);
                    }
                }
            }
            if !decided(k, target) {
                return false;
            }
        }
    }
    true
}

/// [`whole_components`] where the pieces are the large components: each is labelled by
/// how many large ones come before it, from the start, and a small one's cells
/// (written `i32::MAX` until decided) take the label of the piece it joins, so that no
/// renumbering is left. `None` where some small component found nothing earlier next to
/// it after all (the caller then takes [`named_pieces`]).
fn labelled_pieces(labels: &mut [i32], c: &Components, min_size: usize) -> Option<usize> {
    let (mut names, mut earlier) = (Vec::with_capacity(c.size.len()), Vec::new());
    let mut large = 0;
    for &size in &c.size {
        earlier.push(large);
        names.push(if size >= min_size { large } else { i32::MAX });
        large += (size >= min_size) as i32;
    }
    let joined = |_: usize, target: Option<i32>| target.is_some();
    sweep(labels, c, min_size, &names, |k| earlier[k], joined).then_some(large as usize)
}

/// [`whole_components`] in general: a piece is named by the component that made it
/// (which orders pieces as the numbering does: by first cell), so that a small component
/// `k` sees exactly the pieces final before it as the names below `k`. The pieces left
/// small (nothing earlier next to them) join a neighbour afterwards, and a last pass
/// renumbers the cells by first cell.
fn named_pieces(labels: &mut [i32], c: &Components, min_size: usize) -> usize {
    let n_components = c.size.len();
    // Per piece (by the component that made it): cells, first cell, and the components
    // of the pieces that were below the minimum size when made.
    let mut sizes = c.size.clone();
    let mut first: Vec<usize> = c
        .first_run
        .iter()
        .map(|&r| c.runs[r as usize].start as usize)
        .collect();
    // The pieces below the minimum size when made (few: those with nothing final next
    // to them) in the order made, with their components; `group` of such a piece is its
    // place there.
    let mut groups: Vec<(usize, Option<Vec<u32>>)> = Vec::new();
    let mut group = vec![u32::MAX; n_components];
    let names: Vec<i32> = (0..n_components as i32).collect();
    let decided = |k: usize, target: Option<i32>| {
        let Some(target) = target else {
            group[k] = groups.len() as u32;
            groups.push((k, Some(vec![k as u32])));
            return true;
        };
        let t = target as usize;
        sizes[t] += sizes[k];
        sizes[k] = 0;
        if let Some((_, Some(m))) = groups.get_mut(group[t] as usize) {
            m.push(k as u32);
        }
        true
    };
    sweep(labels, c, min_size, &names, |k| k as i32, decided);
    // Pieces that stayed below the minimum because nothing was final next to them yet
    // (the first pieces in raster order) join a neighbour now, in label order.
    let mut border: Vec<i32> = Vec::new();
    for g in 0..groups.len() {
        let (piece, Some(own)) = std::mem::take(&mut groups[g]) else {
            continue;
        };
        if sizes[piece] == 0 || sizes[piece] >= min_size {
            continue;
        }
        let runs = || own.iter().flat_map(|&k| c.runs_of(k as usize));
        let other = |l: i32| (l >= 0) & (l != piece as i32);
        if let Some(target) = longest_border_of_runs(runs(), labels, other, c.raster, &mut border) {
            for run in runs() {
                labels[run.start as usize..run.end as usize].fill(target);
            }
            let t = target as usize;
            sizes[t] += sizes[piece];
            sizes[piece] = 0;
            first[t] = first[t].min(first[piece]);
            if let Some((_, Some(m))) = groups.get_mut(group[t] as usize) {
                m.extend(own);
            }
        }
    }
    let (renamed, n_labels) = renaming_by_first_cell(&sizes, &first);
    rename(labels, &renamed);
    n_labels
}

/// The label in `0..below` that occurs most often among `labels`, ties to the lower one;
/// [`longest_border`] of a single cell from its four neighbours' labels.
fn most_common_below(labels: [i32; 4], below: i32) -> Option<i32> {
    let mut best = 0u64;
    for &l in &labels {
        let times = labels.iter().filter(|&&m| m == l).count() as u64;
        // Negative labels are above `below` as unsigned numbers.
        let counted = ((l as u32) < below as u32) as u64;
        best = best.max(counted * (times << 32 | u64::from(!(l as u32))));
    }
    (best > 0).then_some(!(best as u32) as i32)
}

/// The label that occurs most often in `labels` (all non-negative), ties to the lower
/// one; reorders `labels`.
fn most_common(labels: &mut [i32]) -> Option<i32> {
    if labels.len() <= 16 {
        // Few: every label counted against all, without a branch on the labels.
        let mut best = 0u64;
        for &l in labels.iter() {
            let times = labels.iter().filter(|&&m| m == l).count() as u64;
            best = best.max(times << 32 | u64::from(!(l as u32)));
        }
        return (best > 0).then_some(!(best as u32) as i32);
    }
    labels.sort_unstable();
    // The first of the longest runs of equal labels in sorted order.
    let (mut best, mut best_times) = (labels[0], 0);
    for run in labels.chunk_by(|a, b| a == b) {
        if run.len() > best_times {
            (best, best_times) = (run[0], run.len());
        }
    }
    Some(best)
}

/// The new number of every label, `0..L` in raster order of first cells, leaving out the
/// empty ones (`-1`), and `L`.
fn renaming_by_first_cell(sizes: &[usize], first: &[usize]) -> (Vec<i32>, usize) {
    let mut order: Vec<usize> = (0..sizes.len()).filter(|&l| sizes[l] > 0).collect();
    order.sort_unstable_by_key(|&l| first[l]);
    let mut renamed = vec![-1i32; sizes.len()];
    for (new, &l) in order.iter().enumerate() {
        renamed[l] = new as i32;
    }
    (renamed, order.len())
}

/// Every label `l >= 0` becomes `renamed[l]`, every negative one `-1`.
fn rename(labels: &mut [i32], renamed: &[i32]) {
    if renamed.iter().enumerate().all(|(l, &r)| r == l as i32) {
        for l in labels.iter_mut() {
            *l = (*l).max(-1);
        }
        return;
    }
    // Shifted by one so that `-1` (every negative label) looks up `-1`: no branch.
    let table: Vec<i32> = std::iter::once(-1).chain(renamed.iter().copied()).collect();
    for l in labels.iter_mut() {
        *l = table[((*l).max(-1) + 1) as usize];
    }
}

/// Row length and cell count of a raster, and columns without a division.
#[derive(Debug, Clone, Copy)]
struct Raster {
    w: usize,
    n: usize,
    inv_w: f64,
}

impl Raster {
    fn new(h: usize, w: usize) -> Self {
        Self {
            w,
            n: h * w,
            inv_w: if w == 0 { 0.0 } else { 1.0 / w as f64 },
        }
    }

    /// The row of cell `i`: the rounded quotient is off by at most one for grids of
    /// fewer than 2^32 cells, and corrected.
    fn row(&self, i: usize) -> usize {
        let y = (i as f64 * self.inv_w) as usize;
        if y * self.w > i {
            y - 1
        } else if (y + 1) * self.w <= i {
            y + 1
        } else {
            y
        }
    }

    /// The column of cell `i`.
    fn column(&self, i: usize) -> usize {
        i - self.row(i) * self.w
    }
}

/// A run of equal labels along a row: cells `start..end` (raster indices).
#[derive(Debug, Clone, Copy)]
struct Run {
    start: u32,
    end: u32,
}

/// The 4-connected components of equal labels (masked cells belong to none), as runs.
struct Components {
    raster: Raster,
    /// Every run of unmasked cells, in raster order.
    runs: Vec<Run>,
    /// `runs[row_first_run[y]..row_first_run[y + 1]]` are the runs of row `y`.
    row_first_run: Vec<usize>,
    /// Component of every run; components are numbered in raster order of their first
    /// cell.
    component_of_run: Vec<u32>,
    /// Cells per component.
    size: Vec<usize>,
    /// The first and last run of every component; the next run of the same component
    /// after every run, in raster order (`u32::MAX` after the last).
    first_run: Vec<u32>,
    last_run: Vec<u32>,
    next_run: Vec<u32>,
    /// Cells in components (the unmasked ones).
    unmasked: usize,
}

impl Components {
    /// Union-find over the runs of equal labels in each row: a run joins every run of
    /// the row above with the same label that shares a column with it.
    fn of(labels: &[i32], h: usize, w: usize) -> Self {
        assert!(
            labels.len() < u32::MAX as usize,
            "grids of fewer than 2^32 cells"
        );
        let mut runs: Vec<Run> = Vec::new();
        let mut row_first_run = Vec::with_capacity(h + 1);
        for y in 0..h {
            row_first_run.push(runs.len());
            let row = &labels[y * w..(y + 1) * w];
            if row.is_empty() {
                continue;
            }
            let mut start = 0;
            let mut push = |start: usize, end: usize| {
                if row[start] >= 0 {
                    runs.push(Run {
                        start: (y * w + start) as u32,
                        end: (y * w + end) as u32,
                    });
                }
            };
            // Where a run ends: the label changes between x and x + 1. 64 columns at a
            // time into a bit mask (comparisons that vectorise), then its set bits.
            let (ends, pairs) = (row.len() - 1, row.windows(2));
            let mut chunks = row[..ends].chunks_exact(64).zip(row[1..].chunks_exact(64));
            let mut x = 0;
            for (a, b) in &mut chunks {
                let mut bits = 0u64;
                for (i, (p, q)) in a.iter().zip(b).enumerate() {
                    bits |= ((p != q) as u64) << i;
                }
                while bits != 0 {
                    let end = x + bits.trailing_zeros() as usize + 1;
                    push(start, end);
                    start = end;
                    bits &= bits - 1;
                }
                x += 64;
            }
            for (i, pair) in pairs.enumerate().skip(x) {
                if pair[0] != pair[1] {
                    push(start, i + 1);
                    start = i + 1;
                }
            }
            push(start, row.len());
        }
        row_first_run.push(runs.len());
        let n_runs = runs.len();
        let mut parent: Vec<u32> = (0..n_runs as u32).collect();
        fn find(parent: &mut [u32], mut a: u32) -> u32 {
            while parent[a as usize] != a {
                let up = parent[parent[a as usize] as usize];
                parent[a as usize] = up;
                a = up;
            }
            a
        }
        // Row by row, the pairs of runs (this row's, the row above's) that share a column
        // and a label, found by one merge of the two rows' runs without a branch on the
        // labels, then joined.
        let mut pairs: Vec<(u32, u32)> = vec![(0, 0); 2 * w + 2];
        for y in 1..h {
            let (mut a, above_end) = (row_first_run[y - 1], row_first_run[y]);
            let (mut r, here_end) = (row_first_run[y], row_first_run[y + 1]);
            let (row_above, row_here) = (((y - 1) * w) as u32, (y * w) as u32);
            let mut found = 0;
            while a < above_end && r < here_end {
                let (ra, rr) = (runs[a], runs[r]);
                let (a0, a1) = (ra.start - row_above, ra.end - row_above);
                let (r0, r1) = (rr.start - row_here, rr.end - row_here);
                pairs[found] = (r as u32, a as u32);
                let same = labels[ra.start as usize] == labels[rr.start as usize];
                found += ((a0 < r1) & (r0 < a1) & same) as usize;
                // The run that ends first can overlap nothing further.
                a += (a1 <= r1) as usize;
                r += (r1 <= a1) as usize;
            }
            // A run of this row is a root until its first join, and only its own joins
            // (which come one after the other) move its root: no search for it.
            let (mut last, mut root_of_last) = (u32::MAX, u32::MAX);
            for &(r, b) in &pairs[..found] {
                let ra = if r == last { root_of_last } else { r };
                let rb = find(&mut parent, b);
                // The root is always the earlier run, so roots are first runs.
                let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                parent[hi as usize] = lo;
                (last, root_of_last) = (r, lo);
            }
        }
        // Components numbered in raster order of their first run (= first cell); each
        // component's runs chained in raster order. Without a branch on whether a run
        // starts a component: the arrays have a slot past the last component (and run)
        // that takes the writes of runs that do not.
        let mut component_of_run = vec![0u32; n_runs];
        let mut next_run = vec![u32::MAX; n_runs + 1];
        let mut size = vec![0usize; n_runs + 1];
        let mut first_run = vec![0u32; n_runs + 1];
        let mut last_run = vec![0u32; n_runs + 1];
        let mut n_components = 0;
        for r in 0..n_runs {
            // Parents come before their children, so a run's parent already has its
            // component, which is the run's.
            let up = parent[r] as usize;
            let starts = up == r;
            let k = if starts {
                n_components
            } else {
                component_of_run[up] as usize
            };
            first_run[n_components] = r as u32;
            let previous = if starts { n_runs } else { last_run[k] as usize };
            next_run[previous] = r as u32;
            last_run[k] = r as u32;
            n_components += starts as usize;
            component_of_run[r] = k as u32;
            size[k] += (runs[r].end - runs[r].start) as usize;
        }
        next_run.truncate(n_runs);
        size.truncate(n_components);
        first_run.truncate(n_components);
        last_run.truncate(n_components);
        let unmasked: usize = size.iter().sum();
        Self {
            raster: Raster::new(h, w),
            runs,
            row_first_run,
            component_of_run,
            size,
            first_run,
            last_run,
            next_run,
            unmasked,
        }
    }

    /// Writes `names[k]` into every unmasked cell of component `k` in rows `rows`. Where
    /// no cell is masked, a run may write `SPAN` cells at once: the cells past its end
    /// are written again by the runs after it (in the next row, by the next call).
    fn write_rows(&self, labels: &mut [i32], rows: std::ops::Range<usize>, names: &[i32]) {
        const SPAN: usize = 32;
        let spans = self.unmasked == labels.len();
        let runs = self.row_first_run[rows.start]..self.row_first_run[rows.end];
        for (run, &k) in self.runs[runs.clone()]
            .iter()
            .zip(&self.component_of_run[runs])
        {
            let (start, end, k) = (run.start as usize, run.end as usize, names[k as usize]);
            if spans && start + SPAN <= labels.len() {
                labels[start..start + SPAN].copy_from_slice(&[k; SPAN]);
                if end > start + SPAN {
                    labels[start + SPAN..end].fill(k);
                }
            } else {
                labels[start..end].fill(k);
            }
        }
    }

    /// The runs of component `k`, in raster order.
    fn runs_of(&self, k: usize) -> impl Iterator<Item = Run> + '_ {
        let mut r = self.first_run[k];
        std::iter::from_fn(move || {
            (r != u32::MAX).then(|| {
                let run = self.runs[r as usize];
                r = self.next_run[r as usize];
                run
            })
        })
    }
}

/// [`longest_border`] of the cells of `runs` (one piece) among the neighbour labels
/// `counts` accepts (never the piece's own), run by run: the cells left of a run's first
/// cell and right of its last, and the cells above and below it. `border` is scratch
/// space.
fn longest_border_of_runs(
    runs: impl Iterator<Item = Run>,
    out: &[i32],
    counts: impl Fn(i32) -> bool,
    raster: Raster,
    border: &mut Vec<i32>,
) -> Option<i32> {
    let Raster { w, n, .. } = raster;
    // The accepted labels are kept at the front, without a branch on them.
    let mut kept = 0;
    for run in runs {
        let (start, end) = (run.start as usize, run.end as usize);
        let len = end - start;
        if border.len() < kept + 2 * len + 2 {
            border.resize(kept + 2 * len + 2, -1);
        }
        let mut keep = |l: i32| {
            border[kept] = l;
            kept += counts(l) as usize;
        };
        let x = raster.column(start);
        if x > 0 {
            keep(out[start - 1]);
        }
        if x + len < w {
            keep(out[end]);
        }
        if start >= w {
            out[start - w..end - w].iter().for_each(|&l| keep(l));
        }
        if end + w <= n {
            out[start + w..end + w].iter().for_each(|&l| keep(l));
        }
    }
    most_common(&mut border[..kept])
}
