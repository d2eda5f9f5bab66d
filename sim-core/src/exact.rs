//! The exact integrator of a system affine in its state ([`IntegratorConfig::LinearExact`]).
//!
//! For a held input `u`, `dx/dt = A x + b` with `A = A(u)`, `b = b(u)` constant over the
//! interval, so `x(t + h) = Φ x(t) + Ψ b` with `Φ = e^{A h}` and `Ψ = ∫₀ʰ e^{A s} ds`, both
//! read from one matrix exponential of the augmented matrix `[[A h, I h], [0, 0]]`, whose
//! top row is `[Φ, Ψ]` (Van Loan). `A` is probed column by column from the right-hand side
//! (`A e_j = f(e_j) − f(0)`), checked for affinity at one more state, and rebuilt only when
//! the input changes it; `[Φ, Ψ]` is kept for each interval length met. Per interval the cost
//! is one right-hand side (`b = f(0)`) and one `n × 2n` matrix–vector product.
//!
//! [`IntegratorConfig::LinearExact`]: crate::IntegratorConfig::LinearExact

use nalgebra::{DMatrix, DVector};

use crate::engine::Advance;
use crate::system::ContinuousSystem;

/// Largest relative misfit of the affine model at the check state before the system is
/// called not affine (rounding of a 40-state right-hand side stays near 1e-14).
const AFFINE_TOL: f64 = 1e-9;

/// The exact stepper; `I` is the held input type.
pub(crate) struct LinearExact<I> {
    base_dt_s: f64,
    /// The input `A` was probed at; `None` before the first interval.
    probed_at: Option<I>,
    a: DMatrix<f64>,
    /// `[Φ, Ψ]` (n × 2n) for each interval length (in base steps) met since `A` was probed.
    maps: Vec<(u64, DMatrix<f64>)>,
    /// `[x; b]` and the product.
    w: DVector<f64>,
    out: DVector<f64>,
    /// Scratch for probing: a state and its derivative.
    e: Vec<f64>,
    f: Vec<f64>,
    count: u64,
}

impl<I> LinearExact<I> {
    pub(crate) fn new(n: usize, base_dt_s: f64, count: u64) -> Self {
        Self {
            base_dt_s,
            probed_at: None,
            a: DMatrix::zeros(n, n),
            maps: Vec::new(),
            w: DVector::zeros(2 * n),
            out: DVector::zeros(n),
            e: vec![0.0; n],
            f: vec![0.0; n],
            count,
        }
    }
}

impl<I: Clone> LinearExact<I> {
    /// Probe `A(u)` (with `b(u)` already in the lower half of `w`) and check it at one state.
    fn probe<P: ContinuousSystem<Input = I>>(
        &mut self,
        plant: &P,
        t_s: f64,
        u: &I,
    ) -> Result<(), String> {
        let n = self.e.len();
        self.e.fill(0.0);
        for j in 0..n {
            self.e[j] = 1.0;
            plant.rhs(t_s, &self.e, u, &mut self.f);
            self.e[j] = 0.0;
            for i in 0..n {
                self.a[(i, j)] = self.f[i] - self.w[n + i];
            }
        }
        // Affinity check at a state with every entry non-zero and of unit order.
        for (i, e) in self.e.iter_mut().enumerate() {
            *e = ((i + 1) as f64).sin();
        }
        plant.rhs(t_s, &self.e, u, &mut self.f);
        for i in 0..n {
            let mut pred = self.w[n + i];
            let mut scale = self.w[n + i].abs();
            for j in 0..n {
                pred += self.a[(i, j)] * self.e[j];
                scale += (self.a[(i, j)] * self.e[j]).abs();
            }
            if !pred.is_finite() || !self.f[i].is_finite() {
                return Err(format!("non-finite state matrix (row {i})"));
            }
            if (self.f[i] - pred).abs() > AFFINE_TOL * scale.max(f64::MIN_POSITIVE) {
                return Err(format!(
                    "the system is not affine in its state (derivative {i}: {} against the \
                     affine model's {pred}); the exact integrator needs a linear model, use RK4",
                    self.f[i]
                ));
            }
        }
        self.probed_at = Some(u.clone());
        self.maps.clear();
        Ok(())
    }

    /// Index in `maps` of `[Φ, Ψ]` for an interval of `steps` base steps (computed once per
    /// probed `A`).
    fn map_index(&mut self, steps: u64) -> usize {
        if let Some(i) = self.maps.iter().position(|(s, _)| *s == steps) {
            return i;
        }
        let n = self.e.len();
        let h = steps as f64 * self.base_dt_s;
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        for i in 0..n {
            m[(i, n + i)] = h;
        }
        let top = m.exp().rows(0, n).into_owned();
        self.maps.push((steps, top));
        self.maps.len() - 1
    }
}

impl<P> Advance<P> for LinearExact<P::Input>
where
    P: ContinuousSystem,
    P::Input: Clone,
{
    fn advance(
        &mut self,
        plant: &P,
        u: &P::Input,
        k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), String> {
        let n = x.len();
        let t_s = k0 as f64 * self.base_dt_s;
        self.e.fill(0.0);
        plant.rhs(t_s, &self.e, u, &mut self.f);
        self.w.as_mut_slice()[n..].copy_from_slice(&self.f);
        let same = self
            .probed_at
            .as_ref()
            .is_some_and(|p| plant.same_state_matrix(p, u));
        if !same {
            self.probe(plant, t_s, u)?;
        }
        self.w.as_mut_slice()[..n].copy_from_slice(x);
        let i = self.map_index(k1 - k0);
        self.out.gemv(1.0, &self.maps[i].1, &self.w, 0.0);
        x.copy_from_slice(self.out.as_slice());
        self.count += 1;
        Ok(())
    }

    fn integrator_steps(&self) -> u64 {
        self.count
    }
}
