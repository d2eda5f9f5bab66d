//! Controllers as run-time plugins: the host side of the C ABI of `flutterlab-plugin-abi`.
//!
//! * [`load_library`] opens a shared library once per process (a registry of
//!   `Arc<PluginLibrary>` keyed by the canonical path; libraries are never unloaded), checks
//!   the descriptor's ABI version and struct size before anything else, then the data struct
//!   sizes, the function pointers and the [`Manifest`].
//! * [`Manifest::resolve`] turns a scenario's `params: {"name": value}` into the values in
//!   manifest order, naming any unknown parameter or out-of-range value
//!   (`params.<name>`); [`ControllerConfig::check`] runs both, so a scenario is refused at
//!   validation time, before the run.
//! * [`PluginController`] is one instance (create/step/reset/destroy on an opaque handle),
//!   a [`Controller`] like the built-ins. Its `step` turns a plugin error status, a caught
//!   panic, a non-finite set-point or one beyond `setpoint_limit_deg` into
//!   [`ControlError::Failed`] naming the plugin; the rig stops the run on it (the recording
//!   is finalized). After a fault the instance is not called again.
//!
//! A crash inside the plugin (segfault, abort) takes the process down: plugins run
//! in-process, without isolation (see docs/plugins.md).

#![expect(
    unsafe_code,
    reason = "the host side of the C ABI: calls into the plugin's C functions with raw pointers"
)]

use std::collections::BTreeMap;
use std::ffi::c_void;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc;
use std::time::Duration;

use flutterlab_plugin_abi as abi;
use serde::{Deserialize, Serialize};

use crate::ControlError;
use crate::interface::{
    BoardInputs, ConfigIssue, Controller, FLAP_CHANNELS, FlapSetpoints, N_FLAPS, SOFTWARE_LIMIT_DEG,
};
use plugin_loader::{
    AbiId, Loaded, MsgBuf, Registry, c_text, check_size, descriptor, read_manifest, status_text,
};
pub use plugin_loader::{ParamInfo, PluginError};

pub use abi::ABI_VERSION;

/// The controller plugins' entry symbol and ABI version.
pub const CONTROLLER_ABI: AbiId = AbiId {
    symbol: abi::ENTRY_SYMBOL,
    symbol_nul: abi::ENTRY_SYMBOL_NUL,
    version: abi::ABI_VERSION,
    crate_name: "flutterlab-plugin-abi",
};

/// A plugin controller in a scenario:
///
/// ```text
/// controller: Plugin((
///     library: "target/debug/libflutterlab_plugin_decentralized.so",
///     params: {"gain_leading_rad_per_m": 6.0, "delay_trailing_s": 0.295},
/// ))
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PluginConfig {
    /// The shared library, absolute or relative to the working directory.
    pub library: PathBuf,
    /// Parameter values by manifest name; parameters not given take their default.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// The host stops the run when a set-point exceeds ±`setpoint_limit_deg`, deg (default
    /// the rig's 30° software limit; at most the 45° hard stop). A plugin clamps its own
    /// set-points, as the built-in laws do.
    #[serde(default = "default_setpoint_limit_deg")]
    pub setpoint_limit_deg: f64,
    /// Wall-clock budget of one plugin call (`step`, `reset`; `create` gets at least
    /// [`MIN_CREATE_BUDGET_S`]), s: a call that does not return within it stops the run as a
    /// hung plugin. The plugin then runs on its
    /// own thread; 0 turns the budget off and calls it on the simulation thread (e.g. under
    /// a debugger). Default [`DEFAULT_STEP_BUDGET_S`].
    #[serde(default = "default_step_budget_s")]
    pub step_budget_s: f64,
}

/// Default `step_budget_s`, s (1000 control ticks of 5 ms: generous, so that a slow
/// machine or a panic printing its backtrace is not taken for a hang).
pub const DEFAULT_STEP_BUDGET_S: f64 = 5.0;

/// `create` runs once and may load tables: its budget is `step_budget_s` but at least this, s.
pub const MIN_CREATE_BUDGET_S: f64 = 10.0;

fn default_step_budget_s() -> f64 {
    DEFAULT_STEP_BUDGET_S
}

