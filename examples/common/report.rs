//! The common JSON report: run figures and every named body's pose and load.

use super::*;

/// The common JSON report.
#[derive(serde::Serialize, Debug)]
pub struct Report {
    pub example: String,
    pub particles: usize,
    pub boundary_samples: usize,
    pub spacing: f32,
    pub steps: u64,
    pub simulated_seconds: f64,
    pub wall_seconds: f64,
    pub avg_density_error: f64,
    pub max_density_error: f32,
    /// The same with the whole existing compression (the solve's error caps it at
    /// `max_density_correction`).
    pub avg_density_error_uncapped: f64,
    pub max_density_error_uncapped: f32,
    pub avg_pressure_iterations: f64,
    pub avg_divergence_iterations: f64,
    /// Steps whose viscosity was implicit, their mean and largest CG iterations.
    pub implicit_viscosity_steps: u64,
    pub avg_viscosity_iterations: f64,
    pub peak_viscosity_iterations: u32,
    /// Implicit viscosity solves started from the last solve's viscous change.
    pub warm_viscosity_solves: u64,
    /// Implicit viscosity solves with the coarse correction (stiff fluids).
    pub coarse_viscosity_solves: u64,
    /// Wall milliseconds per step of each pass (neighbour search, density, divergence
    /// solve, viscosity, pressure solve, friction, integration, heat).
    pub pass_ms_per_step: [f64; 8],
    /// Mean time step (s).
    pub mean_dt: f64,
    pub max_speed: f32,
    pub nan_count: u64,
    pub escaped_particles: u64,
    pub error: Option<String>,
    /// Boundary bodies with a `Name` (examples with rigid bodies).
    pub bodies: Vec<BodyReport>,
    /// Probe time series (scenes with probes).
    pub probes: Vec<ProbeSeries>,
    /// What the example itself measures ([`ReportExtras`]; null if nothing).
    pub extra: serde_json::Value,
    /// Windowed runs: frames drawn up to the report and their mean rate (frames per wall
    /// second) after the first 30 (the renderer compiles its pipelines over those); null
    /// headless.
    pub frames: Option<u64>,
    pub frames_per_second: Option<f64>,
}

/// One rigid body in the report: pose, velocity and the fluid's load on it (SI units).
#[derive(serde::Serialize, Debug, Clone)]
pub struct BodyReport {
    pub name: String,
    pub position: [f32; 3],
    /// Quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    pub linear_velocity: [f32; 3],
    pub angular_velocity: [f32; 3],
    pub fluid_force: [f32; 3],
    pub fluid_torque: [f32; 3],
}

/// The bodies that go into the report.
pub type BodyQuery<'w, 's> = Query<
    'w,
    's,
    (
        &'static Name,
        &'static Transform,
        Option<&'static Velocity>,
        &'static FluidForces,
    ),
    With<SphBoundary>,
>;

pub fn body_reports<'a>(
    bodies: impl Iterator<
        Item = (
            &'a Name,
            &'a Transform,
            Option<&'a Velocity>,
            &'a FluidForces,
        ),
    >,
) -> Vec<BodyReport> {
    bodies
        .map(|(name, t, v, f)| BodyReport {
            name: name.to_string(),
            position: t.translation.to_array(),
            rotation: t.rotation.to_array(),
            linear_velocity: v.map_or([0.0; 3], |v| v.linear.to_array()),
            angular_velocity: v.map_or([0.0; 3], |v| v.angular.to_array()),
            fluid_force: f.force.to_array(),
            fluid_torque: f.torque.to_array(),
        })
        .collect()
}

/// Rapier in the fixed schedule at the examples' fixed step, so that the fluid's load is
/// handed over exactly (see the coupling scheme in `bevy_viscous_sph::coupling`).
pub fn add_rapier(app: &mut App) {
    app.insert_resource(TimestepMode::Fixed {
        dt: FRAME as f32,
        substeps: 1,
    })
    .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule());
}

impl Report {
    /// The report of a run from the plugin's resources and the wall time (s).
    pub fn new(
        example: &str,
        particles: &FluidParticles,
        samples: &BoundarySamples,
        config: &SphConfig,
        d: &SphDiagnostics,
        wall: f64,
    ) -> Self {
        Report {
            example: example.into(),
            particles: particles.len(),
            boundary_samples: samples.len(),
            spacing: config.spacing,
            steps: d.steps,
            simulated_seconds: d.simulated_seconds,
            wall_seconds: wall,
            avg_density_error: d.avg_density_error(),
            max_density_error: d.max_density_error,
            avg_density_error_uncapped: d.avg_density_error_uncapped(),
            max_density_error_uncapped: d.max_density_error_uncapped,
            avg_pressure_iterations: d.avg_pressure_iterations(),
            avg_divergence_iterations: d.avg_divergence_iterations(),
            implicit_viscosity_steps: d.passes.implicit_viscosity,
            avg_viscosity_iterations: d.avg_viscosity_iterations(),
            peak_viscosity_iterations: d.peak_viscosity_iterations,
            warm_viscosity_solves: d.warm_viscosity_solves,
            coarse_viscosity_solves: d.coarse_viscosity_solves,
            pass_ms_per_step: {
                let s = &d.seconds;
                [
                    s.neighbour_search,
                    s.density,
                    s.divergence_solve,
                    s.viscosity,
                    s.pressure_solve,
                    s.friction,
                    s.integration,
                    s.heat,
                ]
                .map(|t| t * 1000.0 / d.steps.max(1) as f64)
            },
            mean_dt: d.mean_dt(),
            max_speed: d.max_speed,
            nan_count: d.nan_count,
            escaped_particles: d.escaped,
            error: d.error.as_ref().map(|e| e.to_string()),
            bodies: Vec::new(),
            probes: Vec::new(),
            extra: serde_json::Value::Null,
            frames: None,
            frames_per_second: None,
        }
    }
}

pub fn report(app: &mut App, example: &str, wall: f64) -> Report {
    let mut q = app
        .world_mut()
        .query_filtered::<(&Name, &Transform, Option<&Velocity>, &FluidForces), With<SphBoundary>>(
        );
    let bodies = body_reports(q.iter(app.world()));
    let w = app.world();
    let mut r = Report::new(
        example,
        w.resource::<FluidParticles>(),
        w.resource::<BoundarySamples>(),
        w.resource::<SphConfig>(),
        w.resource::<SphDiagnostics>(),
        wall,
    );
    r.bodies = bodies;
    r.probes = w
        .get_resource::<ProbeRecorder>()
        .map(|p| p.all_series().to_vec())
        .unwrap_or_default();
    r.extra = w
        .get_resource::<ReportExtras>()
        .map(|e| e.0.clone())
        .unwrap_or_default();
    r
}

pub fn write_report(path: &Option<PathBuf>, r: &Report) {
    if let Some(p) = path {
        let json = serde_json::to_string_pretty(r).expect("report serialises");
        if let Err(e) = std::fs::write(p, json) {
            eprintln!("cannot write report {}: {e}", p.display());
        } else {
            println!("report written to {}", p.display());
        }
    }
}
