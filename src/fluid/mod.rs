//! Fluid particles (struct-of-arrays), materials and the blocks that spawn them.

mod block;
mod material;
pub(crate) mod particles;

pub use block::{FluidBlock, FluidBlockError, FluidBlockSpawned};
pub use material::{CrossModel, FluidMaterial};
pub use particles::FluidParticles;
