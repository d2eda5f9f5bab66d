//! Known-answer tests of the built-in control laws.

use approx::assert_relative_eq;
use controllers::presets::{self, Edges};
use controllers::*;

const TICK_S: f64 = 1.0 / RIG_TICK_HZ;

fn pitch_law(gain: f64, delay_s: f64, edges: (bool, bool)) -> ControllerConfig {
    let law = EdgeLaw {
        gain: Gain::RadPerRad(gain),
        timing: Timing::Delay { delay_s },
    };
    ControllerConfig::AmplitudePhase(AmplitudePhaseConfig {
        input: LawInput::Pitch,
        leading: edges.0.then_some(law),
        trailing: edges.1.then_some(law),
        sections: Sections::All,
        heave_positive: Default::default(),
        limit_deg: SOFTWARE_LIMIT_DEG,
    })
}

fn inputs_at(k: u64) -> BoardInputs {
    BoardInputs {
        t_s: k as f64 * TICK_S,
        ..Default::default()
    }
}

/// Least-squares fit y ≈ a sin ωt + b cos ωt; returns (amplitude, phase lag in rad) of y
/// relative to sin ωt.
fn fit_sine(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let (s, c) = (omega * ti).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += yi * s;
        yc += yi * c;
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    (
        (a * a + b * b).sqrt(),
        (-b).atan2(a).rem_euclid(std::f64::consts::TAU),
    )
}

#[test]
fn delay_line_returns_input_n_ticks_late_and_zero_before() {
    let mut d = DelayLine::new(3);
    let out: Vec<f64> = (1..=6).map(|k| d.push(k as f64)).collect();
    assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    d.clear();
    assert_eq!(d.push(9.0), 0.0);
    let mut d0 = DelayLine::new(0);
    assert_eq!(d0.push(4.5), 4.5);
    assert_eq!(d0.peek(), None);
}

#[test]
fn delay_line_peek_is_the_next_output_and_a_line_of_set_points_delays_them_all() {
    let mut d = DelayLine::new(2);
    for k in 1..=5 {
        d.push(k as f64);
        let next = d.peek();
        assert_eq!(next, Some((k - 1) as f64), "after x_{k}");
        assert_eq!(next, Some(d.clone().push(0.0)));
    }
    let sp = |v: f64| FlapSetpoints { rad: [v; N_FLAPS] };
    let mut lines = DelayLine::new(1);
    assert_eq!(lines.push(sp(1.0)), FlapSetpoints::ZERO);
    assert_eq!(lines.push(sp(2.0)), sp(1.0));
    let saved = lines.state();
    lines.fill(sp(7.0));
    lines.restore(&saved).unwrap();
    assert_eq!(lines.push(sp(3.0)), sp(2.0));
}

#[test]
fn seed_delays_are_whole_ticks_at_200_hz_and_phases_match_table_14_3() {
    // 30, 135, 295 ms are exactly 6, 27, 59 ticks of 5 ms.
    assert_eq!(delay_ticks(0.030, TICK_S).unwrap(), 6);
    assert_eq!(delay_ticks(0.135, TICK_S).unwrap(), 27);
    assert_eq!(delay_ticks(0.295, TICK_S).unwrap(), 59);
    // Table 14.3: phases at the heave frequency 10.94 rad/s are 18.8° and 184.9°.
    let phase_deg = |ticks: usize, w: f64| (w * ticks as f64 * TICK_S).to_degrees();
    assert!((phase_deg(6, 10.94) - 18.8).abs() < 0.05);
    assert!((phase_deg(59, 10.94) - 184.9).abs() < 0.05);
    // Ch. 10.1: 135 ms "in still air ... provides a phase-shift of 107.8°" (ω_α = 13.89
    // rad/s of Table 10.2 gives 107.4°; the seed's still-air pitch frequency was a little
    // higher), and "close to 90°" at the flutter frequency (≈ 11.6 rad/s).
    assert!((phase_deg(27, 13.89) - 107.8).abs() < 0.5);
    // Rounding: 87.6 ms (65° at 12.95 rad/s) → 18 ticks; 2.5 ticks rounds away from zero.
    assert_eq!(delay_ticks(65f64.to_radians() / 12.95, TICK_S).unwrap(), 18);
    assert_eq!(delay_ticks(0.0125, TICK_S).unwrap(), 3);
    assert!(delay_ticks(-0.01, TICK_S).is_err());
    assert!(delay_ticks(135.0, TICK_S).is_err()); // ms typed into a delay_s field
}

