//! Template of a flutterlab controller plugin: copy this folder, rename the package in
//! `Cargo.toml` (and point the `flutterlab-plugin-abi` path at `plugins/abi` of your
//! flutterlab checkout, or copy that crate next to yours), then edit the law below.
//!
//! This template is a working, minimal law: every flap follows the deck pitch,
//! α_flap = gain · α, with the trailing flaps of opposite sign if `trailing_sign` is −1,
//! clamped to ±30° (the rig's software limit; the host stops the run on any set-point
//! beyond the scenario's `setpoint_limit_deg`).
//!
//! Rules (docs/plugins.md): keep all state in the instance struct (no `static mut`, no
//! globals: the host runs several instances at once); never let a panic escape (the
//! `export_plugin!` macro catches them); return `Err(text)` for a failure you detect.
//!
//! Build: `cargo build -p flutterlab-plugin-template` → `target/debug/libflutterlab_plugin_template.so`.
//! Check: `flutterlab plugin check target/debug/libflutterlab_plugin_template.so`.

#![warn(missing_docs)]

use flutterlab_plugin_abi::{
    FL_N_FLAPS, FL_N_SECTIONS, FlBoardInputs, FlFlapSetpoints, ParamDef, Plugin, export_plugin,
};

/// The manifest: name, unit, description, default, inclusive range. The host passes the
/// values to `create` in this order.
pub const PARAMS: [ParamDef; 2] = [
    ParamDef {
        name: c"gain_rad_per_rad",
        unit: c"rad/rad",
        description: c"flap angle per rad of deck pitch",
        default_value: 1.0,
        min: -10.0,
        max: 10.0,
    },
    ParamDef {
        name: c"trailing_sign",
        unit: c"1",
        description: c"+1: trailing flaps like the leading ones, -1: opposite",
        default_value: 1.0,
        min: -1.0,
        max: 1.0,
    },
];

/// One instance: its parameters (and any state your law needs).
pub struct Template {
    gain: f64,
    trailing_sign: f64,
}

const LIMIT_RAD: f64 = 30.0 * std::f64::consts::PI / 180.0;

impl Plugin for Template {
    fn create(p: &[f64], _tick_s: f64) -> Result<Self, String> {
        if p[1] != 1.0 && p[1] != -1.0 {
            return Err(format!("trailing_sign must be +1 or -1, found {}", p[1]));
        }
        Ok(Self {
            gain: p[0],
            trailing_sign: p[1],
        })
    }

    fn step(&mut self, inp: &FlBoardInputs) -> Result<FlFlapSetpoints, String> {
        let mut out = FlFlapSetpoints::default();
        for (i, v) in out.rad.iter_mut().enumerate().take(FL_N_FLAPS) {
            let sign = if i < FL_N_SECTIONS {
                1.0
            } else {
                self.trailing_sign
            };
            *v = (sign * self.gain * inp.alpha_rad).clamp(-LIMIT_RAD, LIMIT_RAD);
        }
        Ok(out)
    }

    fn reset(&mut self) {}
}

export_plugin! {
    plugin: Template,
    name: c"template",
    version: c"0.1.0",
    description: c"template: flaps proportional to deck pitch",
    params: &PARAMS,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_to_pitch_with_trailing_sign() {
        let mut c = Template::create(&[2.0, -1.0], 0.005).unwrap();
        let inp = FlBoardInputs {
            alpha_rad: 0.01,
            ..Default::default()
        };
        let o = c.step(&inp).unwrap();
        assert_eq!(o.rad[0], 0.02);
        assert_eq!(o.rad[7], -0.02);
        assert!(Template::create(&[2.0, 0.5], 0.005).is_err());
    }
}
