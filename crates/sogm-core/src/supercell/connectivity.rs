//! Connectivity enforcement: every label one 4-connected piece of bounded size.
//!
//! Cells are visited in raster order; each unvisited cell grows a piece by breadth-first
//! search over 4-neighbours of the same original label, stopping at `max_size` cells.
//! A piece smaller than `min_size` joins the neighbouring piece it shares the most
//! border with (among pieces already final), otherwise it becomes a label of its own.
//! Masked cells (label `-1`) are left alone. Labels are renumbered `0..L` in raster
//! order of their first cell.
//!
//! The breadth-first search is only needed where a piece can reach `max_size`: the
//! 4-connected components of equal labels are found first, by union-find over the runs
//! of equal labels along each row (their ends found 64 columns at a time as bit masks;
//! the pairs of runs to join found by one merge of two rows' runs, without a branch on
//! their labels),
//! and a component no larger than `max_size` becomes its piece in one step (a search
//! from its first cell would take exactly its cells), written and measured run by run.
//! Larger components are grown cell by cell as described, so the result is the same
//! either way. Runs are visited in raster order, and the cells of a run in order, which
//! is the raster order of the cells. Where every component fits under `max_size` (the
//! usual case after SLIC), the components are taken in their own order instead, which
//! is the order of their first runs.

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
    let mut border: Vec<(i32, usize)> = Vec::new();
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
    let components = Components::of(labels, h, w);
    // Per label: its cells, its first cell (raster order), and for the labels that were
    // below the minimum size when made, their cells (the others never need them).
    let mut pieces = Pieces::default();
    let mut taken = vec![false; components.size.len()];
    let mut whole = Whole {
        components: &components,
        out: &mut out,
        pieces: &mut pieces,
        border: &mut border,
        next: &mut next,
        min_size,
        w,
        n,
    };
    let all_whole = components.size.iter().all(|&s| s <= max_size);
    if all_whole {
        // Every component is taken whole at its first run, and components are numbered
        // in raster order of their first runs: the same as the loop below, without a
        // visit of every run.
        for k in 0..components.size.len() {
            whole.take(k);
        }
    }
    for (r, run) in components.runs.iter().enumerate().filter(|_| !all_whole) {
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
    let mut order: Vec<usize> = (0..sizes.len()).filter(|&l| sizes[l] > 0).collect();
    order.sort_unstable_by_key(|&l| first[l]);
    let mut renamed = vec![-1i32; sizes.len()];
    for (new, &l) in order.iter().enumerate() {
        renamed[l] = new as i32;
    }
    if renamed.iter().enumerate().all(|(l, &r)| r == l as i32) {
        // The usual case: no late join moved a first cell or emptied a label.
        labels.copy_from_slice(&out);
    } else {
        for (l, &o) in labels.iter_mut().zip(&out) {
            *l = if o >= 0 { renamed[o as usize] } else { -1 };
        }
    }
    order.len()
}

/// Takes components whole (see [`enforce_connectivity`]): the components, the labels
/// written so far and the pieces they make.
struct Whole<'a> {
    components: &'a Components,
    out: &'a mut Vec<i32>,
    pieces: &'a mut Pieces,
    border: &'a mut Vec<(i32, usize)>,
    next: &'a mut i32,
    min_size: usize,
    w: usize,
    n: usize,
}

