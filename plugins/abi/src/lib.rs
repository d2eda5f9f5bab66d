//! The C ABI of flutterlab controller plugins, version [`ABI_VERSION`].
//!
//! A plugin is a shared library (`.so`, `.dylib`, `.dll`) exporting one C function,
//! [`ENTRY_SYMBOL`] (`flutterlab_plugin_descriptor`), that returns a pointer to a static
//! [`FlPluginDescriptor`]. The descriptor starts with the ABI version and its own size; the
//! host checks both (and the sizes of the two data structs) before it reads anything else.
//! The same layout is declared for C in `include/flutterlab_plugin.h`.
//!
//! Only plain data crosses the boundary: [`FlBoardInputs`] (what the control board sees at a
//! tick) in, [`FlFlapSetpoints`] (eight flap set-points) out, a status code ([`FL_OK`],
//! [`FL_ERROR`], [`FL_PANIC`]) and a message buffer the host owns.
//!
//! Instances: `create` returns an opaque handle; `step`, `reset` and `destroy` take it. The
//! host may move an instance between threads and may call *different* instances from
//! different threads at the same time, but never one instance from two threads at once. A
//! plugin must therefore keep all state in its instances (no mutable statics).
//!
//! For Rust plugins, implement [`Plugin`] and call [`export_plugin!`]: every generated export
//! catches panics ([`guard`]) and turns them into [`FL_PANIC`] with the panic message, since a
//! panic unwinding out of an `extern "C"` function aborts the whole process.
//!
//! This crate has no dependencies so that it builds in a second and can be copied.

#![warn(missing_docs)]
#![expect(
    unsafe_code,
    reason = "the plugins' C ABI: raw pointers and C exports across the plugin boundary"
)]

use std::ffi::{c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The ABI version this crate describes. Bumped on any change of the descriptor, the data
/// structs or the function signatures.
pub const ABI_VERSION: u32 = 1;

/// Name of the exported entry function (without the trailing NUL: [`ENTRY_SYMBOL_NUL`]).
pub const ENTRY_SYMBOL: &str = "flutterlab_plugin_descriptor";
/// [`ENTRY_SYMBOL`] with its NUL, for `dlsym` / libloading.
pub const ENTRY_SYMBOL_NUL: &[u8] = b"flutterlab_plugin_descriptor\0";

/// Status: success.
pub const FL_OK: i32 = 0;
/// Status: the plugin reports an error (message in the buffer).
pub const FL_ERROR: i32 = 1;
/// Status: the plugin caught a panic (message in the buffer).
pub const FL_PANIC: i32 = 2;

/// Size of the message buffer the host passes, bytes (including the NUL).
pub const FL_MSG_LEN: usize = 512;

/// Number of deck sections, S1..S4 (fixed by the rig).
pub const FL_N_SECTIONS: usize = 4;
/// Number of flaps, l1..l4 and t1..t4 (fixed by the rig).
pub const FL_N_FLAPS: usize = 8;
/// Number of lasers, L1..L4 (fixed by the rig).
pub const FL_N_LASERS: usize = 4;

/// What the control board sees at one tick. Units and signs of `docs/conventions.md`;
/// field for field the host's `controllers::BoardInputs`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlBoardInputs {
    /// Time of this tick, s.
    pub t_s: f64,
    /// Lasers L1..L4, mm, positive down.
    pub lasers_mm: [f64; FL_N_LASERS],
    /// Heave from the lasers, m, positive down.
    pub h_m: f64,
    /// Pitch from the lasers, rad, positive nose-up.
    pub alpha_rad: f64,
    /// Roll from the lasers, rad, positive when side B goes down.
    pub beta_rad: f64,
    /// Local heave of S1..S4, m, positive down.
    pub local_heave_m: [f64; FL_N_SECTIONS],
    /// Encoder flap angles, rad, order l1..l4, t1..t4.
    pub flap_angle_rad: [f64; FL_N_FLAPS],
    /// Motor currents, A, same order.
    pub motor_current_a: [f64; FL_N_FLAPS],
    /// Pitot wind speed, m/s.
    pub wind_mps: f64,
}

