//! Identified (tabulated) flutter derivatives and their weighted polynomial fits in U_red.
//!
//! The seed (ch. 10.5) identifies each derivative as a mean value with a standard deviation σ
//! at a few reduced velocities U_red = 2π/K and expresses it as a function of U_red by a
//! weighted least-squares polynomial fit, each point weighted by 1/σ; the polynomial orders
//! are those of Table 10.6 ([`TABLE_10_6_ORDERS`]).
//!
//! A scenario gives, per derivative, either the identified points (fitted here) or the
//! polynomial coefficients directly ([`TabulatedConfig`]). The resulting [`PolynomialSet`]
//! implements [`DerivativeSet`]; derivatives that are not given are zero (combine with a
//! theoretical set through [`Overlay`] to fill them instead).
//!
//! Outside the fitted U_red range the set either holds the end value (the default,
//! [`Extrapolation::Hold`]: a low-order polynomial extrapolated far beyond its data grows
//! without bound, while the physical derivatives stay bounded) or evaluates the polynomial
//! ([`Extrapolation::Polynomial`]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::derivatives::{DerivativeSet, FlutterDerivatives};

/// Errors of building a tabulated derivative set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TabulatedError {
    /// Fewer points than the polynomial has coefficients.
    #[error("{name:?}: {n} points cannot determine a polynomial of order {order}")]
    TooFewPoints {
        /// The derivative.
        name: DerivativeName,
        /// Points given.
        n: usize,
        /// Polynomial order asked for.
        order: usize,
    },
    /// A point's standard deviation is not finite and > 0.
    #[error("{name:?}: point {index} has sigma {sigma} (must be finite and > 0)")]
    BadSigma {
        /// The derivative.
        name: DerivativeName,
        /// Which point.
        index: usize,
        /// Its sigma.
        sigma: f64,
    },
    /// A point is not finite or has U_red ≤ 0.
    #[error("{name:?}: point {index} is not finite or has U_red <= 0")]
    BadPoint {
        /// The derivative.
        name: DerivativeName,
        /// Which point.
        index: usize,
    },
    /// A derivative is given twice.
    #[error("{name:?} is given more than once")]
    Duplicate {
        /// The derivative.
        name: DerivativeName,
    },
    /// The polynomial's U_red range is empty or not finite.
    #[error("{name:?}: invalid U_red range [{min}, {max}]")]
    BadRange {
        /// The derivative.
        name: DerivativeName,
        /// Lower end, –.
        min: f64,
        /// Upper end, –.
        max: f64,
    },
    /// The weighted least-squares fit is singular.
    #[error("{name:?}: the weighted least-squares problem is singular")]
    Singular {
        /// The derivative.
        name: DerivativeName,
    },
    /// A polynomial without coefficients.
    #[error("{name:?}: no coefficients given")]
    NoCoefficients {
        /// The derivative.
        name: DerivativeName,
    },
}

/// The 16 flutter derivatives by name (index 0..8: H1*..H8*, 8..16: A1*..A8*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DerivativeName {
    /// H1*: lift from heave rate.
    H1,
    /// H2*: lift from pitch rate.
    H2,
    /// H3*: lift from pitch.
    H3,
    /// H4*: lift from heave.
    H4,
    /// H5*: lift from trailing-flap rate.
    H5,
    /// H6*: lift from trailing flap.
    H6,
    /// H7*: lift from leading-flap rate.
    H7,
    /// H8*: lift from leading flap.
    H8,
    /// A1*: moment from heave rate.
    A1,
    /// A2*: moment from pitch rate.
    A2,
    /// A3*: moment from pitch.
    A3,
    /// A4*: moment from heave.
    A4,
    /// A5*: moment from trailing-flap rate.
    A5,
    /// A6*: moment from trailing flap.
    A6,
    /// A7*: moment from leading-flap rate.
    A7,
    /// A8*: moment from leading flap.
    A8,
}

impl DerivativeName {
    /// All 16 in index order.
    pub const ALL: [DerivativeName; 16] = [
        Self::H1,
        Self::H2,
        Self::H3,
        Self::H4,
        Self::H5,
        Self::H6,
        Self::H7,
        Self::H8,
        Self::A1,
        Self::A2,
        Self::A3,
        Self::A4,
        Self::A5,
        Self::A6,
        Self::A7,
        Self::A8,
    ];

    /// Index 0..16: H1* = 0, …, H8* = 7, A1* = 8, …, A8* = 15.
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&n| n == self).unwrap_or(0)
    }

    /// The value of this derivative in a [`FlutterDerivatives`].
    pub fn get(self, fd: &FlutterDerivatives) -> f64 {
        let i = self.index();
        if i < 8 { fd.h[i] } else { fd.a[i - 8] }
    }

    /// Set this derivative in a [`FlutterDerivatives`].
    pub fn set(self, fd: &mut FlutterDerivatives, value: f64) {
        let i = self.index();
        if i < 8 {
            fd.h[i] = value
        } else {
            fd.a[i - 8] = value
        }
    }

    /// The default polynomial order of Table 10.6.
    pub fn table_10_6_order(self) -> usize {
        TABLE_10_6_ORDERS[self.index()]
    }
}