impl Whole<'_> {
    /// Component `k` (no larger than the maximum size) as one piece: a label of its
    /// own, or, below the minimum size, joined to the final neighbour it shares the most
    /// border with where there is one.
    fn take(&mut self, k: usize) {
        let c = self.components;
        let runs = c.runs_of(k);
        let size = c.size[k];
        let first = c.runs[runs[0] as usize].start as usize;
        let fill = |out: &mut [i32], label: i32| {
            for &q in runs {
                let run = c.runs[q as usize];
                out[run.start as usize..run.end as usize].fill(label);
            }
        };
        let cells = || {
            runs.iter().flat_map(|&q| {
                let run = c.runs[q as usize];
                run.start as usize..run.end as usize
            })
        };
        if size < self.min_size {
            // Its cells are still unassigned (-1), which the border count skips as it
            // skips the piece's own label: written once, with the final label.
            if let Some(target) = longest_border_of_runs(
                runs.iter().map(|&q| c.runs[q as usize]),
                self.out,
                *self.next,
                self.w,
                self.n,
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

/// A run of equal labels along a row: cells `start..end` (raster indices).
#[derive(Debug, Clone, Copy)]
struct Run {
    start: u32,
    end: u32,
}

/// The 4-connected components of equal labels (masked cells belong to none), as runs.
struct Components {
    /// Every run of unmasked cells, in raster order.
    runs: Vec<Run>,
    /// Component of every run; components are numbered in raster order of their first
    /// cell.
    component_of_run: Vec<u32>,
    /// Cells per component.
    size: Vec<usize>,
    /// `run_ids[offsets[k]..offsets[k + 1]]` are the runs of component `k`, in raster
    /// order.
    offsets: Vec<u32>,
    run_ids: Vec<u32>,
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
        let mut run_label: Vec<i32> = Vec::new();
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
                    run_label.push(row[start]);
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
                found += ((a0 < r1) & (r0 < a1) & (run_label[a] == run_label[r])) as usize;
                // The run that ends first can overlap nothing further.
                a += (a1 <= r1) as usize;
                r += (r1 <= a1) as usize;
            }
            for &(r, b) in &pairs[..found] {
                let (ra, rb) = (find(&mut parent, r), find(&mut parent, b));
                // The root is always the earlier run, so roots are first runs.
                let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                parent[hi as usize] = lo;
            }
        }
        // Components numbered in raster order of their first run (= first cell).
        let mut component_of_run = vec![0u32; n_runs];
        let mut size: Vec<usize> = Vec::new();
        for r in 0..n_runs {
            let root = find(&mut parent, r as u32) as usize;
            let k = if root == r {
                size.push(0);
                (size.len() - 1) as u32
            } else {
                component_of_run[root]
            };
            component_of_run[r] = k;
            size[k as usize] += (runs[r].end - runs[r].start) as usize;
        }
        let mut offsets = vec![0u32; size.len() + 1];
        for &k in &component_of_run {
            offsets[k as usize + 1] += 1;
        }
        for k in 0..size.len() {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut run_ids = vec![0u32; n_runs];
        for (r, &k) in component_of_run.iter().enumerate() {
            run_ids[fill[k as usize] as usize] = r as u32;
            fill[k as usize] += 1;
        }
        Self {
            runs,
            component_of_run,
            size,
            offsets,
            run_ids,
        }
    }

    /// The runs of component `k`, in raster order.
    fn runs_of(&self, k: usize) -> &[u32] {
        &self.run_ids[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }
}

/// [`longest_border`] of the cells of `runs` (one piece, labelled `own` or still
/// unassigned in `out`), neighbour by neighbour in the same order, run by run: the cells
/// left of a run's first cell and right of its last, and the cells above and below it.
fn longest_border_of_runs(
    runs: impl Iterator<Item = Run>,
    out: &[i32],
    own: i32,
    w: usize,
    n: usize,
    border: &mut Vec<(i32, usize)>,
) -> Option<i32> {
    border.clear();
    let mut count = |l: i32| {
        if l >= 0 && l != own {
            match border.iter_mut().find(|b| b.0 == l) {
                Some(b) => b.1 += 1,
                None => border.push((l, 1)),
            }
        }
    };
    for run in runs {
        let (start, end) = (run.start as usize, run.end as usize);
        if start % w > 0 {
            count(out[start - 1]);
        }
        if end % w > 0 {
            count(out[end]);
        }
        if start >= w {
            out[start - w..end - w].iter().for_each(|&l| count(l));
        }
        if end + w <= n {
            out[start + w..end + w].iter().for_each(|&l| count(l));
        }
    }
    border
        .iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|&(l, _)| l)
}
