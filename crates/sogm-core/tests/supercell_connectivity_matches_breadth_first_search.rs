//! Connectivity enforcement takes whole components where they fit under `max_size`;
//! the result must be the plain algorithm's: grow every piece cell by cell, breadth
//! first, from its first cell in raster order.
use rand::{RngExt, SeedableRng};
use sogm_core::supercell::connectivity::enforce_connectivity;

/// The algorithm of the module docs, written as plainly as possible.
fn breadth_first_reference(
    labels: &[i32],
    h: usize,
    w: usize,
    min_size: usize,
    max_size: usize,
) -> Vec<i32> {
    let n = h * w;
    let neighbours = |i: usize| -> Vec<usize> {
        let (y, x) = (i / w, i % w);
        let mut v = Vec::new();
        if x > 0 {
            v.push(i - 1);
        }
        if x + 1 < w {
            v.push(i + 1);
        }
        if y > 0 {
            v.push(i - w);
        }
        if y + 1 < h {
            v.push(i + w);
        }
        v
    };
    // The final neighbour piece (label >= 0, not `own`) with the most shared border
    // cells, ties to the lower label.
    let longest_border = |cells: &[usize], out: &[i32], own: i32| -> Option<i32> {
        let mut border = std::collections::BTreeMap::new();
        for &i in cells {
            for j in neighbours(i) {
                if out[j] >= 0 && out[j] != own {
                    *border.entry(out[j]).or_insert(0usize) += 1;
                }
            }
        }
        let best = border.values().copied().max()?;
        border.iter().find(|(_, c)| **c == best).map(|(l, _)| *l)
    };
    let mut out = vec![-1i32; n];
    let mut next = 0;
    for start in 0..n {
        if labels[start] < 0 || out[start] >= 0 {
            continue;
        }
        let mut piece = vec![start];
        out[start] = next;
        let mut head = 0;
        'grow: while head < piece.len() {
            let i = piece[head];
            head += 1;
            for j in neighbours(i) {
                if out[j] >= 0 || labels[j] != labels[start] {
                    continue;
                }
                if piece.len() >= max_size {
                    break 'grow;
                }
                out[j] = next;
                piece.push(j);
            }
        }
        if piece.len() < min_size
            && let Some(target) = longest_border(&piece, &out, next)
        {
            for &i in &piece {
                out[i] = target;
            }
            continue;
        }
        next += 1;
    }
    // Pieces still too small join a neighbour, smallest label first.
    for small in 0..next {
        let cells: Vec<usize> = (0..n).filter(|&i| out[i] == small).collect();
        if cells.is_empty() || cells.len() >= min_size {
            continue;
        }
        if let Some(target) = longest_border(&cells, &out, small) {
            for &i in &cells {
                out[i] = target;
            }
        }
    }
    // Renumber in raster order of first cells.
    let mut map = std::collections::HashMap::new();
    for l in out.iter_mut().filter(|l| **l >= 0) {
        let k = map.len() as i32;
        *l = *map.entry(*l).or_insert(k);
    }
    out
}

