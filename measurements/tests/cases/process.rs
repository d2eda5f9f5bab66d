//! The rig's processing checked against closed forms.

use std::path::PathBuf;

use measurements::{BiasMode, Measurement, ProcessOptions, Repairs, process};
use plant::sensors::LaserArray;

const DT: f64 = 0.005;

/// A measurement whose lasers see the deck at q(t) exactly (no quantization).
fn measurement_of(n: usize, q: impl Fn(f64) -> [f64; 3], lasers: &LaserArray) -> Measurement {
    let t_s: Vec<f64> = (0..n).map(|k| k as f64 * DT).collect();
    let mut lasers_mm: [Vec<f64>; 4] = Default::default();
    for &t in &t_s {
        for (l, w) in lasers_mm.iter_mut().zip(lasers.displacements(q(t))) {
            l.push(w * 1e3);
        }
    }
    Measurement {
        source: PathBuf::from("<closed form>"),
        flaps_deg: std::array::from_fn(|i| vec![i as f64; n]),
        wind_mps: vec![9.0; n],
        t_s,
        lasers_mm,
        repairs: Repairs::default(),
    }
}

/// Decaying sinusoids: h = A e^{−σt} sin(ωt + φ) with their exact first and second
/// derivatives.
struct Decay {
    a: f64,
    sigma: f64,
    omega: f64,
    phi: f64,
}

impl Decay {
    fn x(&self, t: f64) -> f64 {
        self.a * (-self.sigma * t).exp() * (self.omega * t + self.phi).sin()
    }
    fn dx(&self, t: f64) -> f64 {
        let (s, c) = (self.omega * t + self.phi).sin_cos();
        self.a * (-self.sigma * t).exp() * (self.omega * c - self.sigma * s)
    }
    fn ddx(&self, t: f64) -> f64 {
        let (s, c) = (self.omega * t + self.phi).sin_cos();
        let (w, g) = (self.omega, self.sigma);
        self.a * (-g * t).exp() * ((g * g - w * w) * s - 2.0 * g * w * c)
    }
}

fn dofs() -> [Decay; 3] {
    // Near the SmartBridge's modes (heave ≈ 1.9 Hz, pitch ≈ 2.9 Hz, roll ≈ 3.6 Hz).
    [
        Decay {
            a: 0.012,
            sigma: 0.25,
            omega: 2.0 * std::f64::consts::PI * 1.9,
            phi: 0.3,
        },
        Decay {
            a: 0.04,
            sigma: 0.4,
            omega: 2.0 * std::f64::consts::PI * 2.9,
            phi: 1.1,
        },
        Decay {
            a: 0.005,
            sigma: 0.3,
            omega: 2.0 * std::f64::consts::PI * 3.6,
            phi: -0.7,
        },
    ]
}

#[test]
fn eq_5_2_inverts_the_laser_displacements_exactly() {
    let lasers = LaserArray::smartbridge();
    for q in [
        [0.01, 0.02, -0.003],
        [-0.025, -0.05, 0.01],
        [0.0, 0.0, 0.0],
        [1e-4, 0.3, -0.2],
    ] {
        let back = lasers.derive(&lasers.displacements(q));
        for i in 0..3 {
            assert!(
                (back[i] - q[i]).abs() <= 1e-15 * (1.0 + q[i].abs()),
                "{q:?} -> {back:?}"
            );
        }
    }
    // Through the whole path (mm in the table, bias off).
    let d = dofs();
    let m = measurement_of(400, |t| [d[0].x(t), d[1].x(t), d[2].x(t)], &lasers);
    let opts = ProcessOptions {
        bias: BiasMode::None,
        ..Default::default()
    };
    let p = process(&m, &lasers, &opts).expect("process");
    for k in 0..m.len() {
        let t = m.t_s[k];
        for i in 0..3 {
            assert!(
                (p.positions.q[i][k] - d[i].x(t)).abs() < 1e-15,
                "dof {i} at {t}"
            );
        }
    }
    assert_eq!(p.positions.bias, [0.0; 3]);
    assert!((p.positions.dt_s - DT).abs() < 1e-15);
    assert_eq!(p.positions.flaps_rad[3][0], 3.0_f64.to_radians());
    assert_eq!(p.positions.wind_mps, m.wind_mps);
}

