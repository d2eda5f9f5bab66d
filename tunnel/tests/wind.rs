//! Known-answer tests of the wind model.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use tunnel::wind::{
    N_SECTIONS, PitotConfig, RampPoint, SectionWindConfig, SpanwiseCoherence, SwitchOffConfig,
    TruckConfig, TurbulenceConfig, WindConfig, WindField,
};

fn ramp_cfg() -> WindConfig {
    WindConfig {
        mean_speed: vec![
            RampPoint {
                t_s: 1.0,
                speed_mps: 0.0,
            },
            RampPoint {
                t_s: 11.0,
                speed_mps: 10.0,
            },
            RampPoint {
                t_s: 21.0,
                speed_mps: 10.0,
            },
            RampPoint {
                t_s: 23.5,
                speed_mps: 16.0,
            },
        ],
        ..WindConfig::uniform(0.0)
    }
}

#[test]
fn ramps_are_exact_at_nodes_and_linear_between() {
    let w = WindField::new(ramp_cfg()).unwrap();
    for p in &w.config().mean_speed.clone() {
        let s = w.sample(0, p.t_s);
        assert_eq!(s.mean_mps.to_bits(), p.speed_mps.to_bits(), "node {p:?}");
        for sec in s.per_section {
            assert_eq!(sec.speed_mps, p.speed_mps);
            assert_eq!(sec.incidence_rad, 0.0);
        }
        assert_eq!(s.pitot_mps, p.speed_mps);
    }
    assert_eq!(w.ramp_speed_mps(-5.0), 0.0);
    assert_eq!(w.ramp_speed_mps(6.0), 5.0);
    assert!((w.ramp_speed_mps(22.25) - 13.0).abs() < 1e-12);
    assert_eq!(w.ramp_speed_mps(100.0), 16.0);
    // travelled air: 0 up to 1 s, 50 m over the first ramp, +100 m, +32.5 m, then 16 m/s
    assert_eq!(w.ramp_distance_m(1.0), 0.0);
    assert!((w.ramp_distance_m(11.0) - 50.0).abs() < 1e-12);
    assert!((w.ramp_distance_m(6.0) - 12.5).abs() < 1e-12);
    assert!((w.ramp_distance_m(23.5) - 182.5).abs() < 1e-12);
    assert!((w.ramp_distance_m(25.5) - 214.5).abs() < 1e-12);
}

#[test]
fn invalid_configs_are_rejected() {
    let mut c = ramp_cfg();
    c.mean_speed[2].t_s = 11.0;
    assert!(
        WindField::new(c)
            .unwrap_err()
            .to_string()
            .contains("increase")
    );
    let mut c = WindConfig::uniform(10.0);
    c.truck = Some(TruckConfig {
        section: 5,
        speed_factor: 1.0,
        incidence_offset_rad: 0.0,
        lift_scale: 1.0,
        moment_scale: 1.0,
    });
    assert!(WindField::new(c).is_err());
    let mut c = WindConfig::uniform(10.0);
    c.sections[1].speed_factor = -0.1;
    assert!(WindField::new(c).is_err());
    assert!(
        WindField::new(WindConfig {
            mean_speed: vec![],
            ..WindConfig::uniform(1.0)
        })
        .is_err()
    );
}

fn turbulent(u: f64, seed: u64, length_scale_m: f64) -> WindField {
    WindField::new(WindConfig {
        turbulence: Some(TurbulenceConfig {
            length_scale_m,
            ..TurbulenceConfig::tunnel(seed)
        }),
        ..WindConfig::uniform(u)
    })
    .unwrap()
}

fn series(w: &WindField, fs_hz: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| w.sample(k as u64, k as f64 / fs_hz).per_section[0].speed_mps)
        .collect()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / x.len() as f64;
    (m, v.sqrt())
}

#[test]
fn turbulence_intensity_is_1_8_percent() {
    // 20 min at 9.7 m/s (the ch. 14 fan speed), sampled at 50 Hz: 11.6 km of air = 58 000 L
    let u = 9.7;
    let w = turbulent(u, 7, 0.2);
    let x = series(&w, 50.0, 60_000);
    let (m, s) = mean_std(&x);
    let intensity = s / m;
    eprintln!("mean {m:.4} m/s, intensity {:.4} %", 100.0 * intensity);
    assert!((m - u).abs() < 0.01 * u, "mean {m}");
    assert!(
        (intensity / 0.018 - 1.0).abs() < 0.05,
        "intensity {intensity}"
    );
}

