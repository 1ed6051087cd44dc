//! SLIC on any small image and settings: NaN, infinities, huge values, masks, SLICO,
//! smoothing, Lab, weights, spacing and subsampling. The checks refuse what is invalid;
//! whatever they accept segments to a label raster of the right size whose labels are
//! `0..n_labels` exactly where the mask is set (each label used; with connectivity
//! enforced, each one 4-connected piece), the same twice over. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::supercell::{SlicParams, slic};
use sogm_fuzz::{byte, numbers, size};

fuzz_target!(|data: &[u8]| {
    let (h, w, c) = (size(data, 0, 20), size(data, 1, 20), size(data, 2, 4));
    let flags = byte(data, 3);
    let mut next = numbers(data, 16, 0.5);
    let scalar = |b: u8, raw: f64| if b & 0x80 != 0 { raw } else { b as f64 / 16.0 };
    let p = SlicParams {
        n_segments: byte(data, 4) as usize % 48,
        compactness: scalar(byte(data, 5), next()),
        max_num_iter: byte(data, 6) as usize % 12,
        spacing: [scalar(byte(data, 7), next()), scalar(byte(data, 8), next())],
        feature_weights: (flags & 1 != 0).then(|| (0..c).map(|_| next()).collect()),
        slic_zero: flags & 2 != 0,
        enforce_connectivity: flags & 4 != 0,
        min_size_factor: scalar(byte(data, 9), next()),
        max_size_factor: scalar(byte(data, 10), next()),
        tol: scalar(byte(data, 11), next()),
        subsample_stride: byte(data, 12) as usize % 4,
        sigma: [
            scalar(byte(data, 13), next()),
            scalar(byte(data, 14), next()),
        ],
        convert2lab: flags & 8 != 0,
    };
    let mask: Option<Vec<bool>> = (flags & 16 != 0).then(|| {
        (0..h * w)
            .map(|i| byte(data, 15).rotate_left(i as u32) & 1 != 0)
            .collect()
    });
    let features: Vec<f64> = (0..h * w * c)
        .map(|i| {
            if flags & 32 != 0 {
                next()
            } else {
                byte(data, 16 + i) as f64 / 255.0
            }
        })
        .collect();
    let Ok(seg) = slic(&features, h, w, c, mask.as_deref(), &p) else {
        return;
    };
    assert_eq!((seg.height, seg.width, seg.labels.len()), (h, w, h * w));
    let n = seg.n_labels;
    let mut size = vec![0usize; n];
    for (i, &l) in seg.labels.iter().enumerate() {
        let observed = mask.as_ref().is_none_or(|m| m[i]);
        assert_eq!(l >= 0, observed, "cell {i}: label {l}");
        if l >= 0 {
            assert!((l as usize) < n, "label {l} of {n}");
            size[l as usize] += 1;
        }
    }
    assert!(size.iter().all(|&s| s > 0), "unused labels: {size:?}");
    if p.enforce_connectivity {
        // Flood each label from its first cell: it must reach all of the label's cells.
        let mut seen = vec![false; h * w];
        for start in 0..h * w {
            let l = seg.labels[start];
            if l < 0 || seen[start] {
                continue;
            }
            let mut stack = vec![start];
            seen[start] = true;
            let mut reached = 0;
            while let Some(i) = stack.pop() {
                reached += 1;
                let (y, x) = (i / w, i % w);
                let neighbours = [
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                ];
                for j in neighbours.into_iter().flatten() {
                    if !seen[j] && seg.labels[j] == l {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            assert_eq!(reached, size[l as usize], "label {l} is in pieces");
        }
    }
    assert_eq!(
        slic(&features, h, w, c, mask.as_deref(), &p).expect("again"),
        seg
    );
});
