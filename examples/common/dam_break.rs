//! The dam break's scene (Martin & Moyce 1952), shared by the `dam_break` example and the
//! benchmark.

use super::*;

/// Column width a (m).
pub const A: f32 = 1.2;

/// Config, tank and column of the dam break at `spacing` (m).
pub fn dam_break_scene(spacing: f32) -> (SphConfig, StaticBoundary, FluidBlock) {
    let tank = Vec3::new(5.0 * A, 2.0 * A, A);
    let config = SphConfig {
        spacing,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    };
    let boundary = StaticBoundary::tank(Vec3::ZERO, tank);
    let column = FluidBlock::new(Vec3::ZERO, Vec3::new(A, 2.0 * A, A), FluidMaterial::water());
    (config, boundary, column)
}
