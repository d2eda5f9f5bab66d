//! Tests of the tabulated derivative fits and of the Roger RFA fit and its realization.

use aero_rfa::derivatives::{DerivativeSet, FlutterDerivatives, N_MOTION};
use aero_rfa::flat_plate::FlatPlate;
use aero_rfa::rfa::{
    KWeighting, PoleSearch, RfaData, RfaFitOptions, RogerRfa, fit_roger, fit_roger_optimized,
};
use aero_rfa::tabulated::{
    DerivativeName, DerivativeSource, Extrapolation, IdentifiedPoint, IdentifiedSeries,
    PolynomialSpec, TabulatedConfig, TabulatedError, Weighting, fit_polynomial,
};
use aero_rfa::theodorsen::{Approximation, CirculationArgument};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;

// ------------------------------------------------------------------------------------------
// Helpers
// ------------------------------------------------------------------------------------------

/// Deterministic Gaussian noise (64-bit LCG + Box–Muller), so the tests are reproducible.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

fn poly(c: &[f64], x: f64) -> f64 {
    c.iter()
        .enumerate()
        .map(|(k, ck)| ck * x.powi(k as i32))
        .sum()
}

/// Jones' poles and amplitudes of Eq 9.4 in the semi-chord reduced frequency k = K/2:
/// C = 1 − Σ a_j p/(p + γ_j), p = ik. (`aero_rfa::theodorsen::jones` holds them inline; the
/// exact-fit test below is what confirms these are its poles.)
const JONES_POLES_SEMICHORD: [f64; 2] = [0.0455, 0.3];
const JONES_AMPS: [f64; 2] = [0.165, 0.335];

/// The flat plate and its Jones poles in full-width K units for a given argument reading.
fn flat_plate(arg: CirculationArgument) -> (FlatPlate, [f64; 2]) {
    let mut fp = FlatPlate::smartbridge();
    fp.circulation.argument = arg;
    let scale = match arg {
        CirculationArgument::SemiChord => 2.0,
        CirculationArgument::FullWidth => 1.0,
    };
    (fp, JONES_POLES_SEMICHORD.map(|g| g * scale))
}

// ------------------------------------------------------------------------------------------
// Tabulated derivatives
// ------------------------------------------------------------------------------------------

fn noisy_points(c: &[f64], noise: &mut Noise, with_noise: bool) -> Vec<IdentifiedPoint> {
    (0..21)
        .map(|i| {
            let u = 2.0 + 0.5 * i as f64;
            let sigma = 0.01 + 0.04 * ((i * 7) % 5) as f64 / 4.0;
            let e = if with_noise {
                sigma * noise.gauss()
            } else {
                0.0
            };
            IdentifiedPoint {
                u_red: u,
                value: poly(c, u) + e,
                sigma,
            }
        })
        .collect()
}

/// Noise-free data of a quadratic: every weighting recovers the coefficients exactly.
#[test]
fn tabulated_recovers_exact_polynomial() {
    let c = [0.5, -0.8, 0.03];
    let pts = noisy_points(&c, &mut Noise(1), false);
    for w in [
        Weighting::InverseSigma,
        Weighting::InverseVariance,
        Weighting::Uniform,
    ] {
        let fit = fit_polynomial(DerivativeName::H1, &pts, 2, w).unwrap();
        for (a, b) in fit.polynomial.coefficients.iter().zip(&c) {
            assert!((a - b).abs() < 1e-10, "{w:?}: {a} vs {b}");
        }
        assert!(fit.weighted_rms_residual < 1e-10);
        assert_eq!(fit.polynomial.u_red_min, 2.0);
        assert_eq!(fit.polynomial.u_red_max, 12.0);
    }
}

