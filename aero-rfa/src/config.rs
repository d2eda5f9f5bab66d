//! Scenario description of a deck's aerodynamics: which derivative set, which derivatives are
//! dropped (model reductions, Table 10.8), and how the set is approximated for the time domain.

use serde::{Deserialize, Serialize};

use crate::derivatives::{DerivativeSet, FlutterDerivatives};
use crate::flat_plate::FlatPlate;
use crate::rfa::{FitReport, KWeighting, PoleSearch, RfaData, RfaError, RfaFitOptions, RogerRfa};
use crate::rfa::{fit_roger, fit_roger_optimized};
use crate::tabulated::{DerivativeName, Overlay, TabulatedConfig, TabulatedError};
use crate::theodorsen::Approximation;

/// Errors building the aerodynamics of a scenario.
#[derive(Debug, thiserror::Error)]
pub enum AeroConfigError {
    /// The tabulated derivatives do not build.
    #[error("derivatives")]
    Tabulated(#[from] TabulatedError),
    /// The RFA fit failed.
    #[error("rfa")]
    Rfa(#[from] RfaError),
    /// The poles are not usable.
    #[error("rfa.poles: {0}")]
    Poles(String),
}

/// Where the flutter derivatives come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DerivativesConfig {
    /// Flat-plate theory (Eq 9.3, 9.7).
    FlatPlate(FlatPlate),
    /// Identified values or polynomials (Table 10.6 style); derivatives not given are zero.
    Tabulated(TabulatedConfig),
    /// Identified values for some derivatives over flat-plate theory for the rest.
    TabulatedOverFlatPlate {
        /// The identified derivatives.
        tabulated: TabulatedConfig,
        /// The theory for the derivatives not identified.
        flat_plate: FlatPlate,
    },
}

/// The lag poles of the rational function approximation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RfaPoles {
    /// The poles of Jones' approximation of Theodorsen's function, in K units: exact for the
    /// flat plate with Jones' C (the realization reproduces Theodorsen's harmonic forces).
    Jones,
    /// Given poles γ_j (K units, > 0).
    Given(Vec<f64>),
    /// `n` poles found by a search (started from a log-spread over the fitting range).
    Fitted {
        /// Number of poles.
        n: usize,
    },
}

/// How a derivative set is approximated for the time domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RfaConfig {
    /// The lag poles (default: Jones').
    #[serde(default = "default_poles")]
    pub poles: RfaPoles,
    /// Lowest reduced velocity U_red = 2π/K of the fitting range (default 2).
    #[serde(default = "default_u_red_min")]
    pub u_red_min: f64,
    /// Highest reduced velocity of the fitting range (default 60).
    #[serde(default = "default_u_red_max")]
    pub u_red_max: f64,
    /// Number of reduced frequencies fitted (log spaced; default 120).
    #[serde(default = "default_n_k")]
    pub n_k: usize,
}

fn default_poles() -> RfaPoles {
    RfaPoles::Jones
}
fn default_u_red_min() -> f64 {
    2.0
}
fn default_u_red_max() -> f64 {
    60.0
}
fn default_n_k() -> usize {
    120
}

impl Default for RfaConfig {
    fn default() -> Self {
        Self {
            poles: default_poles(),
            u_red_min: default_u_red_min(),
            u_red_max: default_u_red_max(),
            n_k: default_n_k(),
        }
    }
}

/// How many RFA fits [`AeroConfig::rfa`] keeps.
pub const FITS_KEPT: usize = 8;

/// The RFA fits kept by [`AeroConfig::rfa`], oldest first (a plain list: a handful of
/// entries compared with `==`, no cache crate needed).
static FITS: std::sync::Mutex<Vec<(AeroConfig, RogerRfa, FitReport)>> =
    std::sync::Mutex::new(Vec::new());

/// A deck's aerodynamics as a scenario gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroConfig {
    /// The derivative set.
    pub derivatives: DerivativesConfig,
    /// Derivatives set to zero (model reductions, e.g. `[H4, A4]`); default none.
    #[serde(default)]
    pub drop: Vec<DerivativeName>,
    /// Time-domain approximation.
    #[serde(default)]
    pub rfa: RfaConfig,
}

/// A derivative set with some derivatives set to zero.
pub struct Dropped {
    inner: Box<dyn DerivativeSet>,
    drop: Vec<DerivativeName>,
}

impl DerivativeSet for Dropped {
    fn at(&self, k: f64) -> FlutterDerivatives {
        let mut fd = self.inner.at(k);
        for name in &self.drop {
            name.set(&mut fd, 0.0);
        }
        fd
    }
}

