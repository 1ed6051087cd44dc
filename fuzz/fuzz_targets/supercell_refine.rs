//! Supercell statistics and refinement on hostile labels and features: labels -1 (no
//! supercell), gaps in the numbering, one label in many pieces, features on lattices
//! (ties) or up to `f64::MAX`, any thresholds. The checks refuse what is invalid; for
//! whatever they accept, the statistics count every labelled cell once, keep every
//! mean within its supercell's range and every variance at or above 0, and agree with a
//! plain recomputation; refinement renumbers to `0..n` in 4-connected pieces, keeps the
//! cells outside every supercell outside, never joins two cells it was given apart
//! unless merging is on, and gives the same labels twice; merging alone gives the same
//! labels for the features scaled by a power of two up to near `f64::MAX`. Never a panic
//! or a hang.
#![no_main]

use std::collections::VecDeque;

use libfuzzer_sys::fuzz_target;
use sogm_core::supercell::SupercellStats;
use sogm_core::supercell::refine::{RefineParams, refine};
use sogm_fuzz::{byte, factor, numbers, size};

/// Whether every label `0..n` is used and forms one 4-connected piece.
fn connected_pieces(labels: &[i32], h: usize, w: usize, n: usize) -> bool {
    let mut seen = vec![false; h * w];
    let mut pieces = vec![0usize; n];
    for start in 0..h * w {
        if seen[start] || labels[start] < 0 {
            continue;
        }
        let l = labels[start];
        pieces[l as usize] += 1;
        let mut queue = VecDeque::from([start]);
        seen[start] = true;
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % w, i / w);
            let next = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in next.into_iter().flatten() {
                if !seen[j] && labels[j] == l {
                    seen[j] = true;
                    queue.push_back(j);
                }
            }
        }
    }
    pieces.iter().all(|&p| p == 1)
}

fuzz_target!(|data: &[u8]| {
    let (h, w, c) = (size(data, 0, 12), size(data, 1, 12), size(data, 2, 3));
    let flags = byte(data, 3);
    let mut next = numbers(data, 8, 0.0);
    let labels: Vec<i32> = (0..h * w)
        .map(|i| {
            let b = byte(data, 8 + i);
            if b < 16 { -1 } else { i32::from(b % 7) }
        })
        .collect();
    let scale = factor(next());
    let features: Vec<f64> = (0..h * w * c)
        .map(|i| {
            let raw = next();
            let lattice = f64::from((raw.to_bits() % 5) as u32) * 0.25;
            match (flags >> (i % 3)) % 3 {
                0 => lattice,
                1 => raw,
                _ => lattice * scale,
            }
        })
        .collect();
    let mut threshold = |b: u8| match b % 4 {
        0 => None,
        1 => Some(f64::from(b) / 64.0),
        _ => Some(next()),
    };
    let params = RefineParams {
        split_variance: threshold(byte(data, 4)),
        merge_difference: threshold(byte(data, 5)),
        max_rounds: byte(data, 6) as usize % 6,
    };

    let Ok(stats) = SupercellStats::compute(&labels, h, w, &features, c) else {
        assert!(features.iter().any(|v| !v.is_finite()));
        return;
    };
    let n_labels = labels.iter().map(|&l| l + 1).max().unwrap_or(0) as usize;
    assert_eq!(stats.n_labels, n_labels);
    assert_eq!(
        stats.size.iter().sum::<usize>(),
        labels.iter().filter(|&&l| l >= 0).count()
    );
    for l in 0..n_labels {
        let members: Vec<usize> = (0..h * w).filter(|&i| labels[i] == l as i32).collect();
        assert_eq!(stats.size[l], members.len());
        for k in 0..c {
            let values: Vec<f64> = members.iter().map(|&i| features[i * c + k]).collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let (mean, var) = (stats.mean[l * c + k], stats.var[l * c + k]);
            if values.is_empty() {
                continue;
            }
            // Within the range, up to the rounding of a sum of a few hundred values.
            let slack = 1e-13 * lo.abs().max(hi.abs());
            assert!(
                lo - slack <= mean && mean <= hi + slack,
                "label {l} feature {k}: mean {mean} of {values:?}"
            );
            assert!(
                var >= 0.0,
                "label {l} feature {k}: variance {var} of {values:?}"
            );
            if lo == hi {
                assert!(
                    var <= slack * slack,
                    "label {l} feature {k}: {var} of {values:?}"
                );
            }
        }
    }

    let mut refined = labels.clone();
    let Ok(n) = refine(&mut refined, h, w, &features, c, &params) else {
        assert_eq!(refined, labels, "a refused refinement changed the labels");
        return;
    };
    assert!(
        (0..h * w).all(|i| (labels[i] < 0) == (refined[i] < 0)),
        "outside cells moved"
    );
    assert!(refined.iter().all(|&l| l < n as i32));
    assert!(connected_pieces(&refined, h, w, n), "{refined:?}");
    if params.merge_difference.is_none() {
        // Splitting only: cells apart stay apart (each new piece lies in one old piece).
        let mut pieces = labels.clone();
        let old_n =
            refine(&mut pieces, h, w, &features, c, &RefineParams::default()).expect("relabel");
        assert!(n >= old_n);
        let mut owner = vec![-1i32; n];
        for i in 0..h * w {
            if refined[i] >= 0 {
                let o = &mut owner[refined[i] as usize];
                assert!(*o < 0 || *o == pieces[i], "split pieces were joined");
                *o = pieces[i];
            }
        }
    }
    if params.split_variance.is_none()
        && let Some(limit) = params.merge_difference
    {
        // Merging only: scaling features and threshold by a power of two towards
        // f64::MAX is exact, so the partition must not change, though the sums overflow.
        let top = features.iter().fold(limit, |a, v| a.max(v.abs()));
        let tiny = features
            .iter()
            .filter(|v| **v != 0.0)
            .fold(f64::INFINITY, |a, v| a.min(v.abs()));
        // Up to 2^1023, where sums of two overflow, by at most 2^1000 (a finite factor).
        let e = if top > 0.0 {
            (1023 - top.log2().ceil() as i32).min(1000)
        } else {
            0
        };
        if e > 0 && tiny >= 2f64.powi(-400) {
            let up = 2f64.powi(e);
            let scaled: Vec<f64> = features.iter().map(|v| v * up).collect();
            let p_up = RefineParams {
                merge_difference: Some(limit * up),
                ..params
            };
            let mut big = labels.clone();
            assert_eq!(
                refine(&mut big, h, w, &scaled, c, &p_up).ok(),
                Some(n),
                "scaled by 2^{e}"
            );
            assert_eq!(big, refined, "scaled by 2^{e}");
        }
    }
    let mut again = labels.clone();
    assert_eq!(
        refine(&mut again, h, w, &features, c, &params).ok(),
        Some(n)
    );
    assert_eq!(again, refined);
});
