//! Supercell statistics of features whose sums or squared deviations overflow (found by
//! fuzzing): the mean stays within its supercell's values and a variance within the
//! range of f64 stays finite.
use sogm_core::supercell::SupercellStats;

/// The sum of -1.8e308 and -1.3e308 overflowed, and the mean came out as -inf.
#[test]
fn a_mean_of_huge_features_lies_within_them() {
    let features = [-f64::MAX, -1.3482698492828454e308, -0.0, 5.0, 1e308, 1e308];
    let labels = [0, 0, 0, 1, 2, 2];
    let s = SupercellStats::compute(&labels, 1, 6, &features, 1).expect("stats");
    let m0 = s.mean[0];
    assert!(m0.is_finite() && m0 < -1e308 && m0 > -f64::MAX, "{m0}");
    assert!((m0 / (-(f64::MAX / 3.0) - 1.3482698492828454e308 / 3.0) - 1.0).abs() < 1e-15);
    assert_eq!(s.mean[1], 5.0); // the ordinary supercell as before, to the bit
    assert_eq!(s.mean[2], 1e308);
    assert_eq!(s.var[2], 0.0);
}

/// Deviations of 1e160 square to infinity although the variance, spread over many
/// cells, is far below f64::MAX.
#[test]
fn a_variance_within_range_is_finite_though_its_squares_overflow() {
    let n = 10_000;
    let mut features = vec![0.0; n];
    features[0] = 2e155;
    let s = SupercellStats::compute(&vec![0; n], 1, n, &features, 1).expect("stats");
    let mean = 2e155 / n as f64;
    let root_n = (n as f64).sqrt(); // 100
    let want = ((2e155 - mean) / root_n).powi(2) + (n - 1) as f64 / n as f64 * mean * mean;
    assert!(want.is_finite() && want > 3.9e306);
    assert!(
        (s.var[0] / want - 1.0).abs() < 1e-12,
        "{} against {want}",
        s.var[0]
    );
    // A variance beyond f64::MAX is infinite.
    let s = SupercellStats::compute(&[0, 0], 1, 2, &[-1e300, 1e300], 1).expect("stats");
    assert_eq!((s.mean[0], s.var[0]), (0.0, f64::INFINITY));
}
