//! The channels a campaign compares, fits and reports: their names, units and labels, and
//! how a processed run is read as those channels.

/// The compared channels, in report order: the deck's h (m), α (rad), β (rad) derived from
/// the lasers (Eq 5.2), and the eight measured flap angles (rad) `flap_l1..flap_t4`.
pub const CHANNELS: [&str; 11] = [
    "h", "alpha", "beta", "flap_l1", "flap_l2", "flap_l3", "flap_l4", "flap_t1", "flap_t2",
    "flap_t3", "flap_t4",
];

/// Index of the first flap channel in [`CHANNELS`] (h, α, β come first).
pub const FIRST_FLAP_CHANNEL: usize = 3;

/// The unit of each entry of [`CHANNELS`] as stored in the report.
pub const CHANNEL_UNITS: [&str; 11] = [
    "m", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad", "rad",
];

/// The plain name of a channel for sentences ("heave", "pitch", "roll", "flap l1").
pub fn channel_label(name: &str) -> String {
    match name {
        "h" => "heave".into(),
        "alpha" => "pitch".into(),
        "beta" => "roll".into(),
        other => other.replace('_', " "),
    }
}

/// The compared channels of a run's positions `q` (h, α, β) and flap angles (rad), in
/// [`CHANNELS`] order (of a [`measurements::Processed`] or [`measurements::Positions`]).
pub fn channels_of<'a>(q: &'a [Vec<f64>; 3], flaps_rad: &'a [Vec<f64>; 8]) -> Vec<&'a [f64]> {
    let mut v: Vec<&[f64]> = q.iter().map(Vec::as_slice).collect();
    v.extend(flaps_rad.iter().map(Vec::as_slice));
    debug_assert_eq!(v.len(), CHANNELS.len());
    v
}
