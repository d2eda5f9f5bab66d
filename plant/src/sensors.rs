//! Sensors of the rig (ch. 5.1.4): the four lasers L1..L4 with the rig's derived h, α, β
//! (Eq 5.2, linearized as on its micro controller) and the flap encoders.
//!
//! Sampling rates (200 Hz) belong to the engine; these models map a state to a reading.
//! Quantization rounds to the nearest step (error at most half a step).

use serde::{Deserialize, Serialize};

use crate::error::{PlantError, Result, non_negative, positive};

/// The four corner lasers (positions in `docs/conventions.md`):
/// L1 (−d/2, −l/2), L2 (+d/2, −l/2), L3 (−d/2, +l/2), L4 (+d/2, +l/2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaserArray {
    /// Distance d between the upwind and downwind laser of one side, m (0.820 m).
    pub d_m: f64,
    /// Cross-channel distance l between the laser pairs, m (2.245 m).
    pub l_m: f64,
    /// Quantization step of a reading, m (0.1 mm); 0: none.
    pub quantization_m: f64,
}

impl Default for LaserArray {
    fn default() -> Self {
        Self::smartbridge()
    }
}

impl LaserArray {
    /// SmartBridge: d = 0.820 m, l = 2.245 m, 0.1 mm resolution (Eq 5.2, ch. 5.1.4).
    pub fn smartbridge() -> Self {
        Self {
            d_m: 0.820,
            l_m: 2.245,
            quantization_m: 1e-4,
        }
    }

    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        positive("d_m", self.d_m)?;
        positive("l_m", self.l_m)?;
        non_negative("quantization_m", self.quantization_m)
    }

    /// (x, y) of L1..L4, m.
    #[inline]
    pub fn positions(&self) -> [(f64, f64); 4] {
        let (x, y) = (0.5 * self.d_m, 0.5 * self.l_m);
        [(-x, -y), (x, -y), (-x, y), (x, y)]
    }

    /// Exact vertical displacements (positive down) at L1..L4 of the deck at (h, α, β):
    /// w = h + x α + y β, m.
    #[inline]
    pub fn displacements(&self, q: [f64; 3]) -> [f64; 4] {
        self.positions().map(|(x, y)| q[0] + x * q[1] + y * q[2])
    }

    /// One reading quantized to the laser resolution, m.
    #[inline]
    pub fn quantize(&self, w_m: f64) -> f64 {
        if self.quantization_m > 0.0 {
            round(w_m / self.quantization_m) * self.quantization_m
        } else {
            w_m
        }
    }

    /// Quantized readings L1..L4 of the deck at (h, α, β), m.
    #[inline]
    pub fn measure(&self, q: [f64; 3]) -> [f64; 4] {
        self.displacements(q).map(|w| self.quantize(w))
    }

    /// The rig's derived (h, α, β) from L1..L4 (Eq 5.2, linearized):
    /// h = ΣL/4, α = (L2 − L1 + L4 − L3)/(2d), β = (L4 − L2 + L3 − L1)/(2l).
    #[inline]
    pub fn derive(&self, l: &[f64; 4]) -> [f64; 3] {
        let [l1, l2, l3, l4] = *l;
        [
            0.25 * (l1 + l2 + l3 + l4),
            (l2 - l1 + l4 - l3) / (2.0 * self.d_m),
            (l4 - l2 + l3 - l1) / (2.0 * self.l_m),
        ]
    }

    /// Worst-case error of the derived (h, α, β) from quantization alone (each reading off
    /// by at most q/2): (q/2, q/d, q/l).
    pub fn derived_error_bounds(&self) -> [f64; 3] {
        let q = self.quantization_m;
        [0.5 * q, q / self.d_m, q / self.l_m]
    }
}

/// Flap encoder: `steps_per_revolution` counts per flap revolution (after the gearhead).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Encoder {
    /// Counts per flap revolution (108544 on the SmartBridge).
    pub steps_per_revolution: u32,
}

impl Default for Encoder {
    fn default() -> Self {
        Self::smartbridge()
    }
}

impl Encoder {
    /// SmartBridge: 108544 steps per flap revolution (ch. 5.1.4).
    pub fn smartbridge() -> Self {
        Self {
            steps_per_revolution: 108_544,
        }
    }

    /// Check the value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.steps_per_revolution == 0 {
            return Err(PlantError::Invalid {
                field: "steps_per_revolution".into(),
                value: 0.0,
                reason: "must be > 0",
            });
        }
        Ok(())
    }

    /// One step, rad.
    pub fn step_rad(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.steps_per_revolution)
    }

    /// Counts for a flap angle (nearest step).
    pub fn counts(&self, angle_rad: f64) -> i64 {
        round(angle_rad / self.step_rad()) as i64
    }

    /// Angle for a count, rad.
    pub fn angle_rad(&self, counts: i64) -> f64 {
        counts as f64 * self.step_rad()
    }

    /// The angle as the encoder reports it, rad.
    pub fn quantize(&self, angle_rad: f64) -> f64 {
        self.angle_rad(self.counts(angle_rad))
    }
}

/// `x.round()` (to the nearest integer, ties away from zero), the same value for every `f64`
/// (−0 and the infinities included; NaN stays NaN), without the C library call that `round`
/// is on the x86-64 baseline (4 % of a run at the control rate).
#[inline]
fn round(x: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let y = x.abs();
    // Below 2^52, y + 2^52 has a unit step: the sum rounds y to the nearest integer, ties to
    // even, and the difference is exact; the ties that went down to even go up.
    let even = (y + TWO_52) - TWO_52;
    let r = if y - even == 0.5 { even + 1.0 } else { even };
    // From 2^52 on every f64 is an integer (or not finite).
    if y < TWO_52 { r.copysign(x) } else { x }
}

#[cfg(test)]
mod tests {
    use super::round;

    /// The same bits as `f64::round` (NaN for NaN): special values, every tie k + ½ and its
    /// neighbours around zero, near 2^52 and 2^53, and 200 000 bit patterns spread over all
    /// exponents.
    #[test]
    fn round_is_f64_round() {
        let same = |x: f64| {
            if x.is_nan() {
                assert!(round(x).is_nan()); // (a NaN's payload is not kept alike)
            } else {
                assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x:e}");
            }
        };
        for x in [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN,
            f64::MAX,
        ] {
            same(x);
            same(-x);
        }
        for x in [
            f64::MIN_POSITIVE,
            5e-324,
            0.49999999999999994,
            0.5,
            1.5,
            2.5,
        ] {
            same(x);
            same(-x);
        }
        for base in [0.0, 4_503_599_627_370_496.0, 9_007_199_254_740_992.0] {
            for k in -2000..2000 {
                let t = base + f64::from(k) + 0.5;
                for x in [t, t.next_up(), t.next_down()] {
                    same(x);
                    same(-x);
                }
            }
        }
        let mut bits: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..200_000 {
            bits = bits
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            same(f64::from_bits(bits));
            // and as many in the range sensors see
            same(f64::from_bits(bits) % 1e6);
        }
    }
}
