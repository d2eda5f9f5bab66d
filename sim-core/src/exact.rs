//! The exact integrator of a system affine in its state ([`IntegratorConfig::LinearExact`]).
//!
//! For a held input `u`, `dx/dt = A x + b` with `A = A(u)`, `b = b(u)` constant over the
//! interval, so `x(t + h) = Φ x(t) + Ψ b` with `Φ = e^{A h}` and `Ψ = ∫₀ʰ e^{A s} ds`, both
//! read from one matrix exponential of the augmented matrix `[[A h, I h], [0, 0]]`, whose
//! top row is `[Φ, Ψ]` (Van Loan; computed on that block form, [`crate::expm`]). `A` is
//! probed column by column from the right-hand side (`A e_j = f(e_j) − f(0)`), checked for
//! affinity at one more state, and rebuilt only when the input changes it; `[Φ, Ψ]` is kept
//! for each interval length met.
//!
//! Per interval the cost is one `n × n` matrix–vector product. An interval whose input (or
//! length) differs from the last one's is stepped as `x + Ψ f(x)`: since `Ψ A = Φ − I`,
//! `Φ x + Ψ b = x + Ψ (A x + b)`, one right-hand side and one product. A run of intervals
//! with the same input (fixed flaps, the steps between two control ticks) is stepped as
//! `Φ x + c` with `c = Ψ b` computed once, at the second interval of the run.
//!
//! [`IntegratorConfig::LinearExact`]: crate::IntegratorConfig::LinearExact

use multiversion::multiversion;
use multiversion::target::match_target;
use nalgebra::DMatrix;

use crate::error::StepError;
use crate::system::{Advance, ContinuousSystem};

/// Largest relative misfit of the affine model at the check state before the system is
/// called not affine (rounding of a 40-state right-hand side stays near 1e-14).
const AFFINE_TOL: f64 = 1e-9;

/// `Φ` and `Ψ` for one interval length.
struct Map {
    steps: u64,
    phi: Padded,
    psi: Padded,
}

/// The exact stepper; `I` is the held input type.
pub(crate) struct LinearExact<I> {
    base_dt_s: f64,
    /// The input `A` was probed at; `None` before the first interval.
    probed_at: Option<I>,
    a: DMatrix<f64>,
    /// `Φ`, `Ψ` for each interval length (in base steps) met since `A` was probed.
    maps: Vec<Map>,
    /// `b(u)` (scratch), and `c = Ψ b` of the input `forced_by` over `forced_steps` base
    /// steps once `c_ready` (module doc).
    b: Vec<f64>,
    c: Vec<f64>,
    c_ready: bool,
    /// Kept only without an input revision (and in debug builds, to check the revision).
    forced_by: Option<I>,
    /// The revision of `forced_by` ([`crate::system::DiscreteParts::input_revision`]).
    forced_revision: Option<u64>,
    forced_steps: u64,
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
            c_ready: false,
            forced_by: None,
            forced_revision: None,
            forced_steps: 0,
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
    /// `b(u) = f(0, u)` into `self.b`.
    fn forcing<P: ContinuousSystem<Input = I>>(&mut self, plant: &P, t_s: f64, u: &I) {
        self.e.fill(0.0);
        plant.rhs(t_s, &self.e, u, &mut self.b);
    }

    /// Probe `A(u)` and `b(u)` and check them at one state.
    fn probe<P: ContinuousSystem<Input = I>>(
        &mut self,
        plant: &P,
        t_s: f64,
        u: &I,
    ) -> Result<(), StepError> {
        let n = self.e.len();
        self.forcing(plant, t_s, u);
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
                return Err(StepError::NonFiniteMatrix { row: i });
            }
            if (self.f[i] - pred).abs() > AFFINE_TOL * scale.max(f64::MIN_POSITIVE) {
                return Err(StepError::NotAffine {
                    index: i,
                    derivative: self.f[i],
                    affine: pred,
                });
            }
        }
        keep(&mut self.probed_at, u);
        self.maps.clear();
        self.forced_by = None;
        self.forced_revision = None;
        self.c_ready = false;
        Ok(())
    }

    /// Index in `maps` of `Φ`, `Ψ` for an interval of `steps` base steps (computed once per
    /// probed `A`, [`crate::expm`]).
    fn map_index(&mut self, steps: u64) -> Result<usize, StepError> {
        if let Some(i) = self.maps.iter().position(|m| m.steps == steps) {
            return Ok(i);
        }
        let h = steps as f64 * self.base_dt_s;
        let (phi, psi) =
            crate::expm::phi_psi(&self.a, h).ok_or(StepError::Exponential { h_s: h })?;
        self.maps.push(Map {
            steps,
            phi: Padded::new(&phi),
            psi: Padded::new(&psi),
        });
        Ok(self.maps.len() - 1)
    }
}

/// Rows per block of the product kernel (held in registers).
const R: usize = 8;

/// A square matrix stored column-major with its row count padded with zeros to a multiple of
/// [`R`], so that the product kernel only sees whole blocks.
struct Padded {
    rows: usize,
    data: Vec<f64>,
}

