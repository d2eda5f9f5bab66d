//! The start of a run (issue 21, point 1): still air keeps the apparent mass (the free
//! frequency is continuous at U = 0 and matches the closed form), `pre_release: Held` starts
//! the law at its equilibrium, a measured run starts where its own lasers read; and synth's
//! rig imperfections, each a switch that changes the data, together out of the baseline's
//! reach.

use std::path::{Path, PathBuf};

use campaign::synth::{self, Imperfections, ReleaseJitter, SynthOptions, SynthSpec};
use plant::release::{PreRelease, Release};
use rig::simulate::simulate;
use scenarios::schema::Scenario;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str, set: &[&str]) -> Scenario {
    let path = root().join("scenarios").join(name);
    let ov: Vec<_> = set
        .iter()
        .map(|s| scenarios::Override::parse(s).unwrap())
        .collect();
    scenarios::load_validated(&path, &ov).unwrap()
}

/// Frequency of `x` (sampled every `dt`) from its upward zero crossings about its mean,
/// interpolated linearly.
fn crossing_frequency_hz(x: &[f64], dt: f64) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let mut t = Vec::new();
    for k in 1..x.len() {
        let (a, b) = (x[k - 1] - m, x[k] - m);
        if a < 0.0 && b >= 0.0 {
            t.push((k as f64 - 1.0 + a / (a - b)) * dt);
        }
    }
    (t.len() - 1) as f64 / (t[t.len() - 1] - t[0])
}

/// The ch10 deck in still air released in pure heave: its frequency is the closed form
/// ω_h √(m / (m + πρb²)) (Table 10.2: 10.94 rad/s → 10.773 rad/s, b = B/2, ρ = 1.3) at
/// U = 0 as at U = 0.001 m/s (it was 1.741 Hz against 1.715 Hz before the still-air loads),
/// and the V–g table's heave mode starts there.
#[test]
fn still_air_frequency_is_continuous_and_has_the_apparent_mass() {
    let run = |u: f64| {
        let s = scenario(
            "smartbridge_ch10.ron",
            &[
                &format!("wind.mean_speed.0.speed_mps={u}"),
                "release=Some(Heave(height_mm: 10.0))",
                "run.duration_s=8",
            ],
        );
        let sim = simulate(&s).unwrap();
        let h: Vec<f64> = sim.frames.iter().map(|f| f.deck.h_m).collect();
        crossing_frequency_hz(&h, sim.t_s(1) - sim.t_s(0))
    };
    let (f0, f1) = (run(0.0), run(0.001));
    let b = 0.5 * 0.74;
    let (m, rho) = (17.92, 1.3);
    let added = std::f64::consts::PI * rho * b * b;
    let closed = 10.94 * (m / (m + added)).sqrt() / std::f64::consts::TAU;
    eprintln!("still air {f0:.5} Hz, 0.001 m/s {f1:.5} Hz, closed form {closed:.5} Hz");
    assert!((f0 - f1).abs() < 2e-4, "{f0} vs {f1} Hz");
    assert!(
        (f0 / closed - 1.0).abs() < 1e-3,
        "{f0} vs closed form {closed}"
    );
    assert!(
        (f0 - 10.94 / std::f64::consts::TAU).abs() > 0.02,
        "the air must be seen"
    );

    let s = scenario("smartbridge_ch10.ron", &[]);
    let rep = rig::flutter_analysis::analyze(&s, rig::flutter_analysis::FlutterMethod::Eigen, &[])
        .unwrap();
    let vg = rep.vg.unwrap();
    let ih = vg.modes.iter().position(|m| m == "heave").unwrap();
    let (w0, w1) = (
        vg.rows[0].modes[ih].omega_rad_s,
        vg.rows[1].modes[ih].omega_rad_s,
    );
    eprintln!(
        "V-g heave: {w0:.4} rad/s at {} m/s, {w1:.4} rad/s at {} m/s",
        vg.rows[0].speed_mps, vg.rows[1].speed_mps
    );
    assert_eq!(vg.rows[0].speed_mps, 0.0);
    assert!(
        (w0 / (closed * std::f64::consts::TAU) - 1.0).abs() < 1e-3,
        "{w0}"
    );
    // No jump: the first step of the table moves the heave frequency by far less than the
    // 0.17 rad/s the missing apparent mass made.
    assert!((w1 - w0).abs() < 0.03, "{w0} → {w1}");
}

