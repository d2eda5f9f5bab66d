//! smartbridge: the vocabulary of the SmartBridge rig that every crate shares — how many
//! sections, flaps and lasers it has, which edge a flap is on, where a flap sits in the
//! eight-element arrays, and what the flaps are called. One definition of each; the crates
//! that need them (controllers, flutter, measurements, recorder, viewer, plant, rig) use
//! these.
//!
//! ```
//! use smartbridge::{Edge, FLAP_NAMES, flap_index, flap_of_index};
//! let i = flap_index(Edge::Trailing, 2);
//! assert_eq!(FLAP_NAMES[i], "t3");
//! assert_eq!(flap_of_index(i), (Edge::Trailing, 2));
//! ```

use serde::{Deserialize, Serialize};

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