/// Flap set-points, rad, order l1..l4, t1..t4, positive like pitch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlFlapSetpoints {
    /// The set-points, rad, order l1..l4, t1..t4.
    pub rad: [f64; FL_N_FLAPS],
}

/// One entry of the parameter manifest. Every parameter is an `f64` (integers and switches
/// are whole numbers in a float; the host checks the range, the plugin checks wholeness if it
/// cares). Strings are NUL-terminated UTF-8 with static lifetime.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FlParamSpec {
    /// Name used in scenario files (`params: {"gain_rad_per_m": 6.0}`).
    pub name: *const c_char,
    /// Unit (`rad/m`, `s`, `1`, ...).
    pub unit: *const c_char,
    /// One-line description.
    pub description: *const c_char,
    /// Value when the scenario does not set it, in `unit`.
    pub default_value: f64,
    /// Lower end of the inclusive range, in `unit`; the host refuses a value outside the
    /// range before the run.
    pub min: f64,
    /// Upper end of the inclusive range, in `unit`.
    pub max: f64,
}

/// `create(params, n_params, tick_s, out_instance, msg, msg_len) -> status`. `params` holds
/// one value per manifest entry, in manifest order, already range-checked by the host.
pub type FlCreateFn = unsafe extern "C" fn(
    params: *const f64,
    n_params: u32,
    tick_s: f64,
    out_instance: *mut *mut c_void,
    msg: *mut c_char,
    msg_len: usize,
) -> i32;
/// `step(instance, inputs, out_setpoints, msg, msg_len) -> status`.
pub type FlStepFn = unsafe extern "C" fn(
    instance: *mut c_void,
    inputs: *const FlBoardInputs,
    out: *mut FlFlapSetpoints,
    msg: *mut c_char,
    msg_len: usize,
) -> i32;
/// `reset(instance, msg, msg_len) -> status`: back to the state right after `create`.
pub type FlResetFn =
    unsafe extern "C" fn(instance: *mut c_void, msg: *mut c_char, msg_len: usize) -> i32;
/// `destroy(instance)`: free the instance. Must not fail.
pub type FlDestroyFn = unsafe extern "C" fn(instance: *mut c_void);

/// The descriptor a plugin's entry function returns. The first two fields are fixed for all
/// ABI versions: the host reads them first and refuses a mismatch.
#[repr(C)]
#[derive(Debug)]
pub struct FlPluginDescriptor {
    /// Must equal the host's [`ABI_VERSION`].
    pub abi_version: u32,
    /// `sizeof(FlPluginDescriptor)` as the plugin was compiled.
    pub struct_size: u32,
    /// `sizeof(FlBoardInputs)` as the plugin was compiled.
    pub board_inputs_size: u32,
    /// `sizeof(FlFlapSetpoints)` as the plugin was compiled.
    pub setpoints_size: u32,
    /// Plugin name (static NUL-terminated UTF-8).
    pub name: *const c_char,
    /// Plugin version (static NUL-terminated UTF-8).
    pub version: *const c_char,
    /// One-line description (static NUL-terminated UTF-8).
    pub description: *const c_char,
    /// Number of entries of the parameter manifest at `params`.
    pub n_params: u32,
    /// The parameter manifest: `n_params` entries (may be null if `n_params` is 0).
    pub params: *const FlParamSpec,
    /// Makes an instance ([`FlCreateFn`]).
    pub create: Option<FlCreateFn>,
    /// Advances an instance by one control tick ([`FlStepFn`]).
    pub step: Option<FlStepFn>,
    /// Returns an instance to its state right after `create` ([`FlResetFn`]).
    pub reset: Option<FlResetFn>,
    /// Frees an instance ([`FlDestroyFn`]).
    pub destroy: Option<FlDestroyFn>,
}

// SAFETY: a descriptor only points at immutable static data and functions.
unsafe impl Sync for FlPluginDescriptor {}
unsafe impl Sync for FlParamSpec {}

/// The entry function's type: `const FlPluginDescriptor *flutterlab_plugin_descriptor(void)`.
pub type FlEntryFn = unsafe extern "C" fn() -> *const FlPluginDescriptor;