#[test]
fn whole_components_give_the_breadth_first_labels_on_random_rasters() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut truncated, mut whole_only) = (0, 0);
    for _ in 0..400 {
        let (h, w) = (rng.random_range(1..36), rng.random_range(1..36));
        let n_labels = rng.random_range(1..6);
        let stripe = rng.random_range(1..5);
        let labels: Vec<i32> = (0..h * w)
            .map(|i| {
                if rng.random_range(0..12) == 0 {
                    -1
                } else if stripe == 1 {
                    rng.random_range(0..n_labels)
                } else {
                    let (y, x) = (i / w, i % w);
                    ((y / stripe + x / 3 + rng.random_range(0..2)) % n_labels as usize) as i32
                }
            })
            .collect();
        let min_size = rng.random_range(0..6);
        let max_size = rng.random_range(min_size + 1..min_size + 40);
        let want = breadth_first_reference(&labels, h, w, min_size, max_size);
        let mut got = labels.clone();
        let n = enforce_connectivity(&mut got, h, w, min_size, max_size);
        assert_eq!(got, want, "{h} x {w}, min {min_size}, max {max_size}");
        let distinct: std::collections::HashSet<i32> =
            got.iter().copied().filter(|&l| l >= 0).collect();
        assert_eq!(n, distinct.len());
        if want.iter().filter(|&&l| l == 0).count() == max_size {
            truncated += 1;
        }
        // A component larger than max_size leaves a piece of exactly max_size cells, so
        // where every label is smaller, every component was taken whole (the fast path).
        let mut sizes = std::collections::HashMap::new();
        for &l in got.iter().filter(|&&l| l >= 0) {
            *sizes.entry(l).or_insert(0usize) += 1;
        }
        if sizes.values().all(|&s| s < max_size) {
            whole_only += 1;
        }
    }
    assert!(
        whole_only > 10,
        "only {whole_only} rasters had every component whole"
    );
    // Pieces cut at max_size (the search path) occurred, not only whole components.
    assert!(
        truncated > 10,
        "only {truncated} rasters had a piece cut at max_size"
    );
}

#[test]
fn empty_grids_and_single_rows_or_columns_are_handled() {
    for (h, w) in [(0, 5), (5, 0), (0, 0)] {
        let mut labels: Vec<i32> = Vec::new();
        assert_eq!(enforce_connectivity(&mut labels, h, w, 2, 10), 0);
    }
    // One row and one column: labels 0 0 1 0 -> the lone 1 joins, the 0s are one piece.
    for (h, w) in [(1, 4), (4, 1)] {
        let mut labels = vec![0, 0, 1, 0];
        assert_eq!(enforce_connectivity(&mut labels, h, w, 2, 10), 1);
        assert_eq!(labels, vec![0, 0, 0, 0]);
        let mut labels = vec![0, 0, 1, 0];
        let expected = breadth_first_reference(&labels, h, w, 1, 10);
        enforce_connectivity(&mut labels, h, w, 1, 10);
        assert_eq!(labels, expected);
    }
}

#[test]
fn supercell_like_rasters_without_masked_cells_give_the_breadth_first_labels() {
    // Blocks of one label each (runs longer and shorter than the 32 cells written at
    // once where nothing is masked), with noise: single cells and short runs of another
    // label, the fragments SLIC leaves.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    for case in 0..60 {
        let (h, w) = (rng.random_range(1..90), rng.random_range(1..90));
        let (bh, bw) = (rng.random_range(2..20), rng.random_range(2..45));
        let n_labels = rng.random_range(2..40);
        let noise = rng.random_range(0.0..0.3);
        let mut labels: Vec<i32> = (0..h * w)
            .map(|i| {
                let (y, x) = (i / w, i % w);
                ((y / bh * 7 + x / bw * 3) % n_labels) as i32
            })
            .collect();
        for i in 0..h * w {
            if rng.random_bool(noise) {
                let len = rng.random_range(1..4).min(h * w - i);
                let l = rng.random_range(0..n_labels as i32);
                labels[i..i + len].fill(l);
            }
        }
        let segment = (bh * bw) as f64;
        let min_size = (0.5 * segment) as usize;
        for max_size in [(3.0 * segment) as usize, h * w + 1] {
            let max_size = max_size.max(min_size + 1);
            let want = breadth_first_reference(&labels, h, w, min_size, max_size);
            let mut got = labels.clone();
            let n = enforce_connectivity(&mut got, h, w, min_size, max_size);
            assert_eq!(
                got, want,
                "case {case}: {h} x {w}, min {min_size}, max {max_size}"
            );
            assert_eq!(n, got.iter().map(|&l| l + 1).max().unwrap_or(0) as usize);
        }
    }
}