/// Polynomial orders of Table 10.6 in index order H1*..H8*, A1*..A8*.
pub const TABLE_10_6_ORDERS: [usize; 16] = [2, 2, 2, 1, 2, 2, 1, 1, 1, 2, 2, 1, 2, 3, 1, 2];

/// One identified value: mean and standard deviation at a reduced velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifiedPoint {
    /// Reduced velocity U_red = 2π/K = U/(f B), –.
    pub u_red: f64,
    /// Mean identified value of the derivative, –.
    pub value: f64,
    /// Standard deviation of the identified value, – (> 0).
    pub sigma: f64,
}

/// How the standard deviations weight the squared residuals: minimize Σ w_i r_i².
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Weighting {
    /// w_i = 1/σ_i, as the seed states ("weighted by the inverse of its standard deviation").
    #[default]
    InverseSigma,
    /// w_i = 1/σ_i² (the maximum-likelihood weighting for Gaussian errors).
    InverseVariance,
    /// w_i = 1.
    Uniform,
}

impl Weighting {
    /// The weight of a squared residual for a point of standard deviation `sigma`.
    pub fn weight(self, sigma: f64) -> f64 {
        match self {
            Weighting::InverseSigma => 1.0 / sigma,
            Weighting::InverseVariance => 1.0 / (sigma * sigma),
            Weighting::Uniform => 1.0,
        }
    }
}

/// What a fitted set returns outside its U_red range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Extrapolation {
    /// Hold the value at the nearest end of the range (U_red clamped).
    #[default]
    Hold,
    /// Evaluate the polynomial anywhere.
    Polynomial,
}

/// A polynomial in U_red valid on [u_red_min, u_red_max].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UredPolynomial {
    /// Coefficients in ascending powers of U_red: value = Σ c_k U_red^k.
    pub coefficients: Vec<f64>,
    /// Lower end of the range the polynomial is valid on, –.
    pub u_red_min: f64,
    /// Upper end of the range, –.
    pub u_red_max: f64,
}

impl UredPolynomial {
    /// The polynomial's value at `u_red` (no clamping).
    pub fn eval(&self, u_red: f64) -> f64 {
        self.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * u_red + c)
    }

    /// The value with the given extrapolation rule.
    pub fn eval_with(&self, u_red: f64, ex: Extrapolation) -> f64 {
        match ex {
            Extrapolation::Hold => self.eval(u_red.clamp(self.u_red_min, self.u_red_max)),
            Extrapolation::Polynomial => self.eval(u_red),
        }
    }
}

/// The result of one weighted polynomial fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolynomialFit {
    /// The fitted polynomial on the range of the data.
    pub polynomial: UredPolynomial,
    /// Weighted RMS residual sqrt(Σ w_i r_i² / Σ w_i), in units of the derivative.
    pub weighted_rms_residual: f64,
}

/// Weighted least-squares fit of a polynomial of `order` in U_red to identified points.
///
/// Minimizes Σ w_i (p(U_red,i) − value_i)² with w_i from `weighting`. Solved by SVD of the
/// row-scaled Vandermonde matrix (U_red is normalized by its largest value for conditioning,
/// and the coefficients transformed back to plain powers of U_red).
pub fn fit_polynomial(
    name: DerivativeName,
    points: &[IdentifiedPoint],
    order: usize,
    weighting: Weighting,
) -> Result<PolynomialFit, TabulatedError> {
    let n = points.len();
    if n < order + 1 {
        return Err(TabulatedError::TooFewPoints { name, n, order });
    }
    for (index, p) in points.iter().enumerate() {
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(TabulatedError::BadSigma {
                name,
                index,
                sigma: p.sigma,
            });
        }
        if !(p.u_red.is_finite() && p.value.is_finite() && p.u_red > 0.0) {
            return Err(TabulatedError::BadPoint { name, index });
        }
    }
    let scale = points.iter().fold(0.0_f64, |m, p| m.max(p.u_red));
    let ncoef = order + 1;
    let mut x = DMatrix::zeros(n, ncoef);
    let mut y = DVector::zeros(n);
    for (i, p) in points.iter().enumerate() {
        let sw = weighting.weight(p.sigma).sqrt();
        let s = p.u_red / scale;
        let mut pow = 1.0;
        for k in 0..ncoef {
            x[(i, k)] = sw * pow;
            pow *= s;
        }
        y[i] = sw * p.value;
    }
    let svd = x.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    if smin.is_nan() || smin <= 1e-12 * smax {
        return Err(TabulatedError::Singular { name });
    }
    let c = svd
        .solve(&y, 0.0)
        .map_err(|_| TabulatedError::Singular { name })?;
    let r = &x * &c - &y;
    let wsum: f64 = points.iter().map(|p| weighting.weight(p.sigma)).sum();
    let coefficients: Vec<f64> = (0..ncoef).map(|k| c[k] / scale.powi(k as i32)).collect();
    let u_min = points.iter().fold(f64::INFINITY, |m, p| m.min(p.u_red));
    Ok(PolynomialFit {
        polynomial: UredPolynomial {
            coefficients,
            u_red_min: u_min,
            u_red_max: scale,
        },
        weighted_rms_residual: (r.norm_squared() / wsum).sqrt(),
    })
}

