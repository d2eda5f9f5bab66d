//! Campaign workflows: the structures `flutterlab compare|diagnose|fit --json` print.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{ScenarioError, convert, err, interrupt};

/// `work` without the GIL, stopped by Ctrl-C through `flag` (the `interrupt` option of
/// compare, diagnose and fit): a KeyboardInterrupt raised meanwhile is raised again, in
/// place of the work's own [`campaign::Interrupted`] error.
fn interruptible<T: Send>(
    py: Python<'_>,
    flag: &Arc<AtomicBool>,
    work: impl FnOnce() -> campaign::Result<T> + Send,
) -> PyResult<T> {
    let (result, signal) = interrupt::run(py, flag, work)?;
    if let Some(e) = signal {
        return Err(e);
    }
    result.map_err(campaign_error)
}

/// A campaign workflow's error in Python: a KeyboardInterrupt for an interrupted one, else
/// the module's error with the whole chain (`outer: cause: …`, as the CLI prints it).
pub(crate) fn campaign_error(e: campaign::Error) -> PyErr {
    if e.interrupted().is_some() {
        pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string())
    } else {
        err(rig::error::chain_text(&e))
    }
}

/// An unknown effect name: a `ValueError` with the known ones.
fn effect_error(e: campaign::Error) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(rig::error::chain_text(&e))
}

fn load(path: &PathBuf) -> PyResult<measurements::LoadedCampaign> {
    measurements::LoadedCampaign::load(path)
        .map_err(|e| ScenarioError::new_err(rig::error::chain_text(&e)))
}

/// The manifest, validated: name, description, folder and runs (id, data, wind).
#[pyfunction]
pub fn campaign_info<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let c = load(&path)?;
    let d = PyDict::new(py);
    d.set_item("name", &c.campaign.name)?;
    d.set_item("description", &c.campaign.description)?;
    d.set_item("path", c.path.display().to_string())?;
    d.set_item("dir", c.dir.display().to_string())?;
    let runs = pyo3::types::PyList::empty(py);
    for r in c.runs() {
        let e = PyDict::new(py);
        e.set_item("id", &r.id)?;
        e.set_item("data", c.data_path(r).display().to_string())?;
        e.set_item("scenario", c.scenario_path(r).display().to_string())?;
        e.set_item("wind_mps", r.wind_mps)?;
        e.set_item("control", campaign::compare::case_label(&r.control))?;
        runs.append(e)?;
    }
    d.set_item("runs", runs)?;
    Ok(d)
}

/// `flutterlab compare --json`.
#[pyfunction]
#[pyo3(signature = (path, decimation = 4, eigen = true))]
pub fn compare<'py>(
    py: Python<'py>,
    path: PathBuf,
    decimation: usize,
    eigen: bool,
) -> PyResult<Bound<'py, PyAny>> {
    load(&path)?;
    if decimation == 0 {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "decimation must be at least 1",
        ));
    }
    let flag = Arc::new(AtomicBool::new(false));
    let opts = campaign::compare::CompareOptions {
        decimation,
        eigen,
        progress: false,
        interrupt: Some(flag.clone()),
        ..Default::default()
    };
    let r = interruptible(py, &flag, || campaign::compare::compare(&path, &opts))?;
    convert::to_py(py, &r)
}

/// `flutterlab diagnose --json` with these candidates (library names; empty: the default
/// candidates).
#[pyfunction]
#[pyo3(signature = (path, candidates = Vec::new()))]
pub fn diagnose<'py>(
    py: Python<'py>,
    path: PathBuf,
    candidates: Vec<String>,
) -> PyResult<Bound<'py, PyAny>> {
    load(&path)?;
    let flag = Arc::new(AtomicBool::new(false));
    let mut opts = campaign::diagnose::DiagnoseOptions {
        interrupt: Some(flag.clone()),
        ..Default::default()
    };
    if !candidates.is_empty() {
        opts.candidates = candidates
            .iter()
            .map(|n| campaign::diagnose::library_effect(n))
            .collect::<campaign::Result<_>>()
            .map_err(effect_error)?;
    }
    let d = interruptible(py, &flag, || campaign::diagnose::diagnose(&path, &opts))?;
    convert::to_py(py, &d)
}

/// `flutterlab fit --json`: the ladder, plus the files written (`scenario`, `manifest`).
#[pyfunction]
#[pyo3(signature = (path, effects, out = None))]
pub fn fit<'py>(
    py: Python<'py>,
    path: PathBuf,
    effects: Vec<String>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    load(&path)?;
    for n in &effects {
        campaign::diagnose::library_effect(n).map_err(effect_error)?;
    }
    let flag = Arc::new(AtomicBool::new(false));
    let opts = campaign::diagnose::DiagnoseOptions {
        interrupt: Some(flag.clone()),
        ..Default::default()
    };
    let (o, d) = interruptible(py, &flag, || {
        campaign::diagnose::fit_campaign(&path, &effects, out, &opts).map(|(o, d, _)| (o, d))
    })?;
    let v = convert::to_py(py, &d)?;
    v.set_item("scenario", o.scenario.display().to_string())?;
    v.set_item("fitted_manifest", o.manifest.display().to_string())?;
    Ok(v)
}
