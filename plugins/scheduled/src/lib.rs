//! A wind-speed-scheduled amplitude-gain / phase-shift law on the deck pitch, a law the
//! built-ins lack. The seed's ch. 10 and 14 tune the gain A of Eq 10.1 for one wind speed;
//! here A follows the wind:
//!
//! * the pitot reading is low-pass filtered (first order, time constant `wind_filter_s`,
//!   backward Euler: U_f[k] = U_f[k−1] + dt/(T+dt) · (U[k] − U_f[k−1]), U_f[−1] = U[0]) so
//!   that turbulence does not modulate the gain;
//! * A(U_f) is linear between (`u_low_mps`, `gain_low_rad_per_rad`) and
//!   (`u_high_mps`, `gain_high_rad_per_rad`) and constant outside;
//! * each edge: α_x(t_k) = A(U_f[k]) · α(t_k − n_x · tick), n_x = round(τ_x / tick), with
//!   `leading_on` / `trailing_on` switches, clamped to ±`limit_deg`.

#![warn(missing_docs)]

use flutterlab_plugin_abi::{
    FL_N_FLAPS, FL_N_SECTIONS, FlBoardInputs, FlFlapSetpoints, ParamDef, Plugin, export_plugin,
};

const MAX_DELAY_S: f64 = 10.0;

/// The manifest: the host passes the values to `create` in this order.
pub const PARAMS: [ParamDef; 10] = [
    ParamDef {
        name: c"gain_low_rad_per_rad",
        unit: c"rad/rad",
        description: c"gain A at and below u_low_mps",
        default_value: 0.0,
        min: -20.0,
        max: 20.0,
    },
    ParamDef {
        name: c"gain_high_rad_per_rad",
        unit: c"rad/rad",
        description: c"gain A at and above u_high_mps",
        default_value: 2.0,
        min: -20.0,
        max: 20.0,
    },
    ParamDef {
        name: c"u_low_mps",
        unit: c"m/s",
        description: c"wind speed of gain_low",
        default_value: 6.0,
        min: 0.0,
        max: 100.0,
    },
    ParamDef {
        name: c"u_high_mps",
        unit: c"m/s",
        description: c"wind speed of gain_high (must exceed u_low_mps)",
        default_value: 12.0,
        min: 0.0,
        max: 100.0,
    },
    ParamDef {
        name: c"wind_filter_s",
        unit: c"s",
        description: c"time constant of the pitot low-pass (0: unfiltered)",
        default_value: 1.0,
        min: 0.0,
        max: 100.0,
    },
    ParamDef {
        name: c"delay_leading_s",
        unit: c"s",
        description: c"delay of the leading flaps",
        default_value: 0.0,
        min: 0.0,
        max: MAX_DELAY_S,
    },
    ParamDef {
        name: c"delay_trailing_s",
        unit: c"s",
        description: c"delay of the trailing flaps",
        default_value: 0.0,
        min: 0.0,
        max: MAX_DELAY_S,
    },
    ParamDef {
        name: c"leading_on",
        unit: c"1",
        description: c"1: leading flaps follow the law, 0: held at 0",
        default_value: 0.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"trailing_on",
        unit: c"1",
        description: c"1: trailing flaps follow the law, 0: held at 0",
        default_value: 1.0,
        min: 0.0,
        max: 1.0,
    },
    ParamDef {
        name: c"limit_deg",
        unit: c"deg",
        description: c"clamp of the set-points",
        default_value: 30.0,
        min: 1e-9,
        max: 45.0,
    },
];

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

/// One instance.
#[derive(Clone, Debug)]
pub struct Scheduled {
    gain_low: f64,
    gain_high: f64,
    u_low: f64,
    u_high: f64,
    /// dt / (T + dt).
    filter_k: f64,
    wind_f: Option<f64>,
    leading: Option<Delay>,
    trailing: Option<Delay>,
    limit_rad: f64,
}

impl Scheduled {
    /// The scheduled gain at a (filtered) wind speed.
    pub fn gain_at(&self, u_mps: f64) -> f64 {
        let s = ((u_mps - self.u_low) / (self.u_high - self.u_low)).clamp(0.0, 1.0);
        self.gain_low + s * (self.gain_high - self.gain_low)
    }
    /// The filtered wind speed after the last step, m/s.
    pub fn filtered_wind_mps(&self) -> Option<f64> {
        self.wind_f
    }
}

fn switch(v: f64, name: &str) -> Result<bool, String> {
    match v {
        0.0 => Ok(false),
        1.0 => Ok(true),
        _ => Err(format!("{name} must be 0 or 1, found {v}")),
    }
}

