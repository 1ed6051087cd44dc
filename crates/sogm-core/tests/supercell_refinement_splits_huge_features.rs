//! Refinement's split (2-means inside a supercell) on features so large that squared
//! distances or sums overflow. Compared as infinities, a cell "infinitely" far from both
//! centres went to the first, whichever it was nearer, and centres of overflowed sums
//! became infinite: a supercell of two clear groups was split in the wrong place.
use sogm_core::supercell::refine::{RefineParams, refine};

fn split(features: &[f64]) -> Vec<i32> {
    let mut labels = vec![0; features.len()];
    let p = RefineParams {
        split_variance: Some(1.0),
        max_rounds: 1,
        ..RefineParams::default()
    };
    refine(&mut labels, 1, features.len(), features, 1, &p).expect("a refinement");
    labels
}

#[test]
fn two_groups_whose_squared_distances_overflow_split_between_them() {
    // Differences of 1.9e200 and 0.1e200 both square to infinity.
    assert_eq!(split(&[-1e200, -0.9e200, 0.9e200, 1e200]), [0, 0, 1, 1]);
    assert_eq!(split(&[1e200, 0.9e200, -0.9e200, -1e200]), [0, 0, 1, 1]);
}

#[test]
fn two_groups_whose_sums_overflow_split_between_them() {
    // The sums of each group's values overflow, and so do the squared distances.
    let v = 1.6e308;
    assert_eq!(
        split(&[-v, -0.95 * v, -v, 0.95 * v, v, v]),
        [0, 0, 0, 1, 1, 1]
    );
}

#[test]
fn ordinary_groups_split_as_before() {
    assert_eq!(split(&[0.0, 0.2, 0.1, 5.0, 5.2, 4.9]), [0, 0, 0, 1, 1, 1]);
}
