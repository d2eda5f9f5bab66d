//! A saved `.rrd` holds the documented entity paths, timelines, layout and the logged values;
//! read back with the Rerun decoder of the same SDK version.

mod common;

use std::path::Path;

use recorder::{EventKind, FLAP_NAMES};
use viewer::{
    DeckGeometry, RrdSummary, Sink, TIMELINE_STEP, TIMELINE_TIME, Viewer, ViewerOptions, paths,
    read_rrd_f32x3_rows, read_rrd_f32x4_rows, read_rrd_f64_rows, read_rrd_summary,
};

const N_FRAMES: u64 = 600; // 3 s at 200 Hz
const BATCH: usize = 100;

/// Write the synthetic run to `path` and return its summary.
fn write_run(path: &Path) -> RrdSummary {
    let opts = ViewerOptions {
        batch_frames: BATCH,
        ..Default::default()
    };
    let mut v = Viewer::open(
        &Sink::Save(path.to_path_buf()),
        &common::info(),
        &DeckGeometry::smartbridge(),
        &opts,
    )
    .unwrap();
    v.event(0, EventKind::Release, "released from 25 mm")
        .unwrap();
    for k in 0..N_FRAMES {
        let f = common::frame(k);
        if f.step == 1000 {
            v.event(
                1000,
                EventKind::ControlTrigger,
                "control triggered by laser L2",
            )
            .unwrap();
        }
        v.frame(&f).unwrap();
        if f.step == 2500 {
            // Reported after its frame, as the engine's observer order may do.
            v.event(
                2500,
                EventKind::SafetyTrip,
                "laser L4 beyond 40 mm: wind off",
            )
            .unwrap();
        }
    }
    v.event(2999, EventKind::Note, "end").unwrap();
    v.finish().unwrap();
    read_rrd_summary(path).unwrap()
}

#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one saved file's documented contents, checked in turn"
)]
fn saved_rrd_holds_the_documented_entities_timelines_and_layout() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let s = write_run(&path);

    assert_eq!(s.application_id.as_deref(), Some(viewer::APPLICATION_ID));
    for p in paths::frame_paths() {
        assert!(
            s.has(&p),
            "missing entity {p}; have {:?}",
            s.entities.keys()
        );
    }
    // Per-frame entities: one row per frame on both timelines, sent in batches.
    let mut per_frame = vec![
        paths::DECK.to_string(),
        paths::LASER_BEAMS.into(),
        paths::WIND.into(),
        paths::PLOT_H.into(),
        paths::PLOT_ALPHA.into(),
        paths::PLOT_BETA.into(),
        paths::PLOT_LASERS.into(),
        paths::PLOT_CURRENT.into(),
        paths::PLOT_WIND.into(),
    ];
    for i in 0..FLAP_NAMES.len() {
        per_frame.extend([
            paths::flap_blade(i),
            paths::flap_setpoint(i),
            paths::plot_flap(i),
        ]);
    }
    let last_step = ((N_FRAMES - 1) * common::STEPS_PER_FRAME) as i64;
    for p in &per_frame {
        let e = &s.entities[p.as_str()];
        assert_eq!(e.temporal_rows, N_FRAMES as usize, "{p}");
        assert_eq!(e.step_range, Some((0, last_step)), "{p}");
        assert!(
            e.timelines.contains(TIMELINE_TIME) && e.timelines.contains(TIMELINE_STEP),
            "{p}: {:?}",
            e.timelines
        );
        // Streamed in batches: ⌈600 / 100⌉ chunks of at most 100 rows.
        assert_eq!(e.temporal_chunks, N_FRAMES as usize / BATCH, "{p}");
        assert!(e.max_rows_per_chunk <= BATCH, "{p}");
    }
    // Static scene.
    for p in [
        paths::WORLD,
        paths::REST,
        paths::DECK_BODY,
        paths::DECK_SUPPORT,
        paths::LASER_HEADS,
        paths::SCENARIO,
    ] {
        let e = &s.entities[p];
        assert!(e.static_rows >= 1 && e.temporal_rows == 0, "{p}: {e:?}");
    }
    assert!(
        s.entities[paths::DECK_BODY.trim_start_matches('/')]
            .components
            .contains("Boxes3D:half_sizes")
    );
    assert!(
        s.entities[paths::DECK]
            .components
            .contains("Transform3D:quaternion")
    );
    for i in 0..FLAP_NAMES.len() {
        // Hinge offset static on the flap entity; the turning on its child.
        let hinge = &s.entities[paths::flap(i).as_str()];
        assert!(hinge.static_rows >= 1 && hinge.temporal_rows == 0);
        assert!(hinge.components.contains("Transform3D:translation"));
        assert!(
            s.entities[paths::flap_blade(i).as_str()]
                .components
                .contains("Boxes3D:half_sizes")
        );
    }
    // Events: four text-log lines and a marker per kind on the heave plot.
    assert_eq!(s.entities[paths::EVENTS].temporal_rows, 4);
    assert!(
        s.entities[paths::EVENTS]
            .components
            .contains("TextLog:text")
    );
    for k in [
        EventKind::Release,
        EventKind::ControlTrigger,
        EventKind::SafetyTrip,
        EventKind::Note,
    ] {
        let e = &s.entities[paths::event_marker(k).as_str()];
        assert_eq!(e.temporal_rows, 1, "{k:?}");
        assert!(e.components.contains("SeriesPoints:markers"));
    }
    // The default layout travels in the file and is activated.
    assert!(s.has_blueprint && s.blueprint_activated);
    assert!(
        s.blueprint_entities.contains("viewport"),
        "{:?}",
        s.blueprint_entities
    );
    assert!(
        s.blueprint_entities
            .iter()
            .filter(|p| p.starts_with("view/"))
            .count()
            >= 11
    );
    // A legend setting for each time-series view: hidden on the two flap plots and the small
    // plots (currents, wind, lasers), top right on heave, pitch and roll.
    assert_eq!(
        s.blueprint_entities
            .iter()
            .filter(|p| p.ends_with(&format!("/{}", viewer::blueprint::PLOT_LEGEND)))
            .count(),
        8,
        "{:?}",
        s.blueprint_entities
    );
}

