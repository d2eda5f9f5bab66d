//! Rust results to Python: frames as numpy columns in SI units, JSON-serializable reports as
//! the same Python objects `json.loads` makes of the CLI's `--json` output.

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use recorder::{EventKind, Frame};

/// `json.loads(serde_json::to_string(v))`: exactly the objects of the CLI's `--json` output.
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("serializing: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn col1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyAny> {
    v.into_pyarray(py).into_any()
}

fn col2<'py, const K: usize>(
    py: Python<'py>,
    frames: &[Frame],
    f: impl Fn(&Frame) -> [f64; K],
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = frames.iter().flat_map(&f).collect();
    let a = Array2::from_shape_vec((frames.len(), K), flat)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The name of an event kind as in recordings.
pub fn kind_name(k: EventKind) -> &'static str {
    match k {
        EventKind::Release => "release",
        EventKind::ControlTrigger => "control_trigger",
        EventKind::SafetyTrip => "safety_trip",
        EventKind::Abort => "abort",
        EventKind::Note => "note",
    }
}

/// The frames of a run as columns (keys and units: docs/python.md, `Run`), the events as a
/// list of dicts, and the step.
pub fn frames_dict<'py>(
    py: Python<'py>,
    frames: &[Frame],
    step_ns: u64,
    events: &[(u64, EventKind, String)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let g = |f: fn(&Frame) -> f64| frames.iter().map(f).collect::<Vec<f64>>();
    d.set_item(
        "t",
        col1(
            py,
            frames
                .iter()
                .map(|f| recorder::step_time_s(f.step, step_ns))
                .collect(),
        ),
    )?;
    let steps: Vec<i64> = frames.iter().map(|f| f.step as i64).collect();
    d.set_item("step", steps.into_pyarray(py))?;
    d.set_item("h", col1(py, g(|f| f.deck.h_m)))?;
    d.set_item("alpha", col1(py, g(|f| f.deck.alpha_rad)))?;
    d.set_item("beta", col1(py, g(|f| f.deck.beta_rad)))?;
    d.set_item("h_dot", col1(py, g(|f| f.deck.h_dot_m_s)))?;
    d.set_item("alpha_dot", col1(py, g(|f| f.deck.alpha_dot_rad_s)))?;
    d.set_item("beta_dot", col1(py, g(|f| f.deck.beta_dot_rad_s)))?;
    d.set_item("lasers_mm", col2(py, frames, |f| f.lasers_mm)?)?;
    d.set_item(
        "lasers",
        col2(py, frames, |f| f.lasers_mm.map(|v| v * 1e-3))?,
    )?;
    d.set_item("derived_h", col1(py, g(|f| f.derived.h_m)))?;
    d.set_item("derived_alpha", col1(py, g(|f| f.derived.alpha_rad)))?;
    d.set_item("derived_beta", col1(py, g(|f| f.derived.beta_rad)))?;
    d.set_item(
        "local_heave",
        col2(py, frames, |f| f.derived.local_heave_m)?,
    )?;
    d.set_item("flaps", col2(py, frames, |f| f.flaps.map(|s| s.angle_rad))?)?;
    d.set_item(
        "flap_setpoints",
        col2(py, frames, |f| f.flaps.map(|s| s.setpoint_rad))?,
    )?;
    d.set_item(
        "encoders",
        col2(py, frames, |f| f.flaps.map(|s| s.measured_angle_rad))?,
    )?;
    d.set_item(
        "flap_rates",
        col2(py, frames, |f| f.flaps.map(|s| s.rate_rad_s))?,
    )?;
    d.set_item(
        "currents",
        col2(py, frames, |f| f.flaps.map(|s| s.current_a))?,
    )?;
    d.set_item(
        "voltages",
        col2(py, frames, |f| f.flaps.map(|s| s.voltage_v))?,
    )?;
    d.set_item("wind", col1(py, g(|f| f.wind.mean_mps)))?;
    d.set_item("pitot", col1(py, g(|f| f.wind.pitot_mps)))?;
    d.set_item("wind_sections", col2(py, frames, |f| f.wind.section_mps)?)?;
    let ev = PyList::empty(py);
    for (step, kind, text) in events {
        let e = PyDict::new(py);
        e.set_item("step", step)?;
        e.set_item("t_s", recorder::step_time_s(*step, step_ns))?;
        e.set_item("kind", kind_name(*kind))?;
        e.set_item("text", text)?;
        ev.append(e)?;
    }
    d.set_item("events", ev)?;
    d.set_item("step_s", step_ns as f64 * 1e-9)?;
    Ok(d)
}

/// A measurement (rig CSV, repaired) as SI columns plus the file's own units.
pub fn measurement_dict<'py>(
    py: Python<'py>,
    m: &measurements::Measurement,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = m.len();
    let two = |cols: &[Vec<f64>], scale: &dyn Fn(f64) -> f64| -> PyResult<Bound<'py, PyAny>> {
        let k = cols.len();
        let flat: Vec<f64> = (0..n)
            .flat_map(|i| cols.iter().map(move |c| c[i]))
            .map(scale)
            .collect();
        let a = Array2::from_shape_vec((n, k), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py).into_any())
    };
    d.set_item("source", m.source.display().to_string())?;
    d.set_item("t", col1(py, m.t_s.clone()))?;
    d.set_item("lasers_mm", two(&m.lasers_mm, &|v| v)?)?;
    d.set_item("lasers", two(&m.lasers_mm, &|v| v * 1e-3)?)?;
    d.set_item("flaps_deg", two(&m.flaps_deg, &|v| v)?)?;
    d.set_item("flaps", two(&m.flaps_deg, &f64::to_radians)?)?;
    d.set_item("wind", col1(py, m.wind_mps.clone()))?;
    let r = PyDict::new(py);
    let gaps = PyList::empty(py);
    for g in &m.repairs.gaps {
        let e = PyDict::new(py);
        e.set_item("column", &g.column)?;
        e.set_item("first_line", g.first_line)?;
        e.set_item("n_samples", g.n_samples)?;
        gaps.append(e)?;
    }
    r.set_item("gaps", gaps)?;
    r.set_item("rows_dropped", m.repairs.rows_dropped)?;
    r.set_item("notes", m.repairs.notes.clone())?;
    r.set_item("filled_samples", m.repairs.filled_samples())?;
    r.set_item("text", m.repairs.to_string())?;
    d.set_item("repairs", r)?;
    Ok(d)
}