fn default_setpoint_limit_deg() -> f64 {
    SOFTWARE_LIMIT_DEG
}

/// What a plugin says about itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Manifest {
    /// The plugin's name.
    pub name: String,
    /// Its version.
    pub version: String,
    /// What it does.
    pub description: String,
    /// The C ABI version it was built against.
    pub abi_version: u32,
    /// Its parameters.
    pub params: Vec<ParamInfo>,
}

impl Manifest {
    /// The parameter values in manifest order: the defaults, overridden by `given`. Unknown
    /// names and non-finite or out-of-range values are issues at `params.<name>`.
    pub fn resolve(&self, given: &BTreeMap<String, f64>) -> Result<Vec<f64>, Vec<ConfigIssue>> {
        let mut issues = Vec::new();
        for name in given.keys() {
            if !self.params.iter().any(|p| &p.name == name) {
                let known: Vec<&str> = self.params.iter().map(|p| p.name.as_str()).collect();
                issues.push(ConfigIssue::new(
                    format!("params.{name}"),
                    format!(
                        "plugin `{}` has no parameter `{name}`; its parameters are: {}",
                        self.name,
                        if known.is_empty() {
                            "(none)".to_string()
                        } else {
                            known.join(", ")
                        }
                    ),
                ));
            }
        }
        let values: Vec<f64> = self
            .params
            .iter()
            .map(|p| {
                let v = given.get(&p.name).copied().unwrap_or(p.default_value);
                if !(v.is_finite() && v >= p.min && v <= p.max) {
                    issues.push(ConfigIssue::new(
                        format!("params.{}", p.name),
                        format!(
                            "must be within [{}, {}] {} (plugin `{}`), found {v}",
                            p.min, p.max, p.unit, self.name
                        ),
                    ));
                }
                v
            })
            .collect();
        if issues.is_empty() {
            Ok(values)
        } else {
            Err(issues)
        }
    }

    /// Human-readable text: name, version, ABI, one line per parameter.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "plugin {} {} (ABI version {})\n  {}\n",
            self.name, self.version, self.abi_version, self.description
        );
        if self.params.is_empty() {
            s += "  no parameters\n";
        }
        for p in &self.params {
            s += &format!(
                "  {:<26} default {:<10} range [{}, {}] {:<8} {}\n",
                p.name, p.default_value, p.min, p.max, p.unit, p.description
            );
        }
        s
    }
}

/// What the checks of a controller plugin library produce: its manifest and functions.
pub struct ControllerLib {
    manifest: Manifest,
    create: abi::FlCreateFn,
    step: abi::FlStepFn,
    reset: abi::FlResetFn,
    destroy: abi::FlDestroyFn,
}

impl std::fmt::Debug for ControllerLib {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerLib")
            .field("manifest", &self.manifest)
            .finish()
    }
}

impl ControllerLib {
    /// What the plugin says about itself.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }
}

/// An opened, checked plugin library. Shared (`Arc`) by its instances and kept loaded for
/// the process.
pub type PluginLibrary = Loaded<ControllerLib>;

static REGISTRY: Registry<ControllerLib> = Registry::new();

/// Open and check a plugin library, or return the one already open at the same canonical
/// path (the shared rules of `plugin_loader`).
pub fn load_library(path: &Path) -> Result<Arc<PluginLibrary>, PluginError> {
    REGISTRY.load(path, check_library)
}

fn check_library(lib: &libloading::Library, path: &Path) -> Result<ControllerLib, PluginError> {
    // SAFETY: the controller ABI's entry returns a `FlPluginDescriptor`.
    let d: &abi::FlPluginDescriptor = unsafe { descriptor(lib, path, &CONTROLLER_ABI)? };
    let v = d.abi_version;
    check_size(
        path,
        "FlBoardInputs",
        d.board_inputs_size,
        size_of::<abi::FlBoardInputs>(),
        v,
    )?;
    check_size(
        path,
        "FlFlapSetpoints",
        d.setpoints_size,
        size_of::<abi::FlFlapSetpoints>(),
        v,
    )?;
    let (Some(create), Some(step), Some(reset), Some(destroy)) =
        (d.create, d.step, d.reset, d.destroy)
    else {
        return Err(PluginError::BadDescriptor {
            path: path.to_path_buf(),
            message: "a function pointer (create/step/reset/destroy) is null".into(),
        });
    };
    // SAFETY: descriptor strings and manifest are NUL-terminated statics by the ABI.
    let manifest = unsafe {
        Manifest {
            name: c_text(d.name, "name", path)?,
            version: c_text(d.version, "version", path)?,
            description: c_text(d.description, "description", path)?,
            abi_version: v,
            params: read_manifest(d.params, d.n_params, path)?,
        }
    };
    Ok(ControllerLib {
        manifest,
        create,
        step,
        reset,
        destroy,
    })
}