#[test]
fn pitch_law_delays_a_sinusoid_by_omega_tau_with_gain_a() {
    // A = 1.2, τ = 135 ms (ch. 10.1); a 0.02 rad pitch oscillation at ω = 11.64 rad/s, a
    // frequency that does not fit a whole number of ticks per period.
    let omega = 11.64;
    let mut c = pitch_law(1.2, 0.135, (true, true)).build(TICK_S).unwrap();
    let (mut t, mut yl, mut yt) = (vec![], vec![], vec![]);
    for k in 0..2000u64 {
        let mut inp = inputs_at(k);
        inp.alpha_rad = 0.02 * (omega * inp.t_s).sin();
        let out = c.step(&inp).unwrap();
        if k < 27 {
            assert_eq!(
                out.rad, [0.0; 8],
                "output before the delay has elapsed, tick {k}"
            );
        } else {
            // Exactly the input 27 ticks earlier times A.
            let expect = 1.2 * 0.02 * (omega * (k - 27) as f64 * TICK_S).sin();
            assert_relative_eq!(out.rad[0], expect, epsilon = 1e-15);
            t.push(inp.t_s);
            yl.push(out.rad[0]);
            yt.push(out.rad[7]);
        }
    }
    let (amp, phase) = fit_sine(&t, &yl, omega);
    assert_relative_eq!(amp, 1.2 * 0.02, max_relative = 1e-9);
    assert_relative_eq!(phase, omega * 0.135, max_relative = 1e-9);
    assert_eq!(yl, yt, "same law on both edges");
}

#[test]
fn phase_timing_is_converted_at_the_design_frequency_and_rounded_to_ticks() {
    // Table 14.2: 65° and 222° at 12.95 rad/s → 87.6 ms and 299.2 ms → 18 and 60 ticks.
    let ControllerConfig::Triggered(tc) = presets::table_14_2(Edges::Both) else {
        panic!("table 14.2 preset is triggered");
    };
    let ControllerConfig::AmplitudePhase(ap) = *tc.inner else {
        panic!("inner law");
    };
    let law = AmplitudePhase::new(&ap, TICK_S).unwrap();
    for j in 0..4 {
        assert_eq!(law.flap_law(flap_index(Edge::Leading, j)), Some((2.0, 18)));
        assert_eq!(law.flap_law(flap_index(Edge::Trailing, j)), Some((2.0, 60)));
    }
    // The realized phases at the design frequency differ from the asked ones by less than
    // half a tick: |Δφ| ≤ ω · 2.5 ms = 1.86°.
    let realized = |n: f64| (12.95 * n * TICK_S).to_degrees();
    assert!((realized(18.0) - 65.0).abs() < 1.86);
    assert!((realized(60.0) - 222.0).abs() < 1.86);
}

#[test]
fn heave_gain_is_rad_per_metre_with_sign_and_clamped_to_30_degrees() {
    let mut c = presets::table_14_3(false, Sections::All)
        .build(TICK_S)
        .unwrap();
    // Constant heave of +10 mm (down): the preset reads the seed's heave positive up
    // (`HeaveSense::Up`), so after 6 ticks the leading flaps go to −0.06 rad, after 59 ticks
    // the trailing flaps too.
    let mut last = FlapSetpoints::ZERO;
    for k in 0..60u64 {
        let mut inp = inputs_at(k);
        inp.h_m = 0.010;
        last = c.step(&inp).unwrap();
        let l_expect = if k >= 6 { -0.06 } else { 0.0 };
        let t_expect = if k >= 59 { -0.06 } else { 0.0 };
        for j in 0..4 {
            assert_relative_eq!(last.get(Edge::Leading, j), l_expect, epsilon = 1e-15);
            assert_relative_eq!(last.get(Edge::Trailing, j), t_expect, epsilon = 1e-15);
        }
    }
    assert!(
        last.rad.iter().all(|&v| v < 0.0),
        "positive (downward) heave → negative flaps (the seed's heave is positive up)"
    );
    c.reset();
    // −200 mm (up) asks for +1.2 rad: clamped at +30°.
    for k in 0..60u64 {
        let mut inp = inputs_at(k);
        inp.h_m = -0.200;
        last = c.step(&inp).unwrap();
    }
    for v in last.rad {
        assert_relative_eq!(v, 30f64.to_radians(), epsilon = 1e-15);
    }
}

