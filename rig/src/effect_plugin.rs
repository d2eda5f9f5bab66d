//! Effect plugins, host side: a shared library with the C ABI of `flutterlab-effect-abi`,
//! loaded like controller plugins (docs/plugins.md): opened once per process and never
//! unloaded, ABI version and struct sizes checked before anything else, the parameter
//! manifest read into `plugin_loader::ParamInfo` and the scenario's values checked
//! against it. An [`EffectPlugin`] is a [`plant::effects::ExternalEffect`]: the deck calls it
//! inside its right-hand side. A plugin error, a caught panic or a non-finite output is
//! recorded as the instance's fault (the effect then contributes nothing) and the rig stops
//! the run at its next sample; evaluation does not allocate.

#![expect(
    unsafe_code,
    reason = "the host side of the effect C ABI: calls into the plugin's C functions with raw pointers"
)]

use std::ffi::c_void;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use crate::error::{Result, RigError, bail};
use flutterlab_effect_abi as abi;
use plant::inputs::{FlapInputs, SectionWinds};
use plugin_loader::{AbiId, Loaded, MsgBuf, Registry, c_text, check_size, descriptor};
use plugin_loader::{ParamInfo, PluginError};
use plugin_loader::{read_manifest, status_text};

/// What the checks of an effect library produce: its manifest and functions.
pub struct EffectFns {
    /// Plugin name.
    pub name: String,
    /// Plugin version.
    pub version: String,
    /// The plugin's one-line description.
    pub description: String,
    /// Parameter manifest, in `create` order.
    pub params: Vec<ParamInfo>,
    create: abi::FlEffectCreateFn,
    forces: abi::FlEffectEvalFn,
    effectiveness: abi::FlEffectEvalFn,
    destroy: abi::FlEffectDestroyFn,
}

impl std::fmt::Debug for EffectFns {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EffectFns")
            .field("name", &self.name)
            .finish()
    }
}

/// An opened, checked effect library (shared by its instances, kept loaded for the process).
pub type EffectLibrary = Loaded<EffectFns>;

/// The effect plugin ABI.
pub const EFFECT_ABI: AbiId = AbiId {
    symbol: abi::EFFECT_ENTRY_SYMBOL,
    symbol_nul: abi::EFFECT_ENTRY_SYMBOL_NUL,
    version: abi::EFFECT_ABI_VERSION,
    crate_name: "flutterlab-effect-abi",
};

static REGISTRY: Registry<EffectFns> = Registry::new();

/// Open and check an effect library, or return the one already open at the same path.
pub fn load_library(path: &Path) -> Result<Arc<EffectLibrary>> {
    REGISTRY.load(path, check).map_err(RigError::part)
}

fn check(lib: &libloading::Library, path: &Path) -> Result<EffectFns, PluginError> {
    // SAFETY: the effect ABI's entry returns a `FlEffectDescriptor`.
    let d: &abi::FlEffectDescriptor = unsafe { descriptor(lib, path, &EFFECT_ABI)? };
    let v = d.abi_version;
    check_size(
        path,
        "FlEffectState",
        d.state_size,
        size_of::<abi::FlEffectState>(),
        v,
    )?;
    check_size(
        path,
        "FlEffectFlaps",
        d.flaps_size,
        size_of::<abi::FlEffectFlaps>(),
        v,
    )?;
    check_size(
        path,
        "FlEffectWind",
        d.wind_size,
        size_of::<abi::FlEffectWind>(),
        v,
    )?;
    let g = size_of::<abi::FlEffectGeometry>();
    check_size(path, "FlEffectGeometry", d.geometry_size, g, v)?;
    let (Some(create), Some(forces), Some(effectiveness), Some(destroy)) = (
        d.create,
        d.generalized_forces,
        d.flap_effectiveness,
        d.destroy,
    ) else {
        return Err(PluginError::BadDescriptor {
            path: path.to_path_buf(),
            message: "a function pointer is null".into(),
        });
    };
    // SAFETY: NUL-terminated statics and `n_params` manifest entries by the ABI.
    unsafe {
        Ok(EffectFns {
            name: c_text(d.name, "name", path)?,
            version: c_text(d.version, "version", path)?,
            description: c_text(d.description, "description", path)?,
            params: read_manifest(d.params, d.n_params, path)?,
            create,
            forces,
            effectiveness,
            destroy,
        })
    }
}

/// One instance of an effect plugin (read-only after `create`).
pub struct EffectPlugin {
    lib: Arc<EffectLibrary>,
    inst: *mut c_void,
    faulted: AtomicBool,
    fault: Mutex<Option<String>>,
}

// SAFETY: the ABI requires the evaluation functions to be pure, read-only functions of their
// arguments on an instance that is not modified after `create`.
unsafe impl Send for EffectPlugin {}
// SAFETY: as above.
unsafe impl Sync for EffectPlugin {}