impl Plugin for Scheduled {
    fn create(p: &[f64], tick_s: f64) -> Result<Self, String> {
        if !(tick_s.is_finite() && tick_s > 0.0) {
            return Err(format!("tick must be positive, found {tick_s} s"));
        }
        if p[3] <= p[2] {
            return Err(format!(
                "u_high_mps ({}) must exceed u_low_mps ({})",
                p[3], p[2]
            ));
        }
        let ticks = |d: f64| (d / tick_s).round() as usize;
        let leading = switch(p[7], "leading_on")?.then(|| Delay::new(ticks(p[5])));
        let trailing = switch(p[8], "trailing_on")?.then(|| Delay::new(ticks(p[6])));
        Ok(Self {
            gain_low: p[0],
            gain_high: p[1],
            u_low: p[2],
            u_high: p[3],
            filter_k: tick_s / (p[4] + tick_s),
            wind_f: None,
            leading,
            trailing,
            limit_rad: p[9].to_radians(),
        })
    }

    fn step(&mut self, inp: &FlBoardInputs) -> Result<FlFlapSetpoints, String> {
        let prev = self.wind_f.unwrap_or(inp.wind_mps);
        let u = prev + self.filter_k * (inp.wind_mps - prev);
        self.wind_f = Some(u);
        let a = self.gain_at(u);
        let mut out = FlFlapSetpoints::default();
        for (range, d) in [
            (0..FL_N_SECTIONS, &mut self.leading),
            (FL_N_SECTIONS..FL_N_FLAPS, &mut self.trailing),
        ] {
            if let Some(d) = d {
                let v = (a * d.push(inp.alpha_rad)).clamp(-self.limit_rad, self.limit_rad);
                out.rad[range].fill(v);
            }
        }
        Ok(out)
    }

    fn reset(&mut self) {
        self.wind_f = None;
        for d in [&mut self.leading, &mut self.trailing]
            .into_iter()
            .flatten()
        {
            d.clear();
        }
    }
}

export_plugin! {
    plugin: Scheduled,
    name: c"scheduled",
    version: c"0.1.0",
    description: c"pitch law with the gain scheduled on the low-passed pitot wind speed",
    params: &PARAMS,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(f: impl FnOnce(&mut Vec<f64>)) -> Vec<f64> {
        let mut p: Vec<f64> = PARAMS.iter().map(|p| p.default_value).collect();
        f(&mut p);
        p
    }

    #[test]
    fn gain_is_linear_between_the_breakpoints_and_flat_outside() {
        let c = Scheduled::create(&params(|_| {}), 0.005).unwrap();
        assert_eq!(c.gain_at(3.0), 0.0);
        assert_eq!(c.gain_at(9.0), 1.0);
        assert!((c.gain_at(10.5) - 1.5).abs() < 1e-15);
        assert_eq!(c.gain_at(20.0), 2.0);
    }

    #[test]
    fn filter_step_response_is_the_backward_euler_geometric_sequence() {
        // T = 1 s, dt = 5 ms: after k ticks the error is (T/(T+dt))^k of the step.
        let mut c = Scheduled::create(&params(|_| {}), 0.005).unwrap();
        c.step(&FlBoardInputs {
            wind_mps: 6.0,
            ..Default::default()
        })
        .unwrap();
        for _ in 0..200 {
            c.step(&FlBoardInputs {
                wind_mps: 12.0,
                ..Default::default()
            })
            .unwrap();
        }
        let expect = 12.0 - 6.0 * (1.0 / 1.005f64).powi(200);
        assert!((c.filtered_wind_mps().unwrap() - expect).abs() < 1e-12);
        // ≈ the continuous 1 − e^{−1} after one time constant, to O(dt/T).
        assert!((c.filtered_wind_mps().unwrap() - (12.0 - 6.0 * (-1f64).exp())).abs() < 0.01);
    }

    #[test]
    fn output_is_scheduled_gain_times_delayed_pitch() {
        // Constant 9 m/s, unfiltered: A = 1; trailing delay 0.05 s = 10 ticks.
        let p = params(|p| {
            p[4] = 0.0;
            p[6] = 0.05;
        });
        let mut c = Scheduled::create(&p, 0.005).unwrap();
        let alpha = |k: usize| 0.01 * (0.3 * k as f64).sin();
        for k in 0..40 {
            let o = c
                .step(&FlBoardInputs {
                    t_s: k as f64 * 0.005,
                    alpha_rad: alpha(k),
                    wind_mps: 9.0,
                    ..Default::default()
                })
                .unwrap();
            let want = if k >= 10 { alpha(k - 10) } else { 0.0 };
            assert_eq!(o.rad[4..], [want; 4]);
            assert_eq!(o.rad[..4], [0.0; 4]);
        }
        assert!(Scheduled::create(&params(|p| p[3] = 6.0), 0.005).is_err());
    }
}
