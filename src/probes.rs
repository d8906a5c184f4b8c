//! Probes: measurements of a running scene sampled at a fixed interval of simulated time and
//! kept as time series ([`ProbeRecorder`]), for reports and validation.
//!
//! Field values at a point are SPH interpolations with Shepard normalisation,
//! A(x) = Σⱼ Vⱼ Aⱼ W(x − xⱼ) / Σⱼ Vⱼ W(x − xⱼ), Vⱼ = mⱼ/ρⱼ, over fluid particles within the
//! support h; a point with no particle within h reads NaN-free zero and counts as dry.

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::SphConfig;
use crate::coupling::FluidForces;
use crate::diagnostics::SphDiagnostics;
use crate::fluid::FluidParticles;

/// One measurement. Positions in metres (world frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Probe {
    /// Velocity (m/s, three components per point) at `points` evenly spaced points from
    /// `from` to `to` (both included).
    VelocityProfile {
        /// Name of the series.
        name: String,
        /// First point (m).
        from: [f32; 3],
        /// Last point (m).
        to: [f32; 3],
        /// Number of points, ≥ 1.
        points: u32,
    },
    /// Pressure (Pa) at a point.
    Pressure {
        /// Name of the series.
        name: String,
        /// The point (m).
        at: [f32; 3],
    },
    /// Height (m) of the fluid above the point `at`, measured against gravity: the top of
    /// the highest particle (its centre plus Δ/2) within Δ of the vertical line through `at`,
    /// minus the height of `at`; 0 when no fluid is above.
    Height {
        /// Name of the series.
        name: String,
        /// The point the height is measured from (m).
        at: [f32; 3],
    },
    /// Front position (m): the largest (x − `origin`)·`direction` over all particles, plus
    /// Δ/2 (the edge of the furthest particle).
    Front {
        /// Name of the series.
        name: String,
        /// Point the front is measured from (m).
        origin: [f32; 3],
        /// Direction the front advances in (non-zero; normalised when used).
        direction: [f32; 3],
    },
    /// Pose and fluid load of the entity with this `Name` (it needs [`FluidForces`]):
    /// position (3, m), rotation quaternion (4, x y z w), force (3, N), torque (3, N·m).
    Body {
        /// `Name` of the entity, also the name of the series.
        name: String,
    },
}

impl Probe {
    /// Name of the probe, which its series carries.
    pub fn name(&self) -> &str {
        match self {
            Probe::VelocityProfile { name, .. }
            | Probe::Pressure { name, .. }
            | Probe::Height { name, .. }
            | Probe::Front { name, .. }
            | Probe::Body { name } => name,
        }
    }

    /// Names of the values one sample holds.
    pub fn columns(&self) -> Vec<String> {
        match self {
            Probe::VelocityProfile { points, .. } => (0..*points)
                .flat_map(|k| ["u", "v", "w"].map(|c| format!("{c}{k}")))
                .collect(),
            Probe::Pressure { .. } => vec!["p".into()],
            Probe::Height { .. } => vec!["height".into()],
            Probe::Front { .. } => vec!["front".into()],
            Probe::Body { .. } => [
                "x", "y", "z", "qx", "qy", "qz", "qw", "fx", "fy", "fz", "tx", "ty", "tz",
            ]
            .map(String::from)
            .to_vec(),
        }
    }

    /// Checks the probe's parameters.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |v: &[f32; 3]| v.iter().all(|c| c.is_finite());
        let ok = match self {
            Probe::VelocityProfile {
                from, to, points, ..
            } => finite(from) && finite(to) && *points >= 1,
            Probe::Pressure { at, .. } | Probe::Height { at, .. } => finite(at),
            Probe::Front {
                origin, direction, ..
            } => finite(origin) && finite(direction) && Vec3::from(*direction).length() > 0.0,
            Probe::Body { .. } => true,
        };
        if ok {
            Ok(())
        } else {
            Err(format!(
                "probe `{}`: positions must be finite, a direction non-zero, points >= 1",
                self.name()
            ))
        }
    }
}

/// The time series of one probe: `values[k]` is the sample at `times[k]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbeSeries {
    /// Name of the probe.
    pub name: String,
    /// Names of the values in each sample, see [`Probe::columns`].
    pub columns: Vec<String>,
    /// Simulated time of each sample (s).
    pub times: Vec<f64>,
    /// The samples, one value per column.
    pub values: Vec<Vec<f32>>,
}

/// Probes and their recorded series. Insert it (or let a scene insert it) and the plugin
/// samples every `interval` seconds of simulated time, starting at t = 0.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct ProbeRecorder {
    /// Sampling interval of simulated time (s); 0 or less samples every frame.
    pub interval: f64,
    /// The probes, in the order of `series`.
    pub probes: Vec<Probe>,
    /// One series per probe.
    pub series: Vec<ProbeSeries>,
    next: f64,
}