impl Padded {
    fn new(m: &DMatrix<f64>) -> Self {
        let rows = m.nrows().div_ceil(R) * R;
        let mut data = vec![0.0; rows * m.ncols()];
        for (j, col) in m.column_iter().enumerate() {
            data[j * rows..j * rows + m.nrows()].copy_from_slice(col.as_slice());
        }
        Self { rows, data }
    }
}

/// `out = g w` (the first `out.len()` rows). This product is nearly the whole cost of an
/// interval: rows in blocks of [`R`] accumulated in registers, even and odd columns in two
/// sets of accumulators to halve the dependency chains (nalgebra's `gemv` loads and stores
/// `out` once per column, which is slower here). With AVX2 present (detected at run time)
/// the same code is compiled 4 lanes wide; with AVX-512 (`multiversion`'s AVX-512 target:
/// the Ice Lake set of AVX-512 extensions) and at most 64 rows, [`mat_vec_whole`].
/// `cargo bench --bench speed` measures the difference. No fused multiply-add in any, so all
/// give the same bits.
// Dispatch by `multiversion`: its clones are `#[target_feature]` copies of this one body.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn mat_vec(g: &Padded, w: &[f64], out: &mut [f64]) {
    match_target! {
        "x86_64+avx512f" => if g.rows <= 64 {
            return mat_vec_rows(g, w, out);
        },
        _ => {},
    }
    mat_vec_kernel(g, w, out);
}

/// `x = g x + c` (`scratch`: a vector of `x`'s length): with AVX-512 and at most 64 rows in
/// place, the sum added as the accumulators are stored ([`mat_vec_sums`] reads all of `x`
/// before anything is written); otherwise `x` is copied to `scratch` first. The bits of
/// [`mat_vec`] followed by the sum.
#[multiversion(targets("x86_64+avx512f"))]
fn affine_step(g: &Padded, x: &mut [f64], c: &[f64], scratch: &mut [f64]) {
    match_target! {
        "x86_64+avx512f" => if g.rows <= 64 {
            return affine_step_rows(g, x, c);
        },
        _ => {},
    }
    scratch.copy_from_slice(x);
    mat_vec(g, scratch, x);
    for (xi, ci) in x.iter_mut().zip(c) {
        *xi += ci;
    }
}

/// `x = g x + c` by [`mat_vec_sums`] for `g`'s row count (at most 64).
#[inline(always)]
fn affine_step_rows(g: &Padded, x: &mut [f64], c: &[f64]) {
    let add = |x: &mut [f64], sums: &[f64]| {
        for ((xi, si), ci) in x.iter_mut().zip(sums).zip(c) {
            *xi = si + ci;
        }
    };
    match g.rows {
        8 => add(x, &mat_vec_sums::<8>(g, x)),
        16 => add(x, &mat_vec_sums::<16>(g, x)),
        24 => add(x, &mat_vec_sums::<24>(g, x)),
        32 => add(x, &mat_vec_sums::<32>(g, x)),
        40 => add(x, &mat_vec_sums::<40>(g, x)),
        48 => add(x, &mat_vec_sums::<48>(g, x)),
        56 => add(x, &mat_vec_sums::<56>(g, x)),
        _ => add(x, &mat_vec_sums::<64>(g, x)),
    }
}

/// [`mat_vec_whole`] for `g`'s row count (at most 64: the whole column's accumulators fit
/// AVX-512's 32 registers).
#[inline(always)]
fn mat_vec_rows(g: &Padded, w: &[f64], out: &mut [f64]) {
    match g.rows {
        8 => mat_vec_whole::<8>(g, w, out),
        16 => mat_vec_whole::<16>(g, w, out),
        24 => mat_vec_whole::<24>(g, w, out),
        32 => mat_vec_whole::<32>(g, w, out),
        40 => mat_vec_whole::<40>(g, w, out),
        48 => mat_vec_whole::<48>(g, w, out),
        56 => mat_vec_whole::<56>(g, w, out),
        _ => mat_vec_whole::<64>(g, w, out),
    }
}

/// [`mat_vec_kernel`] for a matrix of exactly `ROWS` padded rows, with the same sums in the
/// same order: every row's accumulators in registers at once, the columns streamed through
/// in pairs (with AVX-512 this beats the blocks of [`R`]).
#[inline(always)]
fn mat_vec_whole<const ROWS: usize>(g: &Padded, w: &[f64], out: &mut [f64]) {
    let sums = mat_vec_sums::<ROWS>(g, w);
    out.copy_from_slice(&sums[..out.len()]);
}

/// The row sums of [`mat_vec_whole`] (all `ROWS` of them, the padding's zeros included).
#[inline(always)]
fn mat_vec_sums<const ROWS: usize>(g: &Padded, w: &[f64]) -> [f64; ROWS] {
    assert_eq!(g.rows, ROWS);
    assert_eq!(g.data.len(), ROWS * w.len(), "matrix and vector sizes");
    let (mut even, mut odd) = ([0.0; ROWS], [0.0; ROWS]);
    let mut cols = g.data.chunks_exact(2 * ROWS);
    let mut pairs = w.chunks_exact(2);
    for (c, pair) in cols.by_ref().zip(pairs.by_ref()) {
        let (c0, c1) = c.split_at(ROWS);
        for i in 0..ROWS {
            even[i] += c0[i] * pair[0];
            odd[i] += c1[i] * pair[1];
        }
    }
    if let [wk] = pairs.remainder() {
        let c0 = cols.remainder();
        for i in 0..ROWS {
            even[i] += c0[i] * wk;
        }
    }
    std::array::from_fn(|i| even[i] + odd[i])
}

