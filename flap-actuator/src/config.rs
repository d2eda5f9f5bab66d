//! Configuration of the full DC-motor actuator and its presets (seed Tables 6.1, 6.2).
//!
//! All values are SI, on the **motor shaft** unless a name says `flap`/`hinge`. The position
//! controller works on the motor shaft angle θ_m = N δ (N = gear ratio), as the positioning
//! controller does with its motor encoder.

use serde::{Deserialize, Serialize};

use crate::error::{ActuatorError, check_non_negative, check_positive};
use crate::torque::{Edge, GravityTorque, WindTorque};

/// Encoder steps per flap revolution (ch. 5): 512 counts × 4 edges × 53 gear = 108544.
pub const ENCODER_STEPS_PER_FLAP_REV: u32 = 108_544;

/// Electrical and mechanical constants of the DC motor (Eq 6.1, 6.9), motor shaft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConstants {
    /// R, terminal resistance, Ω.
    pub resistance_ohm: f64,
    /// L, terminal inductance, H.
    pub inductance_h: f64,
    /// K_t, torque constant, N m/A.
    pub torque_constant_nm_per_a: f64,
    /// K_e, back-EMF constant, V s/rad.
    pub back_emf_v_s_per_rad: f64,
    /// J, inertia on the motor shaft, kg m² (rotor + gearhead; the seed's identified value
    /// also contains the mounted prototype flap, see [`DcMotorConfig::flap_inertia`]).
    pub inertia_kg_m2: f64,
    /// b, viscous friction on the motor shaft, N m s/rad.
    pub viscous_friction_nm_s_per_rad: f64,
    /// τ_F, constant (Coulomb) friction on the motor shaft, N m; `None` switches it off.
    pub coulomb_friction_nm: Option<f64>,
}

impl MotorConstants {
    /// Maxon RE 25, 20 W, graphite brushes (the seed's motor 118751 belongs to this series).
    ///
    /// Sources and assumptions (the seed gives only Table 6.1):
    /// * J = 9.9 g cm², b = 1.0 µN m s/rad, τ_F = 0.1 mN m: Table 6.1, "Estimation" column
    ///   (identified with the motor mounted in the prototype flap).
    /// * R, L, K_t, K_e are not in the seed. The 24 V winding of the series (118752) has
    ///   K_t = 23.4 mN m/A, 407 rpm/V, R = 2.32 Ω, L = 0.24 mH. The seed's controller limits
    ///   the voltage to 18 V and needs a ±30° move in ≈ 80 ms at top speed (§6.1.1), which
    ///   the 24 V winding cannot reach at 18 V; we therefore take the series' 18 V winding
    ///   (the neighbouring order number 118751), scaled from the 24 V one at the same no-load
    ///   speed: K ∝ U_N (×0.75), R and L ∝ K² (×0.5625): K_t = K_e = 17.55 mN m/A,
    ///   R = 1.305 Ω, L = 0.135 mH (L/R = 0.10 ms as for every winding of the series).
    pub fn re25_20w_18v() -> Self {
        let k = 23.4e-3 * 0.75;
        MotorConstants {
            resistance_ohm: 2.32 * 0.5625,
            inductance_h: 0.24e-3 * 0.5625,
            torque_constant_nm_per_a: k,
            back_emf_v_s_per_rad: k,
            inertia_kg_m2: 9.9e-7,
            viscous_friction_nm_s_per_rad: 1.0e-6,
            coulomb_friction_nm: Some(0.1e-3),
        }
    }

    fn validate(&self) -> Result<(), ActuatorError> {
        check_positive("motor.resistance_ohm", self.resistance_ohm)?;
        check_positive("motor.inductance_h", self.inductance_h)?;
        check_positive(
            "motor.torque_constant_nm_per_a",
            self.torque_constant_nm_per_a,
        )?;
        check_non_negative("motor.back_emf_v_s_per_rad", self.back_emf_v_s_per_rad)?;
        check_positive("motor.inertia_kg_m2", self.inertia_kg_m2)?;
        check_non_negative(
            "motor.viscous_friction_nm_s_per_rad",
            self.viscous_friction_nm_s_per_rad,
        )?;
        if let Some(t) = self.coulomb_friction_nm {
            check_non_negative("motor.coulomb_friction_nm", t)?;
        }
        Ok(())
    }
}

