//! The decentralized amplitude-gain / phase-shift law of Eq 13.2 as a run-time plugin:
//! each section's flaps follow that section's local heave,
//! α_{x,j}(t_k) = A_{x,j} · h_j(t_k − n_x · tick), clamped to ±`limit_deg`, with the delay
//! τ_x realized as n_x = round(τ_x / tick) ticks (the input is taken as 0 before the first
//! tick). The same arithmetic, in the same order, as the built-in
//! `AmplitudePhase { input: LocalHeave, .. }`, so that a run gives the same recording.
//!
//! Parameters (see the manifest below): per edge a gain (rad of flap per m of local heave)
//! and a delay (s); per section an on/off switch (the seed's `A6000` notation with one gain
//! for both edges maps to `enable_s1..4`); the clamp.

#![warn(missing_docs)]

use flutterlab_plugin_abi::{
    FL_N_FLAPS, FL_N_SECTIONS, FlBoardInputs, FlFlapSetpoints, ParamDef, Plugin, export_plugin,
};

/// The longest delay, s (as the built-ins' `MAX_DELAY_S`).
pub const MAX_DELAY_S: f64 = 10.0;

/// A delay of n ticks (x_{k−n}, 0 before n samples).
// Own copy of `controllers::DelayLine`: an example plugin is built against the C ABI crate only.
#[derive(Clone, Debug)]
struct Delay {
    buf: Vec<f64>,
    head: usize,
}

impl Delay {
    fn new(n: usize) -> Self {
        Self {
            buf: vec![0.0; n],
            head: 0,
        }
    }
    fn push(&mut self, x: f64) -> f64 {
        if self.buf.is_empty() {
            return x;
        }
        let out = std::mem::replace(&mut self.buf[self.head], x);
        self.head = (self.head + 1) % self.buf.len();
        out
    }
    fn clear(&mut self) {
        self.buf.fill(0.0);
        self.head = 0;
    }
}

/// One instance of the law.
#[derive(Clone, Debug)]
pub struct Decentralized {
    /// Per flap (l1..l4, t1..t4): gain and delay line, `None` if held at 0.
    flaps: Vec<Option<(f64, Delay)>>,
    limit_rad: f64,
}

/// Manifest order.
pub const PARAMS: [ParamDef; 9] = [
    ParamDef {
        name: c"gain_leading_rad_per_m",
        unit: c"rad/m",
        description: c"amplitude gain A_l of the leading flaps on the local heave",
        default_value: 6.0,
        min: -1000.0,
        max: 1000.0,
    },
    ParamDef {
        name: c"delay_leading_s",
        unit: c"s",
        description: c"delay tau_l of the leading flaps (Table 14.3: 0.030)",
        default_value: 0.030,
        min: 0.0,
        max: MAX_DELAY_S,
    },
    ParamDef {
        name: c"gain_trailing_rad_per_m",
        unit: c"rad/m",
        description: c"amplitude gain A_t of the trailing flaps on the local heave",
        default_value: 6.0,
        min: -1000.0,
        max: 1000.0,
    },
    ParamDef {
        name: c"delay_trailing_s",
        unit: c"s",
        description: c"delay tau_t of the trailing flaps (Table 14.3: 0.295)",
        default_value: 0.295,
        min: 0.0,
        max: MAX_DELAY_S,
    },
    ParamDef {
        name: c"enable_s1",
        unit: c"1",
        description: c"1: section S1 controlled, 0: its flaps held at 0",
        default_value: 1.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"enable_s2",
        unit: c"1",
        description: c"1: section S2 controlled, 0: held at 0",
        default_value: 1.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"enable_s3",
        unit: c"1",
        description: c"1: section S3 controlled, 0: held at 0",
        default_value: 1.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"enable_s4",
        unit: c"1",
        description: c"1: section S4 controlled, 0: held at 0",
        default_value: 1.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"limit_deg",
        unit: c"deg",
        description: c"set-points are clamped to +-limit_deg (the rig's software limit is 30)",
        default_value: 30.0,
        min: 1e-9,
        max: 45.0,
    },
];

