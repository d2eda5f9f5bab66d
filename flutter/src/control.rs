//! Amplitude-gain and phase-shift flap control laws in the frequency domain (Eq 9.17, 10.1,
//! 10.2): α_x = A_x e^{−iφ_x} · input, for the leading (x = l) and trailing (x = t) flaps.
//!
//! The phase is either given directly (`PhaseDeg`) or as a constant time delay (`DelayS`),
//! in which case φ_x = ω τ_x depends on the oscillation frequency (Eq 10.2); the flutter
//! solver then iterates the flutter frequency to self-consistency.
//!
//! Sign of the phase: a positive φ is a lag (the flap follows its input φ later), which is
//! what a delay τ > 0 produces: α_x(t) = A_x · input(t − τ) ⇔ A_x e^{−iωτ} · input.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
pub use smartbridge::LawInput;

/// The phase shift of one flap law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    /// A fixed phase lag φ, degrees.
    PhaseDeg(f64),
    /// A constant time delay τ, s: φ = ω τ at the oscillation frequency ω.
    DelayS(f64),
}

/// One flap's law α_x = A e^{−iφ} · input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapLaw {
    /// Amplitude gain A: rad of flap per rad of pitch, or per m of heave.
    pub gain: f64,
    /// Phase lag, as a fixed angle or a delay.
    pub phase: Phase,
}

impl FlapLaw {
    /// Phase lag φ in rad at the oscillation frequency `omega_rad_s`.
    pub fn phase_rad(&self, omega_rad_s: f64) -> f64 {
        match self.phase {
            Phase::PhaseDeg(d) => d.to_radians(),
            Phase::DelayS(tau) => omega_rad_s * tau,
        }
    }

    /// The complex factor A e^{−iφ} at the oscillation frequency `omega_rad_s`.
    pub fn factor(&self, omega_rad_s: f64) -> Complex64 {
        Complex64::from_polar(self.gain, -self.phase_rad(omega_rad_s))
    }

    /// True if the phase depends on the frequency (a delay).
    pub fn is_delay(&self) -> bool {
        matches!(self.phase, Phase::DelayS(_))
    }
}

/// The flap control of the deck: the input and the law of each flap (`None`: flap fixed).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlLaw {
    /// What the flaps follow (heave gains in rad/m; a local heave is the heave in 2-D).
    #[serde(default)]
    pub input: LawInput,
    /// The leading flap's law; `None`: fixed at 0.
    #[serde(default)]
    pub leading: Option<FlapLaw>,
    /// The trailing flap's law; `None`: fixed at 0.
    #[serde(default)]
    pub trailing: Option<FlapLaw>,
}

impl ControlLaw {
    /// Pitch input, the same law on the flaps selected by `leading` and `trailing`.
    pub fn pitch(law: FlapLaw, leading: bool, trailing: bool) -> Self {
        Self {
            input: LawInput::Pitch,
            leading: leading.then_some(law),
            trailing: trailing.then_some(law),
        }
    }

    /// True if any flap law has a delay (phase depending on the frequency).
    pub fn has_delay(&self) -> bool {
        self.leading.is_some_and(|l| l.is_delay()) || self.trailing.is_some_and(|l| l.is_delay())
    }

    /// Flap participation matrix T (rows α_t, α_l; columns h [m], α [rad]) at the
    /// oscillation frequency `omega_rad_s`: [α_t, α_l]ᵀ = T [h, α]ᵀ.
    pub fn participation(&self, omega_rad_s: f64) -> [[Complex64; 2]; 2] {
        let zero = Complex64::new(0.0, 0.0);
        let f = |l: Option<FlapLaw>| l.map_or(zero, |l| l.factor(omega_rad_s));
        let (gt, gl) = (f(self.trailing), f(self.leading));
        match self.input {
            LawInput::Pitch => [[zero, gt], [zero, gl]],
            // A 2-D section has no roll: a local heave is the heave.
            LawInput::Heave | LawInput::LocalHeave => [[gt, zero], [gl, zero]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_is_a_lag_of_omega_tau() {
        let law = FlapLaw {
            gain: 1.2,
            phase: Phase::DelayS(0.135),
        };
        let w = 11.64;
        assert!((law.phase_rad(w) - w * 0.135).abs() < 1e-15);
        // A e^{−iωτ}: a signal delayed by τ
        let f = law.factor(w);
        assert!((f.norm() - 1.2).abs() < 1e-12);
        assert!((f.arg() + w * 0.135).abs() < 1e-12);
        // seed: 135 ms at ω_α = 13.94 rad/s (still air) is 107.8°
        assert!((law.phase_rad(13.94).to_degrees() - 107.8).abs() < 0.1);
    }
}
