//! Safety switch (ch. 5, ch. 14): the wind is switched off when any laser displacement
//! exceeds 40 mm. The same threshold test is the seed's control trigger in ch. 14 ("control
//! triggered when any laser exceeds 40 mm"), so the helper is usable for both.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

pub use smartbridge::N_LASERS;

/// Threshold configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Trip when |L_i| exceeds this, mm (seed: 40 mm).
    #[serde(default = "default_threshold_mm")]
    pub threshold_mm: f64,
}

fn default_threshold_mm() -> f64 {
    40.0
}

impl SafetyConfig {
    /// Check the threshold (finite and > 0).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.threshold_mm.is_finite() && self.threshold_mm > 0.0 {
            Ok(())
        } else {
            Err(ConfigError {
                part: "safety",
                field: "threshold_mm".into(),
                message: format!("must be > 0, found {}", self.threshold_mm),
            })
        }
    }
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            threshold_mm: default_threshold_mm(),
        }
    }
}

/// The record of a trip (the switch's dynamic state, [`sim_core::Snapshot::State`] of
/// [`SafetySwitch`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trip {
    /// Step at which it tripped.
    pub step: u64,
    /// Index (0-based: 0 = L1) of the first laser beyond the threshold.
    pub laser: usize,
    /// That laser's value, m.
    pub value_m: f64,
}

/// A latching threshold switch on the four laser readings.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetySwitch {
    threshold_m: f64,
    trip: Option<Trip>,
}

impl sim_core::Snapshot for SafetySwitch {
    type State = Option<Trip>;
    fn snapshot(&self) -> Self::State {
        self.trip
    }
    fn restore(&mut self, state: &Self::State) -> Result<(), sim_core::RestoreError> {
        self.trip = *state;
        Ok(())
    }
}

impl SafetySwitch {
    /// A switch with the configured threshold, not tripped.
    pub fn new(cfg: &SafetyConfig) -> Self {
        Self {
            threshold_m: cfg.threshold_mm * 1e-3,
            trip: None,
        }
    }

    /// Threshold, m.
    pub fn threshold_m(&self) -> f64 {
        self.threshold_m
    }

    /// Index of the first laser whose magnitude exceeds the threshold (strictly), if any.
    /// Lasers in m, positive down (conventions). A non-finite reading counts as exceeding.
    #[inline]
    pub fn exceeding(&self, lasers_m: &[f64; N_LASERS]) -> Option<usize> {
        lasers_m
            .iter()
            .position(|v| !v.is_finite() || v.abs() > self.threshold_m)
    }

    /// Check the readings at `step`; returns `true` only at the step where the switch trips.
    /// Once tripped it stays tripped until [`SafetySwitch::reset`].
    #[inline]
    pub fn update(&mut self, step: u64, lasers_m: &[f64; N_LASERS]) -> bool {
        if self.trip.is_some() {
            return false;
        }
        match self.exceeding(lasers_m) {
            Some(laser) => {
                self.trip = Some(Trip {
                    step,
                    laser,
                    value_m: lasers_m[laser],
                });
                true
            }
            None => false,
        }
    }

    /// The trip, if tripped.
    #[inline]
    pub fn trip(&self) -> Option<Trip> {
        self.trip
    }

    /// Clear the trip.
    pub fn reset(&mut self) {
        self.trip = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_above_40_mm_and_latches() {
        let mut s = SafetySwitch::new(&SafetyConfig::default());
        assert_eq!(s.threshold_m(), 0.040);
        assert!(!s.update(0, &[0.039, -0.039, 0.0399, 0.040]));
        assert_eq!(s.trip(), None);
        assert!(s.update(7, &[0.0, 0.0, -0.0401, 0.05]));
        assert_eq!(
            s.trip(),
            Some(Trip {
                step: 7,
                laser: 2,
                value_m: -0.0401
            })
        );
        // latching: no new trip, the first one is kept
        assert!(!s.update(8, &[0.1, 0.0, 0.0, 0.0]));
        assert_eq!(s.trip().unwrap().step, 7);
        s.reset();
        assert!(s.update(9, &[f64::NAN, 0.0, 0.0, 0.0]));
    }
}
