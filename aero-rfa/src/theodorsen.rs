//! Theodorsen's circulatory function C = F + iG.
//!
//! Two evaluations are provided, both as functions of the **semi-chord** reduced frequency
//! k = bω/U (b = B/2), which is the argument Theodorsen's theory and Jones' coefficients are
//! defined on:
//!
//! * [`jones`]: R. T. Jones' rational approximation, the one of Eq 9.4,
//!   C(k) ≈ 1 − 0.165 / (1 − 0.0455 i / k) − 0.335 / (1 − 0.3 i / k);
//! * [`exact`]: the exact function from Hankel functions of the second kind,
//!   C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k)), H_n⁽²⁾ = J_n − i Y_n, with the Bessel functions
//!   J0, J1, Y0, Y1 of this module (power series for x ≤ 12, Hankel's asymptotic expansion
//!   beyond; ≈ 1e-12 absolute).
//!
//! The seed writes C(K) with K = Bω/U on the full width. [`CirculationArgument`] makes the
//! reading explicit: `SemiChord` (the default, the physically correct one) evaluates
//! C at k = K/2, `FullWidth` evaluates it at K itself. Table 10.8 decides between them
//! (see `flutter/README.md`): for the 8-derivative flat plate on Table 10.2 at ρ = 1.3 the
//! semi-chord reading gives U_f = 10.08 m/s (table 10.06), the full-width reading 11.19 m/s.
//!
//! Jones' approximation differs from the exact function by at most |ΔC| = 0.0145 on
//! 0.01 ≤ k ≤ 5 (`tests/flat_plate.rs`); on Table 10.8 the exact function moves the flutter
//! speeds by −0.3 % (8 derivatives) to −2.6 % (6 derivatives).

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Euler–Mascheroni constant.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// Poles of Jones' approximation (Eq 9.4) in its own argument k = bω/U (semi-chord).
pub const JONES_POLES: [f64; 2] = [0.0455, 0.3];
/// Amplitudes of Jones' lag terms, matching [`JONES_POLES`].
pub const JONES_AMPLITUDES: [f64; 2] = [0.165, 0.335];

/// Jones' approximation of Theodorsen's function (Eq 9.4) at the semi-chord reduced frequency
/// `k` = bω/U > 0. Returns C = F + iG. At k → 0 it tends to 1.
pub fn jones(k: f64) -> Complex64 {
    let i = Complex64::i();
    let one = Complex64::new(1.0, 0.0);
    JONES_POLES
        .iter()
        .zip(JONES_AMPLITUDES)
        .fold(one, |c, (p, a)| c - a / (one - i * (p / k)))
}

impl Circulation {
    /// Jones' poles in full-width reduced-frequency units (K = Bω/U) for this reading of the
    /// argument: the lag poles of an exact RFA of the flat plate.
    pub fn jones_poles_full_width(&self) -> [f64; 2] {
        let scale = match self.argument {
            CirculationArgument::SemiChord => 2.0,
            CirculationArgument::FullWidth => 1.0,
        };
        JONES_POLES.map(|p| p * scale)
    }
}

/// Exact Theodorsen function at the semi-chord reduced frequency `k` = bω/U > 0.
pub fn exact(k: f64) -> Complex64 {
    let h0 = Complex64::new(bessel_j0(k), -bessel_y0(k));
    let h1 = Complex64::new(bessel_j1(k), -bessel_y1(k));
    h1 / (h1 + Complex64::i() * h0)
}

/// Which evaluation of C is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Approximation {
    /// Jones' rational approximation, Eq 9.4 (the seed's choice).
    #[default]
    Jones,
    /// The exact function from Bessel functions.
    Exact,
}

/// Which reduced frequency the circulatory function is evaluated at, given K = Bω/U.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum CirculationArgument {
    /// C(k) with k = K/2 = bω/U (semi-chord): Theodorsen's and Jones' definition.
    #[default]
    SemiChord,
    /// C evaluated at K = Bω/U itself (a literal reading of the seed's "C(K)").
    FullWidth,
}