#[test]
fn decentralized_law_follows_each_sections_local_heave() {
    let local = [0.001, -0.002, 0.003, 0.004];
    let run = |decentralized: bool| {
        let mut c = presets::table_14_3(decentralized, Sections::All)
            .build(TICK_S)
            .unwrap();
        let mut out = FlapSetpoints::ZERO;
        for k in 0..60u64 {
            let mut inp = inputs_at(k);
            inp.h_m = 0.0015; // mean of the local heaves
            inp.local_heave_m = local;
            inp.alpha_rad = 0.05; // must not matter
            out = c.step(&inp).unwrap();
        }
        out
    };
    let dec = run(true);
    let sync = run(false);
    for (j, h_j) in local.iter().enumerate() {
        // The preset's heave is read positive up: the flaps follow −6 h.
        assert_relative_eq!(dec.get(Edge::Leading, j), -6.0 * h_j, epsilon = 1e-15);
        assert_relative_eq!(dec.get(Edge::Trailing, j), -6.0 * h_j, epsilon = 1e-15);
        assert_relative_eq!(sync.get(Edge::Leading, j), -6.0 * 0.0015, epsilon = 1e-15);
        assert_relative_eq!(sync.get(Edge::Trailing, j), -6.0 * 0.0015, epsilon = 1e-15);
    }
}

