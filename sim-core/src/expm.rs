//! `Φ = e^{A h}` and `Ψ = ∫₀ʰ e^{A s} ds` of an `n × n` matrix `A`, for the exact integrator.
//!
//! Both are the top row of the exponential of the augmented matrix
//! `M = [[A h, I h], [0, 0]]` (Van Loan). Every power and every rational function of `M` keeps
//! its form `[[X, Y], [0, c I]]`, so the exponential is computed on that form: a product costs
//! two `n × n` products instead of one `2n × 2n` product (a quarter of the arithmetic), and
//! the Padé solve is one `n × n` factorization. The method is scaling and squaring with the degree-13 Padé approximant
//! (Higham 2005, "The scaling and squaring method for the matrix exponential revisited"):
//! `M / 2^s`, `r₁₃`, then `s` squarings, with `s` from the norms of `M⁶` and `M⁸` as in Al-Mohy
//! and Higham 2009 ("A new scaling and squaring algorithm for the matrix exponential").

use nalgebra::DMatrix;

/// `[[x, y], [0, c I]]`.
struct Affine {
    x: DMatrix<f64>,
    y: DMatrix<f64>,
    c: f64,
}

// Few allocations: the exact integrator's set-up is counted (`tests/it_speed.rs`).
impl Affine {
    fn mul(&self, o: &Affine) -> Affine {
        let mut y = &self.x * &o.y;
        y.zip_apply(&self.y, |a, b| *a += b * o.c);
        Affine {
            x: &self.x * &o.x,
            y,
            c: self.c * o.c,
        }
    }

    /// `Σ kᵢ tᵢ`.
    fn combine(terms: &[(f64, &Affine)]) -> Affine {
        let (n, m) = (terms[0].1.x.nrows(), terms[0].1.y.ncols());
        let mut out = Affine {
            x: DMatrix::zeros(n, n),
            y: DMatrix::zeros(n, m),
            c: 0.0,
        };
        for &(k, t) in terms {
            out.x.zip_apply(&t.x, |a, b| *a += b * k);
            out.y.zip_apply(&t.y, |a, b| *a += b * k);
            out.c += k * t.c;
        }
        out
    }

    fn scaled(mut self, k: f64) -> Affine {
        self.x *= k;
        self.y *= k;
        self.c *= k;
        self
    }

    /// The one-norm (largest column sum) of the whole `[[x, y], [0, c I]]`; NaN if an entry
    /// is (a product that overflowed).
    fn norm1(&self) -> f64 {
        let col = |c: nalgebra::DVectorView<f64>| c.iter().map(|v| v.abs()).sum::<f64>();
        let max = |a: f64, b: f64| {
            if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            }
        };
        let left = self.x.column_iter().map(col).fold(0.0, max);
        let right = self.y.column_iter().map(col).fold(0.0, max);
        max(left, right + self.c.abs())
    }

    fn identity(n: usize) -> Affine {
        Affine {
            x: DMatrix::identity(n, n),
            y: DMatrix::zeros(n, n),
            c: 1.0,
        }
    }
}

/// Padé coefficients of degree 13 (Higham 2005, Table 2.3 and Eq 2.3).
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// θ₁₃: the largest one-norm for which `r₁₃` is accurate to double precision (Higham 2005).
const THETA_13: f64 = 5.371920351148152;

