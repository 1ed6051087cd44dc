//! The nearest supercell point (the point-cloud reading of a path) on hostile clouds:
//! points on a lattice (ties everywhere), on a line, in one spot, spread over 1e300, and
//! queries far outside the cloud. The bucket search must return what a brute-force scan
//! returns: the smallest squared distance and the lowest index among the points at that
//! distance. Where two squared distances overflow, the brute force compares them on the
//! coordinates scaled by 2^-600 (exact for such values). Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::supercell::PointCloud;
use sogm_fuzz::{byte, factor, numbers, size};

fuzz_target!(|data: &[u8]| {
    let n_points = size(data, 0, 64);
    let n_queries = size(data, 1, 16);
    let style = byte(data, 2);
    let mut next = numbers(data, 4, 0.0);
    // Coordinates by style: a lattice of halves (exact ties), raw finite numbers, or
    // small integers scaled by a common factor.
    let scale = factor(next());
    let mut coordinate = |k: usize| {
        let raw = next();
        let lattice = f64::from((raw.to_bits() % 17) as u32) * 0.5 - 4.0;
        match (style >> (k % 4)) % 3 {
            0 => lattice,
            1 if raw.is_finite() => raw,
            _ => lattice * scale,
        }
    };
    let points: Vec<[f64; 2]> = (0..n_points)
        .map(|i| [coordinate(2 * i), coordinate(2 * i + 1)])
        .collect();
    let queries: Vec<[f64; 2]> = (0..n_queries)
        .map(|i| [coordinate(2 * i + 1), coordinate(2 * i)])
        .collect();
    if points
        .iter()
        .chain(&queries)
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return; // the bindings refuse them
    }
    let cloud = PointCloud::new(points.clone(), (0..n_points).collect());
    for q in &queries {
        // The plain squared distances decide; only between two that overflow, the squared
        // distances of the coordinates scaled by 2^-600 (exact for such values).
        let s = 2f64.powi(-600);
        let key = |p: &[f64; 2]| {
            let plain = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            let scaled = (p[0] * s - q[0] * s).powi(2) + (p[1] * s - q[1] * s).powi(2);
            (plain, if plain.is_finite() { 0.0 } else { scaled })
        };
        let order = |a: usize, b: usize| {
            let (ka, kb) = (key(&points[a]), key(&points[b]));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(a.cmp(&b))
        };
        let brute = (0..n_points).min_by(|&a, &b| order(a, b)).expect("points");
        let found = cloud.nearest(*q).expect("a non-empty cloud");
        assert_eq!(
            (key(&points[found]), found),
            (key(&points[brute]), brute),
            "query {q:?} in {points:?}"
        );
    }
});