#[test]
fn section_notation_switches_the_right_flaps() {
    assert_eq!(
        parse_section_notation("A6000").unwrap(),
        [6.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(
        parse_section_notation("A0606").unwrap(),
        [0.0, 6.0, 0.0, 6.0]
    );
    assert_eq!(
        parse_section_notation("A12-12-0-0").unwrap(),
        [12.0, 12.0, 0.0, 0.0]
    );
    for bad in ["6000", "A600", "A60000", "A6x00", "A1-2-3", "A-1-0-0-0"] {
        let e = parse_section_notation(bad).unwrap_err();
        assert!(e.to_string().contains(bad), "{e}");
    }

    let steady = |sections: Sections| {
        let mut c = presets::table_14_3(false, sections).build(TICK_S).unwrap();
        let mut out = FlapSetpoints::ZERO;
        for k in 0..60u64 {
            let mut inp = inputs_at(k);
            inp.h_m = 0.01;
            out = c.step(&inp).unwrap();
        }
        out
    };
    let a6000 = steady(Sections::Seed("A6000".into()));
    // (heave read positive up: −6 rad/m on the +10 mm heave)
    assert_eq!(a6000.rad, [-0.06, 0.0, 0.0, 0.0, -0.06, 0.0, 0.0, 0.0]);
    let a0066 = steady(Sections::Seed("A0066".into()));
    assert_eq!(a0066.rad, [0.0, 0.0, -0.06, -0.06, 0.0, 0.0, -0.06, -0.06]);
    // The notation's number is the gain: 12 on S1 and S2 doubles the flap angle there.
    let a12 = steady(Sections::Seed("A12-12-0-0".into()));
    assert_relative_eq!(a12.rad[0], -0.12, epsilon = 1e-15);
    assert_relative_eq!(a12.rad[5], -0.12, epsilon = 1e-15);
    assert_eq!(a12.rad[2], 0.0);
    let act = steady(Sections::Active([false, true, false, true]));
    assert_eq!(act.rad, [0.0, -0.06, 0.0, -0.06, 0.0, -0.06, 0.0, -0.06]);
    // A bad notation is a configuration error naming the field.
    let err = presets::table_14_3(false, Sections::Seed("A60".into()))
        .build(TICK_S)
        .err()
        .unwrap();
    assert!(err.to_string().contains("sections"), "{err}");
}

fn ramp_lasers(k: u64) -> BoardInputs {
    // L3 goes down 0.5 mm per tick: |L3| = 40.0 at tick 80 (not above), 40.5 at tick 81.
    let mut inp = inputs_at(k);
    inp.lasers_mm = [0.1 * k as f64, 0.0, -0.5 * k as f64, 0.2 * k as f64];
    inp.alpha_rad = 0.01;
    inp
}

#[test]
fn trigger_fires_at_first_tick_above_40_mm_and_not_before() {
    let cfg = ControllerConfig::Triggered(TriggerConfig {
        threshold_mm: 40.0,
        run_inner_before_trigger: true,
        inner: Box::new(pitch_law(2.0, 0.0, (true, false))),
    });
    let mut c = cfg.build(TICK_S).unwrap();
    let mut events = Vec::new();
    for k in 0..100u64 {
        let out = c.step(&ramp_lasers(k)).unwrap();
        c.drain_events(&mut events);
        if k < 81 {
            assert_eq!(out, FlapSetpoints::ZERO, "tick {k}");
            assert!(events.is_empty(), "fired early at {k}");
        } else {
            assert_relative_eq!(out.rad[0], 0.02, epsilon = 1e-15);
        }
    }
    assert_eq!(
        events,
        vec![ControlEvent::Triggered {
            tick: 81,
            t_s: 81.0 * TICK_S,
            laser: 2,
            laser_mm: -40.5,
            threshold_mm: 40.0
        }]
    );
    // Reset re-arms it.
    c.reset();
    events.clear();
    for k in 0..82u64 {
        c.step(&ramp_lasers(k)).unwrap();
    }
    c.drain_events(&mut events);
    assert_eq!(events.len(), 1);
}

#[test]
fn trigger_warm_or_cold_delay_lines() {
    // Inner delay 10 ticks. Warm: the inner law ran before the trigger, so at the trigger
    // tick the flap follows the pitch of 10 ticks earlier. Cold: it starts empty.
    let pitch = |k: u64| 0.001 * k as f64;
    for warm in [true, false] {
        let cfg = ControllerConfig::Triggered(TriggerConfig {
            threshold_mm: 40.0,
            run_inner_before_trigger: warm,
            inner: Box::new(pitch_law(1.0, 0.050, (true, true))),
        });
        let mut c = cfg.build(TICK_S).unwrap();
        for k in 0..100u64 {
            let mut inp = ramp_lasers(k);
            inp.alpha_rad = pitch(k);
            let out = c.step(&inp).unwrap();
            let expect = match (k, warm) {
                (0..81, _) => 0.0,
                (_, true) => pitch(k - 10),
                (81..91, false) => 0.0,
                (_, false) => pitch(k - 10),
            };
            assert_relative_eq!(out.rad[3], expect, epsilon = 1e-15);
        }
    }
}

#[test]
fn fixed_flaps_hold_given_angles() {
    let mut angles = [0.0; 8];
    angles[flap_index(Edge::Trailing, 2)] = -12.0;
    let mut c = ControllerConfig::Fixed(FixedConfig { angles_deg: angles })
        .build(TICK_S)
        .unwrap();
    let out = c.step(&inputs_at(0)).unwrap();
    assert_relative_eq!(out.rad[6], -12f64.to_radians());
    assert_eq!(out.rad.iter().filter(|v| **v != 0.0).count(), 1);
    // Case I of ch. 10 is all flaps at 0.
    let mut c1 = presets::ch10_case(Edges::None).build(TICK_S).unwrap();
    let mut inp = inputs_at(0);
    inp.alpha_rad = 0.1;
    assert_eq!(c1.step(&inp).unwrap(), FlapSetpoints::ZERO);
}

#[test]
fn ch10_cases_control_the_right_edges() {
    for (edges, l, t) in [
        (Edges::Leading, true, false),
        (Edges::Trailing, false, true),
        (Edges::Both, true, true),
    ] {
        let mut c = presets::ch10_case(edges).build(TICK_S).unwrap();
        let mut out = FlapSetpoints::ZERO;
        for k in 0..28u64 {
            let mut inp = inputs_at(k);
            inp.alpha_rad = 0.01;
            out = c.step(&inp).unwrap();
        }
        for j in 0..4 {
            assert_eq!(out.get(Edge::Leading, j) != 0.0, l);
            assert_eq!(out.get(Edge::Trailing, j) != 0.0, t);
        }
        assert_relative_eq!(out.rad.iter().cloned().fold(0.0, f64::max), 0.012);
    }
}

#[test]
fn configuration_checks_name_the_field() {
    // Heave-unit gain on pitch input.
    let mut cfg = pitch_law(1.0, 0.1, (true, true));
    if let ControllerConfig::AmplitudePhase(c) = &mut cfg {
        c.leading.as_mut().unwrap().gain = Gain::RadPerM(6.0);
        c.trailing.as_mut().unwrap().timing = Timing::Delay { delay_s: -0.1 };
    }
    let issues = cfg.check();
    let fields: Vec<&str> = issues.iter().map(|i| i.field.as_str()).collect();
    assert_eq!(fields, vec!["leading.gain", "trailing.timing.delay_s"]);
    assert!(issues[0].message.contains("RadPerRad"));
    let wrapped = ControllerConfig::Triggered(TriggerConfig {
        threshold_mm: -1.0,
        run_inner_before_trigger: true,
        inner: Box::new(cfg),
    });
    let fields: Vec<String> = wrapped.check().into_iter().map(|i| i.field).collect();
    assert_eq!(
        fields,
        vec![
            "threshold_mm",
            "inner.leading.gain",
            "inner.trailing.timing.delay_s"
        ]
    );
    assert!(wrapped.build(TICK_S).is_err());
    let over = ControllerConfig::Fixed(FixedConfig {
        angles_deg: [0.0, 0.0, 31.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    });
    assert_eq!(over.check()[0].field, "angles_deg.2");
}

#[test]
fn non_finite_inputs_are_errors() {
    let mut c = presets::ch10_case(Edges::Both).build(TICK_S).unwrap();
    let mut inp = inputs_at(0);
    inp.local_heave_m[2] = f64::NAN;
    let e = c.step(&inp).unwrap_err();
    assert!(e.to_string().contains("local_heave_m"), "{e}");
}

#[test]
fn configs_round_trip_through_ron_and_parse_by_hand() {
    for cfg in [
        presets::ch10_case(Edges::Leading),
        presets::table_14_2(Edges::Both),
        presets::table_14_3(true, Sections::Seed("A6600".into())),
    ] {
        let text = ron::to_string(&cfg).unwrap();
        let back: ControllerConfig = ron::from_str(&text).unwrap();
        assert_eq!(back, cfg, "{text}");
    }
    let text = "AmplitudePhase((input: Heave, \
                leading: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.030))), \
                trailing: Some((gain: RadPerM(6.0), timing: Delay(delay_s: 0.295))), \
                sections: Seed(\"A6600\"), heave_positive: Up))";
    let parsed: ControllerConfig = ron::from_str(text).unwrap();
    assert_eq!(
        parsed,
        presets::table_14_3(false, Sections::Seed("A6600".into()))
    );
    let bad = "AmplitudePhase((input: Heave, leading: None, trailing: None, gian: 1))";
    let e = ron::from_str::<ControllerConfig>(bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gian"), "{e}");
}

#[test]
fn interface_structs_are_plain_c_layout() {
    // 1 + 4 + 3 + 4 + 8 + 8 + 1 doubles, no padding.
    assert_eq!(std::mem::size_of::<BoardInputs>(), 29 * 8);
    assert_eq!(std::mem::size_of::<FlapSetpoints>(), 8 * 8);
    for i in 0..N_FLAPS {
        let (e, j) = flap_of_index(i);
        assert_eq!(flap_index(e, j), i);
    }
    assert_eq!(FLAP_CHANNELS[flap_index(Edge::Trailing, 0)], "flap_t1");
}