impl ProbeRecorder {
    /// Recorder sampling `probes` every `interval` s of simulated time, with empty series.
    pub fn new(interval: f64, probes: Vec<Probe>) -> Self {
        let series = probes
            .iter()
            .map(|p| ProbeSeries {
                name: p.name().to_string(),
                columns: p.columns(),
                ..default()
            })
            .collect();
        Self {
            interval,
            probes,
            series,
            next: 0.0,
        }
    }

    /// The series named `name`.
    pub fn series(&self, name: &str) -> Option<&ProbeSeries> {
        self.series.iter().find(|s| s.name == name)
    }
}

/// Shepard-normalised SPH interpolation of `value(j)` at `x`; `None` where no particle is
/// within the support.
pub fn interpolate<const N: usize>(
    particles: &FluidParticles,
    config: &SphConfig,
    x: Vec3,
    value: impl Fn(usize) -> [f32; N],
) -> Option<[f32; N]> {
    let kernel = config.smoothing_kernel();
    let h2 = kernel.support() * kernel.support();
    let dx3 = config.particle_volume();
    let (mut wsum, mut acc) = (0.0f64, [0.0f64; N]);
    for (j, xj) in particles.position.iter().enumerate() {
        let r2 = (x - *xj).length_squared();
        if r2 >= h2 {
            continue;
        }
        let rest = particles.materials[particles.material[j] as usize].rest_density;
        let vol = (rest * dx3 / particles.density[j].max(1e-6)) as f64;
        let w = kernel.w(r2.sqrt()) as f64 * vol;
        wsum += w;
        for (a, v) in acc.iter_mut().zip(value(j)) {
            *a += w * v as f64;
        }
    }
    (wsum > 0.0).then(|| acc.map(|a| (a / wsum) as f32))
}

/// One sample of `probe`.
pub fn sample_probe(
    probe: &Probe,
    particles: &FluidParticles,
    config: &SphConfig,
    body: impl Fn(&str) -> Option<(Transform, FluidForces)>,
) -> Vec<f32> {
    let dx = config.spacing;
    match probe {
        Probe::VelocityProfile {
            from, to, points, ..
        } => {
            let (a, b) = (Vec3::from(*from), Vec3::from(*to));
            (0..*points)
                .flat_map(|k| {
                    let s = if *points > 1 {
                        k as f32 / (*points - 1) as f32
                    } else {
                        0.0
                    };
                    interpolate(particles, config, a.lerp(b, s), |j| {
                        particles.velocity[j].to_array()
                    })
                    .unwrap_or([0.0; 3])
                })
                .collect()
        }
        Probe::Pressure { at, .. } => {
            vec![
                interpolate(particles, config, Vec3::from(*at), |j| {
                    [particles.pressure[j]]
                })
                .unwrap_or([0.0])[0],
            ]
        }
        Probe::Height { at, .. } => {
            let up = -config.gravity.normalize_or(Vec3::NEG_Y);
            let at = Vec3::from(*at);
            let top = particles
                .position
                .iter()
                .filter_map(|x| {
                    let d = *x - at;
                    let along = d.dot(up);
                    ((d - up * along).length_squared() < dx * dx && along > 0.0)
                        .then_some(along + 0.5 * dx)
                })
                .fold(0.0f32, f32::max);
            vec![top]
        }
        Probe::Front {
            origin, direction, ..
        } => {
            let (o, d) = (Vec3::from(*origin), Vec3::from(*direction).normalize());
            let front = particles
                .position
                .iter()
                .map(|x| (*x - o).dot(d))
                .fold(f32::NEG_INFINITY, f32::max);
            vec![if front.is_finite() {
                front + 0.5 * dx
            } else {
                0.0
            }]
        }
        Probe::Body { name } => match body(name) {
            Some((t, f)) => [
                t.translation.to_array().as_slice(),
                &t.rotation.to_array(),
                &f.force.to_array(),
                &f.torque.to_array(),
            ]
            .concat(),
            None => vec![0.0; 13],
        },
    }
}

/// Samples the probes when their time has come (runs after the fluid advanced a frame).
pub fn record_probes(
    recorder: Option<ResMut<ProbeRecorder>>,
    particles: Res<FluidParticles>,
    config: Res<SphConfig>,
    diag: Res<SphDiagnostics>,
    bodies: Query<(&Name, &Transform, &FluidForces)>,
) {
    let Some(mut rec) = recorder else { return };
    let t = diag.simulated_seconds;
    if rec.probes.is_empty() || t + 1e-9 < rec.next {
        return;
    }
    let body = |name: &str| {
        bodies
            .iter()
            .find(|(n, _, _)| n.as_str() == name)
            .map(|(_, t, f)| (*t, *f))
    };
    let rec = &mut *rec;
    for (probe, series) in rec.probes.iter().zip(rec.series.iter_mut()) {
        series.times.push(t);
        series
            .values
            .push(sample_probe(probe, &particles, &config, body));
    }
    let step = if rec.interval > 0.0 {
        rec.interval
    } else {
        0.0
    };
    rec.next = if step > 0.0 {
        (rec.next + step).max(t + 0.5 * step)
    } else {
        t
    };
}
