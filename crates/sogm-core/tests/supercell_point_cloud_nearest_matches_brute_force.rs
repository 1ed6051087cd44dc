//! Nearest-supercell lookups of the topometric point cloud against brute force: spread,
//! collinear and repeated points, queries near and far (lowest index on ties).
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::supercell::PointCloud;

fn brute_force(points: &[[f64; 2]], q: [f64; 2]) -> usize {
    let d = |p: &[f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    (0..points.len()).fold(0, |b, i| if d(&points[i]) < d(&points[b]) { i } else { b })
}

#[test]
fn nearest_equals_brute_force_for_spread_collinear_and_repeated_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let spread: Vec<[f64; 2]> = (0..500)
        .map(|_| [rng.random_range(0.0..5.0), rng.random_range(0.0..3.0)])
        .collect();
    let column: Vec<[f64; 2]> = (0..7).map(|i| [0.5, 0.5 + i as f64]).collect();
    let row: Vec<[f64; 2]> = (0..300).map(|i| [0.01 * i as f64, -2.0]).collect();
    let repeated: Vec<[f64; 2]> = (0..20).map(|i| [(i % 3) as f64, 1.0]).collect();
    for points in [spread, column, row, repeated, vec![[3.0, 4.0]]] {
        let labels = (0..points.len()).collect();
        let cloud = PointCloud::new(points.clone(), labels);
        for k in 0..600 {
            // Near the points, and (one in six) far outside their box.
            let scale = if k % 6 == 0 { 1e4 } else { 8.0 };
            let q = [
                rng.random_range(-scale..scale),
                rng.random_range(-scale..scale),
            ];
            assert_eq!(cloud.nearest(q), Some(brute_force(&points, q)), "{q:?}");
        }
    }
    assert_eq!(
        PointCloud::new(Vec::new(), Vec::new()).nearest([0.0, 0.0]),
        None
    );
}

/// Found by fuzzing: two points at the same distance from the query, the one of lower
/// index a ring of buckets further out only because its bucket index rounded down
/// (2.9999999999999996 instead of 3). The search stopped at the first ring although the
/// tie of lower index lay beyond it.
#[test]
fn a_tie_of_lower_index_in_the_next_ring_of_buckets_is_found() {
    let points = vec![
        [0.0, -8.63673874871532e-26],
        [4.036557564156933e107, 4.036557564156933e107],
        [4.036557564156933e107, -8.636738748715435e-26],
        [4.036557564156933e107, -1.2109672692470798e108],
    ];
    let q = [-8.636243777167062e-26, 4.036557564156933e107];
    let d = |p: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    assert_eq!(d(points[0]), d(points[1])); // a tie in floating point
    let cloud = PointCloud::new(points.clone(), (0..4).collect());
    assert_eq!(cloud.nearest(q), Some(0));
    assert_eq!(brute_force(&points, q), 0);
}

/// Found by fuzzing: beyond about 1.3e154 squared distances overflow, every candidate
/// was "infinitely" far and the lowest index won. Such coordinates are compared after an
/// exact scaling by a power of two.
#[test]
fn coordinates_whose_squares_overflow_still_give_the_nearest_point() {
    let far = 3.072229478504906e305;
    let points = vec![[0.0, far], [0.0, -4.0], [far, far], [-far, 0.0]];
    let cloud = PointCloud::new(points, (0..4).collect());
    assert_eq!(cloud.nearest([far, 0.0]), Some(1)); // about far away, the others more
    assert_eq!(cloud.nearest([0.0, f64::MAX]), Some(0));
    assert_eq!(cloud.nearest([f64::MAX, f64::MAX]), Some(2));
    assert_eq!(cloud.nearest([-f64::MAX, 1.0]), Some(3));
    assert_eq!(cloud.nearest([1.0, -3.0]), Some(1));
    // The bound where scaling starts and the scale are exact powers of two.
    let big = PointCloud::new(vec![[2f64.powi(510), 0.0], [0.0, 0.0]], vec![0, 1]);
    assert_eq!(big.nearest([2f64.powi(509) - 2f64.powi(460), 0.0]), Some(1));
    assert_eq!(big.nearest([2f64.powi(509) + 2f64.powi(460), 0.0]), Some(0));
}