/// `pre_release: Held` with the leading-edge pitch law (A = 1.2, τ = 135 ms): the flaps
/// start at rest at A·α(0) and stay there while the delay line empties its held α(0); with
/// `Off` (the default) they sit at 0 for the 27 ticks of the delay. Flaps without a law are
/// unaffected: fixed flaps give the same run either way, bit for bit (but for the wind the
/// held board has sampled in the first frame).
#[test]
fn held_pre_release_starts_the_law_at_its_equilibrium() {
    let set = [
        "controller=AmplitudePhase((input: Pitch, leading: Some((gain: RadPerRad(1.2), timing: Delay(delay_s: 0.135))), trailing: None))",
        "wind.mean_speed.0.speed_mps=6",
        "run.duration_s=1",
    ];
    let off = simulate(&scenario("smartbridge_ch10.ron", &set)).unwrap();
    let mut s = scenario("smartbridge_ch10.ron", &set);
    s.pre_release = PreRelease::Held;
    let held = simulate(&s).unwrap();
    // The board's α(0), derived from the quantized lasers.
    let a0 = held.frames[0].derived.alpha_rad;
    assert!(a0 > 0.01, "upwind release: nose up, {a0}");
    let want = 1.2 * a0;
    // 200 Hz frames, 135 ms = 27 ticks: the held α(0) comes out of the delay line until then.
    for k in 0..27 {
        let f = &held.frames[k].flaps[0];
        assert!(
            (f.angle_rad - want).abs() < 1e-12,
            "tick {k}: {} vs {want}",
            f.angle_rad
        );
        assert_eq!(off.frames[k].flaps[0].angle_rad, 0.0, "tick {k}, off");
    }
    assert_eq!(
        held.frames[0].flaps[4].angle_rad, 0.0,
        "trailing flaps have no law"
    );
    // After the delay both follow the released deck.
    assert_ne!(off.frames[30].flaps[0].angle_rad, 0.0);
    // The deck differs: the held flaps load it from the start.
    assert_ne!(held.frames[10].deck, off.frames[10].deck);

    // Fixed flaps: Held is Off.
    let fixed = scenario("smartbridge_ch10.ron", &["run.duration_s=1"]);
    let mut fixed_held = fixed.clone();
    fixed_held.pre_release = PreRelease::Held;
    // (Frame 0 differs only in what the held board had already sampled: the wind.)
    let (a, b) = (
        simulate(&fixed).unwrap().frames,
        simulate(&fixed_held).unwrap().frames,
    );
    assert!(a[0].deck == b[0].deck && a[0].flaps == b[0].flaps);
    assert!(
        a[1..] == b[1..],
        "fixed flaps: Held must be Off after the first tick"
    );

    // Full DC-motor actuators (case II of ch. 10): the motors settle at A·α(0) while held.
    let mut dc = scenario("ch10_case2_leading.ron", &["run.duration_s=0.2"]);
    dc.pre_release = PreRelease::Held;
    let sim = simulate(&dc).unwrap();
    let f = &sim.frames[0];
    let want = 1.2 * f.derived.alpha_rad;
    for i in 0..4 {
        assert!(
            (f.flaps[i].angle_rad - want).abs() < 2e-3 * want.abs(),
            "DC motor l{}: {} vs {want}",
            i + 1,
            f.flaps[i].angle_rad
        );
        assert!(
            f.flaps[i].rate_rad_s.abs() < 1e-3,
            "at rest: {}",
            f.flaps[i].rate_rad_s
        );
    }
}

