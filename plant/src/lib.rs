//! The deck: a rigid 3-DOF section model (heave h, pitch α, roll β) on springs, its spanwise
//! sections with leading and trailing flaps, the sensors, and the assembled aeroelastic model.
//! Units and signs: `docs/conventions.md`.
//!
//! * [`structure`]: the 3-DOF structure from the rig's springs (Eq 5.1) or from identified
//!   modal values (Tables 10.2, 14.1), with the switchable eccentricity and roll terms.
//! * [`modal`]: the per-unit-span 2-DOF values, eccentricity and flap inertia (Eq 9.5).
//! * [`section`]: spanwise sections and their flaps.
//! * [`model`]: the assembled aeroelastic model [`AeroelasticDeck`].
//! * [`sensors`]: lasers L1..L4 (Eq 5.2) and flap encoders.
//! * [`release`]: pull-up release initial conditions (Fig 5.4).
//! * [`effects`]: the library of switchable physical effects and the effect-plugin hook.

#![warn(missing_docs)]

pub mod effects;
pub mod error;
pub mod inputs;
pub mod modal;
pub mod model;
pub mod release;
pub mod section;
pub mod sensors;
pub mod structure;

pub use effects::{Effect, ParamSpec};
pub use error::PlantError;
pub use inputs::{FlapInputs, FlapMotion, FlapPair, SectionWinds};
pub use modal::{Eccentricity, FlapInertia, ModalStructure};
pub use model::{
    AeroParams, AeroelasticDeck, DeckConfig, DofLocks, SectionsConfig, StructuralMatrices,
};
pub use release::{Corner, Edge, PreRelease, Release};
pub use section::{FlapGeometry, FlapInertiaLength, Section, smartbridge_sections};
pub use sensors::{Encoder, LaserArray};
pub use structure::{
    DeckStructure, IdentifiedStructure, RigStructure, RollModel, StructureConfig, StructurePreset,
};
