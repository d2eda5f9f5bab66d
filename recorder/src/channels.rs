//! Channels of a recording: topic names, JSON message bodies and their JSON schemas.
//!
//! Every message is a JSON object (MCAP message encoding `json`) described by a
//! `jsonschema` schema, so standard MCAP tools and Foxglove can plot the fields. Every
//! time-series message carries `step` (the engine's integer step counter) and `t_s`
//! (`step × step_ns`, s); its MCAP log and publish times are the same instant in ns.
//! recorder/README.md documents the channels for users.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::frame::{DeckSample, DerivedSample, Event, FlapSample, WindSample};

/// Run header: scenario text and time base (first message of every recording).
pub const TOPIC_SCENARIO: &str = "/scenario";
/// True deck state.
pub const TOPIC_DECK: &str = "/deck/state";
/// Quantized laser readings.
pub const TOPIC_LASERS: &str = "/sensors/lasers";
/// Deck state as derived by the rig from the lasers.
pub const TOPIC_DERIVED: &str = "/sensors/derived";
/// The eight flap actuators.
pub const TOPIC_FLAPS: &str = "/flaps";
/// Deck pose as a `foxglove.FrameTransform`.
pub const TOPIC_TF: &str = "/tf";
/// Wind.
pub const TOPIC_WIND: &str = "/wind";
/// Run events.
pub const TOPIC_EVENTS: &str = "/events";
/// One summary object at the end of the run.
pub const TOPIC_SUMMARY: &str = "/summary";

/// Parent frame of the deck pose: the tunnel, with flutterlab's axes (x downwind, y from
/// wall side A to B, z down), origin at the deck's centre of rotation at rest.
pub const FRAME_TUNNEL: &str = "tunnel";
/// Child frame of the deck pose: the deck.
pub const FRAME_DECK: &str = "deck";

/// Body of `/scenario`: identifies the run and stores the scenario text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioMsg {
    /// Scenario name.
    pub name: String,
    /// Format of `text` (e.g. `ron`).
    pub format: String,
    /// The scenario file's text, verbatim.
    pub text: String,
    /// Duration of one engine step, ns (time = step × step_ns).
    pub step_ns: u64,
    /// Version of the recorder crate that wrote the file.
    pub recorder_version: String,
}

/// A time-stamped body: `step`, `t_s` and the fields of `T`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stamped<T> {
    /// Engine step counter.
    pub step: u64,
    /// Simulation time, s.
    pub t_s: f64,
    /// The sample.
    #[serde(flatten)]
    pub data: T,
}

/// Body of `/sensors/lasers`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct LasersMsg {
    /// Laser L1 (upwind, side A), mm, positive down, quantized.
    pub L1_mm: f64,
    /// Laser L2 (downwind, side A), mm.
    pub L2_mm: f64,
    /// Laser L3 (upwind, side B), mm.
    pub L3_mm: f64,
    /// Laser L4 (downwind, side B), mm.
    pub L4_mm: f64,
}

/// Body of `/flaps`: one object per flap, named as in [`crate::FLAP_NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlapsMsg {
    /// Leading flap, section S1.
    pub l1: FlapSample,
    /// Leading flap, section S2.
    pub l2: FlapSample,
    /// Leading flap, section S3.
    pub l3: FlapSample,
    /// Leading flap, section S4.
    pub l4: FlapSample,
    /// Trailing flap, section S1.
    pub t1: FlapSample,
    /// Trailing flap, section S2.
    pub t2: FlapSample,
    /// Trailing flap, section S3.
    pub t3: FlapSample,
    /// Trailing flap, section S4.
    pub t4: FlapSample,
}

impl FlapsMsg {
    /// From the frame's array (order l1..l4, t1..t4).
    pub fn from_array(f: &[FlapSample; 8]) -> Self {
        Self {
            l1: f[0],
            l2: f[1],
            l3: f[2],
            l4: f[3],
            t1: f[4],
            t2: f[5],
            t3: f[6],
            t4: f[7],
        }
    }

    /// Back to the frame's array.
    pub fn to_array(&self) -> [FlapSample; 8] {
        [
            self.l1, self.l2, self.l3, self.l4, self.t1, self.t2, self.t3, self.t4,
        ]
    }
}

/// Body of `/events`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventMsg {
    /// Simulation time, s.
    pub t_s: f64,
    /// The event (step, kind, text).
    #[serde(flatten)]
    pub event: Event,
}

