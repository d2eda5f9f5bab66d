//! Unsteady aerodynamics of a bridge deck section with leading and trailing flaps.
//!
//! * [`derivatives`]: the 16 flutter derivatives H1*..H8*, A1*..A8* as functions of the
//!   reduced frequency K = Bω/U, and the aerodynamic transfer matrix built from them.
//! * [`theodorsen`]: Theodorsen's circulatory function C(K) (Jones' approximation, Eq 9.4).
//! * [`flat_plate`]: the flat-plate derivatives of Eq 9.3 and 9.7 with the constants of Eq 9.8.
//! * [`tabulated`]: identified derivatives at U_red points, fitted as weighted polynomials.
//! * [`rfa`]: Roger-type rational function approximation of any derivative set and its
//!   time-domain realization as lag states.
//!
//! Units and signs follow `docs/conventions.md`: lift positive down, moment positive nose-up,
//! flap angles positive in the sense of positive pitch, K on the full width B.

#![warn(missing_docs)]

pub mod config;
pub mod derivatives;
pub mod flat_plate;
pub mod rfa;
pub mod tabulated;
pub mod theodorsen;

pub use config::AeroConfig;
pub use derivatives::{DerivativeSet, FlutterDerivatives};
