//! Solid boundaries as sampled boundary particles (paper §3.4 and §4.1–4.2).
//!
//! | source (`src/boundary/`) | what |
//! |---|---|
//! | `samples.rs` | [`BoundarySamples`] storage (SoA) and the bodies that own ranges of it |
//! | `sampling.rs` | lattice sampling of tanks and boxes, and the sample volumes of eq. 14–15 |
//! | `contact.rs` | no particle passes a wall surface within one step (large CFL factors) |
//! | `friction.rs` | the Coulomb friction boundary condition, eq. 22 |
//! | `adhesion.rs` | the attraction of negative pressure kept at adhesive solids (remark on eq. 17) |
//! | `artificial_viscosity.rs` | boundary friction from artificial viscosity, eq. 18 (Akinci 2012) |
//! | `collider.rs` | [`SphBoundary`]: bevy_rapier3d colliders sampled in their local frame |
//! | `poisson.rs` | Poisson-disk sampling of triangulated surfaces (ref. 22) |

pub(crate) mod adhesion;
pub(crate) mod artificial_viscosity;
pub(crate) mod collider;
pub(crate) mod contact;
pub(crate) mod friction;
pub(crate) mod poisson;
pub(crate) mod samples;
pub(crate) mod sampling;
pub(crate) mod systems;

pub use collider::SphBoundary;
pub use samples::{BodyKind, BodyMotion, BoundaryBody, BoundarySamples};
pub use sampling::{BoundarySampling, BoundaryShape, StaticBoundary};
pub use systems::BoundarySampled;
