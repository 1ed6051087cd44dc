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