/// Identified points of one derivative and the order to fit them with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifiedSeries {
    /// The derivative.
    pub name: DerivativeName,
    /// Polynomial order; `None` takes Table 10.6's.
    #[serde(default)]
    pub order: Option<usize>,
    /// The identified points.
    pub points: Vec<IdentifiedPoint>,
}

/// Polynomial coefficients of one derivative given directly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolynomialSpec {
    /// The derivative.
    pub name: DerivativeName,
    /// Coefficients in ascending powers of U_red.
    pub coefficients: Vec<f64>,
    /// Lower end of the U_red range the polynomial is valid on, –.
    pub u_red_min: f64,
    /// Upper end of that range, –.
    pub u_red_max: f64,
}

/// One derivative of a tabulated set: identified points, or a polynomial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DerivativeSource {
    /// Identified points, fitted by a polynomial.
    Points(IdentifiedSeries),
    /// A polynomial given directly.
    Polynomial(PolynomialSpec),
}

/// Scenario description of a tabulated (identified) derivative set.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TabulatedConfig {
    /// Weighting of the identified points (default 1/σ, as the seed).
    #[serde(default)]
    pub weighting: Weighting,
    /// Behaviour outside each polynomial's U_red range (default: hold the end value).
    #[serde(default)]
    pub extrapolation: Extrapolation,
    /// The derivatives given; the others are zero.
    pub derivatives: Vec<DerivativeSource>,
}

impl TabulatedConfig {
    /// Fit (or take) every given derivative.
    pub fn build(&self) -> Result<PolynomialSet, TabulatedError> {
        let mut set = PolynomialSet {
            polynomials: Default::default(),
            extrapolation: self.extrapolation,
        };
        for src in &self.derivatives {
            let (name, poly) = match src {
                DerivativeSource::Points(s) => {
                    let order = s.order.unwrap_or_else(|| s.name.table_10_6_order());
                    (
                        s.name,
                        fit_polynomial(s.name, &s.points, order, self.weighting)?.polynomial,
                    )
                }
                DerivativeSource::Polynomial(p) => {
                    let q = UredPolynomial {
                        coefficients: p.coefficients.clone(),
                        u_red_min: p.u_red_min,
                        u_red_max: p.u_red_max,
                    };
                    if q.coefficients.is_empty() {
                        return Err(TabulatedError::NoCoefficients { name: p.name });
                    }
                    if !(q.u_red_min.is_finite()
                        && q.u_red_max.is_finite()
                        && q.u_red_min <= q.u_red_max)
                    {
                        return Err(TabulatedError::BadRange {
                            name: p.name,
                            min: q.u_red_min,
                            max: q.u_red_max,
                        });
                    }
                    (p.name, q)
                }
            };
            let slot = &mut set.polynomials[name.index()];
            if slot.is_some() {
                return Err(TabulatedError::Duplicate { name });
            }
            *slot = Some(poly);
        }
        Ok(set)
    }
}

/// A derivative set of polynomials in U_red (missing derivatives are zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolynomialSet {
    /// Per derivative in index order H1*..H8*, A1*..A8*.
    pub polynomials: [Option<UredPolynomial>; 16],
    /// What the set returns outside each polynomial's range.
    pub extrapolation: Extrapolation,
}

impl PolynomialSet {
    /// Whether `name` is given in this set.
    pub fn has(&self, name: DerivativeName) -> bool {
        self.polynomials[name.index()].is_some()
    }

    /// The value of one derivative at reduced velocity `u_red` (0 if not given).
    pub fn value_at_u_red(&self, name: DerivativeName, u_red: f64) -> f64 {
        self.polynomials[name.index()]
            .as_ref()
            .map_or(0.0, |p| p.eval_with(u_red, self.extrapolation))
    }
}

impl DerivativeSet for PolynomialSet {
    /// K > 0 (K = 0 maps to U_red = ∞: with `Hold` the upper end value).
    fn at(&self, k: f64) -> FlutterDerivatives {
        let u_red = 2.0 * std::f64::consts::PI / k;
        let mut fd = FlutterDerivatives::default();
        for name in DerivativeName::ALL {
            name.set(&mut fd, self.value_at_u_red(name, u_red));
        }
        fd
    }
}

/// A polynomial set over a base set: derivatives given in `fitted` come from it, the others
/// from `base` (e.g. identified deck derivatives with theoretical flap derivatives).
pub struct Overlay<B: DerivativeSet> {
    /// The derivatives given.
    pub fitted: PolynomialSet,
    /// The set for the others.
    pub base: B,
}

impl<B: DerivativeSet> DerivativeSet for Overlay<B> {
    fn at(&self, k: f64) -> FlutterDerivatives {
        let mut fd = self.base.at(k);
        let u_red = 2.0 * std::f64::consts::PI / k;
        for name in DerivativeName::ALL {
            if self.fitted.has(name) {
                name.set(&mut fd, self.fitted.value_at_u_red(name, u_red));
            }
        }
        fd
    }
}
