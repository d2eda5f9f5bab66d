//! The C ABI of flutterlab **effect plugins**: a user model term evaluated inside the deck's
//! right-hand side, as generalized forces and flap-effectiveness factors that depend on the
//! state (`docs/effects.md`). It lives beside the controller ABI (`flutterlab-plugin-abi`)
//! and reuses its parameter manifest ([`FlParamSpec`], [`ParamDef`]), its status codes and
//! its panic/message guard ([`guard`]).
//!
//! A plugin is a shared library exporting
//! `const FlEffectDescriptor *flutterlab_effect_descriptor_v1(void)` (the ABI version is in
//! the symbol's name, and again in the descriptor's first field, followed by its size).
//! The host checks version and struct sizes before anything else, then calls
//! * `create(params, n_params, geometry, &instance, msg, msg_len)` once per model,
//! * `generalized_forces(instance, state, flaps, wind, out[3], msg, msg_len)` and
//!   `flap_effectiveness(instance, state, flaps, wind, out[8], msg, msg_len)` at every
//!   evaluation of the right-hand side (several per time step, at trial states: both must be
//!   pure functions of their arguments and must not keep state between calls),
//! * `destroy(instance)` when the model is dropped.
//!
//! Units and signs are those of `docs/conventions.md`: forces (heave N positive down, pitch
//! N m nose-up, roll N m side B down); effectiveness factors multiply each flap's angle, rate
//! and acceleration as the aerodynamics see them (1 = unchanged), order l1..l4, t1..t4.

#![warn(missing_docs)]
#![expect(
    unsafe_code,
    reason = "the effect plugins' C ABI: raw pointers and C exports across the plugin boundary"
)]

use std::ffi::{c_char, c_void};

pub use flutterlab_plugin_abi::{
    FL_ERROR, FL_MSG_LEN, FL_N_FLAPS, FL_N_SECTIONS, FL_OK, FL_PANIC, FlParamSpec, ParamDef, guard,
    panic_text, param_spec_table, spec_table, write_message,
};

/// Version of this ABI (also in the entry symbol's name).
pub const EFFECT_ABI_VERSION: u32 = 1;
/// Name of the entry function.
pub const EFFECT_ENTRY_SYMBOL: &str = "flutterlab_effect_descriptor_v1";
/// The same, NUL-terminated (for `dlsym`).
pub const EFFECT_ENTRY_SYMBOL_NUL: &[u8] = b"flutterlab_effect_descriptor_v1\0";

/// The deck's state: positions (h m, α rad, β rad) and velocities.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlEffectState {
    /// h, α, β.
    pub q: [f64; 3],
    /// ḣ, α̇, β̇.
    pub q_dot: [f64; 3],
}

/// Every flap's motion as the deck sees it (l1..l4, t1..t4).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlEffectFlaps {
    /// Angle, rad.
    pub angle_rad: [f64; FL_N_FLAPS],
    /// Rate, rad/s.
    pub rate_rad_s: [f64; FL_N_FLAPS],
    /// Acceleration, rad/s².
    pub accel_rad_s2: [f64; FL_N_FLAPS],
}

/// The wind of every section (S1..S4).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlEffectWind {
    /// Local speed, m/s.
    pub speed_mps: [f64; FL_N_SECTIONS],
    /// Local incidence, rad.
    pub incidence_rad: [f64; FL_N_SECTIONS],
}

/// The deck geometry, given once at `create`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlEffectGeometry {
    /// Spanwise position of each section, m.
    pub section_y_m: [f64; FL_N_SECTIONS],
    /// Span of each section, m.
    pub section_span_m: [f64; FL_N_SECTIONS],
    /// Full deck width B, m.
    pub width_m: f64,
    /// Air density, kg/m³.
    pub air_density_kg_m3: f64,
}

/// `int32_t create(const double *params, uint32_t n_params, const FlEffectGeometry *geometry,
/// void **out, char *msg, size_t msg_len)`.
pub type FlEffectCreateFn = unsafe extern "C" fn(
    params: *const f64,
    n_params: u32,
    geometry: *const FlEffectGeometry,
    out: *mut *mut c_void,
    msg: *mut c_char,
    msg_len: usize,
) -> i32;

/// `int32_t f(const void *instance, const FlEffectState *, const FlEffectFlaps *,
/// const FlEffectWind *, double *out, char *msg, size_t msg_len)`; `out` has 3 entries
/// (generalized forces, pre-set to 0) or 8 (effectiveness, pre-set to 1).
pub type FlEffectEvalFn = unsafe extern "C" fn(
    instance: *const c_void,
    state: *const FlEffectState,
    flaps: *const FlEffectFlaps,
    wind: *const FlEffectWind,
    out: *mut f64,
    msg: *mut c_char,
    msg_len: usize,
) -> i32;

/// `void destroy(void *instance)`.
pub type FlEffectDestroyFn = unsafe extern "C" fn(instance: *mut c_void);

