//! The non-pressure part of a step (the [`crate::SphSystems::Heat`] and
//! [`crate::SphSystems::Viscosity`] sets): heat conduction for thermal fluids ([`heat`]), then the shear rate, the Cross viscosity ν(M, T) (eq. 2–4,
//! 10–11) and the viscous velocity update, explicit or implicit ([`viscosity`]).

pub mod heat;
pub(crate) mod systems;
pub mod viscosity;
