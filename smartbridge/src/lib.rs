//! smartbridge: the vocabulary of the SmartBridge rig that every crate shares — how many
//! sections, flaps and lasers it has, which edge a flap is on, where a flap sits in the
//! eight-element arrays, what the flaps are called, and the amplitude-gain / time-delay
//! flap law (its input and its parameters). One definition of each; the crates
//! that need them (controllers, flutter, measurements, recorder, viewer, plant, rig) use
//! these. Also [`chain_text`], the user's text of an error with all its causes.
//!
//! ```
//! use smartbridge::{Edge, FLAP_NAMES, flap_index, flap_of_index};
//! let i = flap_index(Edge::Trailing, 2);
//! assert_eq!(FLAP_NAMES[i], "t3");
//! assert_eq!(flap_of_index(i), (Edge::Trailing, 2));
//! ```

#![warn(missing_docs)]

use serde::{Deserialize, Serialize};

mod error;
pub use error::chain_text;

/// Number of spanwise sections S1..S4 (numbered from wall side A to side B).
pub const N_SECTIONS: usize = 4;
/// Number of flaps: a leading and a trailing flap per section.
pub const N_FLAPS: usize = 2 * N_SECTIONS;
/// Number of laser displacement sensors L1..L4.
pub const N_LASERS: usize = 4;

/// A flap edge. The leading flap is upwind, the trailing flap downwind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Edge {
    /// The upwind flap of a section.
    Leading,
    /// The downwind flap of a section.
    Trailing,
}

impl Edge {
    /// Both edges, leading first (the array order).
    pub const BOTH: [Edge; 2] = [Edge::Leading, Edge::Trailing];

    /// The direction of the flap's free edge along the wind: +1 for a trailing flap (free
    /// edge downwind, +x), −1 for a leading flap (free edge upwind, −x).
    #[inline]
    pub fn free_edge_sign(self) -> f64 {
        match self {
            Edge::Leading => -1.0,
            Edge::Trailing => 1.0,
        }
    }
}

/// Index of a flap in the 8-element arrays: `l1..l4` are 0..3, `t1..t4` are 4..7.
/// `section` is 0-based (S1 is 0). Panics if `section >= N_SECTIONS`.
#[inline]
pub const fn flap_index(edge: Edge, section: usize) -> usize {
    assert!(section < N_SECTIONS);
    match edge {
        Edge::Leading => section,
        Edge::Trailing => N_SECTIONS + section,
    }
}

/// Edge and 0-based section of flap `index` (inverse of [`flap_index`]).
pub const fn flap_of_index(index: usize) -> (Edge, usize) {
    assert!(index < N_FLAPS);
    if index < N_SECTIONS {
        (Edge::Leading, index)
    } else {
        (Edge::Trailing, index - N_SECTIONS)
    }
}

/// The flaps' short names in array order: `l1..l4` leading, `t1..t4` trailing (recording
/// topics, report labels).
pub const FLAP_NAMES: [&str; N_FLAPS] = ["l1", "l2", "l3", "l4", "t1", "t2", "t3", "t4"];

/// The flaps' channel names in array order, `flap_` and the short name (`flap_l1`..`flap_t4`:
/// rig-table columns without their unit, campaign channels, plugin diagnostics).
pub const FLAP_CHANNELS: [&str; N_FLAPS] = [
    "flap_l1", "flap_l2", "flap_l3", "flap_l4", "flap_t1", "flap_t2", "flap_t3", "flap_t4",
];

/// Which deck signal drives an amplitude-gain / time-delay flap law: the x(t) of Eq 10.1,
/// 13.1 and 13.2. Scenario files, campaign manifests and the flutter solvers all spell it
/// this way (`Pitch`, `Heave`, `LocalHeave`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LawInput {
    /// Deck pitch α from the lasers (Eq 10.1, 13.1 with x = α). Gain unit: rad/rad.
    #[default]
    Pitch,
    /// Deck heave h from the lasers, the same for all sections (synchronized law, Eq 13.1
    /// with x = h). Gain unit: rad/m.
    Heave,
    /// Each section's local heave h_j = h + y_j β (decentralized law, Eq 13.2). Gain unit:
    /// rad/m.
    LocalHeave,
}

impl LawInput {
    /// The scenario schema's name of the gain unit this input needs (`controllers::Gain`).
    pub fn gain_unit(self) -> &'static str {
        match self {
            LawInput::Pitch => "RadPerRad",
            LawInput::Heave | LawInput::LocalHeave => "RadPerM",
        }
    }

    /// The input's name in sentences and labels: `pitch`, `heave`, `local-heave`.
    pub fn name(self) -> &'static str {
        match self {
            LawInput::Pitch => "pitch",
            LawInput::Heave => "heave",
            LawInput::LocalHeave => "local-heave",
        }
    }

    /// True for the two heave inputs.
    pub fn is_heave(self) -> bool {
        matches!(self, LawInput::Heave | LawInput::LocalHeave)
    }
}

/// The amplitude-gain / time-delay flap law of Eq 10.1: flap(t) = gain · input(t − delay_s),
/// flap in rad. A campaign case's law, and one edge's law in the eigen solver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelayedLaw {
    /// The input signal.
    pub input: LawInput,
    /// Amplitude gain A: rad/rad (pitch input) or rad/m (heave inputs). Signed: a negative
    /// gain is a 180° phase shift at every frequency (including ω = 0, which no delay gives).
    pub gain: f64,
    /// Time delay τ, s (≥ 0; the phase lag at ω is ω τ, Eq 10.2).
    pub delay_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_names_agree() {
        for i in 0..N_FLAPS {
            let (e, s) = flap_of_index(i);
            assert_eq!(flap_index(e, s), i);
            assert_eq!(FLAP_CHANNELS[i], format!("flap_{}", FLAP_NAMES[i]));
            let edge = if e == Edge::Leading { 'l' } else { 't' };
            assert_eq!(FLAP_NAMES[i], format!("{edge}{}", s + 1));
        }
    }
}