impl std::fmt::Debug for EffectPlugin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EffectPlugin")
            .field("lib", &self.lib)
            .finish()
    }
}

impl EffectPlugin {
    /// Load `path` and create an instance with `params` (manifest order; each checked
    /// against its range, the error names `params[i]` and the parameter).
    pub fn load(path: &Path, params: &[f64], geometry: &abi::FlEffectGeometry) -> Result<Self> {
        let lib = load_library(path)?;
        if params.len() != lib.params.len() {
            bail!(
                "params: {} values for the {} parameters of `{}` ({})",
                params.len(),
                lib.params.len(),
                lib.name,
                lib.params
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        for (i, (v, p)) in params.iter().zip(&lib.params).enumerate() {
            if !(v.is_finite() && (p.min..=p.max).contains(v)) {
                bail!(
                    "params[{i}] ({} {}): {v} is not within [{}, {}]",
                    p.name,
                    p.unit,
                    p.min,
                    p.max
                );
            }
        }
        let mut inst: *mut c_void = std::ptr::null_mut();
        let mut msg = MsgBuf::default();
        // SAFETY: per the ABI; buffers outlive the call.
        let st = unsafe {
            (lib.create)(
                params.as_ptr(),
                params.len() as u32,
                geometry,
                &mut inst,
                msg.as_mut_ptr(),
                msg.len(),
            )
        };
        if st != abi::FL_OK || inst.is_null() {
            bail!(
                "effect `{}`: create failed ({}): {}",
                lib.name,
                status_text(st),
                msg.text()
            );
        }
        Ok(Self {
            lib,
            inst,
            faulted: AtomicBool::new(false),
            fault: Mutex::new(None),
        })
    }

    /// The library's manifest.
    pub fn library(&self) -> &EffectLibrary {
        &self.lib
    }

    fn eval(
        &self,
        f: abi::FlEffectEvalFn,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [f64],
    ) {
        if self.faulted.load(Ordering::Relaxed) {
            return;
        }
        let n = abi::FL_N_SECTIONS;
        let state = abi::FlEffectState {
            q: [x[0], x[1], x[2]],
            q_dot: [x[3], x[4], x[5]],
        };
        let mut fl = abi::FlEffectFlaps::default();
        for (j, p) in flaps.sections.iter().enumerate().take(n) {
            for (k, m) in [(j, &p.leading), (n + j, &p.trailing)] {
                fl.angle_rad[k] = m.angle_rad;
                fl.rate_rad_s[k] = m.rate_rad_s;
                fl.accel_rad_s2[k] = m.accel_rad_s2;
            }
        }
        let mut w = abi::FlEffectWind::default();
        for j in 0..n.min(wind.speed_mps.len()) {
            w.speed_mps[j] = wind.speed_mps[j];
            w.incidence_rad[j] = wind.incidence_rad.get(j).copied().unwrap_or(0.0);
        }
        let mut buf = [0.0; abi::FL_N_FLAPS];
        let k = out.len().min(buf.len());
        buf[..k].copy_from_slice(&out[..k]);
        let mut msg = MsgBuf::default();
        // SAFETY: per the ABI; every buffer outlives the call, `buf` holds 8 ≥ 3 values.
        let st = unsafe {
            f(
                self.inst,
                &state,
                &fl,
                &w,
                buf.as_mut_ptr(),
                msg.as_mut_ptr(),
                msg.len(),
            )
        };
        if st != abi::FL_OK || buf[..k].iter().any(|v| !v.is_finite()) {
            let m = if st == abi::FL_OK {
                format!("non-finite output {:?}", &buf[..k])
            } else {
                format!("{} (status {st}): {}", status_text(st), msg.text())
            };
            self.faulted.store(true, Ordering::Relaxed);
            let mut g = self.fault.lock().unwrap_or_else(|p| p.into_inner());
            g.get_or_insert(m);
            return;
        }
        out[..k].copy_from_slice(&buf[..k]);
    }
}

impl plant::effects::ExternalEffect for EffectPlugin {
    fn name(&self) -> &str {
        &self.lib.name
    }
    fn generalized_forces(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [f64; 3],
    ) {
        self.eval(self.lib.forces, x, flaps, wind, out);
    }
    fn flap_effectiveness(
        &self,
        x: &[f64],
        flaps: &FlapInputs,
        wind: &SectionWinds,
        out: &mut [f64],
    ) {
        self.eval(self.lib.effectiveness, x, flaps, wind, out);
    }
    fn fault(&self) -> Option<String> {
        if !self.faulted.load(Ordering::Relaxed) {
            return None;
        }
        self.fault.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

impl Drop for EffectPlugin {
    fn drop(&mut self) {
        // SAFETY: the instance came from this library's create and is destroyed once.
        unsafe { (self.lib.destroy)(self.inst) };
    }
}
