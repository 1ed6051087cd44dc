//! The streaming decoder against offline forward–backward, and model files round trips.
use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform, OnlineDecoder};

mod common;

fn model() -> ClassModel {
    // Three classes of three states, two features, two components; probabilities in.
    let n = 9;
    let class_means = [[-2.0, -1.5], [0.0, 1.0], [2.0, -0.5]];
    let mut means = Vec::new();
    for s in 0..n {
        for k in 0..2 {
            let c = class_means[s / 3];
            means.extend([c[0] + 0.1 * k as f64, c[1] - 0.05 * (s % 3) as f64]);
        }
    }
    let e = Gmm::diag(n, 2, 2, vec![0.5; n * 2], means, vec![0.4; n * 4]).expect("gmm");
    ClassModel::bakis(
        vec!["ground".into(), "table".into(), "object".into()],
        3,
        2,
        0.15,
        e,
        InputTransform::logit(),
    )
    .expect("model")
}

fn stream() -> Vec<f64> {
    let p = |l: f64| 1.0 / (1.0 + (-l).exp());
    (0..60)
        .flat_map(|t| {
            let c = [[-2.0, -1.5], [0.0, 1.0], [2.0, -0.5]][(t / 12) % 3];
            let wobble = ((t * 37 % 11) as f64 / 11.0 - 0.5) * 0.8;
            [p(c[0] + wobble), p(c[1] - wobble)]
        })
        .collect()
}

#[test]
fn the_filtered_posterior_at_the_last_step_equals_the_offline_posterior() {
    let m = model();
    let x = stream();
    let mut online = OnlineDecoder::new(m.clone(), 0);
    for (t, obs) in x.chunks_exact(2).enumerate() {
        online.push(obs).expect("push");
        let (ll, post) = m.class_posteriors(&x[..2 * (t + 1)]).expect("offline");
        let last = &post[3 * t..3 * t + 3];
        for (a, b) in online.filtered().iter().zip(last) {
            assert!((a - b).abs() < 1e-10, "step {t}: {a} vs {b}");
        }
        assert!((online.log_likelihood() - ll).abs() < 1e-9 * ll.abs().max(1.0));
    }
}

#[test]
fn fixed_lag_decisions_equal_the_offline_posterior_of_the_prefix() {
    let m = model();
    let x = stream();
    let lag = 4;
    let mut online = OnlineDecoder::new(m.clone(), lag);
    for (t, obs) in x.chunks_exact(2).enumerate() {
        let decision = online.push(obs).expect("push");
        if t < lag {
            assert!(decision.is_none());
            continue;
        }
        let d = decision.expect("decision");
        assert_eq!(d.step, t - lag);
        let (_, post) = m.class_posteriors(&x[..2 * (t + 1)]).expect("offline");
        let want = &post[3 * d.step..3 * d.step + 3];
        for (a, b) in d.posterior.iter().zip(want) {
            assert!((a - b).abs() < 1e-10);
        }
    }
    // The decoded classes follow the stream's blocks of 12 steps.
    let classes = m.decode_classes(&x, Decoding::Viterbi).expect("decode");
    assert_eq!(classes[5], 0);
    assert_eq!(classes[17], 1);
    assert_eq!(classes[29], 2);
    assert_eq!(classes, m.decode_classes(&x, Decoding::Map).expect("map"));
}

#[test]
fn bad_pushes_leave_the_decoder_unchanged() {
    let mut online = OnlineDecoder::new(model(), 2);
    online.push(&[0.1, 0.2]).expect("push");
    let before = (online.steps(), online.filtered(), online.log_likelihood());
    assert!(online.push(&[0.1]).is_err());
    assert!(online.push(&[0.1, 1.5]).is_err());
    assert!(online.push(&[f64::NAN, 0.5]).is_err());
    assert_eq!(
        before,
        (online.steps(), online.filtered(), online.log_likelihood())
    );
}