#[test]
fn rates_match_the_closed_form_away_from_the_ends() {
    let lasers = LaserArray::smartbridge();
    let d = dofs();
    let n = 1200; // 6 s
    let m = measurement_of(n, |t| [d[0].x(t), d[1].x(t), d[2].x(t)], &lasers);
    let opts = ProcessOptions {
        bias: BiasMode::None,
        ..Default::default()
    };
    let p = process(&m, &lasers, &opts).expect("process");
    let inner = 100..n - 100; // 0.5 s off each end
    for i in 0..3 {
        let peak_v = d[i].a * d[i].omega;
        let peak_a = peak_v * d[i].omega;
        let (mut ev, mut ea) = (0.0_f64, 0.0_f64);
        for k in inner.clone() {
            let t = m.t_s[k];
            ev = ev.max((p.q_dot[i][k] - d[i].dx(t)).abs());
            ea = ea.max((p.q_ddot[i][k] - d[i].ddx(t)).abs());
        }
        // Central differences lose (ω dt)²/6 ≈ 0.2 %; the filtfilt passes these
        // frequencies (≤ 3.6 Hz ≪ 7.42 Hz) with a gain 1/(1 + (f/fc)^6) > 0.98.
        assert!(
            ev / peak_v < 0.02,
            "dof {i}: velocity error {:.2e} of peak",
            ev / peak_v
        );
        assert!(
            ea / peak_a < 0.04,
            "dof {i}: acceleration error {:.2e} of peak",
            ea / peak_a
        );
        eprintln!(
            "dof {i}: velocity error {:.2e}, acceleration error {:.2e} of peak",
            ev / peak_v,
            ea / peak_a
        );
    }
}

#[test]
fn the_filter_removes_high_frequency_noise_from_the_rate() {
    // A 40 Hz ripple on heave (far above the 7.42 Hz cut-off) barely reaches the rate.
    let lasers = LaserArray::smartbridge();
    let w = 2.0 * std::f64::consts::PI * 40.0;
    let m = measurement_of(1200, |t| [1e-4 * (w * t).sin(), 0.0, 0.0], &lasers);
    let opts = ProcessOptions {
        bias: BiasMode::None,
        ..Default::default()
    };
    let p = process(&m, &lasers, &opts).expect("process");
    let peak_raw = 1e-4 * w;
    let peak = p.q_dot[0][100..1100]
        .iter()
        .fold(0.0_f64, |a, v| a.max(v.abs()));
    // |H(40 Hz)|² of the 3rd-order filter twice: ≈ (7.42/40)^6 ≈ 4e-5 (the central
    // difference adds its own sin(ωdt)/(ωdt) < 1).
    assert!(
        peak / peak_raw < 1e-3,
        "ripple passed: {:.2e}",
        peak / peak_raw
    );
}

#[test]
fn bias_modes() {
    let lasers = LaserArray::smartbridge();
    let n = 800;
    // Heave: an offset plus a step at 3 s; pitch and roll constant.
    let q = |t: f64| [0.002 + if t >= 3.0 { 0.001 } else { 0.0 }, 0.01, -0.004];
    let m = measurement_of(n, q, &lasers);
    let mean = |o: BiasMode| {
        process(
            &m,
            &lasers,
            &ProcessOptions {
                bias: o,
                ..Default::default()
            },
        )
        .expect("process")
    };
    let p = mean(BiasMode::Mean);
    let exact_mean = (0..n).map(|k| q(k as f64 * DT)[0]).sum::<f64>() / n as f64;
    assert!((p.positions.bias[0] - exact_mean).abs() < 1e-15);
    assert!(
        (p.positions.bias[1] - 0.01).abs() < 1e-15 && (p.positions.bias[2] + 0.004).abs() < 1e-15
    );
    let p = mean(BiasMode::Tail { seconds: 0.5 });
    assert!(
        (p.positions.bias[0] - 0.003).abs() < 1e-15,
        "{:?}",
        p.positions.bias
    );
    assert!(p.positions.q[0][n - 1].abs() < 1e-15);
    let p = mean(BiasMode::None);
    assert_eq!(
        p.positions.q[1][0],
        lasers.derive(&lasers.displacements(q(0.0)))[1]
    );
}

