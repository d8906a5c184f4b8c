//! Fluid load on boundary bodies: the exact reaction of every fluid–sample pair (eq. 19)
//! summed into a force per body (eq. 20) and a torque about its centre of mass (eq. 21).
//!
//! Each pass that acts on the fluid through boundary samples (the two pressure solves, the
//! viscous wall term, Coulomb friction) adds the opposite of what it gave each fluid particle
//! to the sample it came from, so the total load on all bodies is minus the total boundary
//! force on the fluid, pair by pair. Sums run per neighbour-list chunk in parallel into reused
//! buffers (f64), then over chunks.

use std::sync::atomic::{AtomicBool, Ordering};

use bevy::math::{DVec3, Vec3};

use crate::boundary::BoundarySamples;
use crate::neighbours::{NeighbourLists, Neighbours};

/// Loads of the current step, per body.
#[derive(Debug, Default)]
pub struct BodyLoads {
    /// Whether the passes add loads this step (some body reports its load).
    pub active: bool,
    /// Centre of mass of each body this step (world, m); torques are taken about it.
    coms: Vec<Vec3>,
    per_chunk: Vec<[f64; 6]>,
    /// Force (N) and torque (N·m) on each body summed over the passes of this step.
    pub force: Vec<DVec3>,
    /// Torque (N·m) on each body about its centre of mass, summed over the passes of this step.
    pub torque: Vec<DVec3>,
    /// Per sample: whether a fluid particle has it within its support this step (reused).
    wet: Vec<AtomicBool>,
    /// Per body: the fraction of its samples that fluid touches this step
    /// ([`Self::measure_wetting`]; 0 where not measured).
    pub wetted: Vec<f32>,
}

/// Where a pass adds the reaction of a pair: `add(sample, force)` with the force on the
/// sample's body (N) applied at the sample's world position.
pub struct LoadSink<'a> {
    acc: &'a mut [[f64; 6]],
    coms: &'a [Vec3],
    samples: &'a BoundarySamples,
}

impl LoadSink<'_> {
    /// Adds `force` (N) on the body of sample `k`, applied at the sample.
    #[inline]
    pub fn add(&mut self, k: usize, force: Vec3) {
        let b = self.samples.body[k] as usize;
        let lever = self.samples.position[k] - self.coms[b];
        let t = lever.cross(force);
        let a = &mut self.acc[b];
        a[0] += force.x as f64;
        a[1] += force.y as f64;
        a[2] += force.z as f64;
        a[3] += t.x as f64;
        a[4] += t.y as f64;
        a[5] += t.z as f64;
    }
}

impl BodyLoads {
    /// Starts a step: zero sums, centres of mass from the bodies' motion (static solids: the
    /// origin, so their torque is about the world origin).
    pub fn begin(&mut self, samples: &BoundarySamples) {
        let n = samples.bodies.len();
        self.active = samples.any_report();
        self.coms.clear();
        self.coms.extend(
            samples
                .bodies
                .iter()
                .map(|b| b.motion.map_or(Vec3::ZERO, |m| m.world_com())),
        );
        self.force.clear();
        self.force.resize(n, DVec3::ZERO);
        self.torque.clear();
        self.torque.resize(n, DVec3::ZERO);
    }

    /// Fills [`Self::wetted`]: for each dynamic body, the fraction of its samples that lie
    /// within the kernel support of some fluid particle in `lists` (0 for a body in air, 1
    /// for one fully submerged); 0 for other bodies. Parallel over the fluid; no allocation
    /// once the buffers have grown to the sample count.
    pub fn measure_wetting(&mut self, lists: &NeighbourLists, samples: &BoundarySamples) {
        self.wetted.clear();
        self.wetted.resize(samples.bodies.len(), 0.0);
        let dynamic =
            |b: &crate::boundary::BoundaryBody| b.kind == crate::boundary::BodyKind::Dynamic;
        if lists.is_empty() || !samples.bodies.iter().any(dynamic) {
            return;
        }
        if self.wet.len() < samples.len() {
            self.wet
                .resize_with(samples.len(), || AtomicBool::new(false));
        }
        for w in &self.wet[..samples.len()] {
            w.store(false, Ordering::Relaxed);
        }
        let wet = &self.wet;
        lists.par_for_each(|_, nb| {
            for &k in nb.boundary {
                wet[k as usize].store(true, Ordering::Relaxed);
            }
        });
        for (body, out) in samples.bodies.iter().zip(&mut self.wetted) {
            if dynamic(body) && !body.samples.is_empty() {
                let n = wet[body.samples.clone()]
                    .iter()
                    .filter(|w| w.load(Ordering::Relaxed))
                    .count();
                *out = n as f32 / body.samples.len() as f32;
            }
        }
    }

    /// Runs `f(i, neighbours, sink)` for every fluid particle with boundary neighbours, in
    /// parallel, and adds what it put into the sink to the step's sums. No-op when inactive.
    pub fn add_pairs(
        &mut self,
        lists: &NeighbourLists,
        samples: &BoundarySamples,
        f: impl Fn(usize, Neighbours<'_>, &mut LoadSink<'_>) + Sync,
    ) {
        let n = samples.bodies.len();
        if !self.active || n == 0 || lists.is_empty() {
            return;
        }
        self.per_chunk.clear();
        self.per_chunk.resize(lists.chunk_count() * n, [0.0; 6]);
        let coms = &self.coms;
        lists.par_accumulate(&mut self.per_chunk, n, |i, nb, acc| {
            if !nb.boundary.is_empty() {
                let mut sink = LoadSink { acc, coms, samples };
                f(i, nb, &mut sink);
            }
        });
        for chunk in self.per_chunk.chunks(n) {
            for (b, a) in chunk.iter().enumerate() {
                self.force[b] += DVec3::new(a[0], a[1], a[2]);
                self.torque[b] += DVec3::new(a[3], a[4], a[5]);
            }
        }
    }
}
