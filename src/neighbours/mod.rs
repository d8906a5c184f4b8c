//! Neighbour search: a uniform grid of cell size ≥ h, z-order (Morton) re-sorting of the
//! particle arrays, and neighbour lists in CSR form built once per step and reused by every
//! pass and solver iteration.
//!
//! | piece | what it holds |
//! |---|---|
//! | [`Grid`] | counting-sorted particle indices per cell (`cell_start`, `entries`) |
//! | [`NeighbourLists`] | per chunk of particles: CSR offsets, neighbour indices, W(r) and g = W′(r)/r |
//! | [`Periodic`] | the minimum-image difference xᵢ − xⱼ for periodic axes |
//!
//! Lists are stored per chunk of [`CHUNK`] consecutive particles so that chunks are built in
//! parallel into their own reused buffers: no global prefix sum and no allocation in a
//! steady-state step.

use bevy::math::{UVec3, Vec3, Vec3A};
use rayon::prelude::*;

use crate::config::Domain;
use crate::kernel::Kernel;

/// Particles per neighbour-list chunk (one rayon task).
pub const CHUNK: usize = 256;

mod candidates;
mod grid;
mod lists;
mod ordered;
mod periodic;
pub(crate) mod systems;
#[cfg(test)]
mod tests;

pub use candidates::*;
pub use grid::*;
pub use lists::*;
pub(crate) use ordered::*;
pub use periodic::*;
