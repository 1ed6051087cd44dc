//! k-means (the paper's baseline and the mixture initialisation) on hostile data: ties
//! on lattices, repeated points, empty clusters, and values up to `f64::MAX` whose
//! squared distances overflow. The checks refuse what is not finite; whatever they accept
//! ends with finite centres, every point labelled with its nearest final centre (lowest
//! index on ties; a brute force decides, comparing squared distances that overflow on
//! coordinates scaled exactly by 2^-600, and those that may underflow on differences
//! scaled by 2^600), an inertia that is the sum of those distances, and the same result
//! twice; with the relative tolerance, the same result for the data scaled by 2^600.
//! Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::kmeans::{kmeans, kmeans_relative};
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
    let relative = byte(data, 5) & 1 == 1;
    let run = |points: &[f64], init: &[f64]| {
        if relative {
            kmeans_relative(points, f, init, max_iter, 1e-8)
        } else {
            kmeans(points, f, init, max_iter, tol)
        }
    };
    let Ok(r) = run(&points, &init) else {
        assert!(points.iter().chain(&init).any(|v| !v.is_finite()));
        return;
    };
    assert_eq!(r.centres.len(), k * f);
    assert_eq!(r.labels.len(), n);
    assert!(r.centres.iter().all(|c| c.is_finite()), "{:?}", r.centres);
    assert!(r.iterations <= max_iter);
    // Brute force: the plain squared distances decide; between two that overflow, the
    // squared distances of the coordinates scaled by 2^-600 (exact for such values);
    // between two below 2^-969 (which may have underflowed), those of the differences
    // scaled by 2^600.
    let (s, up) = (2f64.powi(-600), 2f64.powi(600));
    let near = f64::MIN_POSITIVE * 2f64.powi(53);
    let key = |x: &[f64], c: &[f64]| -> (u8, f64, f64) {
        let plain: f64 = x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
        if !plain.is_finite() {
            let scaled: f64 = x.iter().zip(c).map(|(a, b)| (a * s - b * s).powi(2)).sum();
            (2, scaled, plain)
        } else if plain < near {
            let scaled: f64 = x.iter().zip(c).map(|(a, b)| ((a - b) * up).powi(2)).sum();
            (0, scaled, plain)
        } else {
            (1, plain, plain)
        }
    };
    let mut inertia = 0.0;
    for (i, x) in points.chunks_exact(f).enumerate() {
        let keys: Vec<(u8, f64, f64)> = r.centres.chunks_exact(f).map(|c| key(x, c)).collect();
        let best = (0..k)
            .min_by(|&a, &b| {
                (keys[a].0.cmp(&keys[b].0))
                    .then(keys[a].1.total_cmp(&keys[b].1))
                    .then(a.cmp(&b))
            })
            .expect("centres");
        assert_eq!(
            r.labels[i], best,
            "point {i} {x:?}: label {} of centres {:?}",
            r.labels[i], r.centres
        );
        inertia += keys[best].2;
    }
    assert!(
        r.inertia == inertia || (r.inertia - inertia).abs() <= 1e-12 * inertia,
        "inertia {} against {inertia}",
        r.inertia
    );
    assert_eq!(run(&points, &init).ok().as_ref(), Some(&r));
    // The relative tolerance: the same data times 2^600 (exact, for values between
    // 2^-400 and 2^400) stop at the same iteration with the same clusters.
    let moderate = |v: &f64| *v == 0.0 || (2f64.powi(-400)..=2f64.powi(400)).contains(&v.abs());
    if relative && points.iter().chain(&init).all(moderate) {
        let big = |v: &[f64]| v.iter().map(|x| x * up).collect::<Vec<f64>>();
        let b = run(&big(&points), &big(&init)).expect("scaled k-means");
        assert_eq!(b.labels, r.labels);
        assert_eq!(b.iterations, r.iterations);
        assert_eq!(b.centres, big(&r.centres));
    }
});
