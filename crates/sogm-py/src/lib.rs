//! The compiled module `sogm._core`: argument checks, conversion between numpy and the
//! core types, GIL release, and error mapping. No logic lives here: every function checks
//! and converts its arguments, releases the GIL, calls one `sogm-core` function and
//! converts the result back.
#![warn(missing_docs)]

mod class_model;
mod classify;
mod convert;
mod errors;
mod grid;
mod hmm;
mod sim;
mod supercell;
mod watch;

use pyo3::prelude::*;

/// The compiled core of sogm. Import the public API from `sogm`, not from here.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_EPS", sogm_core::logodds::DEFAULT_EPS)?;
    m.add("GRID_FORMAT_VERSION", sogm_core::grid::npz::FORMAT_VERSION)?;
    m.add("MAX_VALUES", sogm_core::grid::MAX_VALUES)?;
    m.add("SIMULATOR_REVISION", sogm_sim::OUTPUT_REVISION)?;
    m.add_class::<grid::PySemanticGrid>()?;
    m.add_class::<grid::PyInverseSensorModel>()?;
    m.add_class::<hmm::PyHmm>()?;
    m.add_class::<sim::PyScene>()?;
    m.add_function(wrap_pyfunction!(sim::simulate_mapping, m)?)?;
    m.add_function(wrap_pyfunction!(sim::random_paths, m)?)?;
    m.add_function(wrap_pyfunction!(hmm::kmeans, m)?)?;
    m.add_function(wrap_pyfunction!(class_model::transform, m)?)?;
    m.add_class::<class_model::PyClassModel>()?;
    m.add_function(wrap_pyfunction!(supercell::slic, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::gaussian_filter, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::rgb_to_lab, m)?)?;
    m.add_function(wrap_pyfunction!(classify::classification_scores, m)?)?;
    m.add_function(wrap_pyfunction!(classify::majority_class, m)?)?;
    m.add_function(wrap_pyfunction!(classify::stratified_random, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::supercell_stats, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::nearest_points, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::refine, m)?)?;
    m.add_function(wrap_pyfunction!(supercell::segmentation_metric, m)?)?;
    m.add_class::<class_model::PyOnlineDecoder>()?;
    Ok(())
}
