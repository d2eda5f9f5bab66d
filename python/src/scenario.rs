//! The native scenario: the file's text, the overrides applied to it, and the validated
//! [`Scenario`]; its run, flutter analysis and V–g table.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use recorder::{EventKind, Frame};
use rig::parts::{DeckPlant, RigParts};
use rig::run::{RunOptions, RunReport};
use scenarios::Override;
use scenarios::schema::Scenario;
use sim_core::system::{Event, Flow, Observer, View};

use crate::controller::{Fault, PyController};
use crate::{ScenarioError, convert, err, interrupt};

/// A scenario loaded from RON, with `--set` style overrides.
#[pyclass(module = "flutterlab._native", name = "NativeScenario")]
#[derive(Clone)]
pub struct NativeScenario {
    /// The file (or document) name used in messages.
    pub file: String,
    /// The file's text as read (stored in recordings, as `flutterlab run` does).
    pub text: String,
    /// The overrides, `path=value`, in order.
    pub overrides: Vec<String>,
    pub scenario: Scenario,
}

fn scenario_error(e: scenarios::ScenarioError) -> PyErr {
    ScenarioError::new_err(rig::error::chain_text(&e))
}

impl NativeScenario {
    fn build(file: String, text: String, overrides: Vec<String>) -> PyResult<Self> {
        let parsed = overrides
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| {
                let msg = e.to_string();
                // An override is located on the file it applies to.
                ScenarioError::new_err(if msg.contains(" (on ") {
                    msg
                } else {
                    msg.replacen("override ", &format!("{file}: override "), 1)
                })
            })?;
        let scenario: Scenario =
            scenarios::from_str_validated(&text, &file, &parsed).map_err(scenario_error)?;
        Ok(Self {
            file,
            text,
            overrides,
            scenario,
        })
    }
}

/// A frame and event collector: the run's series in memory.
#[derive(Default)]
struct Collect {
    frames: Vec<Frame>,
    events: Vec<(u64, EventKind, String)>,
}

impl Observer<DeckPlant, RigParts> for Collect {
    fn on_tick(&mut self, view: &View<'_, DeckPlant, RigParts>) -> Flow {
        self.frames.push(rig::run::frame(view));
        Flow::Continue
    }
    fn on_event(&mut self, ev: &Event) {
        let (kind, text) = rig::run::event_record(ev);
        self.events.push((ev.step, kind, text));
    }
}