#[test]
fn values_read_back_match_the_frames_and_the_conventions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    write_run(&path);

    // Heave plot: true and laser-derived heave in mm, exactly the frame's values.
    let h = read_rrd_f64_rows(&path, paths::PLOT_H, "Scalars:scalars").unwrap();
    assert_eq!(h.len(), N_FRAMES as usize);
    for (k, (step, v)) in h.iter().enumerate() {
        let f = common::frame(k as u64);
        assert_eq!(*step, f.step as i64);
        assert_eq!(v, &vec![f.deck.h_m * 1e3, f.derived.h_m * 1e3]);
    }
    // Flap plot: set-point and angle in degrees.
    let fl = read_rrd_f64_rows(&path, &paths::plot_flap(5), "Scalars:scalars").unwrap();
    let f = common::frame(400);
    assert_eq!(
        fl[400].1,
        vec![
            f.flaps[5].setpoint_rad.to_degrees(),
            f.flaps[5].angle_rad.to_degrees()
        ]
    );

    // Deck pose: translating and rotating a laser point (x, y, 0) with the read-back
    // transform lands on w = h + x α + y β (docs/conventions.md), to first order.
    let tr = read_rrd_f32x3_rows(&path, paths::DECK, "Transform3D:translation").unwrap();
    let q = read_rrd_f32x4_rows(&path, paths::DECK, "Transform3D:quaternion").unwrap();
    assert_eq!((tr.len(), q.len()), (N_FRAMES as usize, N_FRAMES as usize));
    let mut worst = 0.0f64;
    for k in 0..N_FRAMES as usize {
        let f = common::frame(k as u64);
        let t = tr[k].1[0];
        assert_eq!((t[0], t[1]), (0.0, 0.0));
        assert!((f64::from(t[2]) - f.deck.h_m).abs() < 1e-8);
        let [x, y, z, w] = q[k].1[0].map(f64::from);
        let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        for (lx, ly) in common::LASERS {
            let p = rot * nalgebra::Vector3::new(lx, ly, 0.0);
            let w_exact = f.deck.h_m + lx * f.deck.alpha_rad + ly * f.deck.beta_rad;
            worst = worst.max((p.z + f64::from(t[2]) - w_exact).abs());
        }
    }
    // The rotation's z is x sin α cos β + y sin β: the rest is third order,
    // |x| (α³/6 + α β²/2) + |y| β³/6 ≈ 2 µm with α ≤ 0.03, β ≤ 0.004 (plus f32 rounding).
    assert!(worst < 5e-6, "worst {worst} m");
    assert!(worst > 0.0);

    // Trailing flap t1 (index 4): its read-back rotation turns the free (downwind) edge down
    // for a positive angle (docs/conventions.md).
    let qt = read_rrd_f32x4_rows(&path, &paths::flap_blade(4), "Transform3D:quaternion").unwrap();
    let mut checked = 0;
    for (k, (_, qs)) in qt.iter().enumerate() {
        let ang = common::frame(k as u64).flaps[4].angle_rad;
        if ang.abs() < 1e-3 {
            continue;
        }
        let [x, y, z, w] = qs[0].map(f64::from);
        let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let edge = rot * nalgebra::Vector3::new(0.12, 0.0, 0.0);
        assert!(
            (edge.z - 0.12 * ang.sin()).abs() < 1e-6,
            "{k}: {} vs {}",
            edge.z,
            0.12 * ang.sin()
        );
        checked += 1;
    }
    assert!(checked > 100);

    // Markers: at the heave of the first frame at or after the event.
    let m = read_rrd_f64_rows(
        &path,
        &paths::event_marker(EventKind::Release),
        "Scalars:scalars",
    )
    .unwrap();
    assert_eq!(m, vec![(0, vec![common::frame(0).deck.h_m * 1e3])]);
    let m = read_rrd_f64_rows(
        &path,
        &paths::event_marker(EventKind::ControlTrigger),
        "Scalars:scalars",
    )
    .unwrap();
    assert_eq!(m, vec![(1000, vec![common::frame(200).deck.h_m * 1e3])]);
    let m = read_rrd_f64_rows(
        &path,
        &paths::event_marker(EventKind::SafetyTrip),
        "Scalars:scalars",
    )
    .unwrap();
    assert_eq!(m, vec![(2500, vec![common::frame(500).deck.h_m * 1e3])]);

    // Wind arrows: length ∝ the local wind, k = 0.03 m per m/s by default.
    let a = read_rrd_f32x3_rows(&path, paths::WIND, "Arrows3D:vectors").unwrap();
    assert_eq!(a[0].1.len(), 4);
    for (j, v) in a[0].1.iter().enumerate() {
        let u = common::frame(0).wind.section_mps[j];
        assert!((f64::from(v[0]) - 0.03 * u).abs() < 1e-6 && v[1] == 0.0 && v[2] == 0.0);
    }
}

