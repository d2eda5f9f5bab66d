//! `flutterlab.sweep`: a grid over scenario fields run by `campaign::sweep` (the engine of
//! `flutterlab sweep`), so a sweep from Python gives the CLI's table, row for row, for any
//! number of threads.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use campaign::sweep::{
    Axis, FlutterSpec, LoadedSweep, Method, Metric, Points, SweepFile, SweepOptions, TimeDomain,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::scenario::NativeScenario;
use crate::{ScenarioError, interrupt};

fn parse_metric(name: &str) -> PyResult<Metric> {
    Metric::ALL
        .iter()
        .copied()
        .find(|m| m.name() == name)
        .ok_or_else(|| {
            let known: Vec<String> = Metric::ALL.iter().map(|m| m.name()).collect();
            pyo3::exceptions::PyValueError::new_err(format!(
                "time_domain: no metric `{name}` (known: {})",
                known.join(", ")
            ))
        })
}

fn parse_method(name: &str) -> PyResult<Method> {
    match name.to_ascii_lowercase().as_str() {
        "theodorsen" => Ok(Method::Theodorsen),
        "eigen" => Ok(Method::Eigen),
        "selberg" => Ok(Method::Selberg),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "flutter method `{other}`: expected \"theodorsen\", \"eigen\" or \"selberg\""
        ))),
    }
}

/// Run a grid sweep over `axes` (path, RON values) of `sc`. `metrics`: the time-domain
/// columns (None: no time-domain run; empty: all); `flutter`: (method, drop, divergence) or
/// None. Returns `header`, `rows` (text cells, as the CSV) and `interrupted`.
#[pyfunction]
#[pyo3(signature = (sc, axes, metrics = None, flutter = None, seeds = Vec::new(), threads = None))]
pub fn sweep<'py>(
    py: Python<'py>,
    sc: &NativeScenario,
    axes: Vec<(String, Vec<String>)>,
    metrics: Option<Vec<String>>,
    flutter: Option<(String, Vec<String>, bool)>,
    seeds: Vec<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    if axes.is_empty() {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "grid: give at least one axis, {\"path\": [values]}",
        ));
    }
    if metrics.is_none() && flutter.is_none() {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "nothing to compute: ask for time_domain metrics, a flutter method, or both",
        ));
    }
    if threads == Some(0) {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "threads must be at least 1 (None: one per core)",
        ));
    }
    let time_domain = metrics
        .map(|ms| {
            ms.iter()
                .map(|m| parse_metric(m))
                .collect::<PyResult<Vec<_>>>()
                .map(|metrics| TimeDomain { metrics })
        })
        .transpose()?;
    let flutter = flutter
        .map(|(m, drop, divergence)| {
            parse_method(&m).map(|method| FlutterSpec {
                method,
                drop,
                divergence,
            })
        })
        .transpose()?;
    let file = SweepFile {
        name: format!("{}_sweep", sc.scenario.name),
        description: String::new(),
        base: PathBuf::from(&sc.file),
        set: sc.overrides.clone(),
        points: Points::Grid(
            axes.into_iter()
                .map(|(path, values)| Axis::Values {
                    path,
                    values,
                    also: Vec::new(),
                    name: None,
                })
                .collect(),
        ),
        seeds,
        time_domain,
        flutter,
        plots: Vec::new(),
    };
    let label = PathBuf::from(format!("sweep of {}", sc.file));
    let loaded = LoadedSweep::from_base(&label, file, PathBuf::from(&sc.file), sc.text.clone())
        .map_err(|e| ScenarioError::new_err(rig::error::chain_text(&e)))?;
    let flag = Arc::new(AtomicBool::new(false));
    let opts = SweepOptions {
        threads,
        interrupt: Some(flag.clone()),
        ..SweepOptions::default()
    };
    let (table, signal) = interrupt::run(py, &flag, move || {
        campaign::sweep::run_sweep(&loaded, &opts)
    })?;
    if let Some(sig) = signal {
        return Err(sig);
    }
    let table = table.map_err(crate::campaign_py::campaign_error)?;
    let d = PyDict::new(py);
    d.set_item("header", table.header)?;
    d.set_item("rows", table.rows)?;
    Ok(d)
}
