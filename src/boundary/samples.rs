//! [`BoundarySamples`]: boundary particles of every solid, stored as struct-of-arrays, with
//! the bodies that own contiguous ranges of them.

use std::ops::Range;

use bevy::math::Vec3;
use bevy::prelude::{Entity, Resource};

/// How a boundary body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyKind {
    /// Never moves; acts on the fluid only.
    Static,
    /// Moved by the game; moves the fluid and reports its load.
    Kinematic,
    /// Moved by rapier; receives the fluid's force and torque.
    Dynamic,
}

/// One solid: a range of samples and its surface parameters.
#[derive(Clone, Debug)]
pub struct BoundaryBody {
    pub entity: Option<Entity>,
    pub kind: BodyKind,
    pub samples: Range<usize>,
    /// Coulomb friction coefficient μ of eq. 22 (0: no friction pass for this body).
    pub friction: f32,
    /// Force and torque of the fluid on the body in the last step (N, N·m), eq. 20–21.
    pub force: Vec3,
    pub torque: Vec3,
}

/// All boundary samples in world space. Index `k` is the same sample in every array.
#[derive(Resource, Default, Debug, Clone)]
pub struct BoundarySamples {
    /// World position (m).
    pub position: Vec<Vec3>,
    /// Unit normal pointing from the solid into the fluid.
    pub normal: Vec<Vec3>,
    /// World velocity (m/s) of the solid at the sample.
    pub velocity: Vec<Vec3>,
    /// Volume V_b (m³), eq. 14; the density contribution is Ψ = ρ0·V_b (eq. 15).
    pub volume: Vec<f32>,
    /// Depth below the solid surface (m): 0 for surface samples, (l + ½)Δ for lattice layer l.
    pub depth: Vec<f32>,
    /// Index into [`Self::bodies`].
    pub body: Vec<u32>,
    pub bodies: Vec<BoundaryBody>,
    /// Set when samples were added, removed or moved: the boundary grid is rebuilt.
    pub(crate) dirty: bool,
}

impl BoundarySamples {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Whether any body has friction μ > 0 (the friction pass runs).
    pub fn any_friction(&self) -> bool {
        self.bodies.iter().any(|b| b.friction > 0.0)
    }

    /// Whether any body is dynamic (the coupling pass runs).
    pub fn any_dynamic(&self) -> bool {
        self.bodies.iter().any(|b| b.kind == BodyKind::Dynamic)
    }

    /// Appends a body with its samples (position, normal, volume, depth); returns its index.
    pub fn add_body(
        &mut self,
        entity: Option<Entity>,
        kind: BodyKind,
        friction: f32,
        samples: impl IntoIterator<Item = (Vec3, Vec3, f32, f32)>,
    ) -> usize {
        let start = self.position.len();
        let body = self.bodies.len() as u32;
        for (p, n, v, d) in samples {
            self.position.push(p);
            self.normal.push(n);
            self.velocity.push(Vec3::ZERO);
            self.volume.push(v);
            self.depth.push(d);
            self.body.push(body);
        }
        self.bodies.push(BoundaryBody {
            entity,
            kind,
            samples: start..self.position.len(),
            friction,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
        });
        self.dirty = true;
        body as usize
    }
}
