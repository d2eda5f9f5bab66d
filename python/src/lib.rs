//! `flutterlab._native`: the Rust side of the `flutterlab` Python package (PyO3, abi3).
//!
//! The package (`python/flutterlab/`) wraps these functions in the classes a notebook user
//! sees (`Scenario`, `Run`, `Campaign`, `sweep`); this module stays small and typed
//! (`_native.pyi`). Every long call releases the GIL; runs and sweeps also honour Ctrl-C
//! ([`interrupt`]).

mod campaign_py;
mod controller;
mod convert;
mod interrupt;
mod scenario;
mod sweep_py;

use std::path::PathBuf;

use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _native,
    FlutterlabError,
    pyo3::exceptions::PyException,
    "Base class of flutterlab's errors."
);
create_exception!(
    _native,
    ScenarioError,
    FlutterlabError,
    "A scenario, override or campaign manifest that does not load: the message is the CLI's, \
     `file:line:column: field path: message`."
);
create_exception!(
    _native,
    RunError,
    FlutterlabError,
    "A run that could not start, or whose recording could not be written."
);

/// A plain flutterlab error with this message.
pub(crate) fn err(msg: impl Into<String>) -> PyErr {
    FlutterlabError::new_err(msg.into())
}

/// The Python exception for an error of `rig::run::run`: a refused start or an output
/// failure is a `RunError` (with `exit_code`, as `flutterlab run`'s), any other error (bad
/// engine settings, a model that cannot be built) a `ScenarioError`.
pub(crate) fn run_error(py: Python<'_>, e: &rig::RigError) -> PyErr {
    let text = rig::error::chain_text(e);
    let code = rig::run::error_exit_code(e);
    let err = if rig::run::run_error_in(e).is_some() {
        RunError::new_err(text)
    } else {
        ScenarioError::new_err(text)
    };
    let _ = err.value(py).setattr("exit_code", code);
    err
}

/// Read a flutterlab recording (MCAP, complete or cut off): the columns of `Scenario.run`,
/// the events, the summary and the header.
#[pyfunction]
fn read_recording<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let rec = py
        .detach(|| recorder::read_recording(&path))
        .map_err(|e| err(rig::error::chain_text(&e)))?;
    let events: Vec<_> = rec
        .events
        .iter()
        .map(|e| (e.step, e.kind, e.text.clone()))
        .collect();
    let d = convert::frames_dict(py, &rec.frames, rec.header.step_ns, &events)?;
    d.set_item("summary", convert::to_py(py, &rec.summary)?)?;
    d.set_item("scenario", &rec.header.name)?;
    d.set_item("scenario_text", &rec.header.text)?;
    d.set_item("recording", path.display().to_string())?;
    d.set_item("complete", matches!(rec.end, recorder::EndOfData::Complete))?;
    d.set_item(
        "truncated_reason",
        match &rec.end {
            recorder::EndOfData::Complete => None,
            recorder::EndOfData::Truncated { reason } => Some(reason.clone()),
        },
    )?;
    d.set_item("fault", py.None())?;
    d.set_item("interrupted", false)?;
    Ok(d)
}

/// Read a rig CSV table, repairing gaps of at most `max_gap_samples` samples per column.
#[pyfunction]
#[pyo3(signature = (path, max_gap_samples = 10))]
fn read_rig_csv<'py>(
    py: Python<'py>,
    path: PathBuf,
    max_gap_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = measurements::ReadOptions { max_gap_samples };
    let m = py
        .detach(|| measurements::read_rig_csv(&path, &opts))
        .map_err(|e| ScenarioError::new_err(rig::error::chain_text(&e)))?;
    convert::measurement_dict(py, &m)
}

/// Whether this build streams to Rerun (`Scenario.run(rrd=...)`).
#[pyfunction]
fn has_rerun() -> bool {
    cfg!(feature = "rerun")
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("FlutterlabError", py.get_type::<FlutterlabError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add_class::<scenario::NativeScenario>()?;
    m.add_class::<controller::PyBoardInputs>()?;
    m.add_function(wrap_pyfunction!(read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(read_rig_csv, m)?)?;
    m.add_function(wrap_pyfunction!(has_rerun, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_py::campaign_info, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_py::compare, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_py::diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_py::fit, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_py::sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
