//! Static geometry of the deck the viewer draws, and the rigid-body pose math.
//!
//! Frame and signs: `docs/conventions.md` (x downwind, y from wall side A to side B, z down;
//! α nose-up is a rotation about −y, β side-B-down a rotation about +x; flap angles in the
//! sense of positive pitch). The caller fills [`DeckGeometry`] from the plant's sections and
//! laser array; [`DeckGeometry::smartbridge`] is the SmartBridge of Table 5.1 / Eq 5.2.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

pub use smartbridge::N_SECTIONS;

/// One flap's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapGeometry {
    /// x of the hinge line, m (negative: leading/upwind flap; positive: trailing flap).
    pub hinge_x_m: f64,
    /// Chord of the flap, m. The plate is drawn from the hinge outward up to the deck's full
    /// width B (when the chord reaches that far; the rest of the chord lies inboard of the
    /// hinge, as on the SmartBridge: 139 mm chord, 120 mm outside the core).
    pub chord_m: f64,
    /// Spanwise length of the flap, m (centred on its section).
    pub length_m: f64,
}

/// One spanwise section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionGeometry {
    /// Spanwise position y_j of the section's centre, m.
    pub y_m: f64,
    /// Spanwise extent of the section, m.
    pub span_m: f64,
    /// Leading (upwind) flap.
    pub leading: FlapGeometry,
    /// Trailing (downwind) flap.
    pub trailing: FlapGeometry,
}

/// What the viewer needs to draw the deck: widths, thickness, sections with their flaps, and
/// the laser measurement points. Plain data; the caller fills it from `plant`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeckGeometry {
    /// Core width B' (without flaps), m.
    pub core_width_m: f64,
    /// Width B with the flaps, m.
    pub width_m: f64,
    /// Deck thickness D, m (drawing only).
    pub thickness_m: f64,
    /// Sections S1..S4 from side A to side B.
    pub sections: [SectionGeometry; N_SECTIONS],
    /// (x, y) of the laser measurement points L1..L4, m (Eq 5.2: (∓d/2, ∓l/2)).
    pub lasers_xy_m: [[f64; 2]; 4],
}

impl DeckGeometry {
    /// The SmartBridge: B' = 0.5 m, B = 0.74 m, D = 48 mm, L = 1.8 m in four 0.45 m sections,
    /// 0.4 m long flaps of 139 mm chord hinged at ±B'/2 (Table 5.1, ch. 5.1.3), lasers at
    /// (±d/2, ±l/2) with d = 0.820 m, l = 2.245 m (Eq 5.2).
    pub fn smartbridge() -> Self {
        let span = 1.8 / N_SECTIONS as f64;
        let flap = |leading: bool| FlapGeometry {
            hinge_x_m: if leading { -0.25 } else { 0.25 },
            chord_m: 0.139,
            length_m: 0.4,
        };
        let (x, y) = (0.5 * 0.820, 0.5 * 2.245);
        Self {
            core_width_m: 0.5,
            width_m: 0.74,
            thickness_m: 0.048,
            sections: std::array::from_fn(|j| SectionGeometry {
                y_m: -0.9 + (j as f64 + 0.5) * span,
                span_m: span,
                leading: flap(true),
                trailing: flap(false),
            }),
            lasers_xy_m: [[-x, -y], [x, -y], [-x, y], [x, y]],
        }
    }

    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        pos("core_width_m", self.core_width_m)?;
        pos("width_m", self.width_m)?;
        pos("thickness_m", self.thickness_m)?;
        if self.width_m < self.core_width_m {
            return Err(invalid("width_m", "smaller than core_width_m"));
        }
        for (j, s) in self.sections.iter().enumerate() {
            let f = |n: &str| format!("sections[{j}].{n}");
            if !s.y_m.is_finite() {
                return Err(invalid(f("y_m"), "not finite"));
            }
            pos(&f("span_m"), s.span_m)?;
            for (name, fl, leading) in [
                ("leading", &s.leading, true),
                ("trailing", &s.trailing, false),
            ] {
                pos(&f(&format!("{name}.chord_m")), fl.chord_m)?;
                pos(&f(&format!("{name}.length_m")), fl.length_m)?;
                let ok = if leading {
                    fl.hinge_x_m < 0.0
                } else {
                    fl.hinge_x_m > 0.0
                };
                if !ok || !fl.hinge_x_m.is_finite() {
                    return Err(invalid(
                        f(&format!("{name}.hinge_x_m")),
                        if leading {
                            "must be negative (upwind)"
                        } else {
                            "must be positive (downwind)"
                        },
                    ));
                }
            }
        }
        for (i, l) in self.lasers_xy_m.iter().enumerate() {
            if !l[0].is_finite() || !l[1].is_finite() {
                return Err(invalid(format!("lasers_xy_m[{i}]"), "not finite"));
            }
        }
        Ok(())
    }

    /// Spanwise extent of the deck, (y_min, y_max), m: the union of the sections.
    pub fn span_extent_m(&self) -> (f64, f64) {
        self.sections
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (
                    lo.min(s.y_m - 0.5 * s.span_m),
                    hi.max(s.y_m + 0.5 * s.span_m),
                )
            })
    }

    /// The flap of index `i` in the order of [`recorder::FLAP_NAMES`] (l1..l4, t1..t4), with
    /// its section's y.
    pub fn flap(&self, i: usize) -> (FlapGeometry, f64) {
        let s = &self.sections[i % N_SECTIONS];
        (
            if i < N_SECTIONS {
                s.leading
            } else {
                s.trailing
            },
            s.y_m,
        )
    }

    /// Where a flap's plate lies along its own outward axis, measured from the hinge: the
    /// plate runs from `-inboard` to `outboard` (m, both ≥ 0), `outboard + inboard = chord`.
    pub fn flap_plate_extent_m(&self, f: &FlapGeometry) -> (f64, f64) {
        let room = 0.5 * self.width_m - f.hinge_x_m.abs();
        let outboard = if room > 0.0 {
            room.min(f.chord_m)
        } else {
            f.chord_m
        };
        (outboard, f.chord_m - outboard)
    }
}

