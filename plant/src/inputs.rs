//! The held inputs of the deck model: the motion of every flap and the local mean wind of
//! every section, in the model's section order (plain data that the effects and the model
//! both read).

use serde::{Deserialize, Serialize};

/// Position, rate and acceleration of one flap (rad, rad/s, rad/s²), positive in the sense of
/// positive pitch (`docs/conventions.md`).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct FlapMotion {
    /// Angle, rad.
    pub angle_rad: f64,
    /// Rate, rad/s.
    pub rate_rad_s: f64,
    /// Acceleration, rad/s².
    pub accel_rad_s2: f64,
}

// As the derived `PartialEq`, without a branch per value: the held input is compared at
// every interval (the exact integrator, the rig's input revision).
impl PartialEq for FlapMotion {
    #[inline]
    fn eq(&self, other: &Self) -> bool {
        (self.angle_rad == other.angle_rad)
            & (self.rate_rad_s == other.rate_rad_s)
            & (self.accel_rad_s2 == other.accel_rad_s2)
    }
}

/// A value for each of a section's two flaps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FlapPair<T> {
    /// Leading (upwind) flap.
    pub leading: T,
    /// Trailing (downwind) flap.
    pub trailing: T,
}

/// Motion of every flap, one pair per section (section order of the model).
#[derive(Debug, Default)]
pub struct FlapInputs {
    /// `sections[j]`: the flaps of section j.
    pub sections: Vec<FlapPair<FlapMotion>>,
}

// `clone_from` reuses the allocation (the exact integrator keeps the last input in the step loop).
impl Clone for FlapInputs {
    fn clone(&self) -> Self {
        Self {
            sections: self.sections.clone(),
        }
    }
    fn clone_from(&mut self, source: &Self) {
        self.sections.clone_from(&source.sections);
    }
}

impl FlapInputs {
    /// All flaps at rest at zero for `n` sections.
    pub fn zeros(n: usize) -> Self {
        Self {
            sections: vec![FlapPair::default(); n],
        }
    }
}

/// `a == b` as the derived `PartialEq` has it (`f64`'s `==` element by element), without a
/// branch per element: the exact integrator compares the held input at every interval.
#[inline]
fn all_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(true, |ok, (x, y)| ok & (x == y))
}

// As the derived `PartialEq`, without a branch per value ([`all_equal`]).
impl PartialEq for FlapInputs {
    #[inline]
    fn eq(&self, other: &Self) -> bool {
        self.sections.len() == other.sections.len()
            && self
                .sections
                .iter()
                .zip(&other.sections)
                .fold(true, |ok, (a, b)| {
                    ok & (a.leading == b.leading) & (a.trailing == b.trailing)
                })
    }
}

/// Local mean wind of every section (U = 0: still air, only the apparent mass remains).
#[derive(Debug, Default)]
pub struct SectionWinds {
    /// `speed_mps[j]`: wind speed at section j, m/s, ≥ 0.
    pub speed_mps: Vec<f64>,
    /// `incidence_rad[j]`: mean flow incidence at section j, rad, positive in the sense of
    /// pitch (a nose-up relative wind; the ramp under the deck of ch. 13). It adds to the
    /// section's angle of attack in the quasi-steady (A0) term of its RFA, so its steady load
    /// is Q(0)·ψ. Empty: zero everywhere.
    pub incidence_rad: Vec<f64>,
}

// `clone_from` reuses the allocations, as for [`FlapInputs`].
impl Clone for SectionWinds {
    fn clone(&self) -> Self {
        Self {
            speed_mps: self.speed_mps.clone(),
            incidence_rad: self.incidence_rad.clone(),
        }
    }
    fn clone_from(&mut self, source: &Self) {
        self.speed_mps.clone_from(&source.speed_mps);
        self.incidence_rad.clone_from(&source.incidence_rad);
    }
}

impl PartialEq for SectionWinds {
    #[inline]
    fn eq(&self, other: &Self) -> bool {
        all_equal(&self.speed_mps, &other.speed_mps)
            && all_equal(&self.incidence_rad, &other.incidence_rad)
    }
}

impl SectionWinds {
    /// The same wind speed at all `n` sections, no incidence.
    pub fn uniform(n: usize, speed_mps: f64) -> Self {
        Self {
            speed_mps: vec![speed_mps; n],
            incidence_rad: vec![0.0; n],
        }
    }

    /// Given speeds, no incidence.
    pub fn from_speeds(speed_mps: Vec<f64>) -> Self {
        let n = speed_mps.len();
        Self {
            speed_mps,
            incidence_rad: vec![0.0; n],
        }
    }
}
