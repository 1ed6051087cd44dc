//! Streaming-decoder checkpoints: any text is refused with an error or resumes a stream
//! that writes back to the same checkpoint and goes on filtering to distributions. Never
//! a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::hmm::OnlineDecoder;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut online) = OnlineDecoder::from_json(text) else {
        return;
    };
    let checkpoint = online.to_json();
    let resumed = OnlineDecoder::from_json(&checkpoint).expect("a written checkpoint resumes");
    assert_eq!(resumed.to_json(), checkpoint);
    let n_classes = online.model().classes().len();
    let d = online.model().hmm().emissions().n_features();
    for t in 0..3 {
        let x: Vec<f64> = (0..d).map(|i| ((t + i) % 5) as f64 / 5.0 + 0.1).collect();
        let Ok(decision) = online.push(&x) else {
            break;
        };
        let filtered = online.filtered();
        assert_eq!(filtered.len(), n_classes);
        assert!(
            (filtered.iter().sum::<f64>() - 1.0).abs() < 1e-6,
            "{filtered:?}"
        );
        if let Some(decision) = decision {
            assert!(decision.class < n_classes);
        }
    }
});
