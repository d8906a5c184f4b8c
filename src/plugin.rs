//! [`SphPlugin`]: adds the resources, the substep schedule and the frame driver.
//!
//! | adds | kind |
//! |---|---|
//! | [`SphConfig`] (default if absent), [`FluidParticles`], [`BoundarySamples`], [`SphDiagnostics`], the solver state, [`SphTimeStep`] | resources |
//! | [`SphSubstep`] with [`SphSystems`] chained | schedule |
//! | [`SphFrameSystems::Setup`] → [`SphFrameSystems::Advance`] → [`SphFrameSystems::Handover`] | sets in the chosen schedule, before rapier's `SyncBackend` |

use bevy::ecs::schedule::{InternedScheduleLabel, ScheduleLabel, SingleThreadedExecutor};
use bevy::prelude::*;
use bevy_rapier3d::plugin::PhysicsSet;

use crate::boundary::BoundarySamples;
use crate::boundary::systems::{
    artificial_viscosity_pass, friction_pass, sample_static_boundaries,
};
use crate::config::{ConfigCheck, SphConfig, check_config};
use crate::coupling::bodies::{
    carve_fluid_from_bodies, coupling_pass, place_bodies, push_loads_to_rapier, read_body_states,
    sync_collider_boundaries,
};
use crate::density::systems::density_pass;
use crate::dfsph::state::SolverState;
use crate::dfsph::systems::{divergence_pass, pressure_pass};
use crate::diagnostics::SphDiagnostics;
use crate::diagnostics::{FluidError, FluidEscaped, FluidSpawned, send_diagnostic_messages};
use crate::fluid::FluidParticles;
use crate::fluid::emitter::run_emitters;
use crate::fluid::relax::{PendingRelaxation, relax_new_fluid};
use crate::fluid::systems::spawn_fluid_blocks;
use crate::integration::systems::integration_pass;
use crate::kinematic::drive_kinematic_bodies;
use crate::neighbours::systems::neighbour_search;
use crate::non_pressure::systems::{heat_pass, strain_rate_pass, viscosity_pass};
use crate::probes::record_probes;
use crate::schedule::{
    SphFrameSystems, SphSubstep, SphSystems, SphThreadPool, SphTimeStep, advance_fluid,
};

/// The fluid plugin. `SphPlugin::default()` runs in `FixedUpdate`; use
/// [`SphPlugin::in_schedule`] for another schedule (e.g. `Update` for variable frames).
pub struct SphPlugin {
    schedule: InternedScheduleLabel,
}

impl Default for SphPlugin {
    fn default() -> Self {
        Self {
            schedule: FixedUpdate.intern(),
        }
    }
}

impl SphPlugin {
    /// Runs the frame driver in `schedule`; each run advances the fluid by that schedule's
    /// `Time` delta.
    pub fn in_schedule(schedule: impl ScheduleLabel) -> Self {
        Self {
            schedule: schedule.intern(),
        }
    }
}

impl Plugin for SphPlugin {
    /// With the `asset` feature and an `AssetPlugin` in the app: scene files as assets
    /// ([`crate::scene::asset`]).
    fn finish(&self, app: &mut App) {
        #[cfg(feature = "asset")]
        crate::scene::asset::build(app);
        #[cfg(not(feature = "asset"))]
        let _ = app;
    }

