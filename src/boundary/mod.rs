//! Solid boundaries as sampled boundary particles (paper §3.4 and §4.1–4.2).
//!
//! | module | what |
//! |---|---|
//! | [`samples`] | [`BoundarySamples`] storage (SoA) and the bodies that own ranges of it |
//! | [`sampling`] | lattice sampling of tanks and boxes, and the sample volumes of eq. 14–15 |
//! | [`contact`] | no particle passes a wall surface within one step (large CFL factors) |
//! | [`friction`] | the Coulomb friction boundary condition, eq. 22 |
//! | [`adhesion`] | the attraction of negative pressure kept at adhesive solids (remark on eq. 17) |
//! | [`artificial_viscosity`] | boundary friction from artificial viscosity, eq. 18 (Akinci 2012) |
//! | [`collider`] | [`SphBoundary`]: bevy_rapier3d colliders sampled in their local frame |
//! | [`poisson`] | Poisson-disk sampling of triangulated surfaces (ref. 22) |

pub mod adhesion;
pub mod artificial_viscosity;
pub mod collider;
pub mod contact;
pub mod friction;
pub mod poisson;
pub mod samples;
pub mod sampling;
pub(crate) mod systems;

pub use collider::SphBoundary;
pub use samples::{BodyKind, BodyMotion, BoundaryBody, BoundarySamples};
pub use sampling::{BoundarySampling, BoundaryShape, StaticBoundary};
pub use systems::BoundarySampled;