/// Welch estimate (Hann, 50 % overlap) of the one-sided PSD, (m/s)²/Hz.
fn welch(x: &[f64], fs: f64, nseg: usize) -> Vec<f64> {
    let fft = FftPlanner::new().plan_fft_forward(nseg);
    let win: Vec<f64> = (0..nseg)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / nseg as f64).cos())
        .collect();
    let wss: f64 = win.iter().map(|w| w * w).sum();
    let (m, _) = mean_std(x);
    let mut psd = vec![0.0; nseg / 2 + 1];
    let mut count = 0;
    let mut start = 0;
    while start + nseg <= x.len() {
        let mut buf: Vec<Complex<f64>> = (0..nseg)
            .map(|i| Complex::new((x[start + i] - m) * win[i], 0.0))
            .collect();
        fft.process(&mut buf);
        for (k, p) in psd.iter_mut().enumerate() {
            let scale = if k == 0 || k == nseg / 2 { 1.0 } else { 2.0 };
            *p += scale * buf[k].norm_sqr() / (fs * wss);
        }
        count += 1;
        start += nseg / 2;
    }
    psd.iter_mut().for_each(|p| *p /= count as f64);
    psd
}

#[test]
fn turbulence_spectrum_is_von_karman_with_minus_five_thirds_slope() {
    // L = 1 m, U = 10 m/s: the inertial range f L / U ≫ 1 starts near 10 Hz
    let (u, l, fs, n, nseg) = (10.0, 1.0, 1000.0, 1 << 16, 4096);
    let w = turbulent(u, 42, l);
    let x = series(&w, fs, n);
    let psd = welch(&x, fs, nseg);
    let df = fs / nseg as f64;
    let tcfg = w.config().turbulence.unwrap();
    // band-average in log bins of 1/5 decade over 10..160 Hz
    let mut pts = Vec::new();
    let mut ratio_worst: f64 = 0.0;
    let edges: Vec<f64> = (0..=6).map(|i| 10.0 * 10f64.powf(i as f64 / 5.0)).collect();
    for e in edges.windows(2) {
        let ks: Vec<usize> = (0..psd.len())
            .filter(|&k| (k as f64 * df) >= e[0] && (k as f64 * df) < e[1])
            .collect();
        let est = ks.iter().map(|&k| psd[k]).sum::<f64>() / ks.len() as f64;
        let target = ks
            .iter()
            .map(|&k| tcfg.spectrum_mps2_per_hz(u, k as f64 * df))
            .sum::<f64>()
            / ks.len() as f64;
        ratio_worst = ratio_worst.max((est / target).ln().abs());
        pts.push(((e[0] * e[1]).sqrt().ln(), est.ln()));
    }
    // least-squares slope of ln S against ln f
    let nx = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nx;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nx;
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    // the exact von Kármán spectrum's local slope over 10..160 Hz is −1.65 (→ −5/3)
    eprintln!(
        "slope {slope:.4}, worst band level ratio {:.3}",
        ratio_worst.exp()
    );
    assert!((slope + 5.0 / 3.0).abs() < 0.08, "slope {slope}");
    // band levels within ±25 % of the target spectrum
    assert!(
        ratio_worst.exp() < 1.25,
        "level ratio {}",
        ratio_worst.exp()
    );
}

#[test]
fn same_seed_same_series_different_seed_different() {
    let a = series(&turbulent(10.0, 1, 0.2), 200.0, 2000);
    let b = series(&turbulent(10.0, 1, 0.2), 200.0, 2000);
    let c = series(&turbulent(10.0, 2, 0.2), 200.0, 2000);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    let d = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // σ_u = 0.18 m/s: two seeds differ by far more than that somewhere
    assert!(d > 0.18, "max difference {d}");
}

#[test]
fn spanwise_coherence_options() {
    let mk = |spanwise| {
        WindField::new(WindConfig {
            turbulence: Some(TurbulenceConfig {
                spanwise,
                ..TurbulenceConfig::tunnel(3)
            }),
            ..WindConfig::uniform(10.0)
        })
        .unwrap()
    };
    let full = mk(SpanwiseCoherence::Full);
    let ind = mk(SpanwiseCoherence::Independent);
    let mut xs = vec![Vec::new(); N_SECTIONS];
    for k in 0..15_000u64 {
        let t = k as f64 * 0.02;
        let f = full.sample(k, t);
        for j in 1..N_SECTIONS {
            assert_eq!(f.per_section[j].speed_mps, f.per_section[0].speed_mps);
        }
        let s = ind.sample(k, t);
        for (j, x) in xs.iter_mut().enumerate() {
            x.push(s.per_section[j].speed_mps);
        }
        // the pitot sits by S1 and sees S1's stream
        assert_eq!(s.pitot_mps, s.per_section[0].speed_mps);
    }
    let corr = |a: &[f64], b: &[f64]| {
        let (ma, sa) = mean_std(a);
        let (mb, sb) = mean_std(b);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / (a.len() as f64 * sa * sb)
    };
    for j in 1..N_SECTIONS {
        let r = corr(&xs[0], &xs[j]);
        assert!(r.abs() < 0.1, "S1–S{} correlation {r}", j + 1);
        let (m, s) = mean_std(&xs[j]);
        assert!((s / m / 0.018 - 1.0).abs() < 0.1);
    }
}