#[test]
fn bad_options_and_short_records_are_errors() {
    let lasers = LaserArray::smartbridge();
    let m = measurement_of(50, |_| [0.0; 3], &lasers);
    for opts in [
        ProcessOptions {
            butterworth_order: 0,
            ..Default::default()
        },
        ProcessOptions {
            cutoff_normalized: 1.5,
            ..Default::default()
        },
        ProcessOptions {
            bias: BiasMode::Tail { seconds: -1.0 },
            ..Default::default()
        },
    ] {
        let e = process(&m, &lasers, &opts).expect_err("bad options");
        assert!(
            e.to_string().starts_with("<closed form>: cannot process"),
            "{e}"
        );
    }
    let one = measurement_of(1, |_| [0.0; 3], &lasers);
    assert!(process(&one, &lasers, &ProcessOptions::default()).is_err());
}

#[test]
fn simulated_frames_take_the_same_path() {
    let lasers = LaserArray::smartbridge();
    let d = dofs();
    let step_ns = 5_000_000;
    let frames: Vec<recorder::Frame> = (0..600u64)
        .map(|k| {
            let t = k as f64 * 0.005;
            let q = [d[0].x(t), d[1].x(t), d[2].x(t)];
            let mut f = recorder::Frame {
                step: k,
                ..Default::default()
            };
            f.lasers_mm = lasers.measure(q).map(|w| w * 1e3);
            f.flaps[4].measured_angle_rad = 0.1;
            f.wind.pitot_mps = 8.5;
            f
        })
        .filter(|f| !(300..303).contains(&f.step)) // three frames missing
        .collect();
    let m = Measurement::from_frames(&frames, step_ns).expect("frames");
    assert_eq!(m.len(), 600);
    assert_eq!(m.repairs.rows_dropped, 3);
    assert!((m.flaps_deg[4][10] - 0.1_f64.to_degrees()).abs() < 1e-12);
    assert_eq!(m.wind_mps[599], 8.5);
    let p = process(&m, &lasers, &ProcessOptions::default()).expect("process");
    // Quantized to 0.1 mm: the derived pitch is within q/d of the truth (before bias).
    let bound = lasers.derived_error_bounds()[1];
    for k in [0, 100, 250, 450] {
        let t = k as f64 * 0.005;
        assert!((p.positions.q[1][k] + p.positions.bias[1] - d[1].x(t)).abs() <= bound + 1e-15);
    }
    assert!(Measurement::from_frames(&[], step_ns).is_err());
}

/// `positions` is `process` without the rates: the same positions, flap angles, times and
/// bias to the bit under every bias mode, and the same refusal of bad options.
#[test]
fn positions_are_the_processed_positions() {
    let lasers = LaserArray::smartbridge();
    let d = dofs();
    let m = measurement_of(600, |t| [d[0].x(t), d[1].x(t), d[2].x(t)], &lasers);
    for bias in [
        BiasMode::Mean,
        BiasMode::None,
        BiasMode::Tail { seconds: 1.0 },
    ] {
        let opts = ProcessOptions {
            bias,
            ..Default::default()
        };
        let p = process(&m, &lasers, &opts).expect("process");
        let q = measurements::positions(&m, &lasers, &opts).expect("positions");
        assert_eq!(
            (&q.t_s, q.dt_s, &q.q),
            (&p.positions.t_s, p.positions.dt_s, &p.positions.q),
            "{bias:?}"
        );
        assert_eq!(
            (&q.flaps_rad, &q.wind_mps, q.bias),
            (
                &p.positions.flaps_rad,
                &p.positions.wind_mps,
                p.positions.bias
            )
        );
    }
    let bad = ProcessOptions {
        butterworth_order: 0,
        ..Default::default()
    };
    let (a, b) = (
        process(&m, &lasers, &bad).unwrap_err().to_string(),
        measurements::positions(&m, &lasers, &bad)
            .unwrap_err()
            .to_string(),
    );
    assert_eq!(a, b);
}
