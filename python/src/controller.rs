//! A controller written in Python: an object whose `step(inputs)` returns the eight flap
//! set-points, hosted as a [`Controller`] like the built-in laws and the plugins.
//!
//! Containment is the plugins' (controllers::plugin): an exception raised by `step` or
//! `reset`, a result that is not eight numbers, a non-finite set-point or one beyond
//! ±`setpoint_limit_deg` is a [`ControlError::Failed`] naming the tick; the rig stops the run
//! on it and finalizes the recording, and [`PyController::fault`] keeps the tick, the time
//! and the Python exception for the error the caller raises. After a fault the object is not
//! called again.

use std::sync::{Arc, Mutex};

use controllers::{
    BoardInputs, ControlError, ControlEvent, Controller, FLAP_CHANNELS, FlapSetpoints,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// What the board sees at one control tick, as passed to `step` (the fields of the C ABI's
/// `FlBoardInputs`, in the units of docs/conventions.md).
#[pyclass(module = "flutterlab._native", name = "BoardInputs", frozen)]
pub struct PyBoardInputs {
    inp: BoardInputs,
    /// Index of this tick (0 at the first call of `step` in a run).
    #[pyo3(get)]
    tick: u64,
    /// The trigger reported during this call, if any (0-based laser index).
    trigger: Mutex<Option<usize>>,
}

fn tuple<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, v.iter().copied())
}

#[pymethods]
impl PyBoardInputs {
    /// Time of this tick, s.
    #[getter]
    fn t_s(&self) -> f64 {
        self.inp.t_s
    }
    /// Laser readings L1..L4, mm, positive down (4-tuple).
    #[getter]
    fn lasers_mm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        tuple(py, &self.inp.lasers_mm)
    }
    /// Heave derived from the lasers (Eq 5.2), m, positive down.
    #[getter]
    fn h_m(&self) -> f64 {
        self.inp.h_m
    }
    /// Pitch derived from the lasers, rad, positive nose-up.
    #[getter]
    fn alpha_rad(&self) -> f64 {
        self.inp.alpha_rad
    }
    /// Roll derived from the lasers, rad, positive when side B goes down.
    #[getter]
    fn beta_rad(&self) -> f64 {
        self.inp.beta_rad
    }
    /// Local heave of sections S1..S4 (h + y_j β), m, positive down (4-tuple).
    #[getter]
    fn local_heave_m<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        tuple(py, &self.inp.local_heave_m)
    }
    /// Flap angles from the encoders, rad, order l1..l4, t1..t4 (8-tuple).
    #[getter]
    fn flap_angle_rad<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        tuple(py, &self.inp.flap_angle_rad)
    }
    /// Motor currents, A, order l1..l4, t1..t4 (8-tuple).
    #[getter]
    fn motor_current_a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        tuple(py, &self.inp.motor_current_a)
    }
    /// Wind speed from the pitot tube, m/s.
    #[getter]
    fn wind_mps(&self) -> f64 {
        self.inp.wind_mps
    }
    /// Report that the control law switched on at this tick because laser `laser` (0-based:
    /// L1 is 0) exceeded a threshold, as the built-in trigger does: the run records a
    /// `control_trigger` event and the seed's metrics window starts here.
    fn report_trigger(&self, laser: usize) -> PyResult<()> {
        if laser >= 4 {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "report_trigger: laser {laser} is not 0..=3 (L1..L4)"
            )));
        }
        let mut t = self.trigger.lock().unwrap_or_else(|e| e.into_inner());
        t.get_or_insert(laser);
        Ok(())
    }
    fn __repr__(&self) -> String {
        format!(
            "BoardInputs(tick={}, t_s={}, alpha_rad={}, h_m={})",
            self.tick, self.inp.t_s, self.inp.alpha_rad, self.inp.h_m
        )
    }
}

/// Why a Python controller stopped its run.
#[derive(Debug)]
pub struct Fault {
    /// The tick (0-based count of `step` calls) and its time, s.
    pub tick: u64,
    pub t_s: f64,
    /// What went wrong, naming the tick.
    pub message: String,
    /// The exception `step` or `reset` raised, if that was the fault.
    pub exception: Option<PyErr>,
}

/// A Python object as a controller.
pub struct PyController {
    obj: Py<PyAny>,
    name: String,
    limit_rad: f64,
    tick: u64,
    events: Vec<ControlEvent>,
    fault: Arc<Mutex<Option<Fault>>>,
    /// Set when the object has a `reset` method.
    has_reset: bool,
}

