//! Debug gizmos: the domain's box, boundary samples, the fluid's loads on bodies.

use bevy::prelude::*;

use crate::boundary::{BoundarySamples, StaticBoundary};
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
    /// Arrow length per newton (m/N); 0: the largest load on a moving body (or on any solid if
    /// none moves) is drawn as long as a tenth of the domain's diagonal, and no arrow is longer
    /// (a tank's load, the fluid's whole weight, would otherwise dwarf the bodies'). Default 0.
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

/// The gizmo group of the load arrows: drawn over everything (depth bias −1), since an arrow
/// starts inside its body.
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct SphLoadGizmos;

/// One debug shape of [`debug_shapes`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DebugShape {
    /// An axis-aligned box: centre and size (m).
    Box {
        /// Centre (m).
        centre: Vec3,
        /// Size (m).
        size: Vec3,
    },
    /// A line from `a` to `b` (m).
    Line {
        /// Start (m).
        a: Vec3,
        /// End (m).
        b: Vec3,
        /// Whether it belongs to a moving body.
        moving: bool,
    },
    /// An arrow from `a` to `b` (m).
    Arrow {
        /// Tail (m).
        a: Vec3,
        /// Tip (m).
        b: Vec3,
    },
}

/// The shapes the gizmos draw, into `out` (cleared first): the domain's box; every k-th
/// boundary sample as a line of half a spacing along its normal, k chosen so that at most
/// `max_samples` are drawn; an arrow per load (origin m, force N, whether the solid is static)
/// along its force times the load scale ([`SphGizmos::load_scale`]). Non-finite and zero loads
/// are skipped.
pub fn debug_shapes(
    settings: &SphGizmos,
    config: &SphConfig,
    samples: &BoundarySamples,
    loads: &[(Vec3, Vec3, bool)],
    out: &mut Vec<DebugShape>,
) {
    out.clear();
    let d = &config.domain;
    if settings.domain {
        out.push(DebugShape::Box {
            centre: 0.5 * (d.min + d.max),
            size: d.size(),
        });
    }
    if settings.boundary_samples && !samples.is_empty() {
        let stride = samples.len().div_ceil(settings.max_samples.max(1));
        let len = 0.5 * config.spacing;
        for k in (0..samples.len()).step_by(stride) {
            let x = samples.position[k];
            out.push(DebugShape::Line {
                a: x,
                b: x + samples.normal[k] * len,
                moving: samples.velocity[k] != Vec3::ZERO,
            });
        }
    }
    if settings.body_loads {
        let finite = || {
            loads
                .iter()
                .filter(|(x, f, _)| x.is_finite() && f.is_finite() && *f != Vec3::ZERO)
        };
        let longest = 0.1 * d.size().length();
        let (scale, cap) = if settings.load_scale > 0.0 {
            (settings.load_scale, f32::INFINITY)
        } else {
            let largest = |moving_only: bool| {
                finite()
                    .filter(|(_, _, fixed)| !(moving_only && *fixed))
                    .map(|(_, f, _)| f.length())
                    .fold(0.0f32, f32::max)
            };
            let top = match largest(true) {
                0.0 => largest(false),
                m => m,
            };
            (longest / top.max(1e-9), longest)
        };
        out.extend(finite().map(|&(x, f, _)| DebugShape::Arrow {
            a: x,
            b: x + (f * scale).clamp_length_max(cap),
        }));
    }
}

