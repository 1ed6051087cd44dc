//! Conversion of Python arguments into core types, with messages that name the argument,
//! the expected shape and dtype, and what came.
//!
//! Arrays of any real dtype and memory layout are converted once (`numpy.ascontiguousarray`
//! with the target dtype); anything else is refused with a `TypeError`, and wrong shapes
//! with a `ValueError`. Scalar numbers are read by [`number`] and its named extractors
//! ([`real`], [`integer`], [`real_pair`], ...), which refuse bools.

use crate::errors::{argument_type, invalid_argument};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::PyClass;
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyTuple};

/// What a scalar number argument of this type expects, for the messages of [`number`].
pub trait NumberKind {
    /// For example "an integer".
    const EXPECTED: &'static str;
    /// The range beyond which a Python number does not fit, for example "in [0, 2**64)".
    const RANGE: &'static str;
}

macro_rules! number_kind {
    ($($t:ty => $expected:literal, $range:literal;)*) => {
        $(impl NumberKind for $t {
            const EXPECTED: &'static str = $expected;
            const RANGE: &'static str = $range;
        })*
    };
}

number_kind! {
    i64 => "an integer", "in [-2**63, 2**63)";
    i128 => "an integer", "in [-2**127, 2**127)";
    u64 => "an integer", "in [0, 2**64)";
    f64 => "a real number", "within the range of a float64";
}

/// Python's `bool` or numpy's (`numpy.bool`, `numpy.bool_` before numpy 2).
fn is_bool(obj: &Bound<'_, PyAny>) -> bool {
    if obj.is_instance_of::<PyBool>() {
        return true;
    }
    if obj.is_exact_instance_of::<PyFloat>() || obj.is_exact_instance_of::<PyInt>() {
        return false; // the common case, without looking up the type's name
    }
    obj.get_type().fully_qualified_name().is_ok_and(|n| {
        n.to_cow()
            .is_ok_and(|n| n == "numpy.bool" || n == "numpy.bool_")
    })
}

/// A bool, or a list or tuple with one among its elements (or theirs, `depth` levels
/// down): numpy would take it for 1 or 0 beside the numbers.
fn holds_bool(obj: &Bound<'_, PyAny>, depth: u32) -> bool {
    if is_bool(obj) {
        return true;
    }
    if depth == 0 {
        return false;
    }
    if let Ok(list) = obj.cast::<PyList>() {
        return list.iter().any(|v| holds_bool(&v, depth - 1));
    }
    if let Ok(tuple) = obj.cast::<PyTuple>() {
        return tuple.iter().any(|v| holds_bool(&v, depth - 1));
    }
    false
}

/// The repr of `obj`, at most 80 characters (its type's name if it has none).
pub(crate) fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    match obj.repr() {
        Ok(r) => r.to_string().chars().take(80).collect(),
        Err(_) => type_name(obj),
    }
}

/// A scalar number argument: a Python or numpy integer or real, never a bool. Python
/// counts `True` as 1, but a flag passed where a count or a length belongs is a caller's
/// mistake. Anything else is an `ArgumentTypeError`, and an integer too large for `T` an
/// `InvalidArgumentError`. Used as `#[pyo3(from_py_with = convert::real)]` (and the
/// other extractors below), so that pyo3 adds the argument's name as a note
/// (`while processing 'width'`).
pub fn number<T>(obj: &Bound<'_, PyAny>) -> PyResult<T>
where
    T: NumberKind + for<'a, 'py> FromPyObject<'a, 'py>,
{
    let refused = || argument_type(format!("expected {}, got {}", T::EXPECTED, short_repr(obj)));
    if is_bool(obj) {
        return Err(refused());
    }
    let py = obj.py();
    obj.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        if e.is_instance_of::<PyOverflowError>(py) {
            invalid_argument(format!(
                "expected {} {}, got {}",
                T::EXPECTED,
                T::RANGE,
                short_repr(obj)
            ))
        } else if e.is_instance_of::<PyTypeError>(py) {
            refused()
        } else {
            e
        }
    })
}

/// A real number argument (see [`number`]).
pub fn real(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    number(obj)
}

/// An integer argument within `i64` (see [`number`]).
pub fn integer(obj: &Bound<'_, PyAny>) -> PyResult<i64> {
    number(obj)
}

/// An integer argument within `i128`, whose range the caller checks (seeds, counts).
pub fn wide_integer(obj: &Bound<'_, PyAny>) -> PyResult<i128> {
    number(obj)
}

/// `None` or a real number argument.
pub fn optional_real(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        real(obj).map(Some)
    }
}

/// `None` or an integer argument within `i128`.
pub fn optional_wide_integer(obj: &Bound<'_, PyAny>) -> PyResult<Option<i128>> {
    if obj.is_none() {
        Ok(None)
    } else {
        wide_integer(obj).map(Some)
    }
}

/// `True` or `False` (Python's or numpy's); an `ArgumentTypeError` for anything else.
pub fn flag(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    if is_bool(obj) {
        return obj.is_truthy();
    }
    Err(argument_type(format!(
        "expected True or False, got {}",
        short_repr(obj)
    )))
}

