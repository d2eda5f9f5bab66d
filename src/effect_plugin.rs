//! Effect plugins, host side: a shared library with the C ABI of `flutterlab-effect-abi`,
//! loaded like controller plugins (docs/plugins.md): opened once per process and never
//! unloaded, ABI version and struct sizes checked before anything else, the parameter
//! manifest read into `controllers::plugin::ParamInfo` and the scenario's values checked
//! against it. An [`EffectPlugin`] is a [`plant::effects::ExternalEffect`]: the deck calls it
//! inside its right-hand side. A plugin error, a caught panic or a non-finite output is
//! recorded as the instance's fault (the effect then contributes nothing) and the rig stops
//! the run at its next sample; evaluation does not allocate.

use std::collections::HashMap;
use std::ffi::{CStr, c_char, c_void};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use anyhow::{Result, anyhow, bail};
use controllers::plugin::ParamInfo;
use flutterlab_effect_abi as abi;
use plant::model::{FlapInputs, SectionWinds};

/// An opened, checked effect library (shared by its instances, kept loaded for the process).
pub struct EffectLibrary {
    path: PathBuf,
    /// Plugin name, version and description.
    pub name: String,
    pub version: String,
    pub description: String,
    /// Parameter manifest, in `create` order.
    pub params: Vec<ParamInfo>,
    create: abi::FlEffectCreateFn,
    forces: abi::FlEffectEvalFn,
    effectiveness: abi::FlEffectEvalFn,
    destroy: abi::FlEffectDestroyFn,
    _lib: libloading::Library,
}

impl std::fmt::Debug for EffectLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EffectLibrary")
            .field("path", &self.path)
            .field("name", &self.name)
            .finish()
    }
}

fn registry() -> &'static Mutex<HashMap<PathBuf, Arc<EffectLibrary>>> {
    static REG: OnceLock<Mutex<HashMap<PathBuf, Arc<EffectLibrary>>>> = OnceLock::new();
    REG.get_or_init(Default::default)
}

/// Open and check an effect library, or return the one already open at the same path.
pub fn load_library(path: &Path) -> Result<Arc<EffectLibrary>> {
    let canon = std::fs::canonicalize(path)
        .map_err(|e| anyhow!("effect plugin {}: {e}", path.display()))?;
    let mut reg = registry().lock().unwrap_or_else(|p| p.into_inner());
    if let Some(l) = reg.get(&canon) {
        return Ok(l.clone());
    }
    // SAFETY: loading runs the library's initializers; that is the point of a plugin.
    let lib = unsafe { libloading::Library::new(&canon) }
        .map_err(|e| anyhow!("effect plugin {}: {e}", canon.display()))?;
    match check(&lib, &canon) {
        Ok((name, version, description, params, fns)) => {
            let l = Arc::new(EffectLibrary {
                path: canon.clone(),
                name,
                version,
                description,
                params,
                create: fns.0,
                forces: fns.1,
                effectiveness: fns.2,
                destroy: fns.3,
                _lib: lib,
            });
            reg.insert(canon, l.clone());
            Ok(l)
        }
        Err(e) => {
            // Unloading is unreliable (Rust libraries, TLS destructors): keep it mapped.
            std::mem::forget(lib);
            Err(e)
        }
    }
}

type Fns = (
    abi::FlEffectCreateFn,
    abi::FlEffectEvalFn,
    abi::FlEffectEvalFn,
    abi::FlEffectDestroyFn,
);

/// # Safety
/// `p` is null or a NUL-terminated string.
unsafe fn text(p: *const c_char, what: &str) -> Result<String> {
    if p.is_null() {
        bail!("{what} is null");
    }
    // SAFETY: by the ABI, a NUL-terminated static string.
    Ok(unsafe { CStr::from_ptr(p) }.to_str()?.to_string())
}

