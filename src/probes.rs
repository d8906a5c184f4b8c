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
use crate::error::SphError;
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

    /// Checks the probe's parameters: positions finite, a front's direction non-zero, a
    /// profile with at least one point. The error names the field.
    pub fn validate(&self) -> Result<(), SphError> {
        let finite = |field: &'static str, v: &[f32; 3]| {
            if v.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(SphError::param(field, f64::NAN, "must be finite"))
            }
        };
        match self {
            Probe::VelocityProfile {
                from, to, points, ..
            } => {
                finite("from", from)?;
                finite("to", to)?;
                if *points < 1 {
                    return Err(SphError::param(
                        "points",
                        *points as f64,
                        "must be at least 1",
                    ));
                }
            }
            Probe::Pressure { at, .. } | Probe::Height { at, .. } => finite("at", at)?,
            Probe::Front {
                origin, direction, ..
            } => {
                finite("origin", origin)?;
                finite("direction", direction)?;
                if Vec3::from(*direction).length() == 0.0 {
                    return Err(SphError::param("direction", 0.0, "must be non-zero"));
                }
            }
            Probe::Body { .. } => {}
        }
        Ok(())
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
    probes: Vec<Probe>,
    /// One series per probe.
    series: Vec<ProbeSeries>,
    next: f64,
}

impl ProbeRecorder {
    /// Recorder sampling `probes` every `interval` s of simulated time, with empty series.
    /// Refuses a probe that does not pass [`Probe::validate`] or two probes of one name.
    pub fn new(interval: f64, probes: Vec<Probe>) -> Result<Self, SphError> {
        for p in &probes {
            p.validate()?;
        }
        let mut names: Vec<&str> = probes.iter().map(|p| p.name()).collect();
        names.sort_unstable();
        if names.windows(2).any(|w| w[0] == w[1]) {
            return Err(SphError::param(
                "probes",
                f64::NAN,
                "each probe needs a name of its own",
            ));
        }
        let series = probes
            .iter()
            .map(|p| ProbeSeries {
                name: p.name().to_string(),
                columns: p.columns(),
                ..default()
            })
            .collect();
        Ok(Self {
            interval,
            probes,
            series,
            next: 0.0,
        })
    }

    /// The probes, in the order of [`Self::all_series`].
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// Every probe's series, in the order of [`Self::probes`].
    pub fn all_series(&self) -> &[ProbeSeries] {
        &self.series
    }

    /// The series named `name`.
    pub fn series(&self, name: &str) -> Option<&ProbeSeries> {
        self.series.iter().find(|s| s.name == name)
    }
}

/// Shepard-normalised SPH interpolation of `value(j)` at `x`; `None` where no particle is
/// within the support.
pub(crate) fn interpolate<const N: usize>(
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
pub(crate) fn sample_probe(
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
pub(crate) fn record_probes(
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A recorder is built from valid probes only: a non-finite position, a zero direction,
    /// a profile of no points or two probes of one name are refused, naming the field.
    #[test]
    fn a_recorder_refuses_bad_probes() {
        let pressure = |name: &str, at: [f32; 3]| Probe::Pressure {
            name: name.into(),
            at,
        };
        let field = |r: Result<ProbeRecorder, SphError>| match r {
            Err(SphError::InvalidParameter { field, .. }) => field,
            Err(other) => panic!("unexpected error {other}"),
            Ok(_) => panic!("accepted"),
        };
        let ok = ProbeRecorder::new(0.1, vec![pressure("a", [0.0; 3]), pressure("b", [1.0; 3])])
            .unwrap();
        assert_eq!(ok.probes().len(), 2);
        assert_eq!(ok.all_series().len(), 2);
        assert_eq!(ok.series("b").unwrap().columns, ok.probes()[1].columns());
        assert_eq!(
            field(ProbeRecorder::new(
                0.1,
                vec![pressure("a", [f32::NAN, 0.0, 0.0])]
            )),
            "at"
        );
        assert_eq!(
            field(ProbeRecorder::new(
                0.1,
                vec![pressure("a", [0.0; 3]), pressure("a", [1.0; 3])]
            )),
            "probes"
        );
        let front = Probe::Front {
            name: "front".into(),
            origin: [0.0; 3],
            direction: [0.0; 3],
        };
        assert_eq!(field(ProbeRecorder::new(0.1, vec![front])), "direction");
    }
}