/// Noisy data with σ_i, fitted with inverse-variance weights: the coefficients lie within
/// 4 standard errors of the truth (standard errors from (Xᵀ Σ⁻¹ X)⁻¹), over several seeds;
/// and the 1/σ fit equals the solution of its weighted normal equations, solved separately.
#[test]
fn tabulated_noisy_fit_statistics_and_normal_equations() {
    let c = [0.5, -0.8, 0.03];
    let mut worst_z: f64 = 0.0;
    for seed in 1..=20 {
        let mut noise = Noise(seed);
        let pts = noisy_points(&c, &mut noise, true);
        // Covariance of the inverse-variance estimate.
        let n = pts.len();
        let x = DMatrix::from_fn(n, 3, |i, k| pts[i].u_red.powi(k as i32));
        let w = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0 / pts[i].sigma.powi(2)
            } else {
                0.0
            }
        });
        let cov = (x.transpose() * &w * &x).try_inverse().unwrap();
        let fit = fit_polynomial(DerivativeName::A2, &pts, 2, Weighting::InverseVariance).unwrap();
        for k in 0..3 {
            let z = (fit.polynomial.coefficients[k] - c[k]).abs() / cov[(k, k)].sqrt();
            worst_z = worst_z.max(z);
        }
        // Normal equations with w_i = 1/σ_i, Cholesky, raw powers.
        let w1 = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 / pts[i].sigma } else { 0.0 });
        let y = DVector::from_fn(n, |i, _| pts[i].value);
        let lhs = x.transpose() * &w1 * &x;
        let rhs = x.transpose() * &w1 * &y;
        let sol = lhs.cholesky().unwrap().solve(&rhs);
        let fit1 = fit_polynomial(DerivativeName::A2, &pts, 2, Weighting::InverseSigma).unwrap();
        for k in 0..3 {
            let a = fit1.polynomial.coefficients[k];
            assert!(
                (a - sol[k]).abs() <= 1e-8 * sol[k].abs().max(1e-3),
                "seed {seed} k {k}: {a} vs {}",
                sol[k]
            );
        }
        // The two weightings give different estimates on noisy data (the option matters).
        assert!((fit1.polynomial.coefficients[0] - fit.polynomial.coefficients[0]).abs() > 1e-9);
    }
    assert!(
        worst_z < 4.0,
        "worst coefficient deviation {worst_z} standard errors"
    );
    assert!(worst_z > 0.05, "noise had no effect?");
}