/// What the entry function returns (static data).
#[repr(C)]
#[derive(Debug)]
pub struct FlEffectDescriptor {
    /// [`EFFECT_ABI_VERSION`]; first field of every version.
    pub abi_version: u32,
    /// `sizeof(FlEffectDescriptor)`; second field of every version.
    pub struct_size: u32,
    /// `sizeof(FlEffectState)` as the plugin was compiled, checked by the host.
    pub state_size: u32,
    /// `sizeof(FlEffectFlaps)` as the plugin was compiled, checked by the host.
    pub flaps_size: u32,
    /// `sizeof(FlEffectWind)` as the plugin was compiled, checked by the host.
    pub wind_size: u32,
    /// `sizeof(FlEffectGeometry)` as the plugin was compiled, checked by the host.
    pub geometry_size: u32,
    /// Plugin name (NUL-terminated static string).
    pub name: *const c_char,
    /// Plugin version (NUL-terminated static string).
    pub version: *const c_char,
    /// One-line description (NUL-terminated static string).
    pub description: *const c_char,
    /// Number of entries of the parameter manifest at `params`.
    pub n_params: u32,
    /// Parameter manifest (same entries as controller plugins; may be null if `n_params` is 0).
    pub params: *const FlParamSpec,
    /// Makes an instance for one model ([`FlEffectCreateFn`]).
    pub create: Option<FlEffectCreateFn>,
    /// Writes the generalized forces (heave N, pitch N m, roll N m) at a state
    /// ([`FlEffectEvalFn`], 3 outputs).
    pub generalized_forces: Option<FlEffectEvalFn>,
    /// Writes the eight flaps' effectiveness factors, 1 = unchanged, order l1..l4, t1..t4
    /// ([`FlEffectEvalFn`], 8 outputs).
    pub flap_effectiveness: Option<FlEffectEvalFn>,
    /// Frees an instance ([`FlEffectDestroyFn`]).
    pub destroy: Option<FlEffectDestroyFn>,
}

// SAFETY: a descriptor only points at immutable static data and functions.
unsafe impl Sync for FlEffectDescriptor {}

/// The entry function's type.
pub type FlEffectEntryFn = unsafe extern "C" fn() -> *const FlEffectDescriptor;

/// An effect written in Rust; one value is one instance (read-only after `create`).
/// Errors are `String`s (`Err(format!(..))`): the message crosses the C ABI as text.
pub trait EffectPlugin: Sized + Send + Sync + 'static {
    /// Build an instance; `params` has one value per manifest entry, range-checked by the host.
    fn create(params: &[f64], geometry: &FlEffectGeometry) -> Result<Self, String>;
    /// Generalized forces (heave N, pitch N m, roll N m); default none.
    fn generalized_forces(
        &self,
        _s: &FlEffectState,
        _f: &FlEffectFlaps,
        _w: &FlEffectWind,
    ) -> Result<[f64; 3], String> {
        Ok([0.0; 3])
    }
    /// Effectiveness of each flap (l1..l4, t1..t4); default all 1.
    fn flap_effectiveness(
        &self,
        _s: &FlEffectState,
        _f: &FlEffectFlaps,
        _w: &FlEffectWind,
    ) -> Result<[f64; FL_N_FLAPS], String> {
        Ok([1.0; FL_N_FLAPS])
    }
}

/// Generic bodies of the exports, used by [`export_effect!`].
pub mod exports {
    use super::*;

    /// The Rust method an evaluation export forwards to.
    pub type EvalBody<P, const N: usize> =
        fn(&P, &FlEffectState, &FlEffectFlaps, &FlEffectWind) -> Result<[f64; N], String>;

    /// # Safety
    /// Called by the host per the ABI.
    pub unsafe fn create<P: EffectPlugin>(
        params: *const f64,
        n_params: u32,
        expected: usize,
        geometry: *const FlEffectGeometry,
        out: *mut *mut c_void,
        msg: *mut c_char,
        len: usize,
    ) -> i32 {
        // SAFETY: the host passes valid pointers per the ABI.
        unsafe {
            guard(msg, len, || {
                if out.is_null() || geometry.is_null() {
                    return Err("create: null pointer".into());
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
                let inst = P::create(p, &*geometry)?;
                *out = Box::into_raw(Box::new(inst)).cast::<c_void>();
                Ok(())
            })
        }
    }

    /// # Safety
    /// Called by the host per the ABI; `out` has `N` entries.
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn eval<P: EffectPlugin, const N: usize>(
        inst: *const c_void,
        s: *const FlEffectState,
        f: *const FlEffectFlaps,
        w: *const FlEffectWind,
        out: *mut f64,
        msg: *mut c_char,
        len: usize,
        body: EvalBody<P, N>,
    ) -> i32 {
        // SAFETY: the host passes valid pointers per the ABI.
        unsafe {
            guard(msg, len, || {
                if inst.is_null() || s.is_null() || f.is_null() || w.is_null() || out.is_null() {
                    return Err("evaluate: null pointer".into());
                }
                let v = body(&*inst.cast::<P>(), &*s, &*f, &*w)?;
                std::ptr::copy_nonoverlapping(v.as_ptr(), out, N);
                Ok(())
            })
        }
    }

    /// # Safety
    /// Called by the host once per instance from `create`.
    pub unsafe fn destroy<P: EffectPlugin>(inst: *mut c_void) {
        if inst.is_null() {
            return;
        }
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            // SAFETY: the instance came from Box::into_raw in create.
            drop(unsafe { Box::from_raw(inst.cast::<P>()) });
        }));
    }
}

