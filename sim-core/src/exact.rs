//! The exact integrator of a system affine in its state ([`IntegratorConfig::LinearExact`]).
//!
//! For a held input `u`, `dx/dt = A x + b` with `A = A(u)`, `b = b(u)` constant over the
//! interval, so `x(t + h) = Φ x(t) + Ψ b` with `Φ = e^{A h}` and `Ψ = ∫₀ʰ e^{A s} ds`, both
//! read from one matrix exponential of the augmented matrix `[[A h, I h], [0, 0]]`, whose
//! top row is `[Φ, Ψ]` (Van Loan). `A` is probed column by column from the right-hand side
//! (`A e_j = f(e_j) − f(0)`), checked for affinity at one more state, and rebuilt only when
//! the input changes it; `[Φ, Ψ]` is kept for each interval length met. Per interval the cost
//! is one `n × n` matrix–vector product (`Φ x`), plus one right-hand side (`b = f(0)`) and a
//! second product (`Ψ b`) when the input or the interval length changed.
//!
//! [`IntegratorConfig::LinearExact`]: crate::IntegratorConfig::LinearExact

use nalgebra::DMatrix;

use crate::engine::Advance;
use crate::system::ContinuousSystem;

/// Largest relative misfit of the affine model at the check state before the system is
/// called not affine (rounding of a 40-state right-hand side stays near 1e-14).
const AFFINE_TOL: f64 = 1e-9;

/// `Φ` and `Ψ` for one interval length.
struct Map {
    steps: u64,
    phi: DMatrix<f64>,
    psi: DMatrix<f64>,
}

/// The exact stepper; `I` is the held input type.
pub(crate) struct LinearExact<I> {
    base_dt_s: f64,
    /// The input `A` was probed at; `None` before the first interval.
    probed_at: Option<I>,
    a: DMatrix<f64>,
    /// `Φ`, `Ψ` for each interval length (in base steps) met since `A` was probed.
    maps: Vec<Map>,
    /// `b(u)` and `c = Ψ b` of the input and interval length in `forced_by`: an interval with
    /// the same input and length (fixed flaps, the steps between two control ticks) reuses
    /// them and costs one `n × n` product.
    b: Vec<f64>,
    c: Vec<f64>,
    forced_by: Option<(I, u64)>,
    /// Scratch: a state and its derivative.
    e: Vec<f64>,
    f: Vec<f64>,
    count: u64,
}

impl<I> LinearExact<I> {
    pub(crate) fn new(n: usize, base_dt_s: f64) -> Self {
        Self {
            base_dt_s,
            probed_at: None,
            a: DMatrix::zeros(n, n),
            maps: Vec::new(),
            b: vec![0.0; n],
            c: vec![0.0; n],
            forced_by: None,
            e: vec![0.0; n],
            f: vec![0.0; n],
            count: 0,
        }
    }
}

/// `slot = v`, reusing `slot`'s allocations when it holds a value.
fn keep<T: Clone>(slot: &mut Option<T>, v: &T) {
    match slot {
        Some(s) => s.clone_from(v),
        None => *slot = Some(v.clone()),
    }
}

impl<I: Clone> LinearExact<I> {
    /// Probe `A(u)` (with `b(u)` already in `self.b`) and check it at one state.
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
                self.a[(i, j)] = self.f[i] - self.b[i];
            }
        }
        // Affinity check at a state with every entry non-zero and of unit order.
        for (i, e) in self.e.iter_mut().enumerate() {
            *e = ((i + 1) as f64).sin();
        }
        plant.rhs(t_s, &self.e, u, &mut self.f);
        for i in 0..n {
            let mut pred = self.b[i];
            let mut scale = self.b[i].abs();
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
        keep(&mut self.probed_at, u);
        self.maps.clear();
        self.forced_by = None;
        Ok(())
    }

    /// Index in `maps` of `Φ`, `Ψ` for an interval of `steps` base steps (computed once per
    /// probed `A`).
    fn map_index(&mut self, steps: u64) -> usize {
        if let Some(i) = self.maps.iter().position(|m| m.steps == steps) {
            return i;
        }
        let n = self.e.len();
        let h = steps as f64 * self.base_dt_s;
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        for i in 0..n {
            m[(i, n + i)] = h;
        }
        let e = m.exp();
        self.maps.push(Map {
            steps,
            phi: e.view((0, 0), (n, n)).into_owned(),
            psi: e.view((0, n), (n, n)).into_owned(),
        });
        self.maps.len() - 1
    }
}

/// `out = g w` for a column-major `g`, rows in blocks of 8 accumulated in registers (the
/// product is the whole cost of an interval; nalgebra's generic `gemv` loads and stores `out`
/// once per column: 1.5x slower here).
fn mat_vec(g: &DMatrix<f64>, w: &[f64], out: &mut [f64]) {
    const R: usize = 8;
    let n = g.nrows();
    let data = g.as_slice();
    let mut r0 = 0;
    while r0 + R <= n {
        let mut acc = [0.0; R];
        for (k, &wk) in w.iter().enumerate() {
            let col = &data[k * n + r0..k * n + r0 + R];
            for (a, c) in acc.iter_mut().zip(col) {
                *a += c * wk;
            }
        }
        out[r0..r0 + R].copy_from_slice(&acc);
        r0 += R;
    }
    for (i, o) in out.iter_mut().enumerate().skip(r0) {
        *o = w
            .iter()
            .enumerate()
            .map(|(k, &wk)| data[k * n + i] * wk)
            .sum();
    }
}

impl<P> Advance<P> for LinearExact<P::Input>
where
    P: ContinuousSystem,
    P::Input: Clone + PartialEq,
{
    fn advance(
        &mut self,
        plant: &P,
        u: &P::Input,
        k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), String> {
        let steps = k1 - k0;
        let fresh = matches!(&self.forced_by, Some((p, s)) if *s == steps && p == u);
        if !fresh {
            let t_s = k0 as f64 * self.base_dt_s;
            self.e.fill(0.0);
            plant.rhs(t_s, &self.e, u, &mut self.b);
            let same = self
                .probed_at
                .as_ref()
                .is_some_and(|p| plant.same_state_matrix(p, u));
            if !same {
                self.probe(plant, t_s, u)?;
            }
            let i = self.map_index(steps);
            mat_vec(&self.maps[i].psi, &self.b, &mut self.c);
            match &mut self.forced_by {
                Some((p, s)) => {
                    p.clone_from(u);
                    *s = steps;
                }
                None => self.forced_by = Some((u.clone(), steps)),
            }
        }
        let i = self.map_index(steps);
        self.e.copy_from_slice(x);
        mat_vec(&self.maps[i].phi, &self.e, x);
        for (xi, ci) in x.iter_mut().zip(&self.c) {
            *xi += ci;
        }
        self.count += 1;
        Ok(())
    }

    fn integrator_steps(&self) -> u64 {
        self.count
    }
}