/// A set from a config: Table 10.6 default orders, 1/σ weights, hold outside the range,
/// missing derivatives zero, given polynomials taken as they are; errors reported.
#[test]
fn tabulated_set_from_config() {
    let cubic = [0.2, 0.1, -0.05, 0.004];
    let pts: Vec<IdentifiedPoint> = noisy_points(&cubic, &mut Noise(3), false);
    let cfg = TabulatedConfig {
        weighting: Weighting::InverseSigma,
        extrapolation: Extrapolation::Hold,
        derivatives: vec![
            // A6* has order 3 in Table 10.6: recovered exactly.
            DerivativeSource::Points(IdentifiedSeries {
                name: DerivativeName::A6,
                order: None,
                points: pts.clone(),
            }),
            // H4* has order 1: a line cannot follow the cubic.
            DerivativeSource::Points(IdentifiedSeries {
                name: DerivativeName::H4,
                order: None,
                points: pts.clone(),
            }),
            DerivativeSource::Polynomial(PolynomialSpec {
                name: DerivativeName::H1,
                coefficients: vec![1.0, -2.0],
                u_red_min: 3.0,
                u_red_max: 9.0,
            }),
        ],
    };
    let set = cfg.build().unwrap();
    let u = 5.3;
    let fd = set.at(2.0 * PI / u);
    assert!((fd.a[5] - poly(&cubic, u)).abs() < 1e-10);
    assert!((fd.h[3] - poly(&cubic, u)).abs() > 1e-3);
    assert!((fd.h[0] - (1.0 - 2.0 * u)).abs() < 1e-12);
    // Missing derivatives are zero.
    assert_eq!(fd.h[1], 0.0);
    assert_eq!(fd.a[7], 0.0);
    // Hold the end value outside the range (U_red = 20 > 12, and > 9 for H1).
    let far = set.at(2.0 * PI / 20.0);
    assert!((far.a[5] - poly(&cubic, 12.0)).abs() < 1e-10);
    assert!((far.h[0] - (1.0 - 2.0 * 9.0)).abs() < 1e-12);
    let low = set.at(2.0 * PI / 1.0);
    assert!((low.h[0] - (1.0 - 2.0 * 3.0)).abs() < 1e-12);
    // Polynomial extrapolation evaluates the polynomial.
    let mut cfg2 = cfg.clone();
    cfg2.extrapolation = Extrapolation::Polynomial;
    let far2 = cfg2.build().unwrap().at(2.0 * PI / 20.0);
    assert!((far2.a[5] - poly(&cubic, 20.0)).abs() < 1e-9);
    // Errors.
    let mut dup = cfg.clone();
    dup.derivatives.push(dup.derivatives[0].clone());
    assert_eq!(
        dup.build().unwrap_err(),
        TabulatedError::Duplicate {
            name: DerivativeName::A6
        }
    );
    let few = TabulatedConfig {
        derivatives: vec![DerivativeSource::Points(IdentifiedSeries {
            name: DerivativeName::A6,
            order: None,
            points: pts[..3].to_vec(),
        })],
        ..Default::default()
    };
    assert!(matches!(
        few.build(),
        Err(TabulatedError::TooFewPoints { n: 3, order: 3, .. })
    ));
    let mut bad = pts.clone();
    bad[4].sigma = 0.0;
    assert!(matches!(
        fit_polynomial(DerivativeName::H2, &bad, 2, Weighting::InverseSigma),
        Err(TabulatedError::BadSigma { index: 4, .. })
    ));
}

// ------------------------------------------------------------------------------------------
// RFA fit
// ------------------------------------------------------------------------------------------

/// With Jones' poles the flat plate is exactly of Roger form: residual ~1e-10 relative, and
/// the L/h coefficients equal their closed forms: Q_Lh = −(π/2)p² − 2π p C(p) gives
/// A0 = 0, A1 = −2π(1 − Σa_j) = −π, A2 = −π/2, A_{3+j} = −2π a_j γ_j·(−1)… (see below).
#[test]
fn rfa_flat_plate_exact_with_jones_poles() {
    for arg in [
        CirculationArgument::SemiChord,
        CirculationArgument::FullWidth,
    ] {
        exact_fit(arg);
    }
}

fn exact_fit(arg: CirculationArgument) {
    let (fp, poles) = flat_plate(arg);
    let opts = RfaFitOptions::for_u_red(1.0, 200.0, 60);
    let data = RfaData::sample(&fp, &opts).unwrap();
    let (rfa, rep) = fit_roger(&data, &poles, KWeighting::Uniform).unwrap();
    eprintln!("{arg:?}: worst max {:.2e}", rep.worst_max_rel());
    assert!(rep.worst_max_rel() < 1e-10, "worst {}", rep.worst_max_rel());
    // −2π p C = −2π p + 2π Σ a_j p²/(p+γ_j) = −2π p + 2π Σ a_j (p − γ_j p/(p+γ_j)).
    let tol = 1e-8;
    assert!(rfa.a0()[0][0].abs() < tol);
    assert!(
        (rfa.a1()[0][0] - (-2.0 * PI * (1.0 - 0.165 - 0.335))).abs() < tol,
        "{}",
        rfa.a1()[0][0]
    );
    assert!((rfa.a2()[0][0] - (-PI / 2.0)).abs() < tol);
    for j in 0..2 {
        let want = -2.0 * PI * JONES_AMPS[j] * poles[j];
        assert!(
            (rfa.lags()[j][0][0] - want).abs() < tol,
            "lag {j}: {} vs {want}",
            rfa.lags()[j][0][0]
        );
    }
    // The circulatory moment is the circulatory lift times the arm to the quarter chord
    // (M/(q B²) = −¼ L/(q B)): the lag matrices have rank one, one lag state per pole.
    let real = rfa.realize();
    assert_eq!((real.rank(), real.n_lag_states()), (1, 2));
    // Q_Lα = −2π C − (π/2) p − (π/2) p C: A0 = −2π.
    assert!((rfa.a0()[0][1] + 2.0 * PI).abs() < tol);
    // The fit also holds outside the fitting range.
    for k in [0.005, 8.0] {
        let q = aero_rfa::derivatives::transfer_matrix(&fp.at(k), k);
        let f = rfa.evaluate(k);
        for r in 0..2 {
            for c in 0..N_MOTION {
                assert!((q[r][c] - f[r][c]).norm() < 1e-8 * (1.0 + q[r][c].norm()));
            }
        }
    }
}