/// `(Φ, Ψ)` of `a` over `h` (see the module doc); `None` for a non-finite `a` or `h` (or a
/// singular Padé denominator, which a finite `a h` does not give).
pub(crate) fn phi_psi(a: &DMatrix<f64>, h: f64) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    if !(h.is_finite() && a.iter().all(|v| v.is_finite())) {
        return None;
    }
    let m = Affine {
        x: a * h,
        y: DMatrix::identity(n, n) * h,
        c: 0.0,
    };
    let m2 = m.mul(&m);
    let m4 = m2.mul(&m2);
    let m6 = m4.mul(&m2);
    let m8 = m4.mul(&m4);
    // The scaling from ‖M⁶‖^(1/6) and ‖M⁸‖^(1/8) rather than ‖M‖ (η₃ of Al-Mohy and Higham
    // 2009, Algorithm 5.1, never below the η₅ it takes; its ℓ correction is left out, and
    // the tests compare a stiff non-normal matrix with the full exponential): a non-normal M
    // (a structure's stiffness over its mass) is not over-scaled, and fewer squarings lose
    // less to rounding. Powers that overflow fall back to ‖M‖.
    let (d6, d8) = (m6.norm1().powf(1.0 / 6.0), m8.norm1().powf(1.0 / 8.0));
    let overflow = !(d6.is_finite() && d8.is_finite());
    let eta = if overflow { m.norm1() } else { d6.max(d8) };
    if !eta.is_finite() {
        return None;
    }
    let s = if eta > THETA_13 {
        (eta / THETA_13).log2().ceil() as i32
    } else {
        0
    };
    let k = 2f64.powi(-s);
    drop(m8);
    let (m, m2, m4, m6) = if overflow {
        let m = m.scaled(k);
        let m2 = m.mul(&m);
        let m4 = m2.mul(&m2);
        let m6 = m4.mul(&m2);
        (m, m2, m4, m6)
    } else {
        (
            m.scaled(k),
            m2.scaled(k.powi(2)),
            m4.scaled(k.powi(4)),
            m6.scaled(k.powi(6)),
        )
    };
    let b = &B13;
    let id = Affine::identity(n);
    let u_inner = Affine::combine(&[(b[13], &m6), (b[11], &m4), (b[9], &m2)]);
    let u_outer = Affine::combine(&[(b[7], &m6), (b[5], &m4), (b[3], &m2), (b[1], &id)]);
    let u = m.mul(&Affine::combine(&[
        (1.0, &m6.mul(&u_inner)),
        (1.0, &u_outer),
    ]));
    let v_inner = Affine::combine(&[(b[12], &m6), (b[10], &m4), (b[8], &m2)]);
    let v_outer = Affine::combine(&[(b[6], &m6), (b[4], &m4), (b[2], &m2), (b[0], &id)]);
    let v = Affine::combine(&[(1.0, &m6.mul(&v_inner)), (1.0, &v_outer)]);
    // r = (V − U)⁻¹ (V + U); with q = V − U = [[Xq, Yq], [0, cq I]] and p = V + U:
    // r = [[Xq⁻¹ Xp, Xq⁻¹ (Yp − Yq cp / cq)], [0, cp / cq]].
    let p = Affine::combine(&[(1.0, &v), (1.0, &u)]);
    let q = Affine::combine(&[(1.0, &v), (-1.0, &u)]);
    let lu = q.x.lu();
    let mut y = p.y;
    let ratio = p.c / q.c;
    y.zip_apply(&q.y, |a, b| *a -= b * ratio);
    let mut r = Affine {
        x: lu.solve(&p.x)?,
        y: lu.solve(&y)?,
        c: ratio,
    };
    for _ in 0..s {
        r = r.mul(&r);
    }
    Some((r.x, r.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full `2n × 2n` exponential of the augmented matrix (nalgebra's `exp`).
    fn augmented(a: &DMatrix<f64>, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = a.nrows();
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&(a * h));
        for i in 0..n {
            m[(i, n + i)] = h;
        }
        let e = m.exp();
        (
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, n)).into_owned(),
        )
    }

    fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
    }

    /// A damped oscillator: Φ and Ψ in closed form.
    #[test]
    fn oscillator_in_closed_form() {
        let (w, z) = (2.0 * std::f64::consts::PI * 3.0, 0.02);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * z * w]);
        for h in [1e-4, 1e-3, 5e-3, 0.1, 2.0] {
            let (phi, psi) = phi_psi(&a, h).unwrap();
            let (wd, sg) = (w * (1.0 - z * z).sqrt(), z * w);
            let (e, c, s) = ((-sg * h).exp(), (wd * h).cos(), (wd * h).sin());
            let exact = DMatrix::from_row_slice(
                2,
                2,
                &[
                    e * (c + sg / wd * s),
                    e * s / wd,
                    -e * w * w / wd * s,
                    e * (c - sg / wd * s),
                ],
            );
            // as accurate as the full augmented exponential, here within 1e-13 of the truth
            assert!(
                rel(&phi, &exact) < 1e-13,
                "h = {h}: Φ {}",
                rel(&phi, &exact)
            );
            // A Ψ = Φ − I (A is invertible here)
            let back = &a * &psi;
            let want = &exact - DMatrix::identity(2, 2);
            assert!(
                rel(&back, &want) < 1e-12,
                "h = {h}: Ψ {}",
                rel(&back, &want)
            );
        }
    }

    /// A singular and a zero `A` (Ψ = h I for A = 0), and a stiff, non-normal one against the
    /// full augmented exponential.
    #[test]
    fn against_the_augmented_exponential() {
        let (phi, psi) = phi_psi(&DMatrix::zeros(3, 3), 0.25).unwrap();
        assert_eq!(phi, DMatrix::identity(3, 3));
        assert!(rel(&psi, &(DMatrix::identity(3, 3) * 0.25)) < 1e-15);
        let n = 38;
        let a = DMatrix::from_fn(n, n, |i, j| {
            let v = ((i * 37 + j * 11) as f64 * 0.61).sin();
            if i == j {
                -30.0 * (1.0 + i as f64)
            } else if j == i + 1 {
                200.0 * v
            } else {
                5.0 * v
            }
        });
        let mut singular = a.clone();
        singular.row_mut(4).fill(0.0);
        for m in [&a, &singular] {
            for h in [1e-3, 5e-3, 0.05] {
                let (phi, psi) = phi_psi(m, h).unwrap();
                let (phi_ref, psi_ref) = augmented(m, h);
                assert!(
                    rel(&phi, &phi_ref) < 1e-12,
                    "h = {h}: Φ {}",
                    rel(&phi, &phi_ref)
                );
                assert!(
                    rel(&psi, &psi_ref) < 1e-12,
                    "h = {h}: Ψ {}",
                    rel(&psi, &psi_ref)
                );
            }
        }
        assert!(phi_psi(&DMatrix::from_element(2, 2, f64::NAN), 1e-3).is_none());
        // powers beyond the range of f64: scaled by ‖M‖ (Φ = 0, Ψ = A⁻¹ to rounding)
        let (phi, psi) = phi_psi(&(DMatrix::identity(2, 2) * -1e200), 1.0).unwrap();
        assert_eq!(phi, DMatrix::zeros(2, 2));
        assert!(
            rel(&psi, &(DMatrix::identity(2, 2) * 1e-200)) < 1e-12,
            "{psi}"
        );
    }
}
