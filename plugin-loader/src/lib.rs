//! plugin-loader: the loading rules every kind of flutterlab plugin shares (controller plugins
//! in `controllers::plugin`, effect plugins in `rig::effect_plugin`), so that neither kind
//! depends on the other:
//!
//! * [`Registry::load`]: a library is opened once per process, keyed by its canonical path,
//!   and never unloaded (instances hold an `Arc`); a library that fails a check stays mapped
//!   (unloading Rust libraries is unreliable) but is not registered, so every attempt reports
//!   the error.
//! * [`descriptor`]: the entry symbol is looked up and called; the first two `u32` of the
//!   descriptor (ABI version, struct size) are read and checked before anything else.
//! * [`check_size`], [`c_text`], [`read_manifest`]: struct sizes, descriptor strings and the
//!   parameter manifest (`FlParamSpec`, shared by all plugin ABIs), with errors naming the
//!   library.
//! * [`MsgBuf`] and [`status_text`]: the host's message buffer and the status codes.
//!
//! Panics inside a plugin are caught on the plugin side (`flutterlab_plugin_abi::guard`,
//! used by every export the macros generate) and arrive here as `FL_PANIC`.

#![warn(missing_docs)]
#![expect(
    unsafe_code,
    reason = "loading a shared library and resolving its C symbols (libloading) is unsafe by nature"
)]

use std::collections::HashMap;
use std::ffi::{CStr, c_char};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use flutterlab_plugin_abi as abi;

use serde::Serialize;

/// Why a library cannot be used as a plugin.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PluginError {
    /// The file cannot be found or opened as a shared library.
    #[error("plugin library {path}: cannot open it: {message}")]
    Open {
        /// The library's path (canonical once it was found).
        path: PathBuf,
        /// The operating system's or the loader's message.
        message: String,
    },
    /// The library does not export the entry symbol of this plugin kind.
    #[error(
        "plugin library {path}: missing symbol `{symbol}` (not a flutterlab plugin of this \
         kind, or built without the export macro / the exported C function): {message}"
    )]
    MissingSymbol {
        /// The library's canonical path.
        path: PathBuf,
        /// The entry symbol looked up.
        symbol: &'static str,
        /// The loader's message.
        message: String,
    },
    /// The entry function returned a null pointer instead of its descriptor.
    #[error("plugin library {path}: `{symbol}` returned a null descriptor")]
    NullDescriptor {
        /// The library's canonical path.
        path: PathBuf,
        /// The entry symbol called.
        symbol: &'static str,
    },
    /// The descriptor's ABI version is not the one this host speaks.
    #[error(
        "plugin library {path}: ABI version mismatch: the plugin was built for ABI version \
         {found}, this flutterlab speaks ABI version {expected}; rebuild the plugin against \
         {crate_name} {expected}"
    )]
    AbiMismatch {
        /// The library's canonical path.
        path: PathBuf,
        /// The version in the plugin's descriptor.
        found: u32,
        /// The version this host speaks.
        expected: u32,
        /// The ABI crate the plugin builds against.
        crate_name: &'static str,
    },
    /// A struct's size in the plugin differs from its size in the host.
    #[error(
        "plugin library {path}: size of {what} is {found} bytes in the plugin, {expected} in \
         the host (ABI version {version}): header and host disagree"
    )]
    SizeMismatch {
        /// The library's canonical path.
        path: PathBuf,
        /// The struct (e.g. `FlBoardInputs`).
        what: &'static str,
        /// Its size in the plugin, bytes.
        found: u32,
        /// Its size in the host, bytes.
        expected: u32,
        /// The ABI version both declare.
        version: u32,
    },
    /// The descriptor's contents are unusable (a null or non-UTF-8 string, a bad manifest).
    #[error("plugin library {path}: invalid descriptor: {message}")]
    BadDescriptor {
        /// The library's canonical path.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// One entry of a plugin's parameter manifest.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamInfo {
    /// The parameter's name (the key of a scenario's `params` map).
    pub name: String,
    /// Its unit as the plugin spells it (e.g. `rad/m`, `s`, `1`).
    pub unit: String,
    /// What it does, in the plugin's words.
    pub description: String,
    /// The value used when the scenario does not set it, in `unit`.
    pub default_value: f64,
    /// Lower end of the inclusive range, in `unit`.
    pub min: f64,
    /// Upper end of the inclusive range, in `unit`.
    pub max: f64,
}