impl PluginConfig {
    /// Check the configuration: the library loads and passes the ABI checks, the parameters
    /// exist and are in range, the set-point limit and the step budget are sane. Field paths
    /// are relative to the config (`library`, `params.gain`, `setpoint_limit_deg`,
    /// `step_budget_s`).
    pub fn check(&self) -> Vec<ConfigIssue> {
        let mut out = Vec::new();
        if !(self.setpoint_limit_deg.is_finite()
            && self.setpoint_limit_deg > 0.0
            && self.setpoint_limit_deg <= 45.0)
        {
            out.push(ConfigIssue::new(
                "setpoint_limit_deg",
                format!(
                    "must be in (0, 45] (45° is the hard stop), found {}",
                    self.setpoint_limit_deg
                ),
            ));
        }
        if !(self.step_budget_s.is_finite()
            && (0.0..=MAX_STEP_BUDGET_S).contains(&self.step_budget_s))
        {
            out.push(ConfigIssue::new(
                "step_budget_s",
                format!(
                    "must be in [0, {MAX_STEP_BUDGET_S}] s (0: no budget, the plugin runs on the \
                     simulation thread), found {}",
                    self.step_budget_s
                ),
            ));
        }
        match load_library(&self.library) {
            Ok(lib) => {
                if let Err(issues) = lib.manifest.resolve(&self.params) {
                    out.extend(issues);
                }
            }
            Err(e) => out.push(ConfigIssue::new("library", e.to_string())),
        }
        out
    }

    /// Load the library and create an instance for a control tick of `tick_s` seconds.
    pub fn build(&self, tick_s: f64) -> Result<PluginController, ControlError> {
        let issues = self.check();
        if !issues.is_empty() {
            return Err(ControlError::InvalidConfig(issues));
        }
        let lib = load_library(&self.library).map_err(|e| {
            ControlError::InvalidConfig(vec![ConfigIssue::new("library", e.to_string())])
        })?;
        let values = lib
            .manifest
            .resolve(&self.params)
            .map_err(ControlError::InvalidConfig)?;
        PluginController::with_budget(
            lib,
            &values,
            tick_s,
            self.setpoint_limit_deg,
            self.step_budget_s,
        )
    }
}

/// The words every hang fault's message contains (a call over `step_budget_s`).
pub const HUNG: &str = "the plugin is hung";

/// Largest accepted `step_budget_s`, s.
pub const MAX_STEP_BUDGET_S: f64 = 3600.0;

/// An instance handle moved to the plugin's thread.
struct Instance(*mut c_void);
// SAFETY: the ABI requires instances to be movable between threads.
unsafe impl Send for Instance {}

/// A call the host makes on an instance.
enum Call {
    Step(Box<abi::FlBoardInputs>),
    Reset,
}

/// What a call returned.
struct Reply {
    status: i32,
    out: abi::FlFlapSetpoints,
    message: String,
}

/// Call `step` or `reset` on a live instance.
///
/// # Safety
/// `inst` came from `lib.create` and is not destroyed; no other thread uses it.
unsafe fn call(lib: &PluginLibrary, inst: *mut c_void, msg: &mut MsgBuf, c: &Call) -> Reply {
    msg.clear();
    let mut out = abi::FlFlapSetpoints::default();
    // SAFETY: per the ABI, with a live instance (caller's contract).
    let status = unsafe {
        match c {
            Call::Step(x) => (lib.step)(inst, &**x, &mut out, msg.as_mut_ptr(), msg.len()),
            Call::Reset => (lib.reset)(inst, msg.as_mut_ptr(), msg.len()),
        }
    };
    Reply {
        status,
        out,
        message: if status == abi::FL_OK {
            String::new()
        } else {
            msg.text()
        },
    }
}

