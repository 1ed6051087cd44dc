//! Criterion bench of W-SLIC's shape on a smaller grid: SLIC over a 512 x 512 x 3 grid of
//! logits (a piecewise-constant class raster with smooth fields and noise), 500 segments,
//! 10 iterations, connectivity enforced, plain and with subsampled iterations (stride 3);
//! the connectivity step alone; and a round of variance-driven splitting of its supercells
//! (benches/bench_slic.py times 1024 x 1024 against scikit-image and fast-slic).
#![allow(missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use sogm_core::supercell::connectivity::enforce_connectivity;
use sogm_core::supercell::refine::{RefineParams, refine};
use sogm_core::supercell::{SlicParams, slic};
use std::hint::black_box;

const H: usize = 512;
const W: usize = 512;
const C: usize = 3;

fn logits() -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let levels = [[0.3, 0.8, 0.7], [0.2, 0.2, 0.15], [0.85, 0.6, 0.9]];
    let mut x = Vec::with_capacity(H * W * C);
    for y in 0..H {
        for xx in 0..W {
            let (fy, fx) = (y as f64 / H as f64, xx as f64 / W as f64);
            let class = if ((fy - 0.5).powi(2) + (fx - 0.4).powi(2)) < 0.02 {
                2
            } else if fx > 0.15 && fx < 0.85 && fy > 0.2 && fy < 0.8 {
                1
            } else {
                0
            };
            for (k, level) in levels[class].iter().enumerate() {
                let smooth = 0.05 * ((4 + k) as f64 * (fx + fy)).sin();
                let p: f64 = (level + smooth + 0.1 * (rng.random::<f64>() - 0.5)).clamp(0.01, 0.99);
                x.push((p / (1.0 - p)).ln());
            }
        }
    }
    x
}

fn bench_slic(c: &mut Criterion) {
    let x = logits();
    let params = SlicParams {
        n_segments: 500,
        compactness: 0.1,
        ..SlicParams::default()
    };
    let mut group = c.benchmark_group("w_slic_512");
    group.throughput(Throughput::Elements((H * W) as u64));
    group.sample_size(10);
    group.bench_function("slic", |b| {
        b.iter(|| black_box(slic(black_box(&x), H, W, C, None, &params).expect("slic")))
    });
    let subsampled = SlicParams {
        subsample_stride: 3,
        ..params.clone()
    };
    group.bench_function("slic_subsample_stride_3", |b| {
        b.iter(|| black_box(slic(black_box(&x), H, W, C, None, &subsampled).expect("slic")))
    });
    let raw = slic(
        &x,
        H,
        W,
        C,
        None,
        &SlicParams {
            enforce_connectivity: false,
            ..params.clone()
        },
    )
    .expect("slic");
    group.bench_function("enforce_connectivity", |b| {
        b.iter(|| {
            let mut labels = raw.labels.clone();
            black_box(enforce_connectivity(&mut labels, H, W, 262, 1572))
        })
    });
    // Every supercell whose logit variance exceeds 0.01 splits: nearly all of them here.
    let segmented = slic(&x, H, W, C, None, &params).expect("slic");
    let split = RefineParams {
        split_variance: Some(0.01),
        max_rounds: 1,
        ..RefineParams::default()
    };
    group.bench_function("refine_split_one_round", |b| {
        b.iter(|| {
            let mut labels = segmented.labels.clone();
            black_box(refine(&mut labels, H, W, &x, C, &split).expect("refine"))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_slic);
criterion_main!(benches);
