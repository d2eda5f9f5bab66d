//! Pull-up release initial conditions (ch. 5.1.2, Fig 5.4).
//!
//! The pull-up system has four electromagnets latching onto the support bars; we assume they
//! pull at the laser positions (the loop is closed on the laser readings). A release starts
//! from the static deflection under the pull:
//! * `Heave`: all four magnets pull equally → pure heave, h = −height (up is negative w);
//! * `Edge`: the two magnets of one edge (upwind: L1 and L3) → a point force at (∓d/2, 0);
//! * `Corner`: one magnet (at L1..L4) → a point force at that corner;
//! * `Point`: a point force anywhere.
//!
//! For a point force F at (x_p, y_p) the generalized force is F [1, x_p, y_p] and the
//! displacement is u = K⁻¹ F [1, x_p, y_p] over the unlocked DOFs (a locked DOF stays at 0),
//! scaled so that w(x_p, y_p) = h + x_p α + y_p β = −height. Velocities and lag states start
//! at zero. Mirrors: downwind edge (α → −α), the other corners (α and/or β → −).
//!
//! So `Edge` and `Corner` name where the magnets pull, not a shape: the deck takes the static
//! deflection of the springs under that point force, and only the pulled lasers read the
//! height (an `Edge(Upwind, 25 mm)` release puts L1 and L3 at −25 mm and L2, L4 where the
//! pitch-to-heave stiffness ratio puts them).
//! * `Lasers`: the deck at rest where the four lasers read the given values (positive down,
//!   as the lasers and Eq 5.2): the start state of a measured run taken from its record.
//!
//! [`PreRelease`] says what the control board did while the deck was held.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{PlantError, Result, finite};
use crate::model::AeroelasticDeck;
use crate::sensors::LaserArray;
use crate::structure::{DeckStructure, HEAVE};

/// Which edge is pulled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Edge {
    /// The upwind (leading) edge, magnets at L1 and L3.
    Upwind,
    /// The downwind (trailing) edge, magnets at L2 and L4.
    Downwind,
}

/// Which corner is pulled, named by its laser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Corner {
    /// Upwind, side A.
    L1,
    /// Downwind, side A.
    L2,
    /// Upwind, side B.
    L3,
    /// Downwind, side B.
    L4,
}

/// A pull-up release (Fig 5.4); heights are positive upward, in mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Release {
    /// Pure heave: the deck lifted by `height_mm`.
    Heave {
        /// Lift, mm (positive up).
        height_mm: f64,
    },
    /// One edge pulled up (heave + pitch; the seed's identification runs: upwind, 25 mm).
    Edge {
        /// Which edge.
        edge: Edge,
        /// Lift at the edge's lasers, mm (positive up).
        height_mm: f64,
    },
    /// One corner pulled up (heave + pitch + roll).
    Corner {
        /// Which corner.
        corner: Corner,
        /// Lift at that laser, mm (positive up).
        height_mm: f64,
    },
    /// A point force anywhere on the deck.
    Point {
        /// x of the pull, m.
        x_m: f64,
        /// y of the pull, m.
        y_m: f64,
        /// Lift at the pull point, mm (positive up).
        height_mm: f64,
    },
    /// The deck at rest where the lasers L1..L4 read `readings_mm` (mm, **positive down**
    /// as the lasers read; (h, α, β) by Eq 5.2 at the nominal laser positions). A measured
    /// run's own start state ([`Release::from_laser_record`]).
    Lasers {
        /// L1..L4, mm, positive down.
        readings_mm: [f64; 4],
    },
}

/// What the control board did while the deck was held before the release.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PreRelease {
    /// The board starts with the release: delay lines empty (the law outputs 0 until they
    /// fill), actuators at rest at 0 rad.
    #[default]
    Off,
    /// The board's law ran while the deck was held: at the release the flaps sit at rest where
    /// the law puts them for the held deck (A·u(0)), every delay line holds u(0), the control
    /// delay line holds those set-points, an actuation lag has caught up, and the RFA lag
    /// states are at their equilibrium for the static deck (zero).
    Held,
}

impl PreRelease {
    /// Whether this is the default ([`PreRelease::Off`]).
    pub fn is_off(&self) -> bool {
        *self == PreRelease::Off
    }
}

/// Samples at the start of a record fitted by [`Release::from_laser_record`].
pub const START_FIT_SAMPLES: usize = 16;