/// The planetary gearhead between motor and flap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gearhead {
    /// N, reduction ratio (the seed: 53:1).
    pub ratio: f64,
    /// η, efficiency in (0, 1]. Loads are reflected to the motor as τ/(η N) when the motor
    /// drives them and as η τ / N when they drive the motor. 1.0 is lossless; the seed's
    /// Table 6.1 friction and its wind coefficients were identified from motor current with a
    /// lossless gear, so the seed presets use 1.0 (a value < 1 would count losses twice).
    pub efficiency: f64,
}

/// Extra inertia of the flap about its hinge, reflected to the motor as J_f / N².
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapInertia {
    /// J_f about the hinge, kg m².
    pub hinge_inertia_kg_m2: f64,
}

impl FlapInertia {
    /// Rigid-body estimate: a shell of `shell_mass_kg` spread uniformly over the chord from
    /// the hinge (m c² / 3) plus an on-axis cylinder of `axis_mass_kg` and radius
    /// `axis_radius_m` (motor, gearhead, driver: m r² / 2).
    ///
    /// For the final SmartBridge flap (550 g in total, 139 mm chord) with about 280 g on the
    /// axis (motor with gearhead and encoder, driver; radius 12.5 mm) and 270 g of shell:
    /// J_f ≈ 1.76e-3 kg m², i.e. 6.3 g cm² on the motor shaft. This is an upper bound: the
    /// seed's identification (Table 6.1: 9.9 g cm² with the prototype flap mounted against
    /// 9.49 g cm² in the data sheet) leaves only ≈ 0.4 g cm² for the flap, so the presets keep
    /// the identified J and leave this term off.
    pub fn estimate(
        shell_mass_kg: f64,
        chord_m: f64,
        axis_mass_kg: f64,
        axis_radius_m: f64,
    ) -> Self {
        FlapInertia {
            hinge_inertia_kg_m2: shell_mass_kg * chord_m * chord_m / 3.0
                + 0.5 * axis_mass_kg * axis_radius_m * axis_radius_m,
        }
    }

    /// [`FlapInertia::estimate`] for the final 550 g, 139 mm SmartBridge flap.
    pub fn smartbridge_estimate() -> Self {
        Self::estimate(0.27, 0.139, 0.28, 0.0125)
    }
}

/// Position-loop gains in SI on the motor shaft (Eq 6.2b, 6.2c).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionGains {
    /// K_P2, A/rad.
    pub kp_a_per_rad: f64,
    /// K_I2, A/(rad s).
    pub ki_a_per_rad_s: f64,
    /// K_D2, A s/rad.
    pub kd_a_s_per_rad: f64,
    /// K_ω, velocity feed-forward, A s/rad.
    pub k_omega_a_s_per_rad: f64,
    /// K_α, acceleration feed-forward, A s²/rad.
    pub k_alpha_a_s2_per_rad: f64,
}

/// Mapping of the positioning controller's (maxon EPOS2) internal gain units to SI on the
/// motor shaft, maxon "EPOS2 Application Notes Collection" (Feb 2012), §9.3.3 "Position
/// Regulation (with Feedforward)": K_P 10 mA/rad, K_I 78 mA/(rad s), K_D 80 µA s/rad,
/// K_ω 1 µA s/rad, K_α 1 µA s²/rad per unit.
pub mod epos2 {
    /// A/rad per unit of K_P.
    pub const KP_A_PER_RAD: f64 = 10e-3;
    /// A/(rad s) per unit of K_I.
    pub const KI_A_PER_RAD_S: f64 = 78e-3;
    /// A s/rad per unit of K_D.
    pub const KD_A_S_PER_RAD: f64 = 80e-6;
    /// A s/rad per unit of K_ω.
    pub const K_OMEGA_A_S_PER_RAD: f64 = 1e-6;
    /// A s²/rad per unit of K_α.
    pub const K_ALPHA_A_S2_PER_RAD: f64 = 1e-6;
    /// Ω per unit of the current regulator's K_P (1/256 Ω).
    pub const CURRENT_KP_OHM: f64 = 1.0 / 256.0;
    /// Ω/s per unit of the current regulator's K_I (10⁴/256 Ω/s).
    pub const CURRENT_KI_OHM_PER_S: f64 = 1e4 / 256.0;
    /// Position regulator sampling period, s.
    pub const POSITION_PERIOD_S: f64 = 1e-3;
    /// Current regulator sampling period, s (10 kHz).
    pub const CURRENT_PERIOD_S: f64 = 1e-4;
}

