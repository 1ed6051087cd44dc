//! Model files: a versioned, documented JSON format that Python and Rust both read.
//!
//! ```json
//! {
//!   "format": "sogm.class_hmm",
//!   "version": 1,
//!   "classes": ["ground", "table", "object"],
//!   "state_class": [0, 0, ...],            // class of every state
//!   "transform": {"kind": "logit", "eps": 1e-6},   // or {"kind": "identity"}
//!   "n_states": 30, "n_mix": 1, "n_features": 3,
//!   "covariance_type": "diag",             // or "spherical", "full", "tied"
//!   "startprob": [...],                    // (n,)
//!   "transitions": [[from, to, p], ...],   // the stored edges; all others are zero
//!   "weights": [...],                      // (n, M) row-major
//!   "means": [...],                        // (n, M, F) row-major
//!   "covars": [...],                       // diag (n, M, F), spherical (n, M),
//!                                          // full (n, M, F, F), tied (n, F, F)
//!   "metadata": {...}                      // optional free-form provenance
//! }
//! ```
//!
//! Reading refuses another `format`, a newer `version`, unknown or missing fields, and
//! everything [`ClassModel::new`](super::ClassModel::new) refuses (rows that do not sum
//! to one, wrong sizes, ...), so a file either loads into a valid model or not at all.

use super::{ClassModel, CovarianceType, Gmm, Hmm, HmmError, InputTransform, Transitions};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of a model file.
pub const MODEL_FORMAT: &str = "sogm.class_hmm";
/// The version this library writes and the newest it reads.
pub const MODEL_VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
enum TransformFile {
    Identity,
    Logit { eps: f64 },
}

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    classes: Vec<String>,
    state_class: Vec<usize>,
    transform: TransformFile,
    n_states: usize,
    n_mix: usize,
    n_features: usize,
    covariance_type: String,
    startprob: Vec<f64>,
    transitions: Vec<(usize, usize, f64)>,
    weights: Vec<f64>,
    means: Vec<f64>,
    covars: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    metadata: Option<serde_json::Value>,
}

fn bad(reason: impl Into<String>) -> HmmError {
    HmmError::InvalidArgument {
        argument: "model file",
        expected: format!("a {MODEL_FORMAT} file of version <= {MODEL_VERSION}"),
        got: reason.into(),
    }
}

