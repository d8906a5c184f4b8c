//! Fluid particles (struct-of-arrays), materials and the blocks that spawn them.

mod block;
pub(crate) mod emitter;
mod material;
pub(crate) mod particles;
pub mod relax;

pub use block::{FluidBlock, FluidBlockError, FluidBlockSpawned};
pub use emitter::{EmitterState, FluidEmitter};
pub use material::{CrossModel, FluidMaterial, ThermalModel};
pub use particles::{DEFAULT_TEMPERATURE, FluidParticles};