impl Release {
    /// The seed's identification release: upwind edge pulled up 25 mm (ch. 10).
    pub fn seed_identification() -> Self {
        Self::Edge {
            edge: Edge::Upwind,
            height_mm: 25.0,
        }
    }

    /// The pull height, mm (positive up); `None` for a [`Release::Lasers`] start.
    pub fn height_mm(&self) -> Option<f64> {
        match *self {
            Self::Heave { height_mm }
            | Self::Edge { height_mm, .. }
            | Self::Corner { height_mm, .. }
            | Self::Point { height_mm, .. } => Some(height_mm),
            Self::Lasers { .. } => None,
        }
    }

    /// Check the values; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if let Some(h) = self.height_mm() {
            finite("height_mm", h)?;
        }
        if let Self::Point { x_m, y_m, .. } = *self {
            finite("x_m", x_m)?;
            finite("y_m", y_m)?;
        }
        if let Self::Lasers { readings_mm } = self {
            for (i, v) in readings_mm.iter().enumerate() {
                finite(&format!("readings_mm.{i}"), *v)?;
            }
        }
        Ok(())
    }

    /// The start state of a record released from rest at its first sample t₀: per laser, the
    /// value at t₀ of the least-squares fit a + c₂τ² + c₃τ³ + c₄τ⁴ (τ = t − t₀) over the first
    /// [`START_FIT_SAMPLES`] samples. A release from rest has no slope; τ³ takes the damping
    /// and τ⁴ the curvature of the swing (at 200 Hz the window is 75 ms, a third of a pitch
    /// period: the τ⁶ remainder is below 1 % of the swing). `t_s` in s, `lasers_mm` L1..L4 in
    /// mm (positive down); missing samples (NaN) are left out. The fit's noise on a is about
    /// 0.6 σ per laser (σ the laser noise): the record fixes the start to a fraction of its
    /// noise, not exactly. `None` when a laser has fewer than six finite samples there.
    pub fn from_laser_record(t_s: &[f64], lasers_mm: &[Vec<f64>; 4]) -> Option<Release> {
        let t0 = *t_s.first()?;
        let span = t_s[..t_s.len().min(START_FIT_SAMPLES)].last()? - t0;
        if !(span > 0.0 && span.is_finite()) {
            return None;
        }
        let mut readings_mm = [0.0; 4];
        for (r, l) in readings_mm.iter_mut().zip(lasers_mm) {
            let pts: Vec<(f64, f64)> = t_s
                .iter()
                .zip(l)
                .take(START_FIT_SAMPLES)
                .filter(|(t, v)| t.is_finite() && v.is_finite())
                .map(|(t, v)| ((t - t0) / span, *v))
                .collect();
            if pts.len() < 6 {
                return None;
            }
            let x = nalgebra::DMatrix::from_fn(pts.len(), 4, |i, j| {
                let tau = pts[i].0;
                [1.0, tau * tau, tau.powi(3), tau.powi(4)][j]
            });
            let y = nalgebra::DVector::from_fn(pts.len(), |i, _| pts[i].1);
            let sol = x.svd(true, true).solve(&y, 1e-12).ok()?;
            *r = sol[0];
        }
        readings_mm
            .iter()
            .all(|v| v.is_finite())
            .then_some(Release::Lasers { readings_mm })
    }

    /// The pull point (x, y), m; `None` for the pure heave release.
    pub fn pull_point(&self, lasers: &LaserArray) -> Option<(f64, f64)> {
        let p = lasers.positions();
        match *self {
            Self::Heave { .. } => None,
            Self::Edge { edge, .. } => Some(match edge {
                Edge::Upwind => (p[0].0, 0.0),
                Edge::Downwind => (p[1].0, 0.0),
            }),
            Self::Corner { corner, .. } => Some(
                p[match corner {
                    Corner::L1 => 0,
                    Corner::L2 => 1,
                    Corner::L3 => 2,
                    Corner::L4 => 3,
                }],
            ),
            Self::Point { x_m, y_m, .. } => Some((x_m, y_m)),
            Self::Lasers { .. } => None,
        }
    }

    /// Initial displacement (h, α, β) in m, rad, rad for the given structure and locks
    /// (`locks[i]`: DOF i held at zero; roll is held when the structure has none).
    pub fn displacement(
        &self,
        structure: &DeckStructure,
        locks: [bool; 3],
        lasers: &LaserArray,
    ) -> Result<[f64; 3]> {
        self.validate()?;
        let mut locks = locks;
        if structure.roll.is_none() {
            locks[2] = true;
        }
        if let Self::Lasers { readings_mm } = self {
            let q = lasers.derive(&readings_mm.map(|v| 1e-3 * v));
            return Ok(std::array::from_fn(|i| if locks[i] { 0.0 } else { q[i] }));
        }
        let height_m = 1e-3 * self.height_mm().unwrap_or(0.0);
        let Some((xp, yp)) = self.pull_point(lasers) else {
            if locks[HEAVE] {
                return Err(PlantError::Inconsistent {
                    field: "release".into(),
                    reason: "a heave release needs the heave DOF free".into(),
                });
            }
            return Ok([-height_m, 0.0, 0.0]);
        };
        let mut k = structure.stiffness_matrix();
        let mut f = Vector3::new(1.0, xp, yp);
        for (i, &l) in locks.iter().enumerate() {
            if l {
                for j in 0..3 {
                    k[(i, j)] = 0.0;
                    k[(j, i)] = 0.0;
                }
                k[(i, i)] = 1.0;
                f[i] = 0.0;
            }
        }
        let u = k.lu().solve(&f).ok_or_else(|| PlantError::Inconsistent {
            field: "structure".into(),
            reason: "singular stiffness matrix".into(),
        })?;
        let w = u[0] + xp * u[1] + yp * u[2];
        if w.abs() < f64::EPSILON * u.norm().max(f64::MIN_POSITIVE) || w == 0.0 {
            return Err(PlantError::Inconsistent {
                field: "release".into(),
                reason: "the pull point cannot move with these locks".into(),
            });
        }
        let s = -height_m / w;
        Ok([s * u[0], s * u[1], s * u[2]])
    }

    /// Full initial state vector for `deck` (displacement, zero velocities and lag states).
    pub fn initial_state(&self, deck: &AeroelasticDeck, lasers: &LaserArray) -> Result<Vec<f64>> {
        let q = self.displacement(deck.structure(), deck.locks(), lasers)?;
        let mut x = deck.zero_state();
        x[..3].copy_from_slice(&q);
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A free decay from rest, w(t) = w₀ e^{−ζωt} cos(ω_d t) per laser at the deck's pitch
    /// frequency and a windy damping ratio, sampled at 200 Hz: without noise the start comes
    /// back to 0.01 mm of a 25 mm swing, and a `Lasers` release puts the deck exactly where
    /// the readings say (Eq 5.2).
    #[test]
    fn start_state_from_the_first_samples() {
        let w0 = [-25.0, 3.0, -21.0, 7.0];
        let (omega, zeta) = (13.9_f64, 0.05_f64);
        let wd = omega * (1.0 - zeta * zeta).sqrt();
        let t: Vec<f64> = (0..200).map(|k| 0.3 + k as f64 * 0.005).collect();
        let lasers: [Vec<f64>; 4] = std::array::from_fn(|i| {
            t.iter()
                .map(|&t| {
                    let tau = t - 0.3;
                    w0[i]
                        * (-zeta * omega * tau).exp()
                        * ((wd * tau).cos() + zeta * omega / wd * (wd * tau).sin())
                })
                .collect()
        });
        let Some(Release::Lasers { readings_mm }) = Release::from_laser_record(&t, &lasers) else {
            panic!("no start")
        };
        for (r, w) in readings_mm.iter().zip(w0) {
            assert!((r - w).abs() < 0.01, "{r} vs {w} mm");
        }
        let arr = LaserArray::smartbridge();
        let structure = crate::IdentifiedStructure::table_10_2()
            .to_structure()
            .unwrap();
        let q = Release::Lasers { readings_mm: w0 }
            .displacement(&structure, [false; 3], &arr)
            .unwrap();
        let back = arr.derive(&w0.map(|v| 1e-3 * v));
        assert_eq!(q, back);
        // Locked pitch stays at zero.
        let q = Release::Lasers { readings_mm: w0 }
            .displacement(&structure, [false, true, false], &arr)
            .unwrap();
        assert_eq!(q[1], 0.0);
        // Too few finite samples: no start.
        let mut gappy = lasers.clone();
        gappy[2].iter_mut().take(12).for_each(|v| *v = f64::NAN);
        assert!(Release::from_laser_record(&t, &gappy).is_none());
    }
}