/// The pole search on the Jones flat plate, started away from them, finds Jones' poles
/// (the exact solution) with a residual at rounding level.
#[test]
fn rfa_pole_search_recovers_jones_poles() {
    let (fp, jones) = flat_plate(CirculationArgument::SemiChord);
    let data = RfaData::sample(&fp, &RfaFitOptions::for_u_red(2.0, 60.0, 80)).unwrap();
    let (rfa, rep) = fit_roger_optimized(
        &data,
        &[0.2, 1.0],
        KWeighting::Uniform,
        PoleSearch::default(),
    )
    .unwrap();
    let mut p = rfa.poles().to_vec();
    p.sort_by(f64::total_cmp);
    for (a, b) in p.iter().zip(&jones) {
        assert!((a - b).abs() < 1e-4 * b, "poles {p:?} vs Jones {jones:?}");
    }
    assert!(rep.worst_max_rel() < 1e-8, "{}", rep.worst_max_rel());
}

/// The flat plate with the exact Theodorsen function (Bessel functions; no finite Roger form)
/// fitted with 2 and 3 searched poles: within 2 % of each element's peak over U_red 2–60.
/// A single fixed pole far off is measurably worse (the check can fail).
#[test]
fn rfa_flat_plate_fitted_poles_within_two_percent() {
    let (mut fp, _) = flat_plate(CirculationArgument::SemiChord);
    fp.circulation.approximation = Approximation::Exact;
    let opts = RfaFitOptions::for_u_red(2.0, 60.0, 80);
    let data = RfaData::sample(&fp, &opts).unwrap();
    for init in [vec![0.2, 1.0], vec![0.05, 0.4, 2.0]] {
        let (rfa, rep) =
            fit_roger_optimized(&data, &init, KWeighting::Uniform, PoleSearch::default()).unwrap();
        let worst = rep.worst_max_rel();
        eprintln!(
            "poles {:?}: worst max {worst:.2e}, worst rms {:.2e}",
            rfa.poles(),
            rep.worst_rms_rel()
        );
        assert!(worst < 0.02, "poles {:?}: worst {worst}", rfa.poles());
        // Check the report against an independent evaluation on a finer grid inside the range.
        let fine = RfaData::sample(&fp, &RfaFitOptions::for_u_red(2.0, 60.0, 331)).unwrap();
        let rep_fine = aero_rfa::rfa::FitReport::compare(&rfa, &fine);
        assert!(
            rep_fine.worst_max_rel() < 0.02,
            "fine grid: {}",
            rep_fine.worst_max_rel()
        );
    }
    let (_, bad) = fit_roger(&data, &[20.0], KWeighting::Uniform).unwrap();
    assert!(
        bad.worst_max_rel() > 0.02,
        "a far pole fits too well: {}",
        bad.worst_max_rel()
    );
}