/// Write `text` into the host's message buffer (truncated at a UTF-8 boundary, always
/// NUL-terminated). Does nothing if `msg` is null or `len` is 0.
///
/// # Safety
/// `msg` must be null or valid for `len` bytes of writes.
pub unsafe fn write_message(msg: *mut c_char, len: usize, text: &str) {
    if msg.is_null() || len == 0 {
        return;
    }
    let mut n = text.len().min(len - 1);
    while !text.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: n < len bytes fit, plus the NUL at index n.
    unsafe {
        std::ptr::copy_nonoverlapping(text.as_ptr(), msg.cast::<u8>(), n);
        *msg.add(n) = 0;
    }
}

/// The text of a caught panic payload.
pub fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// Run `f` for an export: `Ok` gives [`FL_OK`], `Err(text)` gives [`FL_ERROR`] and a panic
/// gives [`FL_PANIC`], the text or panic message written to the buffer. Use it around the
/// body of every `extern "C"` function of a Rust plugin.
///
/// # Safety
/// `msg` must be null or valid for `len` bytes of writes.
pub unsafe fn guard(msg: *mut c_char, len: usize, f: impl FnOnce() -> Result<(), String>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => FL_OK,
        Ok(Err(text)) => {
            // SAFETY: forwarded from the caller.
            unsafe { write_message(msg, len, &text) };
            FL_ERROR
        }
        Err(payload) => {
            let text = format!("panic: {}", panic_text(payload.as_ref()));
            // SAFETY: forwarded from the caller.
            unsafe { write_message(msg, len, &text) };
            FL_PANIC
        }
    }
}

/// A parameter of a Rust plugin's manifest (`&'static CStr` keeps the strings C-compatible).
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// Name used in scenario files (as [`FlParamSpec::name`]).
    pub name: &'static std::ffi::CStr,
    /// Unit (`rad/m`, `s`, `1`, ...).
    pub unit: &'static std::ffi::CStr,
    /// One-line description.
    pub description: &'static std::ffi::CStr,
    /// Value when the scenario does not set it, in `unit`.
    pub default_value: f64,
    /// Lower end of the inclusive range, in `unit`.
    pub min: f64,
    /// Upper end of the inclusive range, in `unit`.
    pub max: f64,
}

impl ParamDef {
    /// The C view of this entry.
    pub const fn to_spec(&self) -> FlParamSpec {
        FlParamSpec {
            name: self.name.as_ptr(),
            unit: self.unit.as_ptr(),
            description: self.description.as_ptr(),
            default_value: self.default_value,
            min: self.min,
            max: self.max,
        }
    }
}

/// The C view of a manifest: `N` entries of `defs` (`N == defs.len()`), for a `static` table.
pub const fn spec_table<const N: usize>(defs: &[ParamDef]) -> [FlParamSpec; N] {
    assert!(
        defs.len() == N,
        "spec_table: N must be the number of ParamDefs"
    );
    let mut out = [FlParamSpec {
        name: std::ptr::null(),
        unit: std::ptr::null(),
        description: std::ptr::null(),
        default_value: 0.0,
        min: 0.0,
        max: 0.0,
    }; N];
    let mut i = 0;
    while i < N {
        out[i] = defs[i].to_spec();
        i += 1;
    }
    out
}

/// Defines the static `FlParamSpec` table of a manifest (`&[ParamDef]`) and a `const` with
/// its length, as every export macro of the flutterlab plugin ABIs needs it:
///
/// ```ignore
/// param_spec_table!(static TABLE: [_; N_PARAMS] = &PARAMS);
/// ```
#[macro_export]
macro_rules! param_spec_table {
    (static $table:ident : [_; $n:ident] = $params:expr) => {
        const $n: usize = ($params as &[$crate::ParamDef]).len();
        static $table: [$crate::FlParamSpec; $n] =
            $crate::spec_table::<$n>($params as &[$crate::ParamDef]);
    };
}

/// A controller written in Rust. One value of the implementing type is one instance.
/// Errors are `String`s (`Err(format!(..))`): the message crosses the C ABI as text.
pub trait Plugin: Sized + Send + 'static {
    /// Build an instance; `params` has one value per manifest entry, in manifest order,
    /// range-checked by the host. `tick_s` is the control period, s.
    fn create(params: &[f64], tick_s: f64) -> Result<Self, String>;
    /// Set-points for this tick.
    fn step(&mut self, inp: &FlBoardInputs) -> Result<FlFlapSetpoints, String>;
    /// Back to the state right after `create`.
    fn reset(&mut self);
}

