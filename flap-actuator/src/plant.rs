//! The linear electrical + mechanical part of the DC motor, discretized exactly.
//!
//! States x = [i (A), ω (rad/s), θ (rad)] on the motor shaft, inputs u = [V (V), τ (N m)]
//! held over a step h (zero-order hold):
//!
//! ```text
//! L di/dt = V − R i − K_e ω            (Eq 6.1a with the back EMF)
//! J dω/dt = K_t i − b ω + τ            (Eq 6.1b, 6.9; τ = load + friction on the shaft)
//!   dθ/dt = ω
//! ```
//!
//! x⁺ = Φ x + Γ u with Φ = e^{A h}, Γ = ∫₀ʰ e^{A s} ds B, both from one matrix exponential
//! of the augmented matrix [[A, B], [0, 0]] h. The electrical time constant (≈ 0.1 ms) is
//! thereby handled exactly at the 10 kHz current-loop step.

use nalgebra::{Matrix3, Matrix3x2, SMatrix};

use crate::config::MotorConstants;

/// State of the motor plant, motor shaft.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// Armature current, A.
    pub current_a: f64,
    /// Shaft speed, rad/s.
    pub speed_rad_s: f64,
    /// Shaft angle, rad.
    pub angle_rad: f64,
}

/// The exact ZOH discretization of the motor over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorPlant {
    phi: Matrix3<f64>,
    gamma: Matrix3x2<f64>,
    /// Step, s.
    pub step_s: f64,
}

impl MotorPlant {
    /// Discretize `motor` with total shaft inertia `inertia_kg_m2` over `step_s`.
    pub fn new(motor: &MotorConstants, inertia_kg_m2: f64, step_s: f64) -> Self {
        let (a, b) = Self::continuous(motor, inertia_kg_m2);
        let mut m = SMatrix::<f64, 5, 5>::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(a * step_s));
        m.fixed_view_mut::<3, 2>(0, 3).copy_from(&(b * step_s));
        let e = m.exp();
        MotorPlant {
            phi: e.fixed_view::<3, 3>(0, 0).into_owned(),
            gamma: e.fixed_view::<3, 2>(0, 3).into_owned(),
            step_s,
        }
    }

    /// The continuous-time (A, B) of the module doc.
    pub fn continuous(
        motor: &MotorConstants,
        inertia_kg_m2: f64,
    ) -> (Matrix3<f64>, Matrix3x2<f64>) {
        let l = motor.inductance_h;
        let j = inertia_kg_m2;
        let a = Matrix3::new(
            -motor.resistance_ohm / l,
            -motor.back_emf_v_s_per_rad / l,
            0.0,
            motor.torque_constant_nm_per_a / j,
            -motor.viscous_friction_nm_s_per_rad / j,
            0.0,
            0.0,
            1.0,
            0.0,
        );
        let b = Matrix3x2::new(1.0 / l, 0.0, 0.0, 1.0 / j, 0.0, 0.0);
        (a, b)
    }

    /// One exact step with voltage `voltage_v` and shaft torque `torque_nm` held.
    pub fn step(&self, x: &PlantState, voltage_v: f64, torque_nm: f64) -> PlantState {
        let x = [x.current_a, x.speed_rad_s, x.angle_rad];
        let row = |r| self.row_of(r, x, voltage_v, torque_nm);
        PlantState {
            current_a: row(0),
            speed_rad_s: row(1),
            angle_rad: row(2),
        }
    }

    /// Row `r` of `Φ x + Γ u` of this plant ([`Self::row`]).
    #[inline(always)]
    pub(crate) fn row_of(&self, r: usize, x: [f64; 3], voltage_v: f64, torque_nm: f64) -> f64 {
        Self::row(
            |c| self.phi[(r, c)],
            |c| self.gamma[(r, c)],
            x,
            voltage_v,
            torque_nm,
        )
    }

    /// One row of `Φ x + Γ u` from that row's entries `phi(c)` and `gamma(c)`, summed left
    /// to right (the one formula of the scalar step and of the motor bank's lanes).
    #[inline(always)]
    pub(crate) fn row(
        phi: impl Fn(usize) -> f64,
        gamma: impl Fn(usize) -> f64,
        x: [f64; 3],
        voltage_v: f64,
        torque_nm: f64,
    ) -> f64 {
        phi(0) * x[0] + phi(1) * x[1] + phi(2) * x[2] + gamma(0) * voltage_v + gamma(1) * torque_nm
    }

    /// Φ and Γ.
    pub(crate) fn matrices(&self) -> (&Matrix3<f64>, &Matrix3x2<f64>) {
        (&self.phi, &self.gamma)
    }
}