impl AeroConfig {
    /// The SmartBridge flat plate (Jones' C, c = 0.6757, pitch about mid-chord), exact RFA.
    pub fn smartbridge_flat_plate() -> Self {
        Self {
            derivatives: DerivativesConfig::FlatPlate(FlatPlate::smartbridge()),
            drop: Vec::new(),
            rfa: RfaConfig::default(),
        }
    }

    /// The derivative set with the dropped derivatives set to zero: the one source both the
    /// frequency-domain solvers and the RFA use.
    pub fn derivative_set(&self) -> Result<Dropped, AeroConfigError> {
        let inner: Box<dyn DerivativeSet> = match &self.derivatives {
            DerivativesConfig::FlatPlate(fp) => Box::new(*fp),
            DerivativesConfig::Tabulated(t) => Box::new(t.build()?),
            DerivativesConfig::TabulatedOverFlatPlate {
                tabulated,
                flat_plate,
            } => Box::new(Overlay {
                fitted: tabulated.build()?,
                base: *flat_plate,
            }),
        };
        Ok(Dropped {
            inner,
            drop: self.drop.clone(),
        })
    }

    /// The RFA of the set and its fit report (errors relative to each element's peak over the
    /// fitting range). The fits of the last [`FITS_KEPT`] configurations are kept for the
    /// process: diagnose and sweeps build the same aerodynamics thousands of times, and a
    /// fit (sampling the set, a least-squares solve per element) cost about a tenth of a
    /// 6 s replay. A kept fit is returned as a clone, bit for bit the fit itself.
    pub fn rfa(&self) -> Result<(RogerRfa, FitReport), AeroConfigError> {
        if let Ok(kept) = FITS.lock()
            && let Some((_, rfa, report)) = kept.iter().find(|(c, _, _)| c == self)
        {
            return Ok((rfa.clone(), report.clone()));
        }
        let (rfa, report) = self.fit_rfa()?;
        if let Ok(mut kept) = FITS.lock() {
            if kept.len() >= FITS_KEPT {
                kept.remove(0);
            }
            kept.push((self.clone(), rfa.clone(), report.clone()));
        }
        Ok((rfa, report))
    }

    /// The fit behind [`Self::rfa`].
    fn fit_rfa(&self) -> Result<(RogerRfa, FitReport), AeroConfigError> {
        let set = self.derivative_set()?;
        let opts = RfaFitOptions {
            weighting: KWeighting::Uniform,
            ..RfaFitOptions::for_u_red(self.rfa.u_red_min, self.rfa.u_red_max, self.rfa.n_k)
        };
        let data = RfaData::sample(&set, &opts)?;
        Ok(match &self.rfa.poles {
            RfaPoles::Jones => fit_roger(&data, &self.jones_poles()?, opts.weighting)?,
            RfaPoles::Given(p) => fit_roger(&data, p, opts.weighting)?,
            RfaPoles::Fitted { n } => {
                if *n == 0 {
                    return Err(AeroConfigError::Poles("Fitted needs n >= 1".into()));
                }
                let (lo, hi) = (opts.k_min.ln(), opts.k_max.ln());
                let start: Vec<f64> = (0..*n)
                    .map(|j| (lo + (hi - lo) * (j as f64 + 0.5) / *n as f64).exp())
                    .collect();
                fit_roger_optimized(&data, &start, opts.weighting, PoleSearch::default())?
            }
        })
    }

    /// Jones' poles in K units for the flat plate's reading of the circulation argument.
    fn jones_poles(&self) -> Result<Vec<f64>, AeroConfigError> {
        let fp = match &self.derivatives {
            DerivativesConfig::FlatPlate(fp) => fp,
            DerivativesConfig::TabulatedOverFlatPlate { flat_plate, .. } => flat_plate,
            DerivativesConfig::Tabulated(_) => {
                return Err(AeroConfigError::Poles(
                    "Jones poles need a flat-plate set; use Given or Fitted for tabulated data"
                        .into(),
                ));
            }
        };
        if fp.circulation.approximation != Approximation::Jones {
            return Err(AeroConfigError::Poles(
                "Jones poles need circulation.approximation = Jones".into(),
            ));
        }
        Ok(fp.circulation.jones_poles_full_width().to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A kept fit is the fit itself, and a changed configuration is fitted anew.
    #[test]
    fn kept_fits_are_the_fits_of_their_configuration() {
        let a = AeroConfig::smartbridge_flat_plate();
        let first = a.rfa().expect("fit");
        let again = a.rfa().expect("kept fit");
        assert_eq!(first, again);
        assert_eq!(first, a.fit_rfa().expect("fresh fit"));
        let mut b = a.clone();
        b.rfa.n_k += 4;
        let other = b.rfa().expect("fit");
        assert_eq!(other, b.fit_rfa().expect("fresh fit"));
        assert_ne!(
            other.1, first.1,
            "a different sampling gives a different fit report"
        );
    }
}