/// Call `create`; the instance (null on failure, destroyed if create failed but returned one).
///
/// # Safety
/// Per the ABI (`values` in manifest order).
unsafe fn create(
    lib: &PluginLibrary,
    values: &[f64],
    tick_s: f64,
    msg: &mut MsgBuf,
) -> (Instance, Reply) {
    let mut inst: *mut c_void = std::ptr::null_mut();
    // SAFETY: per the ABI; `values` and `msg` outlive the call.
    let status = unsafe {
        (lib.create)(
            values.as_ptr(),
            values.len() as u32,
            tick_s,
            &mut inst,
            msg.as_mut_ptr(),
            msg.len(),
        )
    };
    let message = if status != abi::FL_OK {
        format!("create {}: {}", status_text(status), msg.text())
    } else if inst.is_null() {
        "create returned no instance".to_string()
    } else {
        String::new()
    };
    if !message.is_empty() && !inst.is_null() {
        // SAFETY: the instance came from create; it is not used again.
        unsafe { (lib.destroy)(inst) };
        inst = std::ptr::null_mut();
    }
    let reply = Reply {
        status,
        out: abi::FlFlapSetpoints::default(),
        message,
    };
    (Instance(inst), reply)
}

/// Where an instance's calls run.
enum Exec {
    /// On the caller's (simulation) thread: no budget.
    Direct { inst: Instance, msg: Box<MsgBuf> },
    /// On the instance's own thread; the caller waits at most `budget` for each call.
    Worker {
        calls: Option<mpsc::Sender<Call>>,
        replies: mpsc::Receiver<Reply>,
        thread: Option<std::thread::JoinHandle<()>>,
        budget: Duration,
        /// A call overran the budget: the thread is left behind (it destroys the instance
        /// if the call ever returns).
        hung: bool,
    },
}

/// The plugin's thread: create, then serve calls until the host hangs up, then destroy.
fn serve(
    lib: Arc<PluginLibrary>,
    values: Vec<f64>,
    tick_s: f64,
    calls: mpsc::Receiver<Call>,
    replies: mpsc::Sender<Reply>,
) {
    let mut msg = MsgBuf::default();
    // SAFETY: per the ABI.
    let (inst, reply) = unsafe { create(&lib, &values, tick_s, &mut msg) };
    let created = !inst.0.is_null();
    if replies.send(reply).is_err() || !created {
        if created {
            // SAFETY: from create, not used again.
            unsafe { (lib.destroy)(inst.0) };
        }
        return;
    }
    while let Ok(c) = calls.recv() {
        // SAFETY: our live instance, used by this thread only.
        let r = unsafe { call(&lib, inst.0, &mut msg, &c) };
        if replies.send(r).is_err() {
            break;
        }
    }
    // SAFETY: the instance came from create and is destroyed once, after its last call.
    unsafe { (lib.destroy)(inst.0) };
}

/// One instance of a plugin controller.
pub struct PluginController {
    lib: Arc<PluginLibrary>,
    exec: Exec,
    name: String,
    limit_rad: f64,
    /// Set by the first fault: the instance is not called again.
    fault: Option<String>,
}

// SAFETY: the ABI requires instances to be movable between threads; one instance is only
// ever used through `&mut self`, i.e. from one thread at a time (or from its own thread).
unsafe impl Send for PluginController {}

impl PluginController {
    /// Create an instance with `values` in manifest order (see [`Manifest::resolve`]),
    /// called on the caller's thread without a time budget.
    pub fn new(
        lib: Arc<PluginLibrary>,
        values: &[f64],
        tick_s: f64,
        setpoint_limit_deg: f64,
    ) -> Result<Self, ControlError> {
        Self::with_budget(lib, values, tick_s, setpoint_limit_deg, 0.0)
    }