#[test]
fn reading_a_file_that_is_not_rrd_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.rrd");
    std::fs::write(&path, b"not an rrd file at all").unwrap();
    let e = read_rrd_summary(&path).unwrap_err();
    assert!(e.to_string().contains("x.rrd"), "{e}");
    assert!(read_rrd_summary(&dir.path().join("missing.rrd")).is_err());
}

#[test]
fn an_mcap_recording_replays_into_the_same_rrd_content() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("run.mcap");
    let mut r = recorder::Recorder::create(
        &mcap,
        &common::info(),
        &recorder::RecorderOptions::default(),
    )
    .unwrap();
    r.write_event(0, EventKind::Release, "released").unwrap();
    for k in 0..250 {
        r.write_frame(&common::frame(k)).unwrap();
        if k == 200 {
            r.write_event(1000, EventKind::SafetyTrip, "wind off")
                .unwrap();
        }
    }
    r.finish().unwrap();

    let rrd = dir.path().join("run.rrd");
    let stats = viewer::replay_recording(
        &mcap,
        &Sink::Save(rrd.clone()),
        &DeckGeometry::smartbridge(),
        &ViewerOptions::default(),
    )
    .unwrap();
    assert_eq!(
        stats,
        viewer::ReplayStats {
            frames: 250,
            events: 2,
            complete: true
        }
    );
    let s = read_rrd_summary(&rrd).unwrap();
    for p in paths::frame_paths() {
        assert!(s.has(&p), "{p}");
    }
    assert_eq!(s.entities[paths::PLOT_H].temporal_rows, 250);
    assert_eq!(s.entities[paths::EVENTS].temporal_rows, 2);
    // The MCAP's JSON round trip keeps f64 exactly (float_roundtrip).
    let h = read_rrd_f64_rows(&rrd, paths::PLOT_H, "Scalars:scalars").unwrap();
    assert_eq!(h[123].1[0], common::frame(123).deck.h_m * 1e3);
}