#[test]
fn funnel_ramp_truck_and_pitot() {
    let mut c = WindConfig::uniform(9.7);
    // funnel on the side of S3, S4 (lower speed); ramp under S1, S2 (incidence)
    c.sections = [
        SectionWindConfig {
            speed_factor: 1.0,
            incidence_rad: 0.02,
        },
        SectionWindConfig {
            speed_factor: 1.0,
            incidence_rad: 0.01,
        },
        SectionWindConfig {
            speed_factor: 0.9,
            incidence_rad: 0.0,
        },
        SectionWindConfig {
            speed_factor: 0.8,
            incidence_rad: 0.0,
        },
    ];
    c.truck = Some(TruckConfig {
        section: 1,
        speed_factor: 0.95,
        incidence_offset_rad: -0.005,
        lift_scale: 1.1,
        moment_scale: 0.9,
    });
    c.pitot = PitotConfig {
        speed_factor: 10.0 / 9.7,
        section: 1,
    };
    let w = WindField::new(c).unwrap();
    let s = w.sample(0, 3.0);
    let p = s.per_section;
    assert!((p[0].speed_mps - 9.7 * 0.95).abs() < 1e-12);
    assert!((p[0].incidence_rad - 0.015).abs() < 1e-15);
    assert_eq!((p[0].lift_scale, p[0].moment_scale), (1.1, 0.9));
    assert_eq!(p[1].speed_mps, 9.7);
    assert_eq!((p[1].lift_scale, p[1].moment_scale), (1.0, 1.0));
    assert_eq!(p[1].incidence_rad, 0.01);
    assert!((p[2].speed_mps - 8.73).abs() < 1e-12);
    assert!((p[3].speed_mps - 7.76).abs() < 1e-12);
    // ch. 14: the pitot read 10.0 m/s with the funnel at the 9.7 m/s fan speed
    assert!((s.pitot_mps - 10.0).abs() < 1e-12);
    assert_eq!(s.mean_mps, 9.7);
}

#[test]
fn switch_off_immediate_and_with_rundown() {
    let mut w = turbulent(10.0, 5, 0.2);
    assert!(w.sample(99, 0.099).mean_mps > 0.0);
    w.switch_off(100, 0.1);
    w.switch_off(200, 0.2); // ignored: the first trip holds
    assert_eq!(w.switched_off_at(), Some(100));
    let before = w.sample(99, 0.099);
    assert!(!before.switched_off && before.per_section[0].speed_mps > 9.0);
    for k in [100u64, 101, 5000] {
        let s = w.sample(k, k as f64 * 1e-3);
        assert!(s.switched_off);
        assert_eq!(s.mean_mps, 0.0);
        assert_eq!(s.pitot_mps, 0.0);
        assert!(s.per_section.iter().all(|p| p.speed_mps == 0.0));
    }
    let mut c = WindConfig::uniform(10.0);
    c.switch_off = SwitchOffConfig {
        rundown_time_constant_s: Some(2.0),
    };
    let mut w = WindField::new(c).unwrap();
    w.switch_off(1000, 1.0);
    assert_eq!(w.sample(1000, 1.0).mean_mps, 10.0);
    let s = w.sample(3000, 3.0);
    assert!((s.mean_mps - 10.0 * (-1.0f64).exp()).abs() < 1e-12);
}

#[test]
fn wind_config_from_ron_rejects_typos() {
    let text = "(mean_speed: [(t_s: 0.0, speed_mps: 0.0), (t_s: 20.0, speed_mps: 12.0)], \
                turbulence: Some((seed: 9)), truck: Some((section: 1, lift_scale: 1.2)))";
    let c: WindConfig = ron::from_str(text).unwrap();
    let t = c.turbulence.unwrap();
    assert_eq!(t.intensity, 0.018);
    assert_eq!(t.spanwise, SpanwiseCoherence::Full);
    assert_eq!(c.truck.unwrap().speed_factor, 1.0);
    assert_eq!(c.sections[2], SectionWindConfig::default());
    let bad = "(mean_speed: [(t_s: 0.0, speed_mps: 0.0)], turbulance: None)";
    let e = ron::from_str::<WindConfig>(bad).unwrap_err().to_string();
    assert!(e.contains("turbulance"), "{e}");
}

#[test]
fn sampling_is_cheap_enough() {
    // 10 s at 1 kHz with independent turbulence on all sections: must stay well under a second
    let w = WindField::new(WindConfig {
        turbulence: Some(TurbulenceConfig {
            spanwise: SpanwiseCoherence::Independent,
            ..TurbulenceConfig::tunnel(1)
        }),
        ..WindConfig::uniform(10.0)
    })
    .unwrap();
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for k in 0..10_000u64 {
        acc += w.sample(k, k as f64 * 1e-3).per_section[3].speed_mps;
    }
    let el = t0.elapsed().as_secs_f64();
    eprintln!("10 000 samples in {el:.3} s");
    assert!(acc.is_finite());
    assert!(el < 1.0);
}