/// Theodorsen's function as used by the flat-plate derivatives: an approximation and the
/// reading of its argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circulation {
    /// Which approximation of C (default Jones').
    #[serde(default)]
    pub approximation: Approximation,
    /// Where C is evaluated (default k = K/2).
    #[serde(default)]
    pub argument: CirculationArgument,
}

impl Circulation {
    /// C = F + iG at the full-width reduced frequency `k_full` = Bω/U > 0.
    pub fn at_full_width(&self, k_full: f64) -> Complex64 {
        let k = match self.argument {
            CirculationArgument::SemiChord => 0.5 * k_full,
            CirculationArgument::FullWidth => k_full,
        };
        match self.approximation {
            Approximation::Jones => jones(k),
            Approximation::Exact => exact(k),
        }
    }
}

/// Bessel function of the first kind, order 0.
pub fn bessel_j0(x: f64) -> f64 {
    let x = x.abs();
    if x <= SERIES_LIMIT {
        series_j(0, x)
    } else {
        asymptotic(0, x).0
    }
}

/// Bessel function of the first kind, order 1.
pub fn bessel_j1(x: f64) -> f64 {
    let s = x.signum();
    let x = x.abs();
    s * if x <= SERIES_LIMIT {
        series_j(1, x)
    } else {
        asymptotic(1, x).0
    }
}

/// Bessel function of the second kind, order 0, for x > 0.
pub fn bessel_y0(x: f64) -> f64 {
    if x > SERIES_LIMIT {
        return asymptotic(0, x).1;
    }
    // Y0 = (2/π)[(ln(x/2) + γ) J0(x) + Σ_{m≥1} (−1)^{m+1} H_m (x²/4)^m / (m!)²]
    let q = 0.25 * x * x;
    let mut term = 1.0; // (−1)^m (x²/4)^m / (m!)², m = 0
    let mut harmonic = 0.0;
    let mut sum = 0.0;
    for m in 1..200 {
        let mf = m as f64;
        term *= -q / (mf * mf);
        harmonic += 1.0 / mf;
        let add = -term * harmonic;
        sum += add;
        if add.abs() < 1e-17 * sum.abs().max(1e-300) && m > 2 {
            break;
        }
    }
    std::f64::consts::FRAC_2_PI * (((0.5 * x).ln() + EULER_GAMMA) * series_j(0, x) + sum)
}

/// Bessel function of the second kind, order 1, for x > 0.
pub fn bessel_y1(x: f64) -> f64 {
    if x > SERIES_LIMIT {
        return asymptotic(1, x).1;
    }
    // Y1 = (2/π)(ln(x/2) + γ) J1 − 2/(πx)
    //      − (1/π) Σ_{m≥0} (−1)^m (H_m + H_{m+1}) (x/2)^{2m+1} / (m!(m+1)!)
    let h = 0.5 * x;
    let mut term = h; // (−1)^m (x/2)^{2m+1} / (m!(m+1)!), m = 0
    let mut hm = 0.0;
    let mut hm1 = 1.0;
    let mut sum = term * (hm + hm1);
    for m in 1..200 {
        let mf = m as f64;
        term *= -h * h / (mf * (mf + 1.0));
        hm += 1.0 / mf;
        hm1 += 1.0 / (mf + 1.0);
        let add = term * (hm + hm1);
        sum += add;
        if add.abs() < 1e-17 * sum.abs().max(1e-300) && m > 2 {
            break;
        }
    }
    let pi = std::f64::consts::PI;
    (2.0 / pi) * ((h.ln() + EULER_GAMMA) * series_j(1, x)) - 2.0 / (pi * x) - sum / pi
}

/// Above this argument the asymptotic expansion is used.
const SERIES_LIMIT: f64 = 12.0;