/// Harmonic forces of Eq 9.2/9.6 at reduced frequency K for motion amplitudes q̂ at time t:
/// [L/(q_d B), M/(q_d B²)], computed directly from the derivatives.
fn harmonic_loads(
    fd: &FlutterDerivatives,
    k: f64,
    u: f64,
    b: f64,
    qhat: &[Complex64; 4],
    t: f64,
) -> [f64; 2] {
    let w = k * u / b;
    let e = Complex64::from_polar(1.0, w * t);
    let pos: Vec<f64> = qhat.iter().map(|q| (q * e).re).collect();
    let vel: Vec<f64> = qhat
        .iter()
        .map(|q| (q * e * Complex64::new(0.0, w)).re)
        .collect();
    // q = [h/B, α, α_t, α_l]; ḣ/U = (B/U) d(h/B)/dt.
    let s = b / u;
    let row = |d: &[f64; 8]| {
        k * (d[0] * s * vel[0]
            + d[1] * s * vel[1]
            + k * d[2] * pos[1]
            + k * d[3] * pos[0]
            + d[4] * s * vel[2]
            + k * d[5] * pos[2]
            + d[6] * s * vel[3]
            + k * d[7] * pos[3])
    };
    [row(&fd.h), row(&fd.a)]
}

/// The time-domain realization (`LagRealization::loads` and `lag_derivatives`, lag states
/// integrated by RK4 from zero) driven by sinusoidal motion reproduces, after the transient,
/// the harmonic forces of the flutter derivatives in amplitude and phase.
#[test]
fn rfa_realization_reproduces_harmonic_forces() {
    let (fp, poles) = flat_plate(CirculationArgument::SemiChord);
    let opts = RfaFitOptions::for_u_red(1.0, 200.0, 60);
    let data = RfaData::sample(&fp, &opts).unwrap();
    let (rfa, rep) = fit_roger(&data, &poles, KWeighting::Uniform).unwrap();
    assert!(rep.worst_max_rel() < 1e-10);
    let real = rfa.realize();
    let (u, b) = (30.0, 0.74);
    let qhat = [
        Complex64::from_polar(0.02, 0.0),
        Complex64::from_polar(0.03, 0.7),
        Complex64::from_polar(0.05, -1.1),
        Complex64::from_polar(0.04, 2.0),
    ];
    for k in [0.1, 0.4, 1.0, 2.5] {
        let fd = fp.at(k);
        let w = k * u / b;
        let period = 2.0 * PI / w;
        let slowest = rfa.poles().iter().cloned().fold(f64::INFINITY, f64::min) * u / b;
        let t_settle = 25.0 / slowest; // e^-25 of the slowest lag transient
        let steps_per_period = 400usize;
        let dt = period / steps_per_period as f64;
        let n_settle = (t_settle / dt).ceil() as usize;
        let n_total = n_settle + 2 * steps_per_period;
        let motion = |t: f64| {
            let e = Complex64::from_polar(1.0, w * t);
            let iw = Complex64::new(0.0, w);
            let mut q = [0.0; 4];
            let mut qd = [0.0; 4];
            let mut qdd = [0.0; 4];
            for i in 0..4 {
                q[i] = (qhat[i] * e).re;
                qd[i] = (qhat[i] * e * iw).re;
                qdd[i] = (qhat[i] * e * iw * iw).re;
            }
            (q, qd, qdd)
        };
        let nl = real.n_lag_states();
        let mut x = vec![0.0; nl];
        let f = |t: f64, x: &[f64]| {
            let (_, qd, _) = motion(t);
            let mut dx = vec![0.0; nl];
            real.lag_derivatives(u, b, &qd, x, &mut dx);
            dx
        };
        // Fourier projections over the last two periods.
        let mut proj_rfa = [Complex64::new(0.0, 0.0); 2];
        let mut proj_ref = [Complex64::new(0.0, 0.0); 2];
        let mut max_diff: f64 = 0.0;
        let mut max_ref: f64 = 0.0;
        for n in 0..n_total {
            let t = n as f64 * dt;
            if n >= n_settle {
                let (q, qd, qdd) = motion(t);
                let l = real.loads(u, b, &q, &qd, &qdd, &x);
                let r = harmonic_loads(&fd, k, u, b, &qhat, t);
                let e = Complex64::from_polar(1.0, -w * t);
                for i in 0..2 {
                    proj_rfa[i] += l[i] * e;
                    proj_ref[i] += r[i] * e;
                    max_diff = max_diff.max((l[i] - r[i]).abs());
                    max_ref = max_ref.max(r[i].abs());
                }
            }
            // RK4 step.
            let k1 = f(t, &x);
            let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, d)| a + 0.5 * dt * d).collect();
            let k2 = f(t + 0.5 * dt, &x2);
            let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, d)| a + 0.5 * dt * d).collect();
            let k3 = f(t + 0.5 * dt, &x3);
            let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, d)| a + dt * d).collect();
            let k4 = f(t + dt, &x4);
            for i in 0..nl {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        assert!(
            max_diff < 1e-6 * max_ref,
            "K {k}: max diff {max_diff:e} of {max_ref:e}"
        );
        for i in 0..2 {
            let ratio = proj_rfa[i].norm() / proj_ref[i].norm();
            let dphi = (proj_rfa[i] / proj_ref[i]).arg();
            assert!(
                (ratio - 1.0).abs() < 1e-6,
                "K {k} row {i}: amplitude ratio {ratio}"
            );
            assert!(dphi.abs() < 1e-6, "K {k} row {i}: phase {dphi}");
        }
    }
}