/// An instance of the compiled class `T`, borrowed; an `ArgumentTypeError` naming the
/// class for anything else (pyo3's own refusal is a plain `TypeError`).
pub fn instance<'py, T: PyClass>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, T>> {
    match obj.cast::<T>() {
        Ok(it) => Ok(it.try_borrow()?),
        Err(_) => {
            let class = T::type_object(obj.py()).name()?;
            Err(argument_type(format!(
                "expected a {class}, got {}",
                type_name(obj)
            )))
        }
    }
}

/// A file path: a `str` or an `os.PathLike` such as `pathlib.Path`.
pub fn path(obj: &Bound<'_, PyAny>) -> PyResult<std::path::PathBuf> {
    obj.extract().map_err(|_| {
        argument_type(format!(
            "expected a path (str or os.PathLike), got {}",
            type_name(obj)
        ))
    })
}

/// A text argument (a name, a mode, JSON): a `str`.
pub fn text(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    obj.extract()
        .map_err(|_| argument_type(format!("expected a str, got {}", type_name(obj))))
}

/// A pair `(a, b)` of real numbers: a tuple, a list or an array of two.
pub fn real_pair(obj: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    let refused = || {
        argument_type(format!(
            "expected a pair (a, b) of real numbers, got {}",
            short_repr(obj)
        ))
    };
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.len().ok() != Some(2) {
        return Err(refused());
    }
    let item = |i: usize| obj.get_item(i).map_err(|_| refused());
    Ok((real(&item(0)?)?, real(&item(1)?)?))
}

/// A contiguous copy (or view) of an argument as a numpy array of `dtype`, after checking
/// that its dtype kind is one of `kinds` (numpy's kind letters).
fn as_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    kinds: &str,
    dtype: &str,
    what: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    if !kinds.contains('b') && holds_bool(obj, 2) {
        let among = if is_bool(obj) {
            ""
        } else {
            "a bool among them: "
        };
        return Err(argument_type(format!(
            "{name}: expected {what}, got {among}{}",
            short_repr(obj)
        )));
    }
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|_| argument_type(format!("{name}: expected {what}, got {}", type_name(obj))))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !kinds.contains(kind.as_str()) {
        let dt = arr.getattr("dtype")?.str()?.to_string();
        return Err(argument_type(format!(
            "{name}: expected {what}, got an array of dtype {dt}"
        )));
    }
    np.call_method1("ascontiguousarray", (arr, dtype))
}

/// The name of `obj`'s type, for messages ("an object" if it has none).
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an object".into())
}

/// A shape as Python prints it: `(3,)`, `(3, 2)`.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Reads an array of real numbers as `f64` with its shape.
pub fn floats(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let arr = as_array(obj, name, "fiu", "float64", "real numbers")?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>()?;
    let ro = arr.readonly();
    Ok((ro.as_slice()?.to_vec(), ro.shape().to_vec()))
}

/// Calls `f` with an array of real numbers as `f64` and its shape, borrowed from numpy
/// where the array already is C-contiguous `float64` (no copy). The GIL stays held
/// while `f` runs, so no Python code can change the buffer meanwhile.
pub fn with_floats<R>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    f: impl FnOnce(&[f64], &[usize]) -> PyResult<R>,
) -> PyResult<R> {
    let arr = as_array(obj, name, "fiu", "float64", "real numbers")?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>()?;
    let ro = arr.readonly();
    f(ro.as_slice()?, ro.shape())
}

/// Reads an array of integers as `i64` with its shape.
pub fn ints(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<i64>, Vec<usize>)> {
    let arr = as_array(obj, name, "iu", "int64", "integers")?;
    let arr = arr.cast_into::<PyArrayDyn<i64>>()?;
    let ro = arr.readonly();
    Ok((ro.as_slice()?.to_vec(), ro.shape().to_vec()))
}

/// Reads an array of booleans (or 0/1 integers) with its shape.
pub fn bools(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<bool>, Vec<usize>)> {
    let arr = as_array(obj, name, "biu", "bool", "booleans")?;
    let arr = arr.cast_into::<PyArrayDyn<bool>>()?;
    let ro = arr.readonly();
    Ok((ro.as_slice()?.to_vec(), ro.shape().to_vec()))
}

/// An `(n, 2)` array of world points.
pub fn points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 2]>> {
    let (v, shape) = floats(obj, name)?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid_argument(format!(
            "{name}: expected an array of shape (n, 2), got shape {}",
            shape_text(&shape)
        )));
    }
    finite(&v, name)?;
    Ok(v.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
}