impl PyController {
    /// Wrap `obj` (it must have a callable `step`); set-points beyond ±`limit_deg` stop the
    /// run. Calls `obj.reset()` if it has one, so every run starts from the same state.
    pub fn new(
        py: Python<'_>,
        obj: Py<PyAny>,
        limit_deg: f64,
    ) -> PyResult<(Self, Arc<Mutex<Option<Fault>>>)> {
        let b = obj.bind(py).clone();
        let step = b.getattr("step").map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "controller: the object has no `step(inputs)` method",
            )
        })?;
        if !step.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(
                "controller: `step` is not callable",
            ));
        }
        if !(limit_deg.is_finite() && limit_deg > 0.0 && limit_deg <= 45.0) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "setpoint_limit_deg must be in (0, 45] (45° is the hard stop), found {limit_deg}"
            )));
        }
        let has_reset = b.getattr("reset").map(|r| r.is_callable()).unwrap_or(false);
        let class = b
            .get_type()
            .qualname()
            .map(|q| q.to_string())
            .unwrap_or_else(|_| "?".into());
        let fault = Arc::new(Mutex::new(None));
        let c = Self {
            obj,
            name: format!("python controller `{class}`"),
            limit_rad: limit_deg.to_radians(),
            tick: 0,
            events: Vec::new(),
            fault: fault.clone(),
            has_reset,
        };
        if c.has_reset {
            b.call_method0("reset").map_err(|e| {
                let msg = format!("controller: reset() raised before the run: {e}");
                let err = pyo3::exceptions::PyRuntimeError::new_err(msg);
                err.set_cause(py, Some(e));
                err
            })?;
        }
        Ok((c, fault))
    }

    fn fail(&mut self, t_s: f64, message: String, exception: Option<PyErr>) -> ControlError {
        let mut slot = self.fault.lock().unwrap_or_else(|e| e.into_inner());
        slot.get_or_insert(Fault {
            tick: self.tick,
            t_s,
            message: message.clone(),
            exception,
        });
        ControlError::Failed {
            name: self.name.clone(),
            message,
        }
    }

    fn faulted(&self) -> Option<String> {
        let slot = self.fault.lock().unwrap_or_else(|e| e.into_inner());
        slot.as_ref().map(|f| f.message.clone())
    }

    /// One call of `step` with the GIL held: the set-points, or the fault's text and exception.
    fn call_step(
        &self,
        py: Python<'_>,
        inp: &BoardInputs,
    ) -> Result<([f64; 8], Option<usize>), (String, Option<PyErr>)> {
        let at = format!("at tick {} (t = {:.4} s)", self.tick, inp.t_s);
        let arg = Py::new(
            py,
            PyBoardInputs {
                inp: *inp,
                tick: self.tick,
                trigger: Mutex::new(None),
            },
        )
        .map_err(|e| (format!("cannot build the inputs {at}: {e}"), Some(e)))?;
        let out = self
            .obj
            .bind(py)
            .call_method1("step", (arg.clone_ref(py),))
            .map_err(|e| (format!("step raised {at}: {e}"), Some(e)))?;
        let trigger = *arg.get().trigger.lock().unwrap_or_else(|e| e.into_inner());
        if out.is_instance_of::<pyo3::types::PyString>() {
            return Err((
                format!("step returned a string {at}; it must return 8 set-points in rad"),
                None,
            ));
        }
        let v: Vec<f64> = out.extract().map_err(|e| {
            (
                format!(
                    "step returned {} {at}, not 8 numbers (rad): {e}",
                    type_name(&out)
                ),
                None,
            )
        })?;
        let sp: [f64; 8] = v.as_slice().try_into().map_err(|_| {
            (
                format!(
                    "step returned {} set-points {at}; it must return 8 (l1..l4, t1..t4), rad",
                    v.len()
                ),
                None,
            )
        })?;
        Ok((sp, trigger))
    }
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .qualname()
        .map(|q| format!("a {q}"))
        .unwrap_or_else(|_| "an object".into())
}

impl Controller for PyController {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        if let Some(f) = self.faulted() {
            return Err(ControlError::Failed {
                name: self.name.clone(),
                message: format!("not called again after an earlier fault: {f}"),
            });
        }
        if let Some(field) = inp.first_non_finite() {
            return Err(ControlError::NonFiniteInput { field });
        }
        let r = Python::attach(|py| self.call_step(py, inp));
        let (sp, trigger) = match r {
            Ok(v) => v,
            Err((message, exception)) => return Err(self.fail(inp.t_s, message, exception)),
        };
        for (i, v) in sp.iter().enumerate() {
            if !v.is_finite() {
                let m = format!(
                    "non-finite set-point {v} for {} at tick {} (t = {:.4} s)",
                    FLAP_CHANNELS[i], self.tick, inp.t_s
                );
                return Err(self.fail(inp.t_s, m, None));
            }
            if v.abs() > self.limit_rad {
                let m = format!(
                    "set-point {:.3}° for {} at tick {} (t = {:.4} s) beyond the limit ±{:.3}° \
                     (setpoint_limit_deg)",
                    v.to_degrees(),
                    FLAP_CHANNELS[i],
                    self.tick,
                    inp.t_s,
                    self.limit_rad.to_degrees()
                );
                return Err(self.fail(inp.t_s, m, None));
            }
        }
        if let Some(laser) = trigger {
            self.events.push(ControlEvent::Triggered {
                tick: self.tick,
                t_s: inp.t_s,
                laser,
                laser_mm: inp.lasers_mm[laser],
                threshold_mm: f64::NAN,
            });
        }
        self.tick += 1;
        Ok(FlapSetpoints { rad: sp })
    }

    fn reset(&mut self) {
        if self.faulted().is_some() {
            return;
        }
        self.tick = 0;
        self.events.clear();
        if !self.has_reset {
            return;
        }
        // A failing reset is reported by the next step.
        let r = Python::attach(|py| self.obj.bind(py).call_method0("reset").map(|_| ()));
        if let Err(e) = r {
            let m = format!("reset raised: {e}");
            let _ = self.fail(f64::NAN, m, Some(e));
        }
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn drain_events(&mut self, out: &mut Vec<ControlEvent>) {
        out.append(&mut self.events);
    }
}