impl PositionGains {
    /// From the controller's internal units (the seed's Table 6.2 numbers); K_ω = 0 as set by
    /// the auto-tuning (§6.4).
    pub fn from_epos2(kp: f64, ki: f64, kd: f64, k_omega: f64, k_alpha: f64) -> Self {
        PositionGains {
            kp_a_per_rad: kp * epos2::KP_A_PER_RAD,
            ki_a_per_rad_s: ki * epos2::KI_A_PER_RAD_S,
            kd_a_s_per_rad: kd * epos2::KD_A_S_PER_RAD,
            k_omega_a_s_per_rad: k_omega * epos2::K_OMEGA_A_S_PER_RAD,
            k_alpha_a_s2_per_rad: k_alpha * epos2::K_ALPHA_A_S2_PER_RAD,
        }
    }

    /// Table 6.2, auto-tuning: K_P2 148, K_I2 667, K_D2 176, K_α 23.
    pub fn table_6_2_auto_tuned() -> Self {
        Self::from_epos2(148.0, 667.0, 176.0, 0.0, 23.0)
    }

    /// Table 6.2, model-based at 0 m/s: 325, 600, 325, 100.
    pub fn table_6_2_model_based_0() -> Self {
        Self::from_epos2(325.0, 600.0, 325.0, 0.0, 100.0)
    }

    /// Table 6.2, model-based at 16 m/s: 400, 300, 400, 250.
    pub fn table_6_2_model_based_16() -> Self {
        Self::from_epos2(400.0, 300.0, 400.0, 0.0, 250.0)
    }
}

/// Integrator anti-windup of both loops (§6.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AntiWindup {
    /// Conditional integration (integrator clamping): the integrator holds while the output
    /// is saturated and the error would drive it further into saturation.
    Clamping,
    /// Plain integration (for comparison).
    None,
}

/// The cascade of Eq 6.2: PI current loop inside a PID position loop with feed-forward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CascadeConfig {
    /// K_P1, V/A.
    pub current_kp_v_per_a: f64,
    /// K_I1, V/(A s). (Eq 6.2a prints 1/(K_I1 s); the controller's integral term is a gain.)
    pub current_ki_v_per_a_s: f64,
    /// Output limit of the current loop, V (the seed: 18 V).
    pub voltage_limit_v: f64,
    /// Position-loop gains.
    pub position: PositionGains,
    /// N of the derivative filter K_D s / (K_D/(N K_P) s + 1), Eq 6.2b (fixed at 16).
    pub derivative_filter_n: f64,
    /// Output limit of the position loop (current command), A (the seed: 3 A).
    pub current_limit_a: f64,
    /// Anti-windup of both integrators.
    pub anti_windup: AntiWindup,
    /// Current-loop period, s (EPOS2: 0.1 ms).
    pub current_period_s: f64,
    /// Position-loop period, s (EPOS2: 1 ms); an integer multiple of the current period.
    pub position_period_s: f64,
}

impl CascadeConfig {
    /// Current loop by pole–zero cancellation of the armature (K_P1 = L ω_c, K_I1 = R ω_c)
    /// at ω_c = 3000 rad/s (≈ 0.3/T at 10 kHz); 18 V, 3 A, N = 16, EPOS2 loop rates.
    pub fn seed(motor: &MotorConstants, position: PositionGains) -> Self {
        let wc = 3000.0;
        CascadeConfig {
            current_kp_v_per_a: motor.inductance_h * wc,
            current_ki_v_per_a_s: motor.resistance_ohm * wc,
            voltage_limit_v: 18.0,
            position,
            derivative_filter_n: 16.0,
            current_limit_a: 3.0,
            anti_windup: AntiWindup::Clamping,
            current_period_s: epos2::CURRENT_PERIOD_S,
            position_period_s: epos2::POSITION_PERIOD_S,
        }
    }
}