fn pos(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be positive and finite, got {v}"),
        ))
    }
}

/// Rotation of the deck for pitch α (nose-up, about −y) and roll β (side B down, about +x):
/// R = R_x(β) · R_{−y}(α). To first order a deck point (x, y, 0) moves down by x α + y β.
pub fn deck_rotation(alpha_rad: f64, beta_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), beta_rad)
        * UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), alpha_rad)
}

/// Rotation of a flap about its hinge (parallel to y) by its angle, in the sense of positive
/// pitch (about −y): a positive trailing flap turns its free (downwind) edge down, a positive
/// leading flap its free (upwind) edge up.
pub fn flap_rotation(angle_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), angle_rad)
}

/// A deck-fixed point `p` (m, deck frame) in the world for the deck state (h, α, β):
/// (0, 0, h) + R(α, β) p.
pub fn deck_point(h_m: f64, alpha_rad: f64, beta_rad: f64, p: [f64; 3]) -> [f64; 3] {
    let w = deck_rotation(alpha_rad, beta_rad) * Vector3::new(p[0], p[1], p[2])
        + Vector3::new(0.0, 0.0, h_m);
    [w.x, w.y, w.z]
}

/// A rerun quaternion (x, y, z, w; f32) of a nalgebra unit quaternion.
pub(crate) fn to_rerun(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let c = q.coords; // nalgebra stores (i, j, k, w)
    rerun::Quaternion::from_xyzw([c.x as f32, c.y as f32, c.z as f32, c.w as f32])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smartbridge_is_valid_and_spans_1_8_m() {
        let g = DeckGeometry::smartbridge();
        g.validate().unwrap();
        let (lo, hi) = g.span_extent_m();
        assert!((lo + 0.9).abs() < 1e-12 && (hi - 0.9).abs() < 1e-12);
        // 120 mm of the 139 mm chord outside the core (ch. 5.1.3): B/2 − B'/2 = 0.12 m.
        let (out, inb) = g.flap_plate_extent_m(&g.sections[0].trailing);
        assert!((out - 0.12).abs() < 1e-12 && (inb - 0.019).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_field() {
        let mut g = DeckGeometry::smartbridge();
        g.sections[2].leading.hinge_x_m = 0.25;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("sections[2].leading.hinge_x_m"), "{e}");
        let mut g = DeckGeometry::smartbridge();
        g.sections[1].span_m = 0.0;
        assert!(
            g.validate()
                .unwrap_err()
                .to_string()
                .contains("sections[1].span_m")
        );
    }
}
