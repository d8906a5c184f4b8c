//! The fluid's frame system: new [`FluidBlock`]s become particles.

use bevy::prelude::*;

use crate::config::{ConfigCheck, SphConfig};
use crate::diagnostics::SphDiagnostics;
use crate::fluid::relax::PendingRelaxation;
use crate::fluid::{FluidBlock, FluidBlockError, FluidBlockSpawned, FluidParticles};

/// Fluid blocks not spawned yet (nor refused), with their placement.
type NewBlocks<'w, 's> = Query<
    'w,
    's,
    (Entity, &'static FluidBlock, Option<&'static Transform>),
    (Without<FluidBlockSpawned>, Without<FluidBlockError>),
>;

/// Turns new [`FluidBlock`]s into particles; a bad block gets [`FluidBlockError`] and a log line.
pub fn spawn_fluid_blocks(
    mut commands: Commands,
    blocks: NewBlocks,
    (config, check): (Res<SphConfig>, Res<ConfigCheck>),
    mut particles: ResMut<FluidParticles>,
    mut diag: ResMut<SphDiagnostics>,
    mut relax: ResMut<PendingRelaxation>,
    mut spawned: MessageWriter<crate::diagnostics::FluidSpawned>,
) {
    if blocks.is_empty() || !check.is_ok() {
        return;
    }
    for (entity, block, placement) in &blocks {
        let placement = placement.copied().unwrap_or_default();
        match block.spawn_placed(&mut particles, &config, &placement) {
            Ok(count) => {
                relax.0 |= count > 0;
                let moved = particles.separate_coincident(config.spacing);
                if moved > 0 {
                    warn!(
                        "bevy_viscous_sph: {moved} particles of fluid block {entity} sat exactly on others; moved apart by a quarter spacing"
                    );
                }
                commands.entity(entity).insert(FluidBlockSpawned { count });
                spawned.write(crate::diagnostics::FluidSpawned {
                    block: entity,
                    count,
                });
            }
            Err(e) => {
                error!("bevy_viscous_sph: fluid block {entity}: {e}");
                commands.entity(entity).insert(FluidBlockError(e.clone()));
                diag.error = Some(e);
            }
        }
    }
}