fn check(
    lib: &libloading::Library,
    path: &Path,
) -> Result<(String, String, String, Vec<ParamInfo>, Fns)> {
    let bad = |m: String| anyhow!("effect plugin {}: {m}", path.display());
    // SAFETY: the symbol's type is the ABI's entry type.
    let entry = unsafe { lib.get::<abi::FlEffectEntryFn>(abi::EFFECT_ENTRY_SYMBOL_NUL) }
        .map(|s| *s)
        .map_err(|e| bad(format!("no symbol {}: {e}", abi::EFFECT_ENTRY_SYMBOL)))?;
    // SAFETY: calling the plugin's entry function per the ABI.
    let desc = unsafe { entry() };
    if desc.is_null() {
        return Err(bad("null descriptor".into()));
    }
    // SAFETY: every ABI version starts with two u32.
    let (version, size) = unsafe {
        let head = desc.cast::<u32>();
        (head.read_unaligned(), head.add(1).read_unaligned())
    };
    if version != abi::EFFECT_ABI_VERSION {
        return Err(bad(format!(
            "effect ABI version {version}, this flutterlab speaks {}",
            abi::EFFECT_ABI_VERSION
        )));
    }
    if size as usize != size_of::<abi::FlEffectDescriptor>() {
        return Err(bad(format!("descriptor size {size}")));
    }
    // SAFETY: version and size match: the descriptor has our layout.
    let d = unsafe { &*desc };
    for (what, found, expected) in [
        (
            "FlEffectState",
            d.state_size,
            size_of::<abi::FlEffectState>(),
        ),
        (
            "FlEffectFlaps",
            d.flaps_size,
            size_of::<abi::FlEffectFlaps>(),
        ),
        ("FlEffectWind", d.wind_size, size_of::<abi::FlEffectWind>()),
        (
            "FlEffectGeometry",
            d.geometry_size,
            size_of::<abi::FlEffectGeometry>(),
        ),
    ] {
        if found as usize != expected {
            return Err(bad(format!("{what} size {found}, expected {expected}")));
        }
    }
    let (Some(c), Some(f), Some(e), Some(x)) = (
        d.create,
        d.generalized_forces,
        d.flap_effectiveness,
        d.destroy,
    ) else {
        return Err(bad("a function pointer is null".into()));
    };
    if d.n_params > 0 && d.params.is_null() {
        return Err(bad("null parameter manifest".into()));
    }
    let specs: &[abi::FlParamSpec] = if d.n_params == 0 {
        &[]
    } else {
        // SAFETY: n_params entries by the ABI.
        unsafe { std::slice::from_raw_parts(d.params, d.n_params as usize) }
    };
    let mut params = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        // SAFETY: NUL-terminated statics by the ABI.
        let info = unsafe {
            ParamInfo {
                name: text(s.name, &format!("parameter {i} name"))
                    .map_err(|e| bad(e.to_string()))?,
                unit: text(s.unit, "unit").map_err(|e| bad(e.to_string()))?,
                description: text(s.description, "description").map_err(|e| bad(e.to_string()))?,
                default_value: s.default_value,
                min: s.min,
                max: s.max,
            }
        };
        params.push(info);
    }
    // SAFETY: as above.
    let strings = unsafe {
        (
            text(d.name, "name").map_err(|e| bad(e.to_string()))?,
            text(d.version, "version").map_err(|e| bad(e.to_string()))?,
            text(d.description, "description").map_err(|e| bad(e.to_string()))?,
        )
    };
    Ok((strings.0, strings.1, strings.2, params, (c, f, e, x)))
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
        let mut msg = [0 as c_char; abi::FL_MSG_LEN];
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
            // SAFETY: the plugin NUL-terminates the message (write_message).
            let m = unsafe { CStr::from_ptr(msg.as_ptr()) }.to_string_lossy();
            bail!("effect `{}`: create failed: {m}", lib.name);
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
        for j in 0..n.min(wind.speed_m_s.len()) {
            w.speed_mps[j] = wind.speed_m_s[j];
            w.incidence_rad[j] = wind.incidence_rad.get(j).copied().unwrap_or(0.0);
        }
        let mut buf = [0.0; abi::FL_N_FLAPS];
        let k = out.len().min(buf.len());
        buf[..k].copy_from_slice(&out[..k]);
        let mut msg = [0 as c_char; abi::FL_MSG_LEN];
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
                // SAFETY: NUL-terminated by the plugin.
                unsafe { CStr::from_ptr(msg.as_ptr()) }
                    .to_string_lossy()
                    .into_owned()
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