/// `foxglove.Time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FoxgloveTime {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds within the second.
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (scalar part).
    pub w: f64,
}

/// Body of `/tf` (`foxglove.FrameTransform`); written only (the reader rebuilds frames
/// from `/deck/state`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameTransformMsg {
    /// Time of the pose.
    pub timestamp: FoxgloveTime,
    /// Always [`FRAME_TUNNEL`].
    pub parent_frame_id: &'static str,
    /// Always [`FRAME_DECK`].
    pub child_frame_id: &'static str,
    /// (0, 0, h): the deck's centre of rotation moves down by h.
    pub translation: Vector3,
    /// Pitch α about −y, then roll β about +x: q = q_x(β) ⊗ q_y(−α).
    pub rotation: Quaternion,
}

impl FrameTransformMsg {
    /// The deck pose of a true deck sample at `log_time_ns`.
    ///
    /// A deck point (x, y, 0) ends at z ≈ h + x α + y β (docs/conventions.md).
    pub fn from_deck(deck: &DeckSample, log_time_ns: u64) -> Self {
        // q_y(−α) = (0, sin(−α/2), 0, cos(α/2)); q_x(β) = (sin(β/2), 0, 0, cos(β/2)).
        let (sa, ca) = (-deck.alpha_rad / 2.0).sin_cos();
        let (sb, cb) = (deck.beta_rad / 2.0).sin_cos();
        // Hamilton product q_x ⊗ q_y: (w1 w2, x1 w2, w1 y2, x1 y2) for these axes.
        let rotation = Quaternion {
            x: sb * ca,
            y: cb * sa,
            z: sb * sa,
            w: cb * ca,
        };
        Self {
            timestamp: FoxgloveTime {
                sec: log_time_ns / 1_000_000_000,
                nsec: (log_time_ns % 1_000_000_000) as u32,
            },
            parent_frame_id: FRAME_TUNNEL,
            child_frame_id: FRAME_DECK,
            translation: Vector3 {
                x: 0.0,
                y: 0.0,
                z: deck.h_m,
            },
            rotation,
        }
    }
}

/// Static description of a channel: topic, schema name and JSON schema.
pub struct ChannelSpec {
    /// Topic.
    pub topic: &'static str,
    /// Schema name (`foxglove.FrameTransform` for the pose).
    pub schema_name: &'static str,
    /// JSON schema of the message body.
    pub schema: Value,
}

fn num(desc: &str) -> Value {
    json!({ "type": "number", "description": desc })
}

fn int(desc: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": desc })
}

fn arr4(desc: &str) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "minItems": 4, "maxItems": 4,
            "description": desc })
}

fn object(title: &str, desc: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let mut map = serde_json::Map::new();
    for (k, v) in props {
        map.insert(k.to_string(), v);
    }
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": desc,
        "type": "object",
        "properties": Value::Object(map),
        "required": required,
    })
}

fn stamp() -> Vec<(&'static str, Value)> {
    vec![
        ("step", int("engine step counter")),
        ("t_s", num("simulation time, s (step × step_ns)")),
    ]
}

fn flap_schema() -> Value {
    json!({
        "type": "object",
        "properties": {
            "setpoint_rad": num("angle set-point, rad"),
            "angle_rad": num("true flap angle, rad, positive in the sense of positive pitch"),
            "measured_angle_rad": num("encoder angle (quantized), rad"),
            "rate_rad_s": num("true flap rate, rad/s"),
            "current_a": num("motor current, A"),
            "voltage_v": num("motor voltage, V"),
        },
        "required": ["setpoint_rad", "angle_rad", "measured_angle_rad", "rate_rad_s",
                     "current_a", "voltage_v"],
    })
}