    fn build(&self, app: &mut App) {
        // Here too, for apps stepped by `update()` without `finish()` (AssetPlugin added
        // before this plugin); `finish` covers the other order.
        #[cfg(feature = "asset")]
        crate::scene::asset::build(app);
        app.init_resource::<SphConfig>()
            .init_resource::<ConfigCheck>()
            .init_resource::<FluidParticles>()
            .init_resource::<BoundarySamples>()
            .init_resource::<SphDiagnostics>()
            .init_resource::<SolverState>()
            .init_resource::<SphTimeStep>()
            .init_resource::<SphThreadPool>()
            .init_resource::<PendingRelaxation>()
            .add_message::<FluidError>()
            .add_message::<FluidEscaped>()
            .add_message::<FluidSpawned>();
        // Every public component, resource and configuration type, for inspectors, scenes
        // and the remote protocol.
        app.register_type::<SphConfig>()
            .register_type::<SphDiagnostics>()
            .register_type::<crate::FluidBlock>()
            .register_type::<crate::FluidEmitter>()
            .register_type::<crate::StaticBoundary>()
            .register_type::<crate::SphBoundary>()
            .register_type::<crate::FluidForces>()
            .register_type::<crate::KinematicMotion>()
            .register_type::<crate::FluidMaterial>()
            .register_type::<crate::FluidSink>()
            .register_type::<crate::FluidExport>()
            .register_type::<crate::SinkCount>()
            .register_type::<crate::SphError>();

        let mut substep = Schedule::new(SphSubstep);
        substep.set_executor(SingleThreadedExecutor::new());
        app.add_schedule(substep);
        app.configure_sets(
            SphSubstep,
            (
                SphSystems::NeighbourSearch,
                SphSystems::Density,
                SphSystems::DivergenceSolve,
                SphSystems::Heat,
                SphSystems::Viscosity,
                SphSystems::Pressure,
                SphSystems::Friction,
                SphSystems::Integration,
                SphSystems::Coupling,
            )
                .chain(),
        );
        app.add_systems(
            SphSubstep,
            (
                (
                    place_bodies.run_if(|b: Res<BoundarySamples>| b.any_moving()),
                    neighbour_search,
                )
                    .chain()
                    .in_set(SphSystems::NeighbourSearch),
                density_pass.in_set(SphSystems::Density),
                divergence_pass.in_set(SphSystems::DivergenceSolve),
                heat_pass
                    .run_if(|p: Res<FluidParticles>| p.any_thermal())
                    .in_set(SphSystems::Heat),
                (
                    strain_rate_pass
                        .run_if(|p: Res<FluidParticles>| p.any_viscous() || p.any_thermal()),
                    viscosity_pass,
                    artificial_viscosity_pass
                        .run_if(|b: Res<BoundarySamples>| b.any_artificial_viscosity()),
                )
                    .chain()
                    .in_set(SphSystems::Viscosity),
                pressure_pass.in_set(SphSystems::Pressure),
                friction_pass
                    .run_if(|b: Res<BoundarySamples>| b.any_friction())
                    .in_set(SphSystems::Friction),
                (
                    integration_pass,
                    crate::fluid::sink_pass
                        .run_if(|s: Query<(), With<crate::FluidSink>>| !s.is_empty()),
                )
                    .chain()
                    .in_set(SphSystems::Integration),
                coupling_pass
                    .run_if(|b: Res<BoundarySamples>| b.any_report())
                    .in_set(SphSystems::Coupling),
            ),
        );

        app.configure_sets(
            self.schedule,
            (
                SphFrameSystems::Setup,
                SphFrameSystems::Advance,
                SphFrameSystems::Handover,
            )
                .chain()
                .before(PhysicsSet::SyncBackend),
        );
        app.add_systems(
            self.schedule,
            (
                (
                    check_config.run_if(resource_changed::<SphConfig>),
                    run_emitters,
                    spawn_fluid_blocks,
                    sample_static_boundaries,
                    sync_collider_boundaries,
                    drive_kinematic_bodies,
                    (carve_fluid_from_bodies, read_body_states),
                    relax_new_fluid,
                )
                    .chain()
                    .in_set(SphFrameSystems::Setup),
                (ApplyDeferred, advance_fluid)
                    .chain()
                    .in_set(SphFrameSystems::Advance),
                (
                    push_loads_to_rapier,
                    record_probes,
                    send_diagnostic_messages,
                    crate::export::export_frames.run_if(resource_exists::<crate::FluidExport>),
                )
                    .in_set(SphFrameSystems::Handover),
            ),
        );
    }
}
