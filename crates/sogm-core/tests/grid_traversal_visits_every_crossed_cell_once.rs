//! The exact traversal against a dense-sampling reference on random segments.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::grid::CellTraversal;
use std::collections::HashSet;

fn sampled_cells(p0: (f64, f64), p1: (f64, f64), samples: usize) -> Vec<(i64, i64)> {
    let mut out: Vec<(i64, i64)> = Vec::new();
    for s in 0..=samples {
        let t = s as f64 / samples as f64;
        let c = (
            (p0.0 + t * (p1.0 - p0.0)).floor() as i64,
            (p0.1 + t * (p1.1 - p0.1)).floor() as i64,
        );
        if out.last() != Some(&c) {
            out.push(c);
        }
    }
    out
}

#[test]
fn random_segments_match_dense_sampling_in_order_without_repeats() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..3000 {
        let p0 = (rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
        let p1 = (rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
        let cells: Vec<_> = CellTraversal::new(p0, p1).collect();
        let unique: HashSet<_> = cells.iter().collect();
        assert_eq!(
            unique.len(),
            cells.len(),
            "repeated cell for {p0:?} -> {p1:?}"
        );
        assert_eq!(cells[0], (p0.0.floor() as i64, p0.1.floor() as i64));
        assert_eq!(
            *cells.last().expect("non-empty"),
            (p1.0.floor() as i64, p1.1.floor() as i64)
        );
        // Consecutive cells are 4-neighbours (a random segment hits no corner exactly).
        for w in cells.windows(2) {
            assert_eq!((w[0].0 - w[1].0).abs() + (w[0].1 - w[1].1).abs(), 1);
        }
        // Every sampled cell is visited, and in the same order.
        let sampled = sampled_cells(p0, p1, 20_000);
        let mut it = cells.iter();
        for c in &sampled {
            assert!(
                it.any(|x| x == c),
                "sampled cell {c:?} missing or out of order"
            );
        }
    }
}

#[test]
fn corner_crossings_follow_half_open_cells() {
    let run = |a, b| CellTraversal::new(a, b).collect::<Vec<_>>();
    // Up-right through the corner (1, 1): diagonal step.
    assert_eq!(run((0.5, 0.5), (1.5, 1.5)), vec![(0, 0), (1, 1)]);
    // Down-left through it: diagonal step as well.
    assert_eq!(run((1.5, 1.5), (0.5, 0.5)), vec![(1, 1), (0, 0)]);
    // Down-right: the corner point belongs to cell (1, 1).
    assert_eq!(run((0.5, 1.5), (1.5, 0.5)), vec![(0, 1), (1, 1), (1, 0)]);
    // Up-left: likewise.
    assert_eq!(run((1.5, 0.5), (0.5, 1.5)), vec![(1, 0), (1, 1), (0, 1)]);
}

#[test]
fn axis_aligned_and_degenerate_segments() {
    let run = |a, b| CellTraversal::new(a, b).collect::<Vec<_>>();
    assert_eq!(run((0.5, 0.5), (0.5, 0.5)), vec![(0, 0)]);
    assert_eq!(
        run((0.5, 2.0), (3.5, 2.0)),
        vec![(0, 2), (1, 2), (2, 2), (3, 2)]
    );
    // Ending exactly on a border going up enters the next cell; going down does not leave.
    assert_eq!(run((0.5, 0.5), (2.0, 0.5)), vec![(0, 0), (1, 0), (2, 0)]);
    assert_eq!(run((2.0, 0.5), (1.0, 0.5)), vec![(2, 0), (1, 0)]);
    assert_eq!(
        run((-0.5, -0.5), (-2.5, -0.5)),
        vec![(-1, -1), (-2, -1), (-3, -1)]
    );
}