/// `evaluate` of a hand-made RFA equals its definition, and `loads` of the steady harmonic
/// lag states equals Re(Q q̂ e^{iωt}).
#[test]
fn rfa_evaluate_matches_steady_state_of_loads() {
    let rfa = RogerRfa::new(
        vec![0.2, 1.3],
        [[1.0, -2.0, 0.5, 0.1], [0.3, 0.2, -0.4, 0.7]],
        [[-0.5, 0.4, 0.2, -0.1], [0.6, -0.3, 0.1, 0.2]],
        [[0.1, 0.0, -0.2, 0.3], [-0.2, 0.1, 0.4, -0.1]],
        vec![
            [[0.3, -0.1, 0.2, 0.5], [0.1, 0.4, -0.3, 0.2]],
            [[-0.2, 0.6, 0.1, -0.4], [0.5, -0.2, 0.3, 0.1]],
        ],
    )
    .unwrap();
    let (u, b, k) = (12.0, 0.74, 0.8);
    let w = k * u / b;
    let qhat = [
        Complex64::new(0.1, 0.2),
        Complex64::new(-0.3, 0.1),
        Complex64::new(0.05, 0.0),
        Complex64::new(0.0, -0.2),
    ];
    let q = rfa.evaluate(k);
    let iw = Complex64::new(0.0, w);
    let t = 0.37;
    let e = Complex64::from_polar(1.0, w * t);
    let mut qq = [0.0; 4];
    let mut qd = [0.0; 4];
    let mut qdd = [0.0; 4];
    let mut lag = vec![0.0; 8];
    for i in 0..4 {
        qq[i] = (qhat[i] * e).re;
        qd[i] = (qhat[i] * e * iw).re;
        qdd[i] = (qhat[i] * e * iw * iw).re;
        for (j, g) in rfa.poles().iter().enumerate() {
            // Steady state of ẋ = q̇ − (U/B)γ x: x̂ = iω q̂ / (iω + (U/B)γ).
            lag[j * 4 + i] = (iw * qhat[i] * e / (iw + u / b * g)).re;
        }
    }
    // In the realization's lag states (two per pole: the matrices have full rank).
    let real = rfa.realize();
    assert_eq!(real.rank(), 2);
    let l = real.loads(u, b, &qq, &qd, &qdd, &real.lag_states_of(&lag));
    for r in 0..2 {
        let want: Complex64 = (0..4).map(|c| q[r][c] * qhat[c] * e).sum();
        assert!(
            (l[r] - want.re).abs() < 1e-12,
            "row {r}: {} vs {}",
            l[r],
            want.re
        );
    }
}