impl ClassModel {
    /// The model as JSON text, with optional free-form `metadata` (provenance).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// let text = m.to_json(Some(serde_json::json!({"note": "by hand"})));
    /// assert!(text.contains("\"format\": \"sogm.class_hmm\"") || text.contains("\"format\":\"sogm.class_hmm\""));
    /// let (read, metadata) = ClassModel::from_json(&text)?;
    /// assert_eq!((read, metadata.unwrap()["note"].as_str()), (m, Some("by hand")));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn to_json(&self, metadata: Option<serde_json::Value>) -> String {
        let hmm = self.hmm();
        let e = hmm.emissions();
        let file = ModelFile {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            classes: self.classes().to_vec(),
            state_class: self.state_class().to_vec(),
            transform: match self.transform() {
                InputTransform::Identity => TransformFile::Identity,
                InputTransform::Logit { eps } => TransformFile::Logit { eps },
            },
            n_states: hmm.n_states(),
            n_mix: e.n_mix(),
            n_features: e.n_features(),
            covariance_type: e.covariance_type().as_str().into(),
            startprob: hmm.start().to_vec(),
            transitions: hmm
                .transitions()
                .edges()
                .zip(hmm.transitions().probs())
                .map(|((i, j), &p)| (i, j, p))
                .collect(),
            weights: e.weights().to_vec(),
            means: e.means().to_vec(),
            covars: e.covars().to_vec(),
            metadata,
        };
        serde_json::to_string_pretty(&file).unwrap_or_default()
    }

    /// Reads a model from JSON text; also returns the file's metadata.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.1; 2])?;
    /// let m = ClassModel::bakis(vec!["a".into(), "b".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// let text = m.to_json(None);
    /// assert_eq!(ClassModel::from_json(&text)?.0, m);
    /// assert!(ClassModel::from_json(&text.replace("\"version\": 1", "\"version\": 2")).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn from_json(text: &str) -> Result<(ClassModel, Option<serde_json::Value>), HmmError> {
        let header: Header =
            serde_json::from_str(text).map_err(|e| bad(format!("unreadable JSON: {e}")))?;
        if header.format != MODEL_FORMAT {
            return Err(bad(format!("format {:?}", header.format)));
        }
        if header.version > MODEL_VERSION || header.version == 0 {
            return Err(bad(format!(
                "version {} (written by a newer sogm?)",
                header.version
            )));
        }
        let f: ModelFile =
            serde_json::from_str(text).map_err(|e| bad(format!("invalid content: {e}")))?;
        let kind = CovarianceType::parse(&f.covariance_type)
            .map_err(|_| bad(format!("covariance_type {:?}", f.covariance_type)))?;
        // The declared sizes must agree with the arrays the file holds before anything
        // is allocated by them (a header asking for 10^12 states is refused here).
        let means_len = f
            .n_states
            .checked_mul(f.n_mix)
            .and_then(|k| k.checked_mul(f.n_features));
        if f.startprob.len() != f.n_states || means_len != Some(f.means.len()) {
            return Err(bad(format!(
                "sizes: {} states x {} components x {} features, but {} start probabilities \
                 and {} mean values",
                f.n_states,
                f.n_mix,
                f.n_features,
                f.startprob.len(),
                f.means.len()
            )));
        }
        let transitions = Transitions::from_edges(f.n_states, &f.transitions)?;
        let emissions = Gmm::new(
            kind,
            f.n_states,
            f.n_mix,
            f.n_features,
            f.weights,
            f.means,
            f.covars,
        )?;
        let hmm = Hmm::new(f.startprob, transitions, emissions)?;
        let transform = match f.transform {
            TransformFile::Identity => InputTransform::Identity,
            TransformFile::Logit { eps } => InputTransform::Logit { eps },
        };
        Ok((
            ClassModel::new(hmm, f.classes, f.state_class, transform)?,
            f.metadata,
        ))
    }

    /// Writes the model file at `path`.
    ///
    /// # Errors
    /// [`HmmError::Io`] naming the file.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.1; 2])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "object".into()], 1, 1, 0.1, e,
    ///     InputTransform::Logit { eps: 1e-6 })?;
    /// let path = std::env::temp_dir().join(format!("sogm-doc-model-{}.json", std::process::id()));
    /// m.save(&path, Some(serde_json::json!({"trained_on": "nothing"})))?;
    /// let (read, metadata) = ClassModel::load(&path)?;
    /// assert_eq!(read, m); // every number read back to the same bits
    /// assert_eq!(metadata.unwrap()["trained_on"], "nothing");
    /// # std::fs::remove_file(&path).ok();
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn save(
        &self,
        path: impl AsRef<Path>,
        metadata: Option<serde_json::Value>,
    ) -> Result<(), HmmError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json(metadata)).map_err(|e| HmmError::Io {
            path: path.display().to_string(),
            source: e,
        })
    }

    /// Reads a model file (see [`save`](Self::save) for an example).
    ///
    /// # Errors
    /// [`HmmError::Io`] naming the file, and the errors of [`from_json`](Self::from_json).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::ClassModel;
    /// let missing = std::env::temp_dir().join("sogm-doc-no-such-model.json");
    /// let err = ClassModel::load(&missing).unwrap_err();
    /// assert!(err.to_string().contains("sogm-doc-no-such-model.json")); // names the file
    /// ```
    pub fn load(
        path: impl AsRef<Path>,
    ) -> Result<(ClassModel, Option<serde_json::Value>), HmmError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| HmmError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_json(&text)
    }
}
