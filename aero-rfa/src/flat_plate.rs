//! Theoretical (flat-plate) flutter derivatives: the deck of Eq 9.3 and the flaps of Eq 9.7
//! with Theodorsen's constants of Eq 9.8.
//!
//! All derivatives are functions of K = Bω/U on the full width B, and are written in the
//! Scanlan form of Eq 9.2/9.6 with `docs/conventions.md` signs (h and lift positive down,
//! α, moment and both flap angles positive nose-up). The deck derivatives are Theodorsen's
//! thin-aerofoil loads about an elastic axis at `a` semi-chords aft of mid-chord; the trailing
//! flap ones (H5*, H6*, A5*, A6*) are Theodorsen's aileron loads (hinge at c semi-chords aft of
//! mid-chord, moment about mid-chord); the leading flap ones (H7*, H8*, A7*, A8*) are the
//! seed's (Hansen's) non-circulatory model.
//!
//! Two corrections to the printed seed, both decided by numbers we did not choose:
//! * T7 (Eq 9.8) is printed with `−c(7+2c²)/8 √(1−c²)`; Theodorsen's constant (and Table
//!   10.5's 0.0106) has `+c(7+2c²)/8 √(1−c²)`.
//! * A6* (Eq 9.7f) is printed with `−T1` and `+KG T11/4`. Theodorsen's aileron moment gives
//!   `−T4` and `−KG T11/4` (see the closed-form test in `tests/flat_plate.rs`);
//!   [`A6Form`] keeps the printed form selectable so that its effect on Table 10.7 can be
//!   shown; the default is Theodorsen's.

use crate::derivatives::{DerivativeSet, FlutterDerivatives};
use crate::theodorsen::Circulation;
use serde::{Deserialize, Serialize};

/// c = B'/B of the SmartBridge (Table 10.5: 0.6757; 500 mm / 740 mm).
pub const SMARTBRIDGE_C: f64 = 0.6757;

/// Theodorsen's constants for a flap hinged at c semi-chords from mid-chord (Eq 9.8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TheodorsenConstants {
    /// T1 (Eq 9.8), –.
    pub t1: f64,
    /// T4, –.
    pub t4: f64,
    /// T7, –.
    pub t7: f64,
    /// T8, –.
    pub t8: f64,
    /// T10, –.
    pub t10: f64,
    /// T11, –.
    pub t11: f64,
}

/// Theodorsen's constants T1, T4, T7, T8, T10, T11 for hinge position `c` (−1 < c < 1,
/// semi-chords from mid-chord), Eq 9.8 (T7 with the sign of Theodorsen and Table 10.5).
pub fn theodorsen_constants(c: f64) -> TheodorsenConstants {
    let s = (1.0 - c * c).sqrt();
    let ac = c.acos();
    TheodorsenConstants {
        t1: -(2.0 + c * c) / 3.0 * s + c * ac,
        t4: c * s - ac,
        t7: c * (7.0 + 2.0 * c * c) / 8.0 * s - (0.125 + c * c) * ac,
        t8: -(1.0 + 2.0 * c * c) / 3.0 * s + c * ac,
        t10: s + ac,
        t11: (2.0 - c) * s + (1.0 - 2.0 * c) * ac,
    }
}

/// Which form of A6* (Eq 9.7f) is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum A6Form {
    /// Theodorsen's aileron moment: (1/2K²)[−T4 − T10 − K²(T7 + cT1)/4 + F T10 − KG T11/4].
    #[default]
    Theodorsen,
    /// As printed in the seed: (1/2K²)[−T1 − T10 − K²(T7 + cT1)/4 + F T10 + KG T11/4].
    Printed,
}

/// Flat-plate deck with a leading and a trailing flap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatPlate {
    /// Theodorsen's a: the position of the elastic axis (the axis the pitch α and moment M
    /// refer to) aft of mid-chord, in semi-chords b = B/2 (dimensionless; positive downwind).
    /// This is the r_e of Eq 9.3, which there is a non-dimensional position, not the
    /// centre-of-mass offset r_e (in m) of Eq 9.1. 0 for the SmartBridge (pitch about mid-chord).
    pub elastic_axis_semichords: f64,
    /// Flap hinge position c = B'/B, in semi-chords from mid-chord (both flaps, symmetric).
    pub c: f64,
    /// Theodorsen's function (approximation and argument reading).
    #[serde(default)]
    pub circulation: Circulation,
    /// Form of A6* (default: Theodorsen's).
    #[serde(default)]
    pub a6_form: A6Form,
}

