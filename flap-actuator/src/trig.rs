//! sin and cos without branches, so that a loop over the motor lanes vectorizes (the C
//! library's `sincos` is a call per angle: eight per millisecond for the reference angles of
//! [`HeldTorque::around`](crate::torque::HeldTorque::around), ≈ 11 % of the full SmartBridge).
//!
//! The method and constants are fdlibm's (as in musl): the angle is reduced by π/2 in two
//! Cody–Waite rounds (π/2 to 118 bits, the remainder kept as a head and a tail), then the
//! kernel polynomials on [−π/4, π/4] and the quadrant by selects. Within one unit in the last
//! place of the correctly rounded values for |x| ≤ [`MAX_RAD`] (`tests` below); farther or
//! non-finite angles go to [`f64::sin_cos`].

// fdlibm's constants are kept digit for digit as published, so they can be checked against it.
#![allow(clippy::excessive_precision)]

/// Largest |x|, rad, that [`sin_cos`] reduces itself (the two rounds hold while n π/2 has
/// at most 20 bits of n).
pub const MAX_RAD: f64 = 1e5;

/// 2/π (the same f64 as `std::f64::consts::FRAC_2_PI`, written as in fdlibm's `__rem_pio2`).
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5 · 2⁵²: adding and subtracting it rounds to an integer, whose low bits are the
/// quadrant.
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// π/2 as PIO2_1 + PIO2_2 + PIO2_2T (33 + 33 + 53 bits).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x, cos x): [`reduced_sin_cos`] for |x| ≤ [`MAX_RAD`], else [`f64::sin_cos`].
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= MAX_RAD {
        reduced_sin_cos(x)
    } else {
        x.sin_cos()
    }
}

/// [`sin_cos`] of every entry, the same bits; the loop over the entries vectorizes (inlined
/// always, to be compiled as wide as its caller).
#[inline(always)]
pub fn sin_cos_each<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    for l in 0..N {
        (s[l], c[l]) = reduced_sin_cos(x[l]);
    }
    for l in 0..N {
        if !(x[l].abs() <= MAX_RAD) {
            (s[l], c[l]) = x[l].sin_cos();
        }
    }
    (s, c)
}

/// (sin x, cos x) for |x| ≤ [`MAX_RAD`] (meaningless beyond), without branches.
#[inline(always)]
pub fn reduced_sin_cos(x: f64) -> (f64, f64) {
    let t = x * INV_PIO2 + TO_INT;
    let quadrant = t.to_bits() & 3;
    let n = t - TO_INT;
    // x − n π/2 as y + yy: n PIO2_1 and n PIO2_2 are exact, the first difference too
    // (Sterbenz), the second's rounding error is carried into the tail
    let r0 = x - n * PIO2_1;
    let w0 = n * PIO2_2;
    let r = r0 - w0;
    let w = n * PIO2_2T - ((r0 - r) - w0);
    let y = r - w;
    let yy = (r - y) - w;
    // fdlibm's __kernel_sin and __kernel_cos with the tail
    let z = y * y;
    let z2 = z * z;
    let v = z * y;
    let rs = S2 + z * (S3 + z * S4) + z * z2 * (S5 + z * S6);
    let sin = y - ((z * (0.5 * yy - v * rs) - yy) - v * S1);
    let rc = z * (C1 + z * (C2 + z * C3)) + z2 * z2 * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_hz = 1.0 - hz;
    let cos = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y * yy));
    let (s, c) = if quadrant & 1 == 0 {
        (sin, cos)
    } else {
        (cos, -sin)
    };
    if quadrant & 2 == 0 { (s, c) } else { (-s, -c) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_one_ulp_of_the_c_library() {
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            for (got, want) in [(s, s_ref), (c, c_ref)] {
                // near a zero of the function, one ulp of the argument's reduction
                let e = if want.abs() < 1e-300 {
                    (got - want).abs() / f64::MIN_POSITIVE
                } else {
                    (got - want).abs() / (f64::EPSILON * 2.0f64.powf(want.abs().log2().floor()))
                };
                worst = worst.max(e);
                assert!(e <= 1.0, "x = {x:e}: {got:e} against {want:e} ({e} ulp)");
            }
        };
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..400_000 {
            check((uniform() - 0.5) * 2.0 * std::f64::consts::PI);
        }
        for _ in 0..100_000 {
            check((uniform() - 0.5) * 2.0 * 1e3);
            check((uniform() - 0.5) * 2.0 * MAX_RAD);
            // within 1e-3 of a multiple of π/2, where the reduction cancels
            let k = (uniform() * 40.0).floor() - 20.0;
            check(k * std::f64::consts::FRAC_PI_2 + (uniform() - 0.5) * 2e-3);
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            5e-324,
            1e-8,
            std::f64::consts::FRAC_PI_4,
            1.0,
            100.0,
        ] {
            check(x);
        }
        assert!(
            worst > 0.0,
            "some result differs (the test compares something)"
        );
    }

    #[test]
    fn each_entry_is_sin_cos_bit_for_bit() {
        let x = [0.3, -1.2, 2e5, f64::NAN, 1e-9, -7.0, 3.1, f64::NEG_INFINITY];
        let (s, c) = sin_cos_each(&x);
        for l in 0..8 {
            let (s1, c1) = sin_cos(x[l]);
            assert_eq!(
                (s[l].to_bits(), c[l].to_bits()),
                (s1.to_bits(), c1.to_bits()),
                "{}",
                x[l]
            );
        }
    }

    #[test]
    fn far_and_non_finite_angles_go_to_the_library() {
        for x in [1e6, -3e7, 1e300, f64::INFINITY, f64::NAN] {
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            assert_eq!(s.to_bits(), s_ref.to_bits(), "{x}");
            assert_eq!(c.to_bits(), c_ref.to_bits(), "{x}");
        }
    }
}