/// Export an [`EffectPlugin`] type with its manifest (like `export_plugin!` of the controller
/// ABI): defines `flutterlab_effect_descriptor_v1` and the exports, each catching panics.
#[macro_export]
macro_rules! export_effect {
    (
        effect: $ty:ty,
        name: $name:expr,
        version: $version:expr,
        description: $desc:expr,
        params: $params:expr $(,)?
    ) => {
        $crate::param_spec_table!(static __FLE_PARAMS: [_; __FLE_N_PARAMS] = $params);

        unsafe extern "C" fn __fle_create(
            params: *const f64,
            n_params: u32,
            geometry: *const $crate::FlEffectGeometry,
            out: *mut *mut ::std::ffi::c_void,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe {
                $crate::exports::create::<$ty>(
                    params,
                    n_params,
                    __FLE_N_PARAMS,
                    geometry,
                    out,
                    msg,
                    len,
                )
            }
        }
        unsafe extern "C" fn __fle_forces(
            inst: *const ::std::ffi::c_void,
            s: *const $crate::FlEffectState,
            f: *const $crate::FlEffectFlaps,
            w: *const $crate::FlEffectWind,
            out: *mut f64,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe {
                $crate::exports::eval::<$ty, 3>(
                    inst,
                    s,
                    f,
                    w,
                    out,
                    msg,
                    len,
                    <$ty as $crate::EffectPlugin>::generalized_forces,
                )
            }
        }
        unsafe extern "C" fn __fle_effectiveness(
            inst: *const ::std::ffi::c_void,
            s: *const $crate::FlEffectState,
            f: *const $crate::FlEffectFlaps,
            w: *const $crate::FlEffectWind,
            out: *mut f64,
            msg: *mut ::std::ffi::c_char,
            len: usize,
        ) -> i32 {
            unsafe {
                $crate::exports::eval::<$ty, { $crate::FL_N_FLAPS }>(
                    inst,
                    s,
                    f,
                    w,
                    out,
                    msg,
                    len,
                    <$ty as $crate::EffectPlugin>::flap_effectiveness,
                )
            }
        }
        unsafe extern "C" fn __fle_destroy(inst: *mut ::std::ffi::c_void) {
            unsafe { $crate::exports::destroy::<$ty>(inst) }
        }

        static __FLE_DESCRIPTOR: $crate::FlEffectDescriptor = $crate::FlEffectDescriptor {
            abi_version: $crate::EFFECT_ABI_VERSION,
            struct_size: ::std::mem::size_of::<$crate::FlEffectDescriptor>() as u32,
            state_size: ::std::mem::size_of::<$crate::FlEffectState>() as u32,
            flaps_size: ::std::mem::size_of::<$crate::FlEffectFlaps>() as u32,
            wind_size: ::std::mem::size_of::<$crate::FlEffectWind>() as u32,
            geometry_size: ::std::mem::size_of::<$crate::FlEffectGeometry>() as u32,
            name: ($name as &'static ::std::ffi::CStr).as_ptr(),
            version: ($version as &'static ::std::ffi::CStr).as_ptr(),
            description: ($desc as &'static ::std::ffi::CStr).as_ptr(),
            n_params: __FLE_N_PARAMS as u32,
            params: __FLE_PARAMS.as_ptr(),
            create: Some(__fle_create),
            generalized_forces: Some(__fle_forces),
            flap_effectiveness: Some(__fle_effectiveness),
            destroy: Some(__fle_destroy),
        };

        /// The effect plugin's entry point (see `flutterlab_effect_abi`).
        #[unsafe(no_mangle)]
        pub extern "C" fn flutterlab_effect_descriptor_v1() -> *const $crate::FlEffectDescriptor {
            &__FLE_DESCRIPTOR
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(size_of::<FlEffectState>(), 6 * 8);
        assert_eq!(size_of::<FlEffectFlaps>(), 24 * 8);
        assert_eq!(size_of::<FlEffectWind>(), 8 * 8);
        assert_eq!(size_of::<FlEffectGeometry>(), 10 * 8);
        assert_eq!(std::mem::offset_of!(FlEffectDescriptor, struct_size), 4);
        #[cfg(target_pointer_width = "64")]
        assert_eq!(size_of::<FlEffectDescriptor>(), 24 + 3 * 8 + 8 + 8 + 4 * 8);
    }
}
