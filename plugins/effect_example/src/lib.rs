//! Example flutterlab effect plugin (`docs/effects.md`): a drag wire as a user would add it
//! without the built-in `DragWireStiffness` — a heave force −k h (k N/m) — and, optionally,
//! a loss of aerodynamic effectiveness of the leading flaps (factor 1 − loss).
//!
//! With `loss = 0` it reproduces the built-in `DragWireStiffness(k_n_per_m: k)` (tested in
//! `tests/it_effects.rs`).
//!
//! Build: `cargo build -p flutterlab-effect-example` →
//! `target/debug/libflutterlab_effect_example.so`; use it in a scenario as
//! `effects: [Plugin(library: "target/debug/libflutterlab_effect_example.so", params: [300.0, 0.0])]`.

#![warn(missing_docs)]

use flutterlab_effect_abi::{
    EffectPlugin, FL_N_FLAPS, FL_N_SECTIONS, FlEffectFlaps, FlEffectGeometry, FlEffectState,
    FlEffectWind, ParamDef, export_effect,
};

/// The manifest: the host passes the values to `create` in this order.
pub const PARAMS: [ParamDef; 2] = [
    ParamDef {
        name: c"k_n_per_m",
        unit: c"N/m",
        description: c"drag-wire vertical stiffness acting on heave",
        default_value: 0.0,
        min: 0.0,
        max: 1.0e5,
    },
    ParamDef {
        name: c"leading_loss",
        unit: c"1",
        description: c"fraction of aerodynamic effectiveness the leading flaps lose",
        default_value: 0.0,
        min: 0.0,
        max: 1.0,
    },
];

/// One instance: its parameters.
pub struct DragWire {
    k_n_per_m: f64,
    leading_loss: f64,
}

impl EffectPlugin for DragWire {
    fn create(p: &[f64], _g: &FlEffectGeometry) -> Result<Self, String> {
        Ok(Self {
            k_n_per_m: p[0],
            leading_loss: p[1],
        })
    }

    fn generalized_forces(
        &self,
        s: &FlEffectState,
        _f: &FlEffectFlaps,
        _w: &FlEffectWind,
    ) -> Result<[f64; 3], String> {
        Ok([-self.k_n_per_m * s.q[0], 0.0, 0.0])
    }

    fn flap_effectiveness(
        &self,
        _s: &FlEffectState,
        _f: &FlEffectFlaps,
        _w: &FlEffectWind,
    ) -> Result<[f64; FL_N_FLAPS], String> {
        let mut out = [1.0; FL_N_FLAPS];
        for v in out.iter_mut().take(FL_N_SECTIONS) {
            *v = 1.0 - self.leading_loss;
        }
        Ok(out)
    }
}

export_effect! {
    effect: DragWire,
    name: c"drag-wire-example",
    version: c"0.1.0",
    description: c"drag-wire heave stiffness k and a leading-flap effectiveness loss",
    params: &PARAMS,
}
