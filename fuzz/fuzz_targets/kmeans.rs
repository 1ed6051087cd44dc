//! k-means (the paper's baseline and the mixture initialisation) on hostile data: ties
//! on lattices, repeated points, empty clusters, and values up to `f64::MAX` whose
//! squared distances overflow. The checks refuse what is not finite; whatever they accept
//! ends with finite centres, every point labelled with its nearest final centre (lowest
//! index on ties; a brute force decides, comparing squared distances that overflow on
//! coordinates scaled exactly by 2^-600), an inertia that is the sum of those distances,
//! and the same result twice. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::kmeans::kmeans;
use sogm_fuzz::{byte, factor, numbers, size};

fuzz_target!(|data: &[u8]| {
    let f = size(data, 0, 3);
    let n = size(data, 1, 24);
    let k = size(data, 2, 5);
    let style = byte(data, 3);
    let max_iter = byte(data, 4) as usize % 20;
    let mut next = numbers(data, 8, 0.0);
    let scale = factor(next());
    let mut value = |i: usize| {
        let raw = next();
        let lattice = f64::from((raw.to_bits() % 9) as u32) - 4.0;
        match (style >> (i % 4)) % 3 {
            0 => lattice,
            1 => raw,
            _ => lattice * scale,
        }
    };
    let points: Vec<f64> = (0..n * f).map(&mut value).collect();
    let init: Vec<f64> = (0..k * f).map(|i| value(i + 1)).collect();
    let tol = if style & 0x80 != 0 { 0.0 } else { 1e-9 };
    let Ok(r) = kmeans(&points, f, &init, max_iter, tol) else {
        assert!(points.iter().chain(&init).any(|v| !v.is_finite()));
        return;
    };
    assert_eq!(r.centres.len(), k * f);
    assert_eq!(r.labels.len(), n);
    assert!(r.centres.iter().all(|c| c.is_finite()), "{:?}", r.centres);
    assert!(r.iterations <= max_iter);
    // Brute force: the plain squared distances decide; only between two that overflow,
    // the squared distances of the coordinates scaled by 2^-600 (exact for such values).
    let s = 2f64.powi(-600);
    let key = |x: &[f64], c: &[f64]| -> (f64, f64) {
        let plain: f64 = x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
        let scaled: f64 = x.iter().zip(c).map(|(a, b)| (a * s - b * s).powi(2)).sum();
        (plain, if plain.is_finite() { 0.0 } else { scaled })
    };
    let mut inertia = 0.0;
    for (i, x) in points.chunks_exact(f).enumerate() {
        let keys: Vec<(f64, f64)> = r.centres.chunks_exact(f).map(|c| key(x, c)).collect();
        let best = (0..k)
            .min_by(|&a, &b| {
                (keys[a].0.total_cmp(&keys[b].0))
                    .then(keys[a].1.total_cmp(&keys[b].1))
                    .then(a.cmp(&b))
            })
            .expect("centres");
        assert_eq!(
            r.labels[i], best,
            "point {i} {x:?}: label {} of centres {:?}",
            r.labels[i], r.centres
        );
        inertia += keys[best].0;
    }
    assert!(
        r.inertia == inertia || (r.inertia - inertia).abs() <= 1e-12 * inertia,
        "inertia {} against {inertia}",
        r.inertia
    );
    assert_eq!(kmeans(&points, f, &init, max_iter, tol).ok(), Some(r));
});
