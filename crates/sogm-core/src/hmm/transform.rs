//! The input transform applied to observations before the emissions see them.
//!
//! SOGM observations are probabilities; the paper models them as logit-normal, so the
//! mixtures live on `logit(p)`. [`InputTransform::Logit`] clips every probability to
//! `[eps, 1 - eps]` first (default [`DEFAULT_EPS`](crate::logodds::DEFAULT_EPS) = 1e-6,
//! so logits stay within about ±13.8) and refuses values outside `[0, 1]`.

use super::HmmError;
use crate::logodds;

/// How observations are mapped into the emissions' feature space.
///
/// # Example
/// ```
/// use sogm_core::hmm::InputTransform;
/// assert_eq!(InputTransform::default(), InputTransform::Identity);
/// assert_eq!(InputTransform::Identity.apply(&[2.5])?.into_owned(), [2.5]);
/// assert_eq!(InputTransform::logit().apply(&[0.5])?.into_owned(), [0.0]);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum InputTransform {
    /// Features are used as they are.
    #[default]
    Identity,
    /// Features are probabilities; the model sees `logit(clip(p, eps, 1 - eps))`.
    Logit {
        /// The clipping constant, `0 < eps < 0.5`.
        eps: f64,
    },
}

impl InputTransform {
    /// The logit transform with the default `eps`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::InputTransform;
    /// let z = InputTransform::logit().apply(&[0.0, 1.0])?; // clipped to [1e-6, 1 - 1e-6]
    /// assert!((z[0] + 13.8155).abs() < 1e-3 && (z[1] - 13.8155).abs() < 1e-3);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn logit() -> Self {
        InputTransform::Logit {
            eps: logodds::DEFAULT_EPS,
        }
    }

    /// Checks the transform's own parameters.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::InputTransform;
    /// assert!(InputTransform::logit().validate().is_ok());
    /// assert!(InputTransform::Logit { eps: 0.5 }.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), HmmError> {
        if let InputTransform::Logit { eps } = *self
            && !(eps > 0.0 && eps < 0.5)
        {
            return Err(HmmError::InvalidArgument {
                argument: "eps",
                expected: "0 < eps < 0.5".into(),
                got: format!("{eps}"),
            });
        }
        Ok(())
    }

    /// Applies the transform to observations (any layout), checking them.
    ///
    /// # Errors
    /// NaN or infinity; with `Logit`, values outside `[0, 1]`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::InputTransform;
    /// let y = InputTransform::Logit { eps: 0.25 }.apply(&[0.5, 1.0])?;
    /// assert_eq!(y.into_owned(), vec![0.0, 3.0_f64.ln()]);
    /// assert!(InputTransform::logit().apply(&[1.5]).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn apply<'a>(&self, x: &'a [f64]) -> Result<std::borrow::Cow<'a, [f64]>, HmmError> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(HmmError::NonFinite {
                argument: "X",
                index: i,
            });
        }
        match *self {
            InputTransform::Identity => Ok(std::borrow::Cow::Borrowed(x)),
            InputTransform::Logit { eps } => {
                if let Some(i) = x.iter().position(|v| !(0.0..=1.0).contains(v)) {
                    return Err(HmmError::InvalidArgument {
                        argument: "X",
                        expected: "probabilities in [0, 1] (transform=\"logit\")".into(),
                        got: format!("{} at flat index {i}", x[i]),
                    });
                }
                Ok(std::borrow::Cow::Owned(
                    x.iter().map(|&p| logodds::logit_clipped(p, eps)).collect(),
                ))
            }
        }
    }

    /// Maps features back to observations (the logistic function for `Logit`), for
    /// example to turn sampled logits into probabilities.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::InputTransform;
    /// let t = InputTransform::logit();
    /// let mut z = t.apply(&[0.2, 0.7])?.into_owned();
    /// t.invert(&mut z);
    /// assert!((z[0] - 0.2).abs() < 1e-12 && (z[1] - 0.7).abs() < 1e-12);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn invert(&self, z: &mut [f64]) {
        if let InputTransform::Logit { .. } = self {
            z.iter_mut().for_each(|v| *v = logodds::probability(*v));
        }
    }
}