fn ticks(delay_s: f64, tick_s: f64) -> Result<usize, String> {
    if !(tick_s.is_finite() && tick_s > 0.0) {
        return Err(format!("tick must be positive, found {tick_s} s"));
    }
    if !(delay_s.is_finite() && (0.0..=MAX_DELAY_S).contains(&delay_s)) {
        return Err(format!("delay {delay_s} s outside [0, {MAX_DELAY_S}] s"));
    }
    Ok((delay_s / tick_s).round() as usize)
}

impl Plugin for Decentralized {
    fn create(p: &[f64], tick_s: f64) -> Result<Self, String> {
        let (gl, dl, gt, dt) = (p[0], p[1], p[2], p[3]);
        let enable = [p[4], p[5], p[6], p[7]];
        if let Some(e) = enable.iter().find(|e| **e != 0.0 && **e != 1.0) {
            return Err(format!("enable_s* must be 0 or 1, found {e}"));
        }
        let nl = ticks(dl, tick_s)?;
        let nt = ticks(dt, tick_s)?;
        let flaps = (0..FL_N_FLAPS)
            .map(|i| {
                let j = i % FL_N_SECTIONS;
                let (g, n) = if i < FL_N_SECTIONS {
                    (gl, nl)
                } else {
                    (gt, nt)
                };
                (enable[j] == 1.0).then(|| (g, Delay::new(n)))
            })
            .collect();
        Ok(Self {
            flaps,
            limit_rad: p[8].to_radians(),
        })
    }

    fn step(&mut self, inp: &FlBoardInputs) -> Result<FlFlapSetpoints, String> {
        let mut out = FlFlapSetpoints::default();
        for (i, slot) in self.flaps.iter_mut().enumerate() {
            let Some((g, d)) = slot else { continue };
            let x = inp.local_heave_m[i % FL_N_SECTIONS];
            out.rad[i] = *g * d.push(x);
        }
        for v in &mut out.rad {
            *v = v.clamp(-self.limit_rad, self.limit_rad);
        }
        Ok(out)
    }

    fn reset(&mut self) {
        for (_, d) in self.flaps.iter_mut().flatten() {
            d.clear();
        }
    }
}

export_plugin! {
    plugin: Decentralized,
    name: c"decentralized",
    version: c"0.1.0",
    description: c"Eq 13.2: each section's flaps follow its local heave, A * h_j(t - tau) per edge",
    params: &PARAMS,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> Vec<f64> {
        PARAMS.iter().map(|p| p.default_value).collect()
    }

    #[test]
    fn delays_of_table_14_3_are_6_and_59_ticks_and_each_section_uses_its_own_heave() {
        let mut c = Decentralized::create(&defaults(), 0.005).unwrap();
        let heave = |k: usize, j: usize| 1e-5 * (k as f64 + 1.0) * (j as f64 + 1.0);
        let mut outs = Vec::new();
        for k in 0..80 {
            let inp = FlBoardInputs {
                local_heave_m: std::array::from_fn(|j| heave(k, j)),
                ..Default::default()
            };
            outs.push(c.step(&inp).unwrap());
        }
        for j in 0..4 {
            assert_eq!(outs[5].rad[j], 0.0);
            assert_eq!(outs[6].rad[j], 6.0 * heave(0, j));
            assert_eq!(outs[70].rad[j], 6.0 * heave(64, j));
            assert_eq!(outs[58].rad[4 + j], 0.0);
            assert_eq!(outs[59].rad[4 + j], 6.0 * heave(0, j));
        }
        c.reset();
        let o = c.step(&FlBoardInputs::default()).unwrap();
        assert_eq!(o, FlFlapSetpoints::default());
    }

    #[test]
    fn clamp_and_section_switches() {
        let mut p = defaults();
        p[1] = 0.0;
        p[3] = 0.0;
        p[5] = 0.0; // S2 off
        let mut c = Decentralized::create(&p, 0.005).unwrap();
        let inp = FlBoardInputs {
            local_heave_m: [0.5, 0.5, 0.01, -0.5],
            ..Default::default()
        };
        let o = c.step(&inp).unwrap();
        let lim = 30f64.to_radians();
        assert_eq!(o.rad, [lim, 0.0, 0.06, -lim, lim, 0.0, 0.06, -lim]);
        p[4] = 0.5;
        assert!(Decentralized::create(&p, 0.005).is_err());
    }
}
