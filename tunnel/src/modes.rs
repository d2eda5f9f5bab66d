//! The sum of a turbulence stream's Fourier modes, ξ(x) = Σ a_m cos(2π(κ_m x + φ_m)), in
//! SIMD lanes.
//!
//! The phase is reduced to a fraction of a cycle before the cosine, and the cosine of a
//! fraction of a cycle is a short polynomial ([`cos_cycles`]): no call to libm's `cos`,
//! whose cost decided a turbulent run's time. The modes are summed in [`LANES`] partial sums
//! combined in a fixed order, so the result is the same bits on every CPU: the same operations
//! run lane by lane whether the compiler uses AVX-512, AVX2 or the baseline's two lanes (Rust
//! does not fuse a multiplication and an addition).

use multiversion::multiversion;

/// Partial sums of [`Modes::sum`].
const LANES: usize = 8;

/// 1/n! for the even n of the cosine's Taylor series, 2..20 (correctly rounded).
const COS: [f64; 10] = [
    0.5,
    0.041666666666666664,
    0.001388888888888889,
    2.48015873015873e-05,
    2.755731922398589e-07,
    2.08767569878681e-09,
    1.1470745597729725e-11,
    4.779477332387385e-14,
    1.5619206968586225e-16,
    4.110317623312165e-19,
];

/// cos(2π f) for |f| < 1 (f a fraction of a cycle), within a few units in the last place.
///
/// f = q/2 + r with q = round(2f) and |r| ≤ 1/4, so cos(2πf) = (−1)^q cos t with t = 2πr
/// within ±π/2, where the Taylor series of cos to t²⁰ leaves out less than 2e-17. No
/// branch, so that the modes run in SIMD lanes.
#[inline(always)]
pub(crate) fn cos_cycles(f: f64) -> f64 {
    let q = (2.0 * f).round_ties_even();
    let t = std::f64::consts::TAU * (f - 0.5 * q);
    // 1 + u (k₁ + u (k₂ + … + u k₁₀)) with u = −t²: the series' alternating signs
    let u = -(t * t);
    let c = 1.0 + u * COS.iter().rev().fold(0.0, |p, &k| k + u * p);
    // (−1)^q: q mod 2 is 0 or 1
    let odd = q - 2.0 * (0.5 * q).floor();
    c - 2.0 * odd * c
}

/// The modes of one stream as columns, padded with modes of zero amplitude to a whole
/// number of [`LANES`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Modes {
    kappa_per_m: Vec<f64>,
    phase_cycles: Vec<f64>,
    amplitude: Vec<f64>,
}

impl Modes {
    /// From (wavenumber κ, cycles/m; amplitude a; phase φ, cycles) of each mode.
    pub(crate) fn new(modes: impl IntoIterator<Item = (f64, f64, f64)>) -> Self {
        let mut m = Modes {
            kappa_per_m: Vec::new(),
            phase_cycles: Vec::new(),
            amplitude: Vec::new(),
        };
        for (k, a, p) in modes {
            m.kappa_per_m.push(k);
            m.amplitude.push(a);
            m.phase_cycles.push(p);
        }
        let padded = m.kappa_per_m.len().next_multiple_of(LANES);
        m.kappa_per_m.resize(padded, 0.0);
        m.amplitude.resize(padded, 0.0);
        m.phase_cycles.resize(padded, 0.0);
        m
    }

    /// ξ(x) at the travelled distance `x_m`.
    pub(crate) fn sum(&self, x_m: f64) -> f64 {
        lane_sum(self, x_m)
    }

    /// The sum in [`LANES`] partial sums, combined in a fixed order.
    #[inline(always)]
    pub(crate) fn sum_lanes(&self, x_m: f64) -> f64 {
        let mut acc = [0.0; LANES];
        let cols = self
            .kappa_per_m
            .chunks_exact(LANES)
            .zip(self.phase_cycles.chunks_exact(LANES))
            .zip(self.amplitude.chunks_exact(LANES));
        for ((k, p), a) in cols {
            for l in 0..LANES {
                acc[l] += a[l] * cos_cycles((k[l] * x_m + p[l]).fract());
            }
        }
        ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
    }
}

/// [`Modes::sum_lanes`] compiled for the widest vectors the CPU has (AVX-512, AVX2 or the
/// baseline, chosen at run time).
// Dispatch by `multiversion`: its clones are `#[target_feature]` copies of this one body.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn lane_sum(modes: &Modes, x_m: f64) -> f64 {
    modes.sum_lanes(x_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn cos_cycles_matches_the_cosine_and_its_exact_values() {
        // exact values at the quarters and eighths and sixths of a cycle
        let r2 = std::f64::consts::FRAC_1_SQRT_2;
        for (f, want) in [
            (0.0, 1.0),
            (0.25, 0.0),
            (0.5, -1.0),
            (0.75, 0.0),
            (-0.25, 0.0),
            (-0.5, -1.0),
            (0.125, r2),
            (0.375, -r2),
            (-0.875, r2),
            (1.0 / 6.0, 0.5),
            (1.0 / 3.0, -0.5),
        ] {
            let got = cos_cycles(f);
            assert!(
                (got - want).abs() <= 3e-16,
                "cos(2π·{f}) = {got}, want {want}"
            );
        }
        // against libm on 200 000 fractions of (−1, 1): of the polynomial alone, with libm's
        // cosine of the same reduced argument; and of the whole, with libm's cos(2πf), whose
        // argument is itself rounded by up to half an ulp of 2π
        let tau = std::f64::consts::TAU;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut poly, mut whole): (f64, f64) = (0.0, 0.0);
        for _ in 0..200_000 {
            let f: f64 = rng.random_range(-1.0..1.0);
            let q = (2.0 * f).round_ties_even();
            let reduced = (tau * (f - 0.5 * q)).cos() * if q % 2.0 == 0.0 { 1.0 } else { -1.0 };
            poly = poly.max((cos_cycles(f) - reduced).abs());
            whole = whole.max((cos_cycles(f) - (tau * f).cos()).abs());
        }
        assert!(poly < 4e-16, "polynomial against libm: {poly:e}");
        assert!(whole < 1e-15, "against libm's cos(2πf): {whole:e}");
        assert!(cos_cycles(f64::NAN).is_nan());
    }

    #[test]
    fn the_lane_sum_is_the_plain_sum_and_the_same_bits_on_every_path() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let raw: Vec<(f64, f64, f64)> = (0..61)
            .map(|_| {
                (
                    rng.random_range(0.01..20.0),
                    rng.random_range(0.0..0.3),
                    rng.random::<f64>(),
                )
            })
            .collect();
        let modes = Modes::new(raw.iter().copied());
        assert_eq!(modes.amplitude.len(), 64, "padded to whole lanes");
        for i in 0..500 {
            let x = 0.37 * i as f64;
            let plain: f64 = raw
                .iter()
                .map(|&(k, a, p)| a * (std::f64::consts::TAU * (k * x + p).fract()).cos())
                .sum();
            let s = modes.sum(x);
            assert!((s - plain).abs() < 1e-13, "x = {x}: {s} against {plain}");
            // the dispatched path (AVX-512 or AVX2 here) and the baseline give the same bits
            assert_eq!(s.to_bits(), modes.sum_lanes(x).to_bits(), "x = {x}");
        }
    }
}