#[test]
fn save_load_decode_is_identical() {
    let m = model();
    let dir = std::env::temp_dir().join(format!("sogm-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("model.json");
    let meta = serde_json::json!({"trained_on": "test"});
    m.save(&path, Some(meta.clone())).expect("save");
    let (back, back_meta) = ClassModel::load(&path).expect("load");
    assert_eq!(back, m);
    assert_eq!(back_meta, Some(meta));
    let x = stream();
    assert_eq!(
        back.decode_classes(&x, Decoding::Viterbi).expect("decode"),
        m.decode_classes(&x, Decoding::Viterbi).expect("decode")
    );
    let text = std::fs::read_to_string(&path).expect("read");
    for broken in [
        text.replace("sogm.class_hmm", "other.format"),
        text.replace("\"version\": 1", "\"version\": 7"),
        text.replace("\"n_mix\": 2", "\"n_mix\": 2, \"surprise\": 1"),
        text[..text.len() / 2].to_string(),
        text.replace("\"startprob\": [", "\"startprob\": [0.5, "),
    ] {
        assert!(ClassModel::from_json(&broken).is_err());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Two Bakis chains of 30 over the emissions of the offline tests' nearly impossible
/// state (`common::ruled_out_emissions`).
fn ruled_out_model() -> ClassModel {
    ClassModel::bakis(
        vec!["a".into(), "b".into()],
        30,
        2,
        0.1,
        common::ruled_out_emissions(),
        InputTransform::Identity,
    )
    .expect("model")
}

#[test]
fn fixed_lag_decisions_stay_finite_when_the_filter_ruled_the_true_class_out() {
    // Chain 1 falls to a subnormal filtered probability during 37 steps that fit chain 0,
    // then the data fit chain 1 only (see the offline test of the same case): the scaled
    // backward recursion over the lag window overflows, and the decoder smooths the
    // window in log space instead.
    let m = ruled_out_model();
    let x: Vec<f64> = (0..82).map(|i| if i < 37 { 1.0 } else { -1.0 }).collect();
    let lag = 40;
    let mut online = OnlineDecoder::new(m.clone(), lag);
    let mut worst: f64 = 0.0;
    for (t, obs) in x.chunks_exact(1).enumerate() {
        let Some(d) = online.push(obs).expect("push") else {
            continue;
        };
        let (_, post) = m.class_posteriors(&x[..t + 1]).expect("offline");
        for (a, b) in d.posterior.iter().zip(&post[2 * d.step..2 * d.step + 2]) {
            assert!(a.is_finite());
            worst = worst.max((a - b).abs());
        }
    }
    assert!(worst < 1e-6, "largest difference {worst}");
}

#[test]
fn the_filter_keeps_a_state_that_falls_below_the_smallest_double() {
    // The offline case of a nearly impossible state (see the brute-force tests): for k
    // from 38 on, chain 1's filtered probability is below the smallest double when the
    // data turn to it. A scaled filter keeps it as 0 and then follows chain 0 with a
    // log-likelihood hundreds of nats too low; the log-space filter follows the data.
    let m = ruled_out_model();
    for k in [36, 38, 60, 100] {
        let x: Vec<f64> = (0..k + 45)
            .map(|i| if i < k { 1.0 } else { -1.0 })
            .collect();
        let mut online = OnlineDecoder::new(m.clone(), 0);
        for t in 0..x.len() {
            online.push(&x[t..t + 1]).expect("push");
            if t + 1 < k || (t + 1 - k) % 5 != 0 {
                continue;
            }
            let (ll, post) = m.class_posteriors(&x[..t + 1]).expect("offline");
            for (a, b) in online.filtered().iter().zip(&post[2 * t..2 * t + 2]) {
                assert!((a - b).abs() < 1e-9, "k={k} step {t}: {a} vs {b}");
            }
            let diff = (online.log_likelihood() - ll).abs();
            assert!(diff < 1e-9 * ll.abs(), "k={k} step {t}: {diff}");
        }
        // Chain 1 costs e^-19 a step while the data fit chain 0 and saves e^-20 a step
        // after: up to k = 47 the last 45 steps win it back.
        let want = if k <= 47 { 1 } else { 0 };
        assert_eq!(online.filtered_class(), want, "k={k}");
    }
}

#[test]
fn a_resumed_checkpoint_continues_the_stream_bit_for_bit() {
    let x = stream();
    for lag in [0, 3] {
        for cut in [0, 1, 2, 17, 59] {
            let mut whole = OnlineDecoder::new(model(), lag);
            for obs in x[..2 * cut].chunks_exact(2) {
                whole.push(obs).expect("push");
            }
            let text = whole.to_json();
            let mut resumed = OnlineDecoder::from_json(&text).expect("resume");
            assert_eq!(resumed.to_json(), text);
            assert_eq!(resumed.steps(), cut);
            for obs in x[2 * cut..].chunks_exact(2) {
                assert_eq!(
                    resumed.push(obs).expect("push"),
                    whole.push(obs).expect("push")
                );
                assert_eq!(resumed.filtered(), whole.filtered());
                assert_eq!(
                    resumed.log_likelihood().to_bits(),
                    whole.log_likelihood().to_bits()
                );
            }
        }
    }
}

#[test]
fn broken_checkpoints_are_refused() {
    let mut online = OnlineDecoder::new(model(), 2);
    for obs in stream()[..10].chunks_exact(2) {
        online.push(obs).expect("push");
    }
    let text = online.to_json();
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut w = v.clone();
        f(&mut w);
        w.to_string()
    };
    for broken in [
        text[..text.len() / 2].to_string(),
        edit(&|w| w["format"] = "sogm.class_hmm".into()),
        edit(&|w| w["version"] = 2.into()),
        edit(&|w| w["surprise"] = 1.into()),
        edit(&|w| w["steps"] = 2.into()),
        edit(&|w| w["lag"] = 7.into()),
        edit(&|w| w["log_likelihood"] = serde_json::Value::Null),
        edit(&|w| {
            w["window"][0]["log_alpha"]
                .as_array_mut()
                .expect("an array")
                .pop();
        }),
        edit(&|w| w["window"][1]["log_alpha"][0] = 3.0.into()),
        edit(&|w| w["window"][2]["log_c"] = serde_json::Value::Null),
        edit(&|w| w["model"]["startprob"][0] = 0.9.into()),
    ] {
        assert!(OnlineDecoder::from_json(&broken).is_err(), "{broken}");
    }
}
