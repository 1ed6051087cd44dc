//! Criterion bench of W-HMM inference: 3 Bakis chains of 30 states (90 states), 2
//! diagonal Gaussian components over 3 features; Viterbi, score, the emission
//! log-likelihoods and the E-step's sufficient statistics of one sequence of
//! T = 20 000 (benches/bench_hmm.py times T = 100 000 against hmmlearn); Viterbi and the
//! emissions again for a model whose densities are evaluated in direct form (variances
//! of 1e-7).
#![allow(missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use sogm_core::hmm::{Gmm, Hmm, Transitions};
use std::hint::black_box;

const C: usize = 3;
const J: usize = 30;
const M: usize = 2;
const F: usize = 3;
const T: usize = 20_000;
const LEVELS: [[f64; F]; C] = [[-2.0, -1.0, -2.0], [0.0, 1.5, 0.5], [2.0, 0.0, 2.5]];

/// The W-HMM model with every variance `var`.
fn model_with_variance(var: f64) -> Hmm {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let n = C * J;
    let mut means = Vec::with_capacity(n * M * F);
    for s in 0..n {
        for _ in 0..M {
            for level in LEVELS[s / J] {
                means.push(level + 0.4 * (rng.random::<f64>() - 0.5));
            }
        }
    }
    let emissions = Gmm::diag(n, M, F, vec![0.5; n * M], means, vec![var; n * M * F]).expect("gmm");
    let transitions = Transitions::bakis(C, J, 2, 0.1).expect("bakis");
    let mut start = vec![0.0; n];
    for c in 0..C {
        start[c * J] = 1.0 / C as f64;
    }
    Hmm::new(start, transitions, emissions).expect("hmm")
}

fn model() -> Hmm {
    model_with_variance(0.5)
}

fn observations() -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut x = Vec::with_capacity(T * F);
    let mut class = 0;
    for t in 0..T {
        if t % 50 == 0 {
            class = rng.random_range(0..C);
        }
        for level in LEVELS[class] {
            x.push(level + 0.8 * (rng.random::<f64>() - 0.5) * 3.4);
        }
    }
    x
}

fn bench_inference(c: &mut Criterion) {
    let hmm = model();
    let x = observations();
    let mut group = c.benchmark_group("w_hmm");
    group.throughput(Throughput::Elements((T * C * J) as u64));
    group.bench_function("viterbi", |b| {
        b.iter(|| black_box(hmm.viterbi(black_box(&x)).expect("ok")))
    });
    group.bench_function("score", |b| {
        b.iter(|| black_box(hmm.score(black_box(&x)).expect("ok")))
    });
    group.bench_function("emission_log_likelihoods", |b| {
        b.iter(|| black_box(hmm.emission_log_likelihoods(black_box(&x)).expect("ok")))
    });
    // The E-step of one EM iteration: forward-backward and every statistic.
    group.bench_function("sufficient_statistics", |b| {
        b.iter(|| black_box(hmm.sequence_stats(black_box(&x)).expect("ok")))
    });
    // Variances of 1e-7 for means some 4 apart: the expanded forms are inaccurate even
    // about the means' centre, so the densities are evaluated in direct form.
    let direct = model_with_variance(1e-7);
    group.bench_function("viterbi_direct_forms", |b| {
        b.iter(|| black_box(direct.viterbi(black_box(&x)).expect("ok")))
    });
    group.bench_function("emission_log_likelihoods_direct_forms", |b| {
        b.iter(|| black_box(direct.emission_log_likelihoods(black_box(&x)).expect("ok")))
    });
    group.finish();
}

criterion_group!(benches, bench_inference);
criterion_main!(benches);