    /// Like [`PluginController::new`]; with `budget_s > 0` the instance lives on its own
    /// thread and every call (`create`, `step`, `reset`) that does not return within
    /// `budget_s` seconds is a fault (the plugin is hung; see docs/reliability.md).
    pub fn with_budget(
        lib: Arc<PluginLibrary>,
        values: &[f64],
        tick_s: f64,
        setpoint_limit_deg: f64,
        budget_s: f64,
    ) -> Result<Self, ControlError> {
        let m = &lib.manifest;
        let name = format!(
            "plugin `{}` {} ({})",
            m.name,
            m.version,
            lib.path().file_name().map_or_else(
                || lib.path().display().to_string(),
                |f| f.to_string_lossy().into()
            )
        );
        let failed = |message: String| ControlError::Failed {
            name: name.clone(),
            message,
        };
        if values.len() != m.params.len() {
            return Err(failed(format!(
                "{} parameter values for {} manifest entries",
                values.len(),
                m.params.len()
            )));
        }
        if !(tick_s.is_finite() && tick_s > 0.0) {
            return Err(ControlError::BadTick { tick_s });
        }
        if !(budget_s.is_finite() && budget_s >= 0.0) {
            return Err(failed(format!(
                "step budget must be finite and ≥ 0, found {budget_s} s"
            )));
        }
        let exec = if budget_s == 0.0 {
            let mut msg = Box::<MsgBuf>::default();
            // SAFETY: per the ABI.
            let (inst, reply) = unsafe { create(&lib, values, tick_s, &mut msg) };
            if inst.0.is_null() {
                return Err(failed(reply.message));
            }
            Exec::Direct { inst, msg }
        } else {
            let budget = Duration::from_secs_f64(budget_s);
            let (call_tx, call_rx) = mpsc::channel();
            let (reply_tx, reply_rx) = mpsc::channel();
            let (l, v) = (lib.clone(), values.to_vec());
            let thread = std::thread::Builder::new()
                .name(format!("plugin {}", m.name))
                .spawn(move || serve(l, v, tick_s, call_rx, reply_tx))
                .map_err(|e| failed(format!("cannot start the plugin's thread: {e}")))?;
            let create_s = budget_s.max(MIN_CREATE_BUDGET_S);
            match reply_rx.recv_timeout(Duration::from_secs_f64(create_s)) {
                Ok(r) if r.message.is_empty() => {}
                Ok(r) => {
                    let _ = thread.join();
                    return Err(failed(r.message));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    return Err(failed(format!(
                        "create did not return within its budget of {create_s} s \
                         (step_budget_s, at least {MIN_CREATE_BUDGET_S} s for create): {HUNG}; \
                         its thread is left behind"
                    )));
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(failed("the plugin's thread ended during create".into()));
                }
            }
            Exec::Worker {
                calls: Some(call_tx),
                replies: reply_rx,
                thread: Some(thread),
                budget,
                hung: false,
            }
        };
        Ok(Self {
            lib,
            exec,
            name,
            limit_rad: setpoint_limit_deg.to_radians(),
            fault: None,
        })
    }

    /// The plugin's manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.lib.manifest
    }

    fn fail(&mut self, message: String) -> ControlError {
        self.fault = Some(message.clone());
        ControlError::Failed {
            name: self.name.clone(),
            message,
        }
    }

    /// Make a call where the instance lives; `Err` is the fault (a hang or a lost thread),
    /// `what` names the call in it.
    fn invoke(&mut self, c: Call, what: &str) -> Result<Reply, CallFault> {
        match &mut self.exec {
            // SAFETY: our live instance, used through `&mut self` only.
            Exec::Direct { inst, msg } => Ok(unsafe { call(&self.lib, inst.0, msg, &c) }),
            Exec::Worker {
                calls,
                replies,
                budget,
                hung,
                ..
            } => {
                let Some(tx) = calls.as_ref() else {
                    return Err(CallFault::ThreadGone);
                };
                if tx.send(c).is_err() {
                    return Err(CallFault::ThreadEnded);
                }
                match replies.recv_timeout(*budget) {
                    Ok(r) => Ok(r),
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        *hung = true;
                        Err(CallFault::Hung {
                            what: what.to_string(),
                            budget_s: budget.as_secs_f64(),
                        })
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => Err(CallFault::ThreadEnded),
                }
            }
        }
    }
}