/// Generic bodies of the exports, used by [`export_plugin!`].
pub mod exports {
    use super::*;

    /// # Safety
    /// Called by the host per the ABI.
    pub unsafe fn create<P: Plugin>(
        params: *const f64,
        n_params: u32,
        expected: usize,
        tick_s: f64,
        out: *mut *mut c_void,
        msg: *mut c_char,
        len: usize,
    ) -> i32 {
        // SAFETY: the host passes valid pointers per the ABI.
        unsafe {
            guard(msg, len, || {
                if out.is_null() {
                    return Err("create: null instance pointer".into());
                }
                if n_params as usize != expected || (expected > 0 && params.is_null()) {
                    return Err(format!(
                        "create: expected {expected} parameters, got {n_params}"
                    ));
                }
                let p: &[f64] = if expected == 0 {
                    &[]
                } else {
                    std::slice::from_raw_parts(params, expected)
                };
                let inst = P::create(p, tick_s)?;
                *out = Box::into_raw(Box::new(inst)).cast::<c_void>();
                Ok(())
            })
        }
    }

    /// # Safety
    /// Called by the host per the ABI with an instance from `create`.
    pub unsafe fn step<P: Plugin>(
        inst: *mut c_void,
        inp: *const FlBoardInputs,
        out: *mut FlFlapSetpoints,
        msg: *mut c_char,
        len: usize,
    ) -> i32 {
        // SAFETY: the host passes valid pointers per the ABI.
        unsafe {
            guard(msg, len, || {
                if inst.is_null() || inp.is_null() || out.is_null() {
                    return Err("step: null pointer".into());
                }
                let p = &mut *inst.cast::<P>();
                *out = p.step(&*inp)?;
                Ok(())
            })
        }
    }

    /// # Safety
    /// Called by the host per the ABI with an instance from `create`.
    pub unsafe fn reset<P: Plugin>(inst: *mut c_void, msg: *mut c_char, len: usize) -> i32 {
        // SAFETY: the host passes valid pointers per the ABI.
        unsafe {
            guard(msg, len, || {
                if inst.is_null() {
                    return Err("reset: null instance".into());
                }
                (*inst.cast::<P>()).reset();
                Ok(())
            })
        }
    }

    /// # Safety
    /// Called by the host once per instance from `create`.
    pub unsafe fn destroy<P: Plugin>(inst: *mut c_void) {
        if inst.is_null() {
            return;
        }
        // A panic in Drop is caught and dropped: destroy cannot report.
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: the instance came from Box::into_raw in create.
            drop(unsafe { Box::from_raw(inst.cast::<P>()) });
        }));
    }
}