#[inline(always)]
fn mat_vec_kernel(g: &Padded, w: &[f64], out: &mut [f64]) {
    let rows = g.rows;
    assert_eq!(g.data.len(), rows * w.len(), "matrix and vector sizes");
    for r0 in (0..out.len()).step_by(R) {
        let (mut even, mut odd) = ([0.0; R], [0.0; R]);
        let mut pairs = w.chunks_exact(2);
        let mut k = 0;
        for pair in pairs.by_ref() {
            let c0 = &g.data[k * rows + r0..][..R];
            let c1 = &g.data[(k + 1) * rows + r0..][..R];
            for i in 0..R {
                even[i] += c0[i] * pair[0];
                odd[i] += c1[i] * pair[1];
            }
            k += 2;
        }
        if let [wk] = pairs.remainder() {
            let c0 = &g.data[k * rows + r0..][..R];
            for i in 0..R {
                even[i] += c0[i] * wk;
            }
        }
        let m = R.min(out.len() - r0);
        for i in 0..m {
            out[r0 + i] = even[i] + odd[i];
        }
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
        revision: Option<u64>,
        k0: u64,
        k1: u64,
        x: &mut [f64],
    ) -> Result<(), StepError> {
        let steps = k1 - k0;
        let t_s = k0 as f64 * self.base_dt_s;
        // With a revision the count alone tells a new input; without one the inputs are
        // compared, and the last one kept (a copy per interval: 9 % of a replay's time).
        let same_input = match revision {
            Some(r) => {
                let same = self.forced_revision == Some(r);
                debug_assert!(
                    !same || self.forced_by.as_ref() == Some(u),
                    "the input changed without a new input revision"
                );
                same
            }
            None => self.forced_by.as_ref() == Some(u),
        };
        let repeat = self.forced_steps == steps && same_input;
        if !repeat {
            let same = self
                .probed_at
                .as_ref()
                .is_some_and(|p| plant.same_state_matrix(p, u));
            if !same {
                self.probe(plant, t_s, u)?;
            }
            if revision.is_none() || cfg!(debug_assertions) {
                keep(&mut self.forced_by, u);
            }
            self.forced_revision = revision;
            self.forced_steps = steps;
            self.c_ready = false;
            // x + Ψ f(x)
            let i = self.map_index(steps)?;
            plant.rhs(t_s, x, u, &mut self.f);
            mat_vec(&self.maps[i].psi, &self.f, &mut self.e);
            for (xi, di) in x.iter_mut().zip(&self.e) {
                *xi += di;
            }
        } else {
            self.forced_revision = revision;
            let i = self.map_index(steps)?;
            if !self.c_ready {
                self.forcing(plant, t_s, u);
                mat_vec(&self.maps[i].psi, &self.b, &mut self.c);
                self.c_ready = true;
            }
            // Φ x + c
            affine_step(&self.maps[i].phi, x, &self.c, &mut self.e);
        }
        self.count += 1;
        Ok(())
    }

    fn integrator_steps(&self) -> u64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dispatched product (AVX2 where present) gives the bits of the portable kernel,
    /// and both equal the plain sum to rounding, for sizes around the block size; the
    /// in-place step gives the product's bits plus the sum.
    #[test]
    fn product_kernels_agree_bit_for_bit() {
        for n in [1, 2, 7, 8, 9, 38, 39, 57, 64, 65] {
            let m = DMatrix::from_fn(n, n, |i, j| ((i * 31 + j * 17) as f64 * 0.37).sin());
            let w: Vec<f64> = (0..n).map(|k| (k as f64 * 1.3).cos()).collect();
            let g = Padded::new(&m);
            let (mut fast, mut portable) = (vec![0.0; n], vec![0.0; n]);
            mat_vec(&g, &w, &mut fast);
            mat_vec_kernel(&g, &w, &mut portable);
            assert_eq!(fast, portable, "n = {n}");
            for i in 0..n {
                let plain: f64 = (0..n).map(|k| m[(i, k)] * w[k]).sum();
                assert!((plain - fast[i]).abs() < 1e-13, "n = {n}, row {i}");
            }
            // x = g x + c in place: the product's bits, then the sum
            let c: Vec<f64> = (0..n).map(|k| (k as f64 * 0.9).sin()).collect();
            let (mut x, mut scratch) = (w.clone(), vec![0.0; n]);
            affine_step(&g, &mut x, &c, &mut scratch);
            let sum: Vec<f64> = portable.iter().zip(&c).map(|(p, c)| p + c).collect();
            assert_eq!(x, sum, "n = {n}");
        }
    }
}