pub(super) fn draw_gizmos(
    (mut gizmos, mut arrows): (Gizmos, Gizmos<SphLoadGizmos>),
    settings: Res<SphGizmos>,
    config: Res<SphConfig>,
    samples: Res<BoundarySamples>,
    bodies: Query<(&GlobalTransform, &FluidForces, Has<StaticBoundary>)>,
    mut loads: Local<Vec<(Vec3, Vec3, bool)>>,
    mut shapes: Local<Vec<DebugShape>>,
) {
    loads.clear();
    loads.extend(
        bodies
            .iter()
            .map(|(t, f, fixed)| (t.translation(), f.force, fixed)),
    );
    debug_shapes(&settings, &config, &samples, &loads, &mut shapes);
    for shape in shapes.iter() {
        match *shape {
            DebugShape::Box { centre, size } => gizmos.cube(
                Transform::from_translation(centre).with_scale(size),
                Color::WHITE,
            ),
            DebugShape::Line { a, b, moving } => gizmos.line(
                a,
                b,
                if moving {
                    Color::srgb(1.0, 0.55, 0.1)
                } else {
                    Color::srgb(0.6, 0.6, 0.6)
                },
            ),
            DebugShape::Arrow { a, b } => {
                arrows.arrow(a, b, Color::srgb(0.9, 0.1, 0.1));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Domain;

    #[test]
    fn gizmos_show_the_domain_a_share_of_the_samples_and_scaled_loads() {
        let config = SphConfig {
            spacing: 0.1,
            domain: Domain::new(Vec3::ZERO, Vec3::new(3.0, 4.0, 12.0)),
            ..default()
        };
        let mut samples = BoundarySamples::default();
        for k in 0..1000 {
            samples.position.push(Vec3::new(k as f32 * 0.01, 0.0, 0.0));
            samples.normal.push(Vec3::Y);
            samples
                .velocity
                .push(if k % 2 == 0 { Vec3::ZERO } else { Vec3::X });
            samples.volume.push(1e-3);
        }
        let settings = SphGizmos {
            domain: true,
            boundary_samples: true,
            max_samples: 300,
            body_loads: true,
            load_scale: 0.0,
        };
        let loads = [
            (Vec3::ONE, Vec3::new(0.0, 200.0, 0.0), false),
            (Vec3::ZERO, Vec3::new(50.0, 0.0, 0.0), false),
            (Vec3::ZERO, Vec3::NAN, false),
            (Vec3::ZERO, Vec3::ZERO, false),
            // A tank holding the fluid's weight: capped at the longest arrow, not the scale.
            (Vec3::ZERO, Vec3::new(0.0, -1e5, 0.0), true),
        ];
        let mut out = Vec::new();
        debug_shapes(&settings, &config, &samples, &loads, &mut out);
        let boxes: Vec<_> = out
            .iter()
            .filter(|s| matches!(s, DebugShape::Box { .. }))
            .collect();
        assert_eq!(
            boxes,
            [&DebugShape::Box {
                centre: Vec3::new(1.5, 2.0, 6.0),
                size: Vec3::new(3.0, 4.0, 12.0)
            }]
        );
        let lines = out
            .iter()
            .filter(|s| matches!(s, DebugShape::Line { .. }))
            .count();
        // Every 4th of 1000 samples: 250, at most 300.
        assert_eq!(lines, 250);
        assert!(out.contains(&DebugShape::Line {
            a: Vec3::ZERO,
            b: Vec3::new(0.0, 0.05, 0.0),
            moving: false
        }));
        let arrows: Vec<_> = out
            .iter()
            .filter_map(|s| match s {
                DebugShape::Arrow { a, b } => Some((*a, *b)),
                _ => None,
            })
            .collect();
        // The largest load on a moving body is a tenth of the domain's diagonal (13 m) long;
        // the rest in scale, the tank's capped at that length.
        assert_eq!(arrows.len(), 3, "{arrows:?}");
        let len = |k: usize| (arrows[k].1 - arrows[k].0).length();
        assert!((len(0) - 1.3).abs() < 1e-5, "{}", len(0));
        assert!((len(1) - 0.325).abs() < 1e-5, "{}", len(1));
        assert!((len(2) - 1.3).abs() < 1e-4, "{}", len(2));
        // Off: nothing.
        debug_shapes(&SphGizmos::default(), &config, &samples, &loads, &mut out);
        assert!(out.is_empty());
    }
}