/// Export a [`Plugin`] type with its manifest:
///
/// ```ignore
/// flutterlab_plugin_abi::export_plugin! {
///     plugin: MyLaw,
///     name: c"my-law",
///     version: c"0.1.0",
///     description: c"what it does",
///     params: &[ParamDef { name: c"gain", unit: c"rad/m", description: c"..",
///                          default_value: 6.0, min: 0.0, max: 100.0 }],
/// }
/// ```
///
/// It defines `flutterlab_plugin_descriptor` and the four exports, each catching panics.
#[macro_export]
macro_rules! export_plugin {
    (
        plugin: $ty:ty,
        name: $name:expr,
        version: $version:expr,
        description: $desc:expr,
        params: $params:expr $(,)?
    ) => {
        $crate::param_spec_table!(static __FL_PARAMS: [_; __FL_N_PARAMS] = $params);

        unsafe extern "C" fn __fl_create(
            params: *const f64,
            n_params: u32,
            tick_s: f64,
            out: *mut *mut ::std::ffi::c_void,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe {
                $crate::exports::create::<$ty>(
                    params,
                    n_params,
                    __FL_N_PARAMS,
                    tick_s,
                    out,
                    msg,
                    len,
                )
            }
        }
        unsafe extern "C" fn __fl_step(
            inst: *mut ::std::ffi::c_void,
            inp: *const $crate::FlBoardInputs,
            out: *mut $crate::FlFlapSetpoints,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe { $crate::exports::step::<$ty>(inst, inp, out, msg, len) }
        }
        unsafe extern "C" fn __fl_reset(
            inst: *mut ::std::ffi::c_void,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe { $crate::exports::reset::<$ty>(inst, msg, len) }
        }
        unsafe extern "C" fn __fl_destroy(inst: *mut ::std::ffi::c_void) {
            unsafe { $crate::exports::destroy::<$ty>(inst) }
        }

        static __FL_DESCRIPTOR: $crate::FlPluginDescriptor = $crate::FlPluginDescriptor {
            abi_version: $crate::ABI_VERSION,
            struct_size: ::std::mem::size_of::<$crate::FlPluginDescriptor>() as u32,
            board_inputs_size: ::std::mem::size_of::<$crate::FlBoardInputs>() as u32,
            setpoints_size: ::std::mem::size_of::<$crate::FlFlapSetpoints>() as u32,
            name: ($name as &'static ::std::ffi::CStr).as_ptr(),
            version: ($version as &'static ::std::ffi::CStr).as_ptr(),
            description: ($desc as &'static ::std::ffi::CStr).as_ptr(),
            n_params: __FL_N_PARAMS as u32,
            params: __FL_PARAMS.as_ptr(),
            create: Some(__fl_create),
            step: Some(__fl_step),
            reset: Some(__fl_reset),
            destroy: Some(__fl_destroy),
        };

        /// The plugin's entry point (see `flutterlab_plugin_abi`).
        #[unsafe(no_mangle)]
        pub extern "C" fn flutterlab_plugin_descriptor() -> *const $crate::FlPluginDescriptor {
            &__FL_DESCRIPTOR
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_is_truncated_on_a_char_boundary_and_nul_terminated() {
        let mut buf = [0x55 as c_char; 6];
        // "aéé": 'a' + 2×2 bytes; 5 bytes fit, the second é would need bytes 3..5 → kept.
        unsafe { write_message(buf.as_mut_ptr(), 6, "aééé") };
        let bytes: Vec<u8> = buf.iter().map(|c| *c as u8).collect();
        assert_eq!(&bytes[..6], "aéé\0".as_bytes());
        let mut small = [0x55 as c_char; 3];
        unsafe { write_message(small.as_mut_ptr(), 3, "aé") };
        assert_eq!(small[1], 0, "é does not fit in 1 byte: cut before it");
    }

    #[test]
    fn guard_maps_ok_error_and_panic() {
        let mut buf = [0 as c_char; FL_MSG_LEN];
        let read = |b: &[c_char]| unsafe {
            std::ffi::CStr::from_ptr(b.as_ptr())
                .to_string_lossy()
                .into_owned()
        };
        assert_eq!(
            unsafe { guard(buf.as_mut_ptr(), buf.len(), || Ok(())) },
            FL_OK
        );
        assert_eq!(
            unsafe { guard(buf.as_mut_ptr(), buf.len(), || Err("bad".into())) },
            FL_ERROR
        );
        assert_eq!(read(&buf), "bad");
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let st = unsafe { guard(buf.as_mut_ptr(), buf.len(), || panic!("boom {}", 7)) };
        std::panic::set_hook(prev);
        assert_eq!(st, FL_PANIC);
        assert_eq!(read(&buf), "panic: boom 7");
    }

    #[test]
    fn layout_is_the_documented_one() {
        // 1 + 4 + 3 + 4 + 8 + 8 + 1 doubles.
        assert_eq!(std::mem::size_of::<FlBoardInputs>(), 29 * 8);
        assert_eq!(std::mem::size_of::<FlFlapSetpoints>(), 8 * 8);
        assert_eq!(std::mem::offset_of!(FlBoardInputs, wind_mps), 28 * 8);
        assert_eq!(std::mem::offset_of!(FlPluginDescriptor, struct_size), 4);
        #[cfg(target_pointer_width = "64")]
        assert_eq!(
            std::mem::size_of::<FlPluginDescriptor>(),
            16 + 3 * 8 + 8 + 8 + 4 * 8
        );
    }
}