/// An opened, checked library and what its checks produced (`T`: manifest and function
/// pointers). Dereferences to `T`.
pub struct Loaded<T> {
    path: PathBuf,
    value: T,
    /// Kept mapped for as long as the value (its function pointers point into it).
    _lib: libloading::Library,
}

impl<T> Loaded<T> {
    /// The canonical path the library was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl<T> std::ops::Deref for Loaded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for Loaded<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Loaded")
            .field("path", &self.path)
            .field("value", &self.value)
            .finish()
    }
}

/// The process-wide table of the libraries of one plugin kind.
pub struct Registry<T> {
    map: OnceLock<Mutex<HashMap<PathBuf, Arc<Loaded<T>>>>>,
}

impl<T> Default for Registry<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Registry<T> {
    /// An empty registry (for a `static`).
    pub const fn new() -> Self {
        Self {
            map: OnceLock::new(),
        }
    }

    /// Open `path` and run `check` on it, or return the library already open at the same
    /// canonical path.
    pub fn load(
        &self,
        path: &Path,
        check: impl FnOnce(&libloading::Library, &Path) -> Result<T, PluginError>,
    ) -> Result<Arc<Loaded<T>>, PluginError> {
        let canon = std::fs::canonicalize(path).map_err(|e| PluginError::Open {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut reg = self
            .map
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if let Some(l) = reg.get(&canon) {
            return Ok(l.clone());
        }
        // SAFETY: loading runs the library's initializers; that is the point of a plugin.
        let lib = unsafe { libloading::Library::new(&canon) }.map_err(|e| PluginError::Open {
            path: canon.clone(),
            message: e.to_string(),
        })?;
        match check(&lib, &canon) {
            Ok(value) => {
                let l = Arc::new(Loaded {
                    path: canon.clone(),
                    value,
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
}

/// What identifies one plugin ABI: its entry symbol and version.
#[derive(Debug, Clone, Copy)]
pub struct AbiId {
    /// Entry symbol, without its NUL.
    pub symbol: &'static str,
    /// Entry symbol with its NUL (for the symbol lookup).
    pub symbol_nul: &'static [u8],
    /// The version this host speaks.
    pub version: u32,
    /// The crate a plugin builds against (named in the mismatch error).
    pub crate_name: &'static str,
}

// The controller plugin ABI.

/// Look up the entry symbol of `id`, call it and check the descriptor's first two fields
/// (ABI version, then `size_of::<D>()`).
///
/// # Safety
/// The entry symbol of `id`, if present, is an `extern "C" fn() -> *const D` and `D` is a
/// `repr(C)` descriptor starting with two `u32` (version, struct size).
pub unsafe fn descriptor<'l, D>(
    lib: &'l libloading::Library,
    path: &Path,
    id: &AbiId,
) -> Result<&'l D, PluginError> {
    // SAFETY: the symbol's type is the ABI's entry type (caller's contract).
    let entry = unsafe { lib.get::<unsafe extern "C" fn() -> *const D>(id.symbol_nul) }
        .map(|s| *s)
        .map_err(|e| PluginError::MissingSymbol {
            path: path.to_path_buf(),
            symbol: id.symbol,
            message: e.to_string(),
        })?;
    // SAFETY: calling the plugin's entry function per the ABI.
    let desc = unsafe { entry() };
    if desc.is_null() {
        return Err(PluginError::NullDescriptor {
            path: path.to_path_buf(),
            symbol: id.symbol,
        });
    }
    // First the two fixed fields only, whatever the rest of the plugin's layout is.
    // SAFETY: every ABI version starts with two u32.
    let (version, size) = unsafe {
        let head = desc.cast::<u32>();
        (head.read_unaligned(), head.add(1).read_unaligned())
    };
    if version != id.version {
        return Err(PluginError::AbiMismatch {
            path: path.to_path_buf(),
            found: version,
            expected: id.version,
            crate_name: id.crate_name,
        });
    }
    check_size(
        path,
        std::any::type_name::<D>(),
        size,
        size_of::<D>(),
        version,
    )?;
    // SAFETY: version and size match: the descriptor has our layout; it is static data of
    // the library, which stays loaded.
    Ok(unsafe { &*desc })
}

/// A struct size as the plugin was compiled against the host's.
pub fn check_size(
    path: &Path,
    what: &'static str,
    found: u32,
    expected: usize,
    version: u32,
) -> Result<(), PluginError> {
    if found as usize == expected {
        return Ok(());
    }
    Err(PluginError::SizeMismatch {
        path: path.to_path_buf(),
        what: what.rsplit("::").next().unwrap_or(what),
        found,
        expected: expected as u32,
        version,
    })
}

/// A C string of the descriptor, `what` names it in errors.
///
/// # Safety
/// `p` is null or a NUL-terminated string.
pub unsafe fn c_text(p: *const c_char, what: &str, path: &Path) -> Result<String, PluginError> {
    if p.is_null() {
        return Err(PluginError::BadDescriptor {
            path: path.to_path_buf(),
            message: format!("{what} is null"),
        });
    }
    // SAFETY: by the ABI, a NUL-terminated static string.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map(str::to_string)
        .map_err(|_| PluginError::BadDescriptor {
            path: path.to_path_buf(),
            message: format!("{what} is not UTF-8"),
        })
}

/// The parameter manifest: `n` entries at `specs`, each with a non-empty unique name and a
/// finite default within its inclusive range.
///
/// # Safety
/// `specs` is null or points at `n` valid entries whose strings are null or NUL-terminated.
pub unsafe fn read_manifest(
    specs: *const abi::FlParamSpec,
    n: u32,
    path: &Path,
) -> Result<Vec<ParamInfo>, PluginError> {
    let bad = |message: String| PluginError::BadDescriptor {
        path: path.to_path_buf(),
        message,
    };
    if n > 0 && specs.is_null() {
        return Err(bad(format!("{n} parameters but a null manifest")));
    }
    let specs: &[abi::FlParamSpec] = if n == 0 {
        &[]
    } else {
        // SAFETY: n entries (caller's contract).
        unsafe { std::slice::from_raw_parts(specs, n as usize) }
    };
    let mut params: Vec<ParamInfo> = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        // SAFETY: NUL-terminated statics (caller's contract).
        let info = unsafe {
            let name = c_text(s.name, &format!("parameter {i} name"), path)?;
            ParamInfo {
                unit: c_text(s.unit, &format!("unit of `{name}`"), path)?,
                description: c_text(s.description, &format!("description of `{name}`"), path)?,
                default_value: s.default_value,
                min: s.min,
                max: s.max,
                name,
            }
        };
        if info.name.is_empty() || params.iter().any(|p| p.name == info.name) {
            return Err(bad(format!(
                "parameter name `{}` empty or repeated",
                info.name
            )));
        }
        if !(info.min <= info.max
            && info.default_value.is_finite()
            && (info.min..=info.max).contains(&info.default_value))
        {
            return Err(bad(format!(
                "parameter `{}`: default {} not within its range [{}, {}]",
                info.name, info.default_value, info.min, info.max
            )));
        }
        params.push(info);
    }
    Ok(params)
}

/// The host's message buffer of `FL_MSG_LEN` bytes.
pub struct MsgBuf([c_char; abi::FL_MSG_LEN]);

impl Default for MsgBuf {
    fn default() -> Self {
        Self([0; abi::FL_MSG_LEN])
    }
}

impl MsgBuf {
    /// Empty the buffer before a call.
    pub fn clear(&mut self) {
        self.0[0] = 0;
    }
    /// The pointer and length to pass to the plugin.
    pub fn as_mut_ptr(&mut self) -> *mut c_char {
        self.0.as_mut_ptr()
    }
    /// The buffer's length, bytes.
    pub const fn len(&self) -> usize {
        abi::FL_MSG_LEN
    }
    /// Never empty (a fixed-size buffer).
    pub const fn is_empty(&self) -> bool {
        false
    }
    /// The message the plugin wrote (`(no message)` if none).
    pub fn text(&mut self) -> String {
        self.0[abi::FL_MSG_LEN - 1] = 0;
        // SAFETY: NUL-terminated (forced above).
        let s = unsafe { CStr::from_ptr(self.0.as_ptr()) };
        let t = s.to_string_lossy().into_owned();
        if t.is_empty() {
            "(no message)".into()
        } else {
            t
        }
    }
}

/// A status code in words.
pub fn status_text(status: i32) -> &'static str {
    match status {
        abi::FL_OK => "succeeded",
        abi::FL_ERROR => "reported an error",
        abi::FL_PANIC => "panicked",
        _ => "returned an unknown status",
    }
}
