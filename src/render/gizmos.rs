//! Debug gizmos: the domain's box, boundary samples, the fluid's loads on bodies.

use bevy::prelude::*;

use crate::boundary::BoundarySamples;
use crate::config::SphConfig;
use crate::coupling::FluidForces;

/// Which debug gizmos [`super::SphRenderPlugin`] draws (all off by default).
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct SphGizmos {
    /// The domain's box (white).
    pub domain: bool,
    /// Boundary samples, each a short line along its normal (grey static, orange moving).
    pub boundary_samples: bool,
    /// At most this many samples are drawn (every k-th one beyond). Default 20 000.
    pub max_samples: usize,
    /// The fluid's force on each body with [`FluidForces`], as an arrow from the body's
    /// origin (red).
    pub body_loads: bool,
    /// Arrow length per newton (m/N); 0: the largest load is drawn as long as a tenth of the
    /// domain's diagonal. Default 0.
    pub load_scale: f32,
}

impl Default for SphGizmos {
    fn default() -> Self {
        Self {
            domain: false,
            boundary_samples: false,
            max_samples: 20_000,
            body_loads: false,
            load_scale: 0.0,
        }
    }
}

impl SphGizmos {
    /// Whether any gizmo is on.
    pub fn any(&self) -> bool {
        self.domain || self.boundary_samples || self.body_loads
    }
}

pub(super) fn draw_gizmos(
    mut gizmos: Gizmos,
    settings: Res<SphGizmos>,
    config: Res<SphConfig>,
    samples: Res<BoundarySamples>,
    loads: Query<(&GlobalTransform, &FluidForces)>,
) {
    let d = &config.domain;
    if settings.domain {
        gizmos.cube(
            Transform::from_translation(0.5 * (d.min + d.max)).with_scale(d.size()),
            Color::WHITE,
        );
    }
    if settings.boundary_samples && !samples.is_empty() {
        let stride = samples.len().div_ceil(settings.max_samples.max(1));
        let len = 0.5 * config.spacing;
        for k in (0..samples.len()).step_by(stride) {
            let moving = samples.velocity[k] != Vec3::ZERO;
            let colour = if moving {
                Color::srgb(1.0, 0.55, 0.1)
            } else {
                Color::srgb(0.6, 0.6, 0.6)
            };
            let x = samples.position[k];
            gizmos.line(x, x + samples.normal[k] * len, colour);
        }
    }
    if settings.body_loads {
        let scale = if settings.load_scale > 0.0 {
            settings.load_scale
        } else {
            let largest = loads
                .iter()
                .map(|(_, f)| f.force.length())
                .filter(|f| f.is_finite())
                .fold(0.0f32, f32::max);
            0.1 * d.size().length() / largest.max(1e-9)
        };
        for (t, f) in &loads {
            if !f.force.is_finite() || f.force == Vec3::ZERO {
                continue;
            }
            let x = t.translation();
            gizmos.arrow(x, x + f.force * scale, Color::srgb(0.9, 0.1, 0.1));
        }
    }
}
