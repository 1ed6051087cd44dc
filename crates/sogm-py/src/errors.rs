//! The one place where core errors become Python exceptions.
//!
//! The exception classes live in `sogm.errors` (Python, so that they can inherit from both
//! `SogmError` and the matching built-in: `ValueError`, `KeyError`, `IndexError`,
//! `TypeError`); they are looked up once and cached.

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;
use sogm_core::classify::ClassifyError;
use sogm_core::grid::GridError;
use sogm_core::hmm::HmmError;
use sogm_core::kmeans::KMeansError;
use sogm_core::supercell::SupercellError;
use sogm_sim::SimError;

static INVALID_ARGUMENT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static IMPOSSIBLE_SEQUENCE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static GEOMETRY_MISMATCH: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static UNKNOWN_LAYER: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static OUT_OF_MAP: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static FILE_FORMAT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static UNSUPPORTED_VERSION: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ARGUMENT_TYPE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SOGM_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn raise(py: Python<'_>, cell: &'static PyOnceLock<Py<PyType>>, name: &str, msg: String) -> PyErr {
    match cell.import(py, "sogm.errors", name) {
        Ok(ty) => PyErr::from_type(ty.clone(), msg),
        Err(e) => e,
    }
}

/// A `sogm.errors.InvalidArgumentError` (a `ValueError`).
pub fn invalid_argument(msg: impl Into<String>) -> PyErr {
    Python::attach(|py| raise(py, &INVALID_ARGUMENT, "InvalidArgumentError", msg.into()))
}

/// A `sogm.errors.ArgumentTypeError` (a `TypeError`).
pub fn argument_type(msg: impl Into<String>) -> PyErr {
    Python::attach(|py| raise(py, &ARGUMENT_TYPE, "ArgumentTypeError", msg.into()))
}

/// Converts a grid error into the matching Python exception.
pub fn grid_error(err: GridError) -> PyErr {
    let msg = err.to_string();
    Python::attach(|py| match err {
        GridError::GeometryMismatch { .. } => {
            raise(py, &GEOMETRY_MISMATCH, "GeometryMismatchError", msg)
        }
        GridError::UnknownLayer { .. } | GridError::LayerIndexOutOfRange { .. } => {
            raise(py, &UNKNOWN_LAYER, "UnknownLayerError", msg)
        }
        GridError::CellOutOfRange { .. } | GridError::PointOutsideMap { .. } => {
            raise(py, &OUT_OF_MAP, "OutOfMapError", msg)
        }
        GridError::Format { .. } => raise(py, &FILE_FORMAT, "FileFormatError", msg),
        GridError::UnsupportedVersion { .. } => {
            raise(py, &UNSUPPORTED_VERSION, "UnsupportedVersionError", msg)
        }
        GridError::Io { path, source } => os_error(&path, &source),
        _ => raise(py, &INVALID_ARGUMENT, "InvalidArgumentError", msg),
    })
}

/// Converts an HMM error into the matching Python exception.
pub fn hmm_error(err: HmmError) -> PyErr {
    let msg = err.to_string();
    match err {
        HmmError::Io { path, source } => os_error(&path, &source),
        HmmError::ImpossibleSequence { .. } => {
            Python::attach(|py| raise(py, &IMPOSSIBLE_SEQUENCE, "ImpossibleSequenceError", msg))
        }
        _ => Python::attach(|py| raise(py, &INVALID_ARGUMENT, "InvalidArgumentError", msg)),
    }
}

/// A `sogm.errors.FileFormatError`.
pub fn file_format(msg: impl Into<String>) -> PyErr {
    Python::attach(|py| raise(py, &FILE_FORMAT, "FileFormatError", msg.into()))
}

/// The operating system's refusal of a file, raised as Python raises it for `open`:
/// `OSError(errno, strerror, filename)`, which is the subclass the error number names
/// (`FileNotFoundError`, `IsADirectoryError`, `PermissionError`, ...) with `filename`
/// set, and reads `[Errno 2] No such file or directory: 'x'`.
pub fn os_error(path: &str, source: &std::io::Error) -> PyErr {
    let Some(errno) = source.raw_os_error() else {
        let msg = format!("{path:?}: {source}");
        return match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
            _ => PyOSError::new_err(msg),
        };
    };
    Python::attach(|py| {
        let strerror = py
            .import("os")
            .and_then(|os| os.call_method1("strerror", (errno,)))
            .and_then(|text| text.extract::<String>())
            .unwrap_or_else(|_| source.to_string());
        PyOSError::new_err((errno, strerror, path.to_string()))
    })
}

/// `Result<T, E>` of a core module into `PyResult<T>`.
pub trait IntoPy<T> {
    /// Maps the error with the module's conversion.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, GridError> {
    fn py(self) -> PyResult<T> {
        self.map_err(grid_error)
    }
}

impl<T> IntoPy<T> for Result<T, HmmError> {
    fn py(self) -> PyResult<T> {
        self.map_err(hmm_error)
    }
}

/// A supercell error: every variant is bad input, an `InvalidArgumentError`.
pub fn supercell_error(err: SupercellError) -> PyErr {
    invalid_argument(err.to_string())
}

/// A k-means error: bad input, an `InvalidArgumentError`.
pub fn kmeans_error(err: KMeansError) -> PyErr {
    invalid_argument(err.to_string())
}

/// A simulator error: the grid's own errors keep their classes, a stopped run is a plain
/// `SogmError` (the bindings raise the exception that stopped it instead, where there is
/// one), the rest is bad input.
pub fn sim_error(err: SimError) -> PyErr {
    match err {
        SimError::Grid(g) => grid_error(g),
        SimError::Stopped { .. } => {
            let msg = err.to_string();
            Python::attach(|py| raise(py, &SOGM_ERROR, "SogmError", msg))
        }
        other => invalid_argument(other.to_string()),
    }
}

/// A scoring or baseline error: bad input, an `InvalidArgumentError`.
pub fn classify_error(err: ClassifyError) -> PyErr {
    invalid_argument(err.to_string())
}
