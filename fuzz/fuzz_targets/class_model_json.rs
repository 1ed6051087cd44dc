//! Model files: any text is refused with an error or read into a model that decodes a
//! path, and writes back and reads again to the same model. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::hmm::{ClassModel, Decoding};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok((model, metadata)) = ClassModel::from_json(text) else {
        return;
    };
    let d = model.hmm().emissions().n_features();
    let x: Vec<f64> = (0..4 * d).map(|i| (i % 7) as f64 / 7.0).collect();
    for decoding in [Decoding::Viterbi, Decoding::Map] {
        if let Ok(classes) = model.decode_classes(&x, decoding) {
            assert_eq!(classes.len(), 4);
            assert!(classes.iter().all(|&c| c < model.classes().len()));
        }
    }
    let (again, _) = ClassModel::from_json(&model.to_json(metadata)).expect("written model reads");
    assert_eq!(again.to_json(None), model.to_json(None));
});
