//! k-means on values whose squared distances or sums overflow (found by fuzzing): they
//! must cluster like the same values at an ordinary scale.
use sogm_core::kmeans::{kmeans, nearest};

/// Every centre stayed at infinity: the sum of two values of 1e308 overflowed before it
/// was divided by the count.
#[test]
fn a_mean_of_huge_values_is_their_mean() {
    let r = kmeans(&[1e308, 1e308, 0.0], 1, &[0.0, 1.0], 10, 1e-9).expect("k-means");
    assert_eq!(r.centres, [1e308, 0.0]);
    assert_eq!(r.labels, [0, 0, 1]);
    assert_eq!(r.inertia, 0.0);
    let r = kmeans(&[f64::MAX, f64::MAX, f64::MAX], 1, &[0.0], 10, 1e-9).expect("k-means");
    assert_eq!(r.centres, [f64::MAX]);
}

/// Every squared distance was infinite, so every point went to the first centre.
#[test]
fn points_go_to_the_nearest_centre_when_every_squared_distance_overflows() {
    assert_eq!(nearest(&[1e200], &[-1e200, 2e200], 1).0, 1);
    assert_eq!(nearest(&[1e200, 0.0], &[-1e200, 0.0, 0.0, 1.5e200], 2).0, 1); // 1.8e200 < 2e200
    let r = kmeans(&[1e200, -1e200, 3.0], 1, &[-1e200, 2e200], 10, 1e-9).expect("k-means");
    assert_eq!(r.labels, [1, 0, 0]);
    assert_eq!(r.inertia, f64::INFINITY); // the true inertia is beyond f64::MAX
    // A finite distance is below every overflowed one; ties still go to the lowest index.
    assert_eq!(nearest(&[0.0], &[1e300, 5.0, -5.0], 1), (1, 25.0));
    assert_eq!(nearest(&[0.0], &[1e300, -1e300], 1).0, 0);
}

/// The same clustering at every scale: a power of two changes no label, and the centres
/// scale with the data to the bit.
#[test]
fn clustering_is_the_same_at_every_scale() {
    let data = [0.0, 0.5, 1.0, 6.0, 7.5, 7.0, -3.0, -4.0, 0.25, 6.5];
    let init = [0.0, 1.0, 5.0];
    let plain = kmeans(&data, 1, &init, 50, 0.0).expect("k-means");
    for e in [100, 400, 500, 700, 1000] {
        let s = 2f64.powi(e);
        let up = |v: &[f64]| v.iter().map(|x| x * s).collect::<Vec<f64>>();
        let scaled = kmeans(&up(&data), 1, &up(&init), 50, 0.0).expect("k-means");
        assert_eq!(scaled.labels, plain.labels, "2^{e}");
        assert_eq!(scaled.centres, up(&plain.centres), "2^{e}");
    }
}
