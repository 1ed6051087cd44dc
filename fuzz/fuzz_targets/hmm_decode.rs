//! The HMM on hostile numbers: a two-class Bakis model whose means, variances, exit
//! probability and observations come from the input (NaN, infinities, subnormals and huge
//! values included). Construction refuses what is invalid; whatever it accepts scores,
//! decodes and trains to an error or to well-formed results. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform, OnlineDecoder, TrainOptions};
use sogm_fuzz::numbers;

fuzz_target!(|data: &[u8]| {
    let mut next = numbers(data, 0, 0.5);
    let (n_per_class, dims) = (2, 2);
    let n_states = 2 * n_per_class;
    let weights = vec![1.0; n_states];
    let means: Vec<f64> = (0..n_states * dims).map(|_| next()).collect();
    let vars: Vec<f64> = (0..n_states * dims).map(|_| next()).collect();
    let exit = next();
    let Ok(emissions) = Gmm::diag(n_states, 1, dims, weights, means, vars) else {
        return;
    };
    let transform = if next() > 0.0 {
        InputTransform::Logit { eps: next() }
    } else {
        InputTransform::Identity
    };
    let classes = vec!["ground".to_string(), "object".to_string()];
    let Ok(model) = ClassModel::bakis(classes, n_per_class, 1, exit, emissions, transform) else {
        return;
    };
    let x: Vec<f64> = (0..6 * dims).map(|_| next()).collect();
    let t = x.len() / dims;
    if let Ok(score) = model.hmm().score(&x) {
        assert!(!score.is_nan() && score < f64::INFINITY);
    }
    for decoding in [Decoding::Viterbi, Decoding::Map] {
        if let Ok(classes) = model.decode_classes(&x, decoding) {
            assert_eq!(classes.len(), t);
            assert!(classes.iter().all(|&c| c < 2));
        }
    }
    let is_distribution = |p: &[f64]| {
        p.iter().all(|p| (0.0..=1.0 + 1e-9).contains(p))
            && (p.iter().sum::<f64>() - 1.0).abs() < 1e-6
    };
    if let Ok((_, posteriors)) = model.class_posteriors(&x) {
        assert_eq!(posteriors.len(), 2 * t);
        assert!(posteriors.chunks(2).all(is_distribution), "{posteriors:?}");
    }
    let mut online = OnlineDecoder::new(model.clone(), 2);
    for step in x.chunks(dims) {
        if online.push(step).is_err() {
            break;
        }
        assert!(is_distribution(&online.filtered()));
    }
    let mut hmm = model.hmm().clone();
    let opts = TrainOptions {
        n_iter: 3,
        ..TrainOptions::default()
    };
    if hmm.fit(&[&x], &opts).is_ok() {
        assert!(hmm.start().iter().all(|p| p.is_finite()));
    }
});