/// J_n(x) by its power series Σ (−1)^m (x/2)^{2m+n} / (m!(m+n)!).
fn series_j(n: u32, x: f64) -> f64 {
    let h = 0.5 * x;
    let mut term = if n == 0 { 1.0 } else { h };
    let mut sum = term;
    for m in 1..200 {
        let mf = m as f64;
        term *= -h * h / (mf * (mf + n as f64));
        sum += term;
        if term.abs() < 1e-17 * sum.abs().max(1e-300) && m > 2 {
            break;
        }
    }
    sum
}

/// Hankel's asymptotic expansion: (J_n(x), Y_n(x)) for large x.
fn asymptotic(n: u32, x: f64) -> (f64, f64) {
    let mu = 4.0 * (n * n) as f64;
    let mut p = 1.0;
    let mut q = 0.0;
    let mut term = 1.0;
    let mut prev = f64::INFINITY;
    // term_j = Π_{i=1..j} (μ − (2i−1)²) / (i · 8x); even j go to P (alternating), odd to Q.
    for j in 1..60 {
        let jf = j as f64;
        let t = term * (mu - (2.0 * jf - 1.0).powi(2)) / (jf * 8.0 * x);
        if t.abs() >= prev {
            break; // the asymptotic series started to diverge
        }
        prev = t.abs();
        term = t;
        match j % 4 {
            1 => q += term,
            2 => p -= term,
            3 => q -= term,
            _ => p += term,
        }
        if term.abs() < 1e-17 {
            break;
        }
    }
    let chi = x - (0.5 * n as f64 + 0.25) * std::f64::consts::PI;
    let a = (std::f64::consts::FRAC_2_PI / x).sqrt();
    (
        a * (p * chi.cos() - q * chi.sin()),
        a * (p * chi.sin() + q * chi.cos()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn bessel_reference_values() {
        // Abramowitz & Stegun Table 9.1 / standard references.
        assert_abs_diff_eq!(bessel_j0(1.0), 0.765_197_686_557_966_6, epsilon = 1e-13);
        assert_abs_diff_eq!(bessel_j1(1.0), 0.440_050_585_744_933_5, epsilon = 1e-13);
        assert_abs_diff_eq!(bessel_y0(1.0), 0.088_256_964_215_676_96, epsilon = 1e-13);
        assert_abs_diff_eq!(bessel_y1(1.0), -0.781_212_821_300_288_7, epsilon = 1e-13);
        assert_abs_diff_eq!(bessel_j0(10.0), -0.245_935_764_451_348_3, epsilon = 1e-12);
        assert_abs_diff_eq!(bessel_y1(10.0), 0.249_015_424_206_953_9, epsilon = 1e-12);
        assert_abs_diff_eq!(bessel_j1(20.0), 0.066_833_124_175_850_04, epsilon = 1e-11);
        assert_abs_diff_eq!(bessel_y0(20.0), 0.062_640_596_809_383_9, epsilon = 1e-11);
        assert_abs_diff_eq!(bessel_y0(0.1), -1.534_238_651_350_367, epsilon = 1e-12);
    }

    #[test]
    fn series_and_asymptotic_agree_at_the_switch() {
        for n in 0..2 {
            let x = SERIES_LIMIT;
            let (ja, ya) = asymptotic(n, x);
            let js = series_j(n, x);
            assert_abs_diff_eq!(ja, js, epsilon = 1e-10);
            let ys = if n == 0 { bessel_y0(x) } else { bessel_y1(x) };
            assert_abs_diff_eq!(ya, ys, epsilon = 1e-10);
        }
    }

    #[test]
    fn wronskian() {
        // J1 Y0 − J0 Y1 = 2/(πx)
        for &x in &[0.05, 0.3, 1.7, 5.0, 11.9, 12.1, 30.0] {
            let w = bessel_j1(x) * bessel_y0(x) - bessel_j0(x) * bessel_y1(x);
            assert_abs_diff_eq!(w, 2.0 / (std::f64::consts::PI * x), epsilon = 1e-11);
        }
    }
}