/// The positioning controller's trajectory generator ("profile position mode"): the target
/// is approached with bounded velocity and acceleration; the velocity and acceleration
/// feed-forward act on this profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionProfile {
    /// Profile velocity at the flap, rad/s.
    pub max_velocity_rad_s: f64,
    /// Profile acceleration (= deceleration) at the flap, rad/s².
    pub max_acceleration_rad_s2: f64,
}

impl MotionProfile {
    /// The profile used for the seed's 60° steps. §6.1.1 asks for ±30° "at the motor's top
    /// speed and acceleration" in roughly 80 ms; the seed does not give the profile it used.
    /// We take 600°/s and 25000°/s² (a 60° move in 124 ms; 0.9 A of inertial current, the
    /// remainder of the 3 A left to the wind): the profile velocity and acceleration set how
    /// far the flap runs past 30° in wind, and these values reproduce Table 6.3's ordering
    /// (a faster profile sends every gain set into the 45° stop at 16 m/s, a slower one
    /// erases the differences at 0 m/s).
    pub fn seed_steps() -> Self {
        MotionProfile {
            max_velocity_rad_s: 600f64.to_radians(),
            max_acceleration_rad_s2: 25000f64.to_radians(),
        }
    }
}

/// Angle limits of the flap (ch. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Software limit on the setpoint, degrees (±30°).
    pub software_limit_deg: f64,
    /// Inelastic hard stop of the flap, degrees (≈ ±45°); `None` switches it off.
    pub hard_stop_deg: Option<f64>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            software_limit_deg: 30.0,
            hard_stop_deg: Some(45.0),
        }
    }
}

/// The full actuator model: motor, gear, flap loads, encoder, limits and cascade.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotorConfig {
    /// Motor constants.
    pub motor: MotorConstants,
    /// Gearhead.
    pub gear: Gearhead,
    /// Extra flap inertia about the hinge (off in the presets, see [`FlapInertia::estimate`]).
    pub flap_inertia: Option<FlapInertia>,
    /// Which edge the flap is on (sets the signs of gravity and wind torque).
    pub edge: Edge,
    /// Gravity torque, Eq 6.3.
    pub gravity: Option<GravityTorque>,
    /// Wind torque, Eq 6.4–6.8.
    pub wind: Option<WindTorque>,
    /// Encoder steps per flap revolution; `None` = the controller sees the exact angle.
    pub encoder_steps_per_flap_rev: Option<u32>,
    /// Angle limits.
    pub limits: Limits,
    /// The cascaded controller.
    pub controller: CascadeConfig,
    /// Trajectory generator; `None` = the setpoint is applied as a step and the feed-forward
    /// terms see zero reference velocity and acceleration.
    pub profile: Option<MotionProfile>,
}

impl DcMotorConfig {
    /// The seed's single-flap test rig (ch. 6): prototype flap 400 mm × 134 mm hinged at its
    /// nose, RE 25 motor (Table 6.1 J, b, τ_F), 53:1, encoder 108544 steps/rev, the given
    /// Table 6.2 gain set, the step profile of [`MotionProfile::seed_steps`].
    ///
    /// Gravity: the seed took m and r_G from CAD without giving them; we take the part of the
    /// flap off the axis as 0.27 kg at r_G = 45 mm (≈ 0.12 N m at 0°). The rig's orientation
    /// is not given either: we hinge the flap at its downwind edge, like a leading flap
    /// (x_W = −3c/4, a divergent wind torque of ≈ 2.7 N m at the 30° stall at 16 m/s, close to
    /// the 2.8 N m the motor gives at 3 A — the seed dimensioned the drive so that the
    /// largest wind torque "could be reasonably overcome", §5.1.3). This is the reading under
    /// which wind raises overshoot and error as in Table 6.3; a hinge at the upwind edge
    /// (x_W = +c/4) gives a small restoring torque that barely changes the step responses.
    pub fn seed_test_rig(position: PositionGains) -> Self {
        let motor = MotorConstants::re25_20w_18v();
        DcMotorConfig {
            motor,
            gear: Gearhead {
                ratio: 53.0,
                efficiency: 1.0,
            },
            flap_inertia: None,
            edge: Edge::Leading,
            gravity: Some(GravityTorque {
                mass_kg: 0.27,
                cg_offset_m: 0.045,
                g_m_s2: crate::torque::G_M_S2,
            }),
            wind: Some(WindTorque::seed(0.400, 0.134, Edge::Leading)),
            encoder_steps_per_flap_rev: Some(ENCODER_STEPS_PER_FLAP_REV),
            limits: Limits::default(),
            controller: CascadeConfig::seed(&motor, position),
            profile: Some(MotionProfile::seed_steps()),
        }
    }