#[pymethods]
impl NativeScenario {
    /// Read a scenario file and apply `overrides` (`path=value`).
    #[staticmethod]
    #[pyo3(signature = (path, overrides = Vec::new()))]
    fn load(path: PathBuf, overrides: Vec<String>) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            ScenarioError::new_err(format!("reading the scenario {}: {e}", path.display()))
        })?;
        Self::build(path.display().to_string(), text, overrides)
    }

    /// A scenario from RON text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>".to_string(), overrides = Vec::new()))]
    fn from_text(text: String, name: String, overrides: Vec<String>) -> PyResult<Self> {
        Self::build(name, text, overrides)
    }

    /// The same file with `more` overrides after the present ones (validated).
    fn with_overrides(&self, more: Vec<String>) -> PyResult<Self> {
        let mut all = self.overrides.clone();
        all.extend(more);
        Self::build(self.file.clone(), self.text.clone(), all)
    }

    #[getter]
    fn file(&self) -> String {
        self.file.clone()
    }
    #[getter]
    fn text(&self) -> String {
        self.text.clone()
    }
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.clone()
    }
    #[getter]
    fn name(&self) -> String {
        self.scenario.name.clone()
    }
    #[getter]
    fn description(&self) -> String {
        self.scenario.description.clone()
    }
    #[getter]
    fn duration_s(&self) -> f64 {
        self.scenario.run.duration_s
    }
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.scenario.run.engine.control_period_s
    }
    #[getter]
    fn record_period_s(&self) -> f64 {
        self.scenario.run.engine.record_period_s
    }
    #[getter]
    fn base_step_s(&self) -> f64 {
        self.scenario.run.engine.base_step_s
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.scenario.run.seed
    }

    /// The effective scenario (file and overrides) as RON.
    fn to_ron(&self) -> PyResult<String> {
        let body = ron::ser::to_string_pretty(&self.scenario, ron::ser::PrettyConfig::default())
            .map_err(|e| err(format!("serializing the scenario: {e}")))?;
        Ok(body + "\n")
    }

    /// The effective scenario as a dict (its serde form).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.scenario)
    }

    /// Run it. Returns a dict: the columns, the events, `summary` (the `--json` object),
    /// `fault` (a Python controller's, or None), `interrupted`.
    #[pyo3(signature = (duration_s = None, record = None, rrd = None, controller = None, setpoint_limit_deg = controllers::SOFTWARE_LIMIT_DEG))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        duration_s: Option<f64>,
        record: Option<PathBuf>,
        rrd: Option<PathBuf>,
        controller: Option<Py<PyAny>>,
        setpoint_limit_deg: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut s = self.scenario.clone();
        if let Some(d) = duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "duration_s must be a positive number of seconds, found {d}"
                )));
            }
            s.run.duration_s = d;
        }
        let flag = Arc::new(AtomicBool::new(false));
        let opts = RunOptions {
            out_dir: None,
            interrupt: Some(flag.clone()),
            viewer: viewer_sink(rrd)?,
            ..RunOptions::default()
        };
        let mut pyctl = None;
        let mut fault_slot: Option<Arc<Mutex<Option<Fault>>>> = None;
        if let Some(obj) = controller {
            let (c, f) = PyController::new(py, obj, setpoint_limit_deg)?;
            pyctl = Some(c);
            fault_slot = Some(f);
        }
        let text = self.text.clone();
        let rec = record.clone();
        let (result, signal) = interrupt::run(py, &flag, move || {
            let mut collect = Collect::default();
            let r = rig::run::run_custom(
                &s,
                &text,
                &opts,
                rec,
                |parts| {
                    if let Some(c) = pyctl {
                        parts.controller = Box::new(c);
                    }
                },
                &mut [&mut collect as &mut dyn Observer<DeckPlant, RigParts>],
            );
            let release = (0, EventKind::Release, rig::run::release_text(&s));
            collect.events.insert(0, release);
            (r, collect, (s.run.engine.base_step_s * 1e9).round() as u64)
        })?;
        let (report, collect, step_ns) = result;
        let report: RunReport = match report {
            Ok(r) => r,
            Err(e) => {
                if let Some(sig) = signal {
                    return Err(sig);
                }
                return Err(crate::run_error(py, &e));
            }
        };
        let d = convert::frames_dict(py, &collect.frames, step_ns, &collect.events)?;
        d.set_item("summary", convert::to_py(py, &report)?)?;
        d.set_item("scenario", &report.scenario)?;
        d.set_item(
            "recording",
            report.recording.as_ref().map(|p| p.display().to_string()),
        )?;
        let fault = match &fault_slot {
            Some(f) => {
                let mut g = f.lock().unwrap_or_else(|e| e.into_inner());
                g.take()
            }
            None => None,
        };
        match fault {
            Some(f) => {
                let fd = PyDict::new(py);
                fd.set_item("tick", f.tick)?;
                fd.set_item("t_s", f.t_s)?;
                fd.set_item("message", f.message)?;
                fd.set_item("exception", f.exception.map(|e| e.into_value(py)))?;
                d.set_item("fault", fd)?;
            }
            None => d.set_item("fault", py.None())?,
        }
        d.set_item("interrupted", signal.is_some())?;
        if let Some(sig) = signal {
            d.set_item("signal", sig.into_value(py))?;
        }
        Ok(d)
    }

    /// The frequency-domain analysis (`flutterlab flutter --json`).
    #[pyo3(signature = (method = "theodorsen".to_string(), drop = Vec::new()))]
    fn flutter<'py>(
        &self,
        py: Python<'py>,
        method: String,
        drop: Vec<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        use rig::flutter_analysis::FlutterMethod;
        let m = match method.to_ascii_lowercase().as_str() {
            "theodorsen" => FlutterMethod::Theodorsen,
            "eigen" => FlutterMethod::Eigen,
            "selberg" => FlutterMethod::Selberg,
            other => {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "method `{other}`: expected \"theodorsen\", \"eigen\" or \"selberg\""
                )));
            }
        };
        let s = self.scenario.clone();
        let r = py
            .detach(move || rig::flutter_analysis::analyze(&s, m, &drop))
            .map_err(|e| err(format!("{e:#}")))?;
        convert::to_py(py, &r)
    }

    /// The eigen V–g table on `n` evenly spaced speeds from `u_min` to `u_max`, m/s.
    #[pyo3(signature = (u_min, u_max, n, drop = Vec::new()))]
    fn vg<'py>(
        &self,
        py: Python<'py>,
        u_min: f64,
        u_max: f64,
        n: usize,
        drop: Vec<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !(u_min.is_finite() && u_max.is_finite() && u_min >= 0.0 && u_max > u_min && n >= 2) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "speeds: need 0 <= u_min < u_max and at least 2 speeds, found {u_min}..{u_max} m/s, {n}"
            )));
        }
        let s = self.scenario.clone();
        let sweep = flutter::eigen::Sweep::new(u_min, u_max, n);
        let r = py
            .detach(move || rig::flutter_analysis::vg(&s, &sweep, &drop))
            .map_err(|e| err(format!("{e:#}")))?;
        convert::to_py(py, &r)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?} from {}, {} override(s))",
            self.scenario.name,
            self.file,
            self.overrides.len()
        )
    }
}

#[cfg(feature = "rerun")]
fn viewer_sink(rrd: Option<PathBuf>) -> PyResult<Option<viewer::Sink>> {
    Ok(rrd.map(viewer::Sink::Save))
}

#[cfg(not(feature = "rerun"))]
fn viewer_sink(rrd: Option<PathBuf>) -> PyResult<Option<rig::run::ViewerSink>> {
    match rrd {
        None => Ok(None),
        Some(p) => Err(crate::FlutterlabError::new_err(format!(
            "rrd={}: this build of flutterlab has no Rerun support; rebuild the module with \
             the `rerun` feature: MATURIN_PEP517_ARGS=\"--features rerun\" pip install ./python",
            p.display()
        ))),
    }
}