/// Why a call could not be made where the instance lives (the text becomes the plugin's
/// fault).
#[derive(Debug, thiserror::Error)]
enum CallFault {
    /// The host has hung up on the worker thread.
    #[error("the plugin's thread is gone")]
    ThreadGone,
    /// The worker thread ended before it replied.
    #[error("the plugin's thread ended")]
    ThreadEnded,
    /// The call did not return within the budget.
    #[error(
        "{what} did not return within the budget of {budget_s} s (step_budget_s): {HUNG}; its \
         thread is left behind"
    )]
    Hung {
        /// The call (e.g. `step at t = 0.5000 s`).
        what: String,
        /// The budget, s.
        budget_s: f64,
    },
}

fn to_abi(i: &BoardInputs) -> abi::FlBoardInputs {
    abi::FlBoardInputs {
        t_s: i.t_s,
        lasers_mm: i.lasers_mm,
        h_m: i.h_m,
        alpha_rad: i.alpha_rad,
        beta_rad: i.beta_rad,
        local_heave_m: i.local_heave_m,
        flap_angle_rad: i.flap_angle_rad,
        motor_current_a: i.motor_current_a,
        wind_mps: i.wind_mps,
    }
}

impl Controller for PluginController {
    fn step(&mut self, inp: &BoardInputs) -> Result<FlapSetpoints, ControlError> {
        if let Some(f) = &self.fault {
            return Err(ControlError::Failed {
                name: self.name.clone(),
                message: format!("not called again after an earlier fault: {f}"),
            });
        }
        if let Some(field) = inp.first_non_finite() {
            return Err(ControlError::NonFiniteInput { field });
        }
        let what = format!("step at t = {:.4} s", inp.t_s);
        let r = match self.invoke(Call::Step(Box::new(to_abi(inp))), &what) {
            Ok(r) => r,
            Err(e) => return Err(self.fail(e.to_string())),
        };
        if r.status != abi::FL_OK {
            return Err(self.fail(format!(
                "step {} (status {}) at t = {:.4} s: {}",
                status_text(r.status),
                r.status,
                inp.t_s,
                r.message
            )));
        }
        let out = r.out;
        for (i, v) in out.rad.iter().enumerate().take(N_FLAPS) {
            if !v.is_finite() {
                return Err(self.fail(format!(
                    "non-finite set-point {v} for {} at t = {:.4} s",
                    FLAP_CHANNELS[i], inp.t_s
                )));
            }
            if v.abs() > self.limit_rad {
                return Err(self.fail(format!(
                    "set-point {:.3}° for {} at t = {:.4} s beyond the limit ±{:.3}° \
                     (setpoint_limit_deg)",
                    v.to_degrees(),
                    FLAP_CHANNELS[i],
                    inp.t_s,
                    self.limit_rad.to_degrees()
                )));
            }
        }
        Ok(FlapSetpoints { rad: out.rad })
    }

    fn reset(&mut self) {
        if self.fault.is_some() {
            return;
        }
        // Reported by the next step.
        match self.invoke(Call::Reset, "reset") {
            Ok(r) if r.status == abi::FL_OK => {}
            Ok(r) => {
                self.fault = Some(format!(
                    "reset {} (status {}): {}",
                    status_text(r.status),
                    r.status,
                    r.message
                ));
            }
            Err(e) => self.fault = Some(e.to_string()),
        }
    }

    fn name(&self) -> &str {
        &self.name
    }

    /// A plugin's state lives inside the library and the C ABI has no call to save it: opaque.
    fn snapshot_state(&self) -> Option<crate::interface::ControllerState> {
        None
    }

    fn restore_state(
        &mut self,
        _state: &crate::interface::ControllerState,
    ) -> Result<(), crate::StateError> {
        Err(crate::StateError::OpaquePlugin {
            name: self.name.clone(),
        })
    }
}

impl Drop for PluginController {
    fn drop(&mut self) {
        match &mut self.exec {
            // SAFETY: the instance came from create and is destroyed once.
            Exec::Direct { inst, .. } => unsafe { (self.lib.destroy)(inst.0) },
            Exec::Worker {
                calls,
                thread,
                hung,
                ..
            } => {
                // Hanging up ends the thread's loop; it destroys the instance itself.
                calls.take();
                if let Some(t) = thread.take()
                    && !*hung
                {
                    let _ = t.join();
                }
            }
        }
    }
}