/// All channels in the order they are registered in a file.
#[expect(
    clippy::too_many_lines,
    reason = "a table: one entry per recorded channel"
)]
pub fn channel_specs() -> Vec<ChannelSpec> {
    let with_stamp = |extra: Vec<(&'static str, Value)>| {
        let mut v = stamp();
        v.extend(extra);
        v
    };
    vec![
        ChannelSpec {
            topic: TOPIC_SCENARIO,
            schema_name: "flutterlab.Scenario",
            schema: object(
                "flutterlab.Scenario",
                "run header: scenario text and time base",
                vec![
                    (
                        "name",
                        json!({"type": "string", "description": "scenario name"}),
                    ),
                    (
                        "format",
                        json!({"type": "string", "description": "format of text"}),
                    ),
                    (
                        "text",
                        json!({"type": "string", "description": "scenario file text"}),
                    ),
                    ("step_ns", int("duration of one engine step, ns")),
                    ("recorder_version", json!({"type": "string"})),
                ],
            ),
        },
        ChannelSpec {
            topic: TOPIC_DECK,
            schema_name: "flutterlab.DeckState",
            schema: object(
                "flutterlab.DeckState",
                "true deck state",
                with_stamp(vec![
                    ("h_m", num("heave, m, positive down")),
                    ("alpha_rad", num("pitch, rad, positive nose-up")),
                    ("beta_rad", num("roll, rad, positive side B down")),
                    ("h_dot_m_s", num("heave rate, m/s")),
                    ("alpha_dot_rad_s", num("pitch rate, rad/s")),
                    ("beta_dot_rad_s", num("roll rate, rad/s")),
                ]),
            ),
        },
        ChannelSpec {
            topic: TOPIC_LASERS,
            schema_name: "flutterlab.Lasers",
            schema: object(
                "flutterlab.Lasers",
                "laser readings, quantized to 0.1 mm, positive down",
                with_stamp(vec![
                    ("L1_mm", num("L1 upwind side A, mm")),
                    ("L2_mm", num("L2 downwind side A, mm")),
                    ("L3_mm", num("L3 upwind side B, mm")),
                    ("L4_mm", num("L4 downwind side B, mm")),
                ]),
            ),
        },
        ChannelSpec {
            topic: TOPIC_DERIVED,
            schema_name: "flutterlab.DerivedState",
            schema: object(
                "flutterlab.DerivedState",
                "deck state derived from the lasers (Eq 5.2)",
                with_stamp(vec![
                    ("h_m", num("derived heave, m")),
                    ("alpha_rad", num("derived pitch, rad")),
                    ("beta_rad", num("derived roll, rad")),
                    ("local_heave_m", arr4("local heave of sections S1..S4, m")),
                ]),
            ),
        },
        ChannelSpec {
            topic: TOPIC_FLAPS,
            schema_name: "flutterlab.Flaps",
            schema: object(
                "flutterlab.Flaps",
                "the eight flap actuators",
                with_stamp(
                    crate::frame::FLAP_NAMES
                        .iter()
                        .map(|n| (*n, flap_schema()))
                        .collect(),
                ),
            ),
        },
        ChannelSpec {
            topic: TOPIC_TF,
            schema_name: "foxglove.FrameTransform",
            schema: frame_transform_schema(),
        },
        ChannelSpec {
            topic: TOPIC_WIND,
            schema_name: "flutterlab.Wind",
            schema: object(
                "flutterlab.Wind",
                "wind speeds",
                with_stamp(vec![
                    ("mean_mps", num("mean wind speed of the run, m/s")),
                    ("pitot_mps", num("pitot tube reading, m/s")),
                    ("section_mps", arr4("wind at sections S1..S4, m/s")),
                ]),
            ),
        },
        ChannelSpec {
            topic: TOPIC_EVENTS,
            schema_name: "flutterlab.Event",
            schema: object(
                "flutterlab.Event",
                "run event",
                with_stamp(vec![
                    (
                        "kind",
                        json!({"type": "string",
                               "enum": ["release", "control_trigger", "safety_trip", "abort", "note"]}),
                    ),
                    ("text", json!({"type": "string"})),
                ]),
            ),
        },
        ChannelSpec {
            topic: TOPIC_SUMMARY,
            schema_name: "flutterlab.Summary",
            schema: json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "title": "flutterlab.Summary",
                "description": "end-of-run summary (free-form object written by the engine)",
                "type": "object",
            }),
        },
    ]
}

fn frame_transform_schema() -> Value {
    let vec3 = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}});
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": {"type": "object", "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": vec3,
            "rotation": quat,
        }
    })
}

/// Bodies of the per-frame channels, typed.
pub type DeckMsg = Stamped<DeckSample>;
/// Body of `/sensors/lasers`, stamped.
pub type StampedLasers = Stamped<LasersMsg>;
/// Body of `/sensors/derived`, stamped.
pub type DerivedMsg = Stamped<DerivedSample>;
/// Body of `/flaps`, stamped.
pub type StampedFlaps = Stamped<FlapsMsg>;
/// Body of `/wind`, stamped.
pub type WindMsg = Stamped<WindSample>;
