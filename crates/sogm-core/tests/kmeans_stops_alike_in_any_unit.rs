//! k-means on the same points in other units (multiplied by a power of two, exactly).
//! An absolute tolerance stopped points on a small scale after the first step, every
//! centre's move being below it; squared moves and distances that underflowed stopped
//! them, or sent every point to the first centre, even without a tolerance.
use sogm_core::kmeans::{kmeans, kmeans_relative, nearest, spread};

/// A small deterministic generator (64-bit LCG), for reproducible points.
fn uniform(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// Three overlapping groups in two features, and initial centres off their middles.
fn points() -> (Vec<f64>, Vec<f64>) {
    let mut state = 11;
    let middles = [[0.0, 0.0], [3.0, 0.5], [-2.0, 4.0]];
    let mut data = Vec::new();
    for m in middles {
        for _ in 0..200 {
            data.push(m[0] + 4.0 * (uniform(&mut state) - 0.5));
            data.push(m[1] + 4.0 * (uniform(&mut state) - 0.5));
        }
    }
    (data, vec![1.0, 1.0, 2.0, 2.0, -1.0, 3.0])
}

fn times(v: &[f64], s: f64) -> Vec<f64> {
    v.iter().map(|x| x * s).collect()
}

#[test]
fn a_relative_tolerance_clusters_alike_in_every_unit() {
    let (data, init) = points();
    let unit = kmeans_relative(&data, 2, &init, 300, 1e-8).expect("k-means");
    assert!(unit.iterations > 3, "{} iterations", unit.iterations);
    for e in [-1000, -600, -400, -100, -20, 20, 300, 500, 1000] {
        let s = 2f64.powi(e);
        let r = kmeans_relative(&times(&data, s), 2, &times(&init, s), 300, 1e-8).expect("k-means");
        assert_eq!(r.labels, unit.labels, "2^{e}");
        assert_eq!(r.iterations, unit.iterations, "2^{e}");
        assert_eq!(r.centres, times(&unit.centres, s), "2^{e}");
    }
}

#[test]
fn an_absolute_tolerance_stops_small_points_at_once() {
    let (data, init) = points();
    let unit = kmeans(&data, 2, &init, 300, 1e-8).expect("k-means");
    let s = 2f64.powi(-40);
    let small = kmeans(&times(&data, s), 2, &times(&init, s), 300, 1e-8).expect("k-means");
    assert_eq!(small.iterations, 1);
    assert_ne!(small.labels, unit.labels);
}

#[test]
fn without_a_tolerance_tiny_points_cluster_as_at_unit_scale() {
    // At 2^-600 the squared moves and distances underflow to zero: k-means stopped after
    // its first step and put every point into the first cluster.
    let (data, init) = points();
    let unit = kmeans(&data, 2, &init, 300, 0.0).expect("k-means");
    let s = 2f64.powi(-600);
    let tiny = kmeans(&times(&data, s), 2, &times(&init, s), 300, 0.0).expect("k-means");
    assert_eq!(tiny.labels, unit.labels);
    assert_eq!(tiny.iterations, unit.iterations);
    assert_eq!(tiny.centres, times(&unit.centres, s));
    assert_eq!(nearest(&[3e-200], &[0.0, 2e-200, 5e-200], 1).0, 1);
    assert_eq!(nearest(&[0.0], &[1e-300, -1e-300], 1).0, 0); // ties to the lowest index
}

#[test]
fn the_spread_scales_with_the_points_and_refuses_nothing_finite() {
    let (data, _) = points();
    let unit = spread(&data, 2);
    // Against a plain two-pass computation at unit scale.
    let n = (data.len() / 2) as f64;
    let mut total = 0.0;
    for k in 0..2 {
        let mean = data.iter().skip(k).step_by(2).sum::<f64>() / n;
        total += data
            .iter()
            .skip(k)
            .step_by(2)
            .map(|v| (v - mean).powi(2))
            .sum::<f64>()
            / n;
    }
    assert!((unit - (total / 2.0).sqrt()).abs() < 1e-13 * unit);
    for e in [-1060, -600, 600, 1020] {
        let s = 2f64.powi(e);
        assert_eq!(spread(&times(&data, s), 2), unit * s, "2^{e}");
    }
    assert_eq!(spread(&[f64::MAX, -f64::MAX], 1), f64::MAX);
    assert!(spread(&[1.0, f64::NAN], 1).is_nan());
    assert!(spread(&[1.0, 2.0, 3.0], 2).is_nan());
    assert_eq!(spread(&[], 3), 0.0);
    assert!(kmeans_relative(&data, 2, &[0.0, 0.0], 10, f64::NAN).is_err());
    assert!(kmeans_relative(&data, 2, &[0.0, 0.0], 10, -1.0).is_err());
}