    /// A final SmartBridge flap (400 mm × 139 mm, ch. 5) on `edge`, with the model-based
    /// 16 m/s gains (the set the seed recommends for all wind speeds, §6.5).
    pub fn smartbridge_flap(edge: Edge) -> Self {
        let mut c = Self::seed_test_rig(PositionGains::table_6_2_model_based_16());
        c.edge = edge;
        c.wind = Some(WindTorque::seed(0.400, 0.139, edge));
        c
    }

    /// Total inertia on the motor shaft, kg m².
    pub fn motor_side_inertia_kg_m2(&self) -> f64 {
        self.motor.inertia_kg_m2
            + self.flap_inertia.map_or(0.0, |f| {
                f.hinge_inertia_kg_m2 / (self.gear.ratio * self.gear.ratio)
            })
    }

    /// Check every parameter.
    pub fn validate(&self) -> Result<(), ActuatorError> {
        self.motor.validate()?;
        check_positive("gear.ratio", self.gear.ratio)?;
        if !(self.gear.efficiency > 0.0 && self.gear.efficiency <= 1.0) {
            return Err(ActuatorError::InvalidParameter {
                name: "gear.efficiency",
                value: self.gear.efficiency,
                reason: "must be in (0, 1]",
            });
        }
        if let Some(f) = self.flap_inertia {
            check_non_negative("flap_inertia.hinge_inertia_kg_m2", f.hinge_inertia_kg_m2)?;
        }
        if let Some(g) = &self.gravity {
            g.validate()?;
        }
        if let Some(w) = &self.wind {
            w.validate()?;
        }
        if let Some(n) = self.encoder_steps_per_flap_rev {
            check_positive("encoder_steps_per_flap_rev", n as f64)?;
        }
        check_positive("limits.software_limit_deg", self.limits.software_limit_deg)?;
        if let Some(h) = self.limits.hard_stop_deg {
            check_positive("limits.hard_stop_deg", h)?;
        }
        let c = &self.controller;
        check_non_negative("controller.current_kp_v_per_a", c.current_kp_v_per_a)?;
        check_non_negative("controller.current_ki_v_per_a_s", c.current_ki_v_per_a_s)?;
        check_positive("controller.voltage_limit_v", c.voltage_limit_v)?;
        check_positive("controller.current_limit_a", c.current_limit_a)?;
        check_positive("controller.derivative_filter_n", c.derivative_filter_n)?;
        check_non_negative("position.kp_a_per_rad", c.position.kp_a_per_rad)?;
        check_non_negative("position.ki_a_per_rad_s", c.position.ki_a_per_rad_s)?;
        check_non_negative("position.kd_a_s_per_rad", c.position.kd_a_s_per_rad)?;
        check_positive("controller.current_period_s", c.current_period_s)?;
        check_positive("controller.position_period_s", c.position_period_s)?;
        crate::error::steps_per(c.position_period_s, c.current_period_s, "current loop")?;
        if let Some(p) = &self.profile {
            check_positive("profile.max_velocity_rad_s", p.max_velocity_rad_s)?;
            check_positive("profile.max_acceleration_rad_s2", p.max_acceleration_rad_s2)?;
        }
        Ok(())
    }
}