fn synthetic(name: &str) -> PathBuf {
    root().join("campaigns/synthetic").join(name)
}

/// Two runs of `duration_s` at 4 m/s, cases I and II, from the synthetic nominal spec.
fn small_spec(duration_s: f64) -> SynthSpec {
    let mut s = synth::load_spec(&synthetic("nominal.ron")).unwrap();
    s.duration_s = duration_s;
    s.runs[0].wind_mps = vec![4.0];
    s.runs[0].repeats = 1;
    s
}

fn synth_into(spec: &SynthSpec, dir: &Path) -> synth::SynthOutput {
    synth::synth(
        spec,
        &synthetic("nominal.ron"),
        &SynthOptions {
            out_dir: Some(dir.to_path_buf()),
            progress: false,
        },
    )
    .unwrap()
}

/// A hidden release jitter (the manifest keeps the nominal 20 mm edge pull-up): the start
/// fitted to a run's first samples is within a fraction of a millimetre of the truth's
/// laser readings at release, where the nominal release is millimetres off.
#[test]
fn measured_runs_start_where_their_lasers_read() {
    let mut spec = small_spec(2.0);
    spec.imperfections.release_jitter = Some(ReleaseJitter {
        height_mm: 3.0,
        point_mm: 40.0,
    });
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&spec, dir.path());
    let c = measurements::LoadedCampaign::load(&out.manifest).unwrap();
    let model: Scenario = scenarios::load_validated(synthetic("model.ron"), &[]).unwrap();
    let lasers = model.sensors.lasers;
    let (deck, _) = rig::build::deck(&model).unwrap();
    let readings = |r: &Release| {
        let q = r
            .displacement(deck.structure(), deck.locks(), &lasers)
            .unwrap();
        lasers.displacements(q).map(|w| 1e3 * w)
    };
    for (run, truth) in c.runs().iter().zip(&out.truth.runs) {
        assert_eq!(c.start(run), measurements::StartState::FromLasers);
        let data = c.read(run, &Default::default()).unwrap();
        let (_, start) = c.scenario_for_data(run, &data).unwrap();
        let Some(Release::Lasers { readings_mm }) = start else {
            panic!("run {}: start {start:?}", run.id)
        };
        let truth_release = truth.imperfect.as_ref().unwrap().release.unwrap();
        let want = readings(&truth_release);
        let nominal = readings(&run.release.unwrap());
        let err = (0..4).fold(0.0_f64, |m, i| m.max((readings_mm[i] - want[i]).abs()));
        let off = (0..4).fold(0.0_f64, |m, i| m.max((nominal[i] - want[i]).abs()));
        eprintln!(
            "run {}: start off by {err:.3} mm, nominal by {off:.3} mm",
            run.id
        );
        // 0.1 mm white noise and 0.1 mm quantization per laser.
        assert!(err < 0.25, "run {}: fitted start off by {err} mm", run.id);
        assert!(
            off > 4.0 * err,
            "run {}: nominal {off} mm vs fitted {err} mm",
            run.id
        );
    }
}

