//! Refinement's merge on supercell means so large that their size-weighted sum overflows.
//! A merged mean that overflowed to infinity was "infinitely" far from every neighbour for
//! the rest of the pass, so edges that should have merged next were skipped and others
//! merged in their place: the partition depended on the features' scale.
use sogm_core::supercell::refine::{RefineParams, refine};

fn merge(labels: &[i32], h: usize, w: usize, features: &[f64], limit: f64) -> Vec<i32> {
    let mut labels = labels.to_vec();
    let p = RefineParams {
        merge_difference: Some(limit),
        ..RefineParams::default()
    };
    refine(&mut labels, h, w, features, 1, &p).expect("a refinement");
    labels
}

#[test]
fn a_merged_mean_whose_sum_overflows_keeps_merging_its_neighbours() {
    // In units of 1e307: 10, 10, 10.9, 11.8 with a limit of 1. Exactly, the first two merge
    // (mean 10), then the third (0.9 from it; mean 10.3), and the fourth stays apart (1.5).
    // 10 + 10 overflows: the first pair became infinite, the third cell merged with the
    // fourth instead (10.9 + 11.8 overflows too), and the pairs 10 and 11.35 stayed apart.
    let s = 1e307;
    let f = [10.0 * s, 10.0 * s, 10.9 * s, 11.8 * s];
    assert_eq!(merge(&[0, 1, 2, 3], 1, 4, &f, s), [0, 0, 0, 1]);
    let small: Vec<f64> = f.iter().map(|v| v / s).collect();
    assert_eq!(merge(&[0, 1, 2, 3], 1, 4, &small, 1.0), [0, 0, 0, 1]);
}

/// A small deterministic generator (64-bit LCG), for reproducible grids.
fn uniform(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn merging_does_not_depend_on_a_power_of_two_scale_of_the_features() {
    // Scaling features and limit by 2^1020 is exact, and so is every step of the merge;
    // only the overflow of its sums differs. The partitions must be the same.
    let big = 2f64.powi(1020);
    let mut state = 7;
    for case in 0..200 {
        let (h, w) = (1 + case % 5, 2 + case % 7);
        let labels: Vec<i32> = (0..h * w).map(|i| i as i32).collect();
        let f: Vec<f64> = (0..h * w).map(|_| 3.9 * uniform(&mut state)).collect();
        let limit = 0.2 + 0.8 * uniform(&mut state);
        let scaled: Vec<f64> = f.iter().map(|v| v * big).collect();
        assert_eq!(
            merge(&labels, h, w, &scaled, limit * big),
            merge(&labels, h, w, &f, limit),
            "case {case}: {h} x {w}, limit {limit}, features {f:?}"
        );
    }
}