impl Default for FlatPlate {
    fn default() -> Self {
        Self::smartbridge()
    }
}

impl FlatPlate {
    /// The SmartBridge: pitch about mid-chord (a = 0), c = 0.6757, Jones' C at k = K/2.
    pub fn smartbridge() -> Self {
        Self {
            elastic_axis_semichords: 0.0,
            c: SMARTBRIDGE_C,
            circulation: Circulation::default(),
            a6_form: A6Form::default(),
        }
    }

    /// Deck derivatives H1*..H4*, A1*..A4* (Eq 9.3) at K = Bω/U.
    pub fn deck(&self, k: f64) -> ([f64; 4], [f64; 4]) {
        let pi = std::f64::consts::PI;
        let cc = self.circulation.at_full_width(k);
        let (f, g) = (cc.re, cc.im);
        let a = self.elastic_axis_semichords;
        let h1 = -2.0 * pi * f / k;
        let h2 = -pi / (2.0 * k) * (1.0 + 4.0 * g / k + 2.0 * (0.5 - a) * f);
        let h3 = -pi / (k * k) * (2.0 * f - (0.5 - a) * k * g + a * k * k / 4.0);
        let h4 = pi / 2.0 * (1.0 + 4.0 * g / k);
        let a1 = pi * f / k * (a + 0.5);
        let a2 = -pi / (2.0 * k) * ((0.5 - a) / 2.0 - 2.0 * g / k * (a + 0.5) + f * (a * a - 0.25));
        let a3 = pi / (2.0 * k * k)
            * (k * k / 4.0 * (a * a + 0.125) + 2.0 * f * (a + 0.5) + k * g * (a * a - 0.25));
        let a4 = -pi / 2.0 * (a / 2.0 + 2.0 * g / k * (a + 0.5));
        ([h1, h2, h3, h4], [a1, a2, a3, a4])
    }

    /// Flap derivatives [H5*, H6*, H7*, H8*], [A5*, A6*, A7*, A8*] (Eq 9.7) at K = Bω/U.
    pub fn flaps(&self, k: f64) -> ([f64; 4], [f64; 4]) {
        let t = theodorsen_constants(self.c);
        let c = self.c;
        let cc = self.circulation.at_full_width(k);
        let (f, g) = (cc.re, cc.im);
        let k2 = k * k;
        let h5 = (t.t4 - f * t.t11 - 4.0 * g * t.t10 / k) / (2.0 * k);
        let h6 = (-k2 * t.t1 / 4.0 - 2.0 * f * t.t10 + k * g * t.t11 / 2.0) / k2;
        let h7 = t.t4 / (2.0 * k);
        let h8 = -t.t1 / 4.0;
        let a5 = (-t.t1 + t.t8 + c * t.t4 - t.t11 / 2.0 + f * t.t11 / 2.0 + 2.0 * g * t.t10 / k)
            / (4.0 * k);
        let a6 = match self.a6_form {
            A6Form::Theodorsen => {
                (-t.t4 - t.t10 - k2 * (t.t7 + c * t.t1) / 4.0 + f * t.t10 - k * g * t.t11 / 4.0)
                    / (2.0 * k2)
            }
            A6Form::Printed => {
                (-t.t1 - t.t10 - k2 * (t.t7 + c * t.t1) / 4.0 + f * t.t10 + k * g * t.t11 / 4.0)
                    / (2.0 * k2)
            }
        };
        let a7 = -(t.t1 - t.t8 - c * t.t4) / (4.0 * k);
        let a8 = (-t.t4 - k2 / 4.0 * (t.t7 + c * t.t1)) / (2.0 * k2);
        ([h5, h6, h7, h8], [a5, a6, a7, a8])
    }
}

impl DerivativeSet for FlatPlate {
    fn at(&self, k: f64) -> FlutterDerivatives {
        let (hd, ad) = self.deck(k);
        let (hf, af) = self.flaps(k);
        let mut fd = FlutterDerivatives::default();
        fd.h[..4].copy_from_slice(&hd);
        fd.h[4..].copy_from_slice(&hf);
        fd.a[..4].copy_from_slice(&ad);
        fd.a[4..].copy_from_slice(&af);
        fd
    }
}