/// Rows of three numbers, shape `(n, 3)`, or (when `one` is allowed) a single row of
/// shape `(3,)`, all finite.
pub fn rows3(obj: &Bound<'_, PyAny>, name: &str, one: bool) -> PyResult<Vec<[f64; 3]>> {
    let (v, shape) = floats(obj, name)?;
    let ok = (shape.len() == 2 && shape[1] == 3) || (one && shape == [3]);
    if !ok {
        let expected = if one { "(3,) or (n, 3)" } else { "(n, 3)" };
        return Err(invalid_argument(format!(
            "{name}: expected an array of shape {expected}, got shape {}",
            shape_text(&shape)
        )));
    }
    finite(&v, name)?;
    Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// One world point `(x, y)`.
pub fn point(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    let (v, shape) = floats(obj, name)?;
    if shape != [2] {
        return Err(invalid_argument(format!(
            "{name}: expected a point (x, y) of shape (2,), got shape {}",
            shape_text(&shape)
        )));
    }
    finite(&v, name)?;
    Ok([v[0], v[1]])
}

/// A 1-D array (a scalar counts as length 1) with its length checked against `n` if given.
pub fn vector<T>(
    (v, shape): (Vec<T>, Vec<usize>),
    name: &str,
    n: Option<usize>,
) -> PyResult<Vec<T>> {
    if shape.len() > 1 {
        return Err(invalid_argument(format!(
            "{name}: expected a scalar or a 1-D array, got shape {}",
            shape_text(&shape)
        )));
    }
    if let Some(n) = n
        && v.len() != n
    {
        return Err(invalid_argument(format!(
            "{name}: expected length {n}, got length {}",
            v.len()
        )));
    }
    Ok(v)
}

/// Refuses NaN and infinity, naming the first bad element.
pub fn finite(v: &[f64], name: &str) -> PyResult<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid_argument(format!(
            "{name}: expected finite values, got {} at flat index {i}",
            v[i]
        )));
    }
    Ok(())
}

/// `v` as 32-bit floats (the grid's log-odds), refusing NaN, infinity and values beyond a
/// 32-bit float's range (which would become infinite), naming the first bad element.
pub fn finite_f32(v: &[f64], name: &str) -> PyResult<Vec<f32>> {
    v.iter()
        .enumerate()
        .map(|(i, &x)| {
            let y = x as f32;
            if y.is_finite() {
                Ok(y)
            } else {
                Err(invalid_argument(format!(
                    "{name}: expected finite values within the range of a 32-bit float \
                     (|value| <= {:e}), got {x:?} at flat index {i}",
                    f32::MAX
                )))
            }
        })
        .collect()
}

/// One value for every element (a length-1 vector is repeated `n` times) or one each.
pub fn broadcast<T: Copy>(v: Vec<T>, n: usize, name: &str) -> PyResult<Vec<T>> {
    match v.len() {
        len if len == n => Ok(v),
        1 => Ok(vec![v[0]; n]),
        len => Err(invalid_argument(format!(
            "{name}: expected one value or {n} values, got {len}"
        ))),
    }
}

/// Cell indices `(ix, iy)` as `usize`, checked against a `width x height` map (so that a
/// negative index is reported as outside the map, like any other).
pub fn cells(
    ix: &[i64],
    iy: &[i64],
    width: usize,
    height: usize,
) -> PyResult<(Vec<usize>, Vec<usize>)> {
    let mut out = (Vec::with_capacity(ix.len()), Vec::with_capacity(iy.len()));
    for (&x, &y) in ix.iter().zip(iy) {
        if x < 0 || y < 0 || x as u64 >= width as u64 || y as u64 >= height as u64 {
            return Err(crate::errors::grid_error(
                sogm_core::grid::GridError::CellOutOfRange {
                    ix: x,
                    iy: y,
                    width,
                    height,
                },
            ));
        }
        out.0.push(x as usize);
        out.1.push(y as usize);
    }
    Ok(out)
}

/// A non-negative integer argument taken from Python as `i128` (so that -1 arrives as
/// itself, not as pyo3's nameless `OverflowError`), as `usize`; an
/// `InvalidArgumentError` naming the argument otherwise.
pub fn count(v: i128, name: &str) -> PyResult<usize> {
    usize::try_from(v)
        .map_err(|_| invalid_argument(format!("{name}: expected an integer >= 0, got {v}")))
}

/// A seed argument (see [`count`]): an integer in `[0, 2^64)`.
pub fn seed(v: i128, name: &str) -> PyResult<u64> {
    u64::try_from(v).map_err(|_| {
        invalid_argument(format!(
            "{name}: expected an integer in [0, 2**64), got {v}"
        ))
    })
}

/// Per-sequence results one after the other, for one numpy array: a single sequence's
/// vector as it is (no copy of a `(T, n)` posterior table), several by block copies.
pub fn concat<T: Copy>(parts: Vec<Vec<T>>) -> Vec<T> {
    if parts.len() == 1 {
        return parts.into_iter().next().unwrap_or_default();
    }
    let mut out = Vec::with_capacity(parts.iter().map(Vec::len).sum());
    for p in &parts {
        out.extend_from_slice(p);
    }
    out
}

/// An `(n, 2)` integer array of cells `(ix, iy)`, flat; an `InvalidArgumentError` naming
/// the argument for another shape.
pub fn cell_pairs(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<i64>> {
    let (v, shape) = ints(obj, name)?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid_argument(format!(
            "{name}: expected integers of shape (n, 2), got shape {shape:?}"
        )));
    }
    Ok(v)
}