/// Each imperfection alone changes the data (none is a no-op), and with all of them off the
/// truth records no imperfection and the manifest keeps the true release (`start: Nominal`).
#[test]
fn each_imperfection_changes_the_data() {
    let base = small_spec(1.0);
    assert!(base.imperfections.is_off());
    let dir = tempfile::tempdir().unwrap();
    let out = synth_into(&base, dir.path());
    let text = std::fs::read_to_string(&out.truth_path).unwrap();
    assert!(!text.contains("imperfect"), "{text}");
    let c = measurements::LoadedCampaign::load(&out.manifest).unwrap();
    assert_eq!(c.start(&c.runs()[0]), measurements::StartState::Nominal);
    let csv = |d: &Path, o: &synth::SynthOutput| -> Vec<Vec<u8>> {
        o.truth
            .runs
            .iter()
            .map(|r| std::fs::read(d.join(format!("{}.csv", r.id))).unwrap())
            .collect()
    };
    let reference = csv(dir.path(), &out);
    let off = Imperfections::default();
    let variants: Vec<(&str, Imperfections)> = vec![
        (
            "release_jitter",
            Imperfections {
                release_jitter: Some(ReleaseJitter {
                    height_mm: 2.0,
                    point_mm: 20.0,
                }),
                ..off
            },
        ),
        (
            "laser_bias_mm",
            Imperfections {
                laser_bias_mm: 0.5,
                ..off
            },
        ),
        (
            "laser_slow_drift_mm",
            Imperfections {
                laser_slow_drift_mm: 0.3,
                ..off
            },
        ),
        (
            "flaps_held",
            Imperfections {
                flaps_held: true,
                ..off
            },
        ),
        (
            "control_period_s",
            Imperfections {
                control_period_s: 0.001,
                ..off
            },
        ),
        (
            "exact_theodorsen",
            Imperfections {
                exact_theodorsen: true,
                ..off
            },
        ),
        (
            "fine_step_s",
            Imperfections {
                fine_step_s: 0.0002,
                ..off
            },
        ),
        (
            "structure",
            Imperfections {
                structure: Some(synth::StructureSpread {
                    relative: 0.02,
                    damping_relative: 0.15,
                }),
                ..off
            },
        ),
        (
            "turbulence_intensity",
            Imperfections {
                turbulence_intensity: 0.018,
                ..off
            },
        ),
    ];
    for (name, im) in variants {
        let mut spec = base.clone();
        spec.imperfections = im;
        let d = tempfile::tempdir().unwrap();
        let o = synth_into(&spec, d.path());
        let got = csv(d.path(), &o);
        // Case II (the pitch law) shows every one of them; case I all but the board's.
        assert_ne!(got[1], reference[1], "{name} changed nothing in case II");
        assert!(
            o.truth.rig.is_some() && o.truth.runs[0].imperfect.is_some(),
            "{name}"
        );
    }
}

/// The test set's specs load and validate, full and CI size, and their CI null campaign
/// is out of the baseline's reach: its replay misses the data well beyond the noise.
#[test]
fn the_test_set_is_not_reachable_by_the_baseline() {
    let dir = root().join("campaigns/testset");
    let mut n = 0;
    for sub in [dir.clone(), dir.join("ci")] {
        for e in std::fs::read_dir(&sub).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") && !p.ends_with("model.ron") {
                let s = synth::load_spec(&p).unwrap();
                assert!(!s.imperfections.is_off(), "{}", p.display());
                let runs: usize = s
                    .runs
                    .iter()
                    .map(|g| g.wind_mps.len() * g.control.len() * g.repeats as usize)
                    .sum();
                let full = !p.parent().unwrap().ends_with("ci");
                assert_eq!(runs, if full { 40 } else { 8 }, "{}", p.display());
                n += 1;
            }
        }
    }
    assert_eq!(n, 26);
    // The CI null campaign, two of its runs (case II at 4 m/s and case IV at 8 m/s).
    let path = dir.join("ci/null.ron");
    let mut spec = synth::load_spec(&path).unwrap();
    spec.duration_s = 3.0;
    spec.runs[0].control.truncate(2);
    spec.runs[0].control.remove(0);
    spec.runs[1].control = vec![spec.runs[1].control[3]];
    let out_dir = tempfile::tempdir().unwrap();
    let out = synth::synth(
        &spec,
        &path,
        &SynthOptions {
            out_dir: Some(out_dir.path().to_path_buf()),
            progress: false,
        },
    )
    .unwrap();
    let rep = campaign::compare::compare(
        &out.manifest,
        &campaign::compare::CompareOptions {
            eigen: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!rep.at_ceiling_everywhere);
    for r in &rep.runs {
        let h = &r.channels[0];
        eprintln!(
            "{}: heave residual {:.2}x the noise",
            r.id,
            h.residual_rms / h.noise_rms
        );
        assert!(h.residual_rms > 1.5 * h.noise_rms, "run {}", r.id);
    }
}
