//! Wall samples as density constraints of their own: the pressure boundaries of Band et al.
//! 2018 in DFSPH form, for the samples of static lattice walls.
//!
//! With Akinci et al. 2012's wall term alone (Σ_k V_kκᵢ∇W_ik, the boundary mirroring κᵢ) a
//! particle beside a lattice wall is not held at first order: its neighbourhood is full, so
//! Σⱼ V∇Wᵢⱼ + Σ_k V_k∇W_ik = 0, its own κᵢ exerts no net force on it and its density does not
//! see its own motion. Only the κ of the layer above acts on it, pushing it into the wall, and
//! a resting column is no equilibrium for κ ≥ 0 (`docs/quiet_rest.md`, cause A: the fluid
//! sinks into the walls and the column falls with it).
//!
//! Here every sample k of a static lattice wall carries a stiffness κ_k ≥ 0 and the constraint
//! ρ_k/ρ0 = Σᵢ V W_ki + ψ_k ≤ 1 with ψ_k = Σ_k' V_k' W_kk' over the static samples (itself
//! included), computed once per wall layout: a sample whose neighbourhood is full of resting
//! fluid reads 1. The force of a fluid–wall pair becomes −(κᵢV_k + κ_kV)∇W_ik, the symmetric
//! form of the paper's eq. 17 with the sample's own pressure in place of the mirrored one, so
//! every pressure force is again a constraint force of some density. The Jacobi diagonal of a
//! sample is 1/Σᵢ|V∇W_ik|² (a sample sees one fluid layer).
//!
//! Surface-sampled solids (colliders, [`crate::boundary::BoundarySampling::Surface`]) and
//! moving bodies keep Akinci's term: a sheet's own samples already read a full density
//! (ψ_k ≈ 1 by eq. 14), so its fluid share would have to come from the geometry instead.
//! Lattice walls with Coulomb friction (μ > 0 when sampled) keep it too for now: together with
//! the friction pass the constraints let a very viscous fluid's wall layer run away (the butter
//! scene: 9 m/s within 0.05 s on the heated plate, 163 m/s in 1 s on a cold one, against
//! 0.02 m/s without either), which is not understood yet.

use bevy::math::Vec3;
use rayon::prelude::*;

use crate::boundary::{BodyKind, BoundarySamples};
use crate::density::StepGeometry;
use crate::kernel::KernelShape;
use crate::neighbours::{Grid, Lanes, NeighbourLists};

/// The smallest S_k = Σᵢ |V∇W_ki|² of a sample that takes part, as a fraction of the fluid's
/// factor floor [`StepGeometry::min_factor_denominator`]. Beside a resting lattice block a
/// face sample reads 0.76 (Wendland C2) or 0.80 (the cubic spline) of that floor, an edge
/// sample (its fluid only diagonally in reach: three particles at √2Δ and √3Δ) 0.048 or 0.069
/// and a corner sample (one particle at √3Δ) 0.0006 or 0.0028: edges take part, corners keep
/// Akinci's mirrored term. The floor keeps out a sample whose only fluid sits almost on it
/// (where ∇W vanishes and the constraint's κ_k would not be bounded).
const SAMPLE_FLOOR: f32 = 0.01;

/// Wall constraints of the current step: which samples take part, their fluid neighbours,
/// and their stiffnesses (kept between steps for the warm start).
#[derive(Debug, Default)]
pub struct WallConstraints {
    /// Per sample: the fluid's share of a full neighbourhood's density, 1 − ψ_k, for a
    /// constraint sample; NaN for every other sample.
    share: Vec<f32>,
    /// The sample layout, spacing and kernel `share` was computed for.
    share_for: Option<(u64, f32, KernelShape)>,
    /// Number of constraint samples (those with a share).
    constraints: usize,
    /// Per sample: κ_k of the density solve (m²/s²); 0 outside the active set.
    pub(crate) kappa: Vec<f32>,
    /// Per sample: κᵛ_k of the divergence solve (m²/s²); 0 outside the active set.
    pub(crate) kappa_v: Vec<f32>,
    /// Per sample: the increment of the current iteration; 0 outside the active set.
    pub(crate) delta: Vec<f32>,
    /// Per sample: the carried force-balance stiffness of
    /// [`crate::PressureStart::ForceBalance`] (m²/s²); 0 outside the active set.
    pub(crate) kappa_force: Vec<f32>,
    /// Per sample: Dρ_k/Dt/ρ0 at the velocities before the step's non-pressure forces (1/s),
    /// recorded by [`Self::record_start_rates`] for the force-balance update.
    pub(crate) start_rate: Vec<f32>,
    /// Samples with fluid in their support this step (sample indices), and last step's.
    active: Vec<u32>,
    last_active: Vec<u32>,
    /// Per active sample: V Σᵢ W_ki − share_k, the density error at the start without the
    /// cap (fraction), and S_k = Σᵢ |V∇W_ki|² (1/m²).
    excess: Vec<f32>,
    diag: Vec<f32>,
    /// CSR over the active samples: fluid neighbour i and ∇_kW_ki (1/m⁴).
    offset: Vec<u32>,
    fluid: Vec<u32>,
    grad: Vec<Vec3>,
    /// Per sample: its slot in `active` while a step's set is built (u32::MAX otherwise).
    slot: Vec<u32>,
    count: Vec<u32>,
    /// κ_k of a restored snapshot, applied once the layout is computed.
    restored: Option<Vec<f32>>,
    /// The carried force-balance κ_k of a restored snapshot, likewise.
    restored_force: Option<Vec<f32>>,
}

/// What a solve needs of the wall constraints: the pairs (read-only) and the stiffnesses of
/// this solve (κ_k or κᵛ_k, with their increments).
pub struct WallSolve<'a> {
    pub(crate) pairs: WallPairs<'a>,
    /// κ_k per sample (m²/s²).
    pub(crate) kappa: &'a mut [f32],
    /// Increment per sample.
    pub(crate) delta: &'a mut [f32],
    /// The carried force-balance κ_k per sample (m²/s², [`crate::PressureStart::ForceBalance`]).
    pub(crate) force: &'a mut [f32],
    /// Dρ_k/Dt/ρ0 per sample before the step's non-pressure forces (1/s).
    pub(crate) start_rate: &'a [f32],
}

/// The active samples of a step and their fluid neighbours.
#[derive(Clone, Copy)]
pub struct WallPairs<'a> {
    active: &'a [u32],
    excess: &'a [f32],
    diag: &'a [f32],
    offset: &'a [u32],
    fluid: &'a [u32],
    grad: &'a [Vec3],
}

/// The [`WallPairs`] view of a [`WallConstraints`], borrowing only its pair fields (so that
/// the stiffnesses can be borrowed mutably beside it).
macro_rules! wall_pairs {
    ($w:expr) => {
        WallPairs {
            active: &$w.active,
            excess: &$w.excess,
            diag: &$w.diag,
            offset: &$w.offset,
            fluid: &$w.fluid,
            grad: &$w.grad,
        }
    };
}

impl WallConstraints {
    /// Whether any sample is a constraint.
    pub fn any(&self) -> bool {
        self.constraints > 0
    }

    /// κ_k + κᵛ_k per sample (m²/s²), summed into `out` (resized).
    pub fn total_kappa(&self, out: &mut Vec<f32>) {
        out.clear();
        out.extend(self.kappa.iter().zip(&self.kappa_v).map(|(a, b)| a + b));
    }

    /// The density solve's κ_k per sample (m²/s²; empty before the first step with
    /// constraints), what a snapshot keeps for the warm start.
    pub fn stiffness(&self) -> &[f32] {
        &self.kappa
    }

    /// Sets the density solve's κ_k per sample from a snapshot; applied at the next step if
    /// the sample count matches, ignored otherwise.
    pub fn restore_stiffness(&mut self, kappa: Vec<f32>) {
        self.restored = Some(kappa);
    }

    /// The carried force-balance κ_k per sample ([`crate::PressureStart::ForceBalance`];
    /// empty before the first step with constraints).
    pub fn force_stiffness(&self) -> &[f32] {
        &self.kappa_force
    }

    /// Sets the carried force-balance κ_k per sample from a snapshot, as
    /// [`Self::restore_stiffness`].
    pub fn restore_force_stiffness(&mut self, kappa: Vec<f32>) {
        self.restored_force = Some(kappa);
    }

    /// Records each active sample's density rate at the fluid velocities `v` (the samples'
    /// own `vb`, fluid volume `vol`): the rates before the step's non-pressure forces, which
    /// the force-balance update of [`crate::PressureStart::ForceBalance`] subtracts.
    pub fn record_start_rates(&mut self, v: &[Vec3], vb: &[Vec3], vol: f32) {
        let pairs = wall_pairs!(self);
        for s in 0..pairs.len() {
            let k = pairs.sample(s);
            self.start_rate[k] = if pairs.takes_part(s) {
                pairs.rate(s, v, vb[k], vol)
            } else {
                0.0
            };
        }
    }

    /// Each active sample's existing density error ρ_k/ρ0 − 1 of this step (sample index,
    /// fraction): 0 for a sample whose neighbourhood is full of fluid on the lattice.
    /// Samples whose fluid is barely in reach (not taking part) are left out.
    #[cfg(test)]
    pub fn start_errors(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        self.active
            .iter()
            .zip(&self.excess)
            .zip(&self.diag)
            .filter(|(_, d)| **d > 0.0)
            .map(|((&k, &e), _)| (k as usize, e))
    }

    /// Recomputes each sample's fluid share when the sample layout (`layout`, a count of
    /// additions and removals), the spacing or the kernel changed: ψ_k = Σ_k' V_k' W_kk' over
    /// the static samples within the support (`grid` holds every sample). Resets all
    /// stiffnesses then.
    pub fn update_layout(
        &mut self,
        samples: &BoundarySamples,
        layout: u64,
        grid: &Grid,
        geo: &StepGeometry,
    ) {
        let key = (layout, geo.spacing, geo.kernel.shape());
        if self.share_for == Some(key) && self.share.len() == samples.len() {
            self.apply_restored();
            return;
        }
        self.share_for = Some(key);
        let n = samples.len();
        // Walls with Coulomb friction keep the mirrored term for now: with the constraints,
        // friction under a very viscous fluid ran away (docs/quiet_rest.md, fourth session).
        let is_static_lattice = |k: usize| {
            let body = &samples.bodies[samples.body[k] as usize];
            body.lattice && body.kind == BodyKind::Static && body.friction == 0.0
        };
        let kernel = geo.kernel;
        let h2 = kernel.support() * kernel.support();
        self.share.clear();
        self.share.resize(n, f32::NAN);
        self.share
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, share)| {
                if !is_static_lattice(k) {
                    return;
                }
                let xk = samples.position[k];
                let mut psi = 0.0f64;
                grid.for_each_near(xk, |c, xc| {
                    let c = c as usize;
                    if !is_static_lattice(c) {
                        return;
                    }
                    let r2 = geo.periodic.delta(xk, xc).length_squared();
                    if r2 < h2 {
                        psi += (samples.volume[c] * kernel.w(r2.sqrt())) as f64;
                    }
                });
                *share = (1.0 - psi) as f32;
            });
        self.constraints = self.share.iter().filter(|s| !s.is_nan()).count();
        for v in [
            &mut self.kappa,
            &mut self.kappa_v,
            &mut self.delta,
            &mut self.kappa_force,
            &mut self.start_rate,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.slot.clear();
        self.slot.resize(n, u32::MAX);
        self.active.clear();
        self.last_active.clear();
        self.apply_restored();
    }

    /// A restored κ_k, if its length fits; the samples holding one count as last step's set.
    fn apply_restored(&mut self) {
        if let Some(force) = self.restored_force.take()
            && force.len() == self.kappa_force.len()
        {
            self.kappa_force = force;
        }
        let Some(kappa) = self.restored.take() else {
            return;
        };
        if kappa.len() != self.kappa.len() {
            return;
        }
        self.kappa = kappa;
        self.active.clear();
        self.active
            .extend((0..self.kappa.len() as u32).filter(|&k| self.kappa[k as usize] != 0.0));
    }

    /// Builds this step's active set and its fluid pairs from the fluid's neighbour lists
    /// (fluid positions `x`, sample positions `xb`). Samples that left the set lose their
    /// stiffness. A sample with almost no fluid in reach (S_k below [`SAMPLE_FLOOR`] times the
    /// fluid's factor floor) does not take part.
    pub fn build(&mut self, lists: &NeighbourLists, x: &[Vec3], xb: &[Vec3], geo: &StepGeometry) {
        std::mem::swap(&mut self.active, &mut self.last_active);
        self.active.clear();
        self.count.clear();
        debug_assert_eq!(self.share.len(), xb.len(), "update_layout runs first");
        let has_constraints = self.any();
        if has_constraints {
            for i in 0..lists.len() {
                for &b in lists.of(i).boundary {
                    if self.share[b as usize].is_nan() {
                        continue;
                    }
                    let s = &mut self.slot[b as usize];
                    if *s == u32::MAX {
                        *s = self.active.len() as u32;
                        self.active.push(b);
                        self.count.push(0);
                    }
                    self.count[*s as usize] += 1;
                }
            }
        }
        // Offsets, then the pairs in fluid order.
        self.offset.clear();
        self.offset.push(0);
        let mut total = 0u32;
        for c in &mut self.count {
            total += *c;
            self.offset.push(total);
            *c = 0;
        }
        self.fluid.resize(total as usize, 0);
        self.grad.resize(total as usize, Vec3::ZERO);
        self.excess.clear();
        self.excess.resize(self.active.len(), 0.0);
        if has_constraints {
            for (i, &xi) in x.iter().enumerate().take(lists.len()) {
                let nb = lists.of(i);
                for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
                    let s = self.slot[b as usize];
                    if s == u32::MAX {
                        continue;
                    }
                    let s = s as usize;
                    let at = (self.offset[s] + self.count[s]) as usize;
                    self.count[s] += 1;
                    self.fluid[at] = i as u32;
                    self.grad[at] = geo.periodic.delta(xb[b as usize], xi) * g;
                    self.excess[s] += w;
                }
            }
        }
        let vol = geo.fluid_volume;
        self.diag.clear();
        self.diag.resize(self.active.len(), 0.0);
        for (s, &b) in self.active.iter().enumerate() {
            let (a, e) = (self.offset[s] as usize, self.offset[s + 1] as usize);
            self.diag[s] = self.grad[a..e]
                .iter()
                .map(|g| (*g * vol).length_squared())
                .sum();
            self.excess[s] = vol * self.excess[s] - self.share[b as usize];
        }
        // Samples that left the set (or fall below the floor) keep no stiffness.
        let floor = SAMPLE_FLOOR * geo.min_factor_denominator;
        for &b in &self.last_active {
            if self.slot[b as usize] == u32::MAX {
                self.kappa[b as usize] = 0.0;
                self.kappa_v[b as usize] = 0.0;
                self.delta[b as usize] = 0.0;
                self.kappa_force[b as usize] = 0.0;
            }
        }
        for (s, &b) in self.active.iter().enumerate() {
            self.slot[b as usize] = u32::MAX;
            if self.diag[s] < floor {
                self.diag[s] = 0.0;
                self.kappa[b as usize] = 0.0;
                self.kappa_v[b as usize] = 0.0;
                self.kappa_force[b as usize] = 0.0;
            }
        }
    }

    /// The density solve's view: pairs and κ_k.
    pub fn density_solve(&mut self) -> WallSolve<'_> {
        self.solve_view(false)
    }

    /// The divergence solve's view: pairs and κᵛ_k.
    pub fn divergence_solve(&mut self) -> WallSolve<'_> {
        self.solve_view(true)
    }

    fn solve_view(&mut self, divergence: bool) -> WallSolve<'_> {
        let kappa = if divergence {
            &mut self.kappa_v
        } else {
            &mut self.kappa
        };
        WallSolve {
            pairs: wall_pairs!(self),
            kappa,
            delta: &mut self.delta,
            force: &mut self.kappa_force,
            start_rate: &self.start_rate,
        }
    }
}

impl WallSolve<'_> {
    /// κ_k ← f·κ_k for the active samples (the others hold 0).
    pub(crate) fn scale(&mut self, f: f32) {
        for s in 0..self.pairs.len() {
            self.kappa[self.pairs.sample(s)] *= f;
        }
    }
}

impl WallPairs<'_> {
    /// Number of active samples.
    pub(crate) fn len(&self) -> usize {
        self.active.len()
    }

    /// Sample index of active slot `s`.
    #[inline]
    pub(crate) fn sample(&self, s: usize) -> usize {
        self.active[s] as usize
    }

    /// Whether slot `s` takes part (its diagonal is above the floor).
    #[inline]
    pub(crate) fn takes_part(&self, s: usize) -> bool {
        self.diag[s] > 0.0
    }

    /// S_k of slot `s` (1/m²).
    #[inline]
    pub(crate) fn diag(&self, s: usize) -> f32 {
        self.diag[s]
    }

    /// The existing density error of slot `s`: ρ_k/ρ0 − 1 (fraction).
    #[inline]
    pub(crate) fn excess(&self, s: usize) -> f32 {
        self.excess[s]
    }

    /// Dρ_k/Dt/ρ0 = Σᵢ V(v_k − vᵢ)·∇_kW_ki of slot `s` (1/s), fluid velocities `v`, the
    /// sample's velocity `vk`, fluid volume `vol`.
    #[inline]
    pub(crate) fn rate<V: Lanes>(&self, s: usize, v: &[V], vk: Vec3, vol: f32) -> f32 {
        let (a, e) = (self.offset[s] as usize, self.offset[s + 1] as usize);
        let mut r = 0.0f32;
        for (&i, g) in self.fluid[a..e].iter().zip(&self.grad[a..e]) {
            r += (vk - Vec3::from_a(v[i as usize].a())).dot(*g);
        }
        r * vol
    }
}

#[cfg(test)]
mod tests {
    use bevy::prelude::*;

    use crate::{Domain, FluidBlock, FluidMaterial, SphConfig, StaticBoundary};

    /// A lattice block that fills a closed tank of lattice walls: with
    /// `SphConfig::wall_constraints` every wall sample beside the fluid reads the rest density
    /// (its fluid part Σᵢ V W_ki plus its static part ψ_k is 1 within 1e-4: the fluid's lattice
    /// volume Δ³ reads 0.99997 of the walls' 1/ΣW). Measured: 4.2e-6 at worst over the 292
    /// face and 84 edge samples; the corner samples, with one fluid particle in reach at √3Δ,
    /// fall below the diagonal's floor and take no part.
    #[test]
    fn wall_samples_beside_a_full_lattice_read_the_rest_density() {
        let (dx, tank) = (0.05f32, Vec3::new(0.4, 0.3, 0.35));
        let config = SphConfig {
            spacing: dx,
            domain: Domain::new(Vec3::ZERO, tank),
            gravity: Vec3::ZERO,
            wall_constraints: true,
            ..default()
        };
        let mut app = crate::testing::headless_app(config);
        app.world_mut()
            .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
        app.world_mut()
            .spawn(FluidBlock::new(Vec3::ZERO, tank, FluidMaterial::water()));
        for _ in 0..10 {
            app.update();
            if !app.world().resource::<crate::FluidParticles>().is_empty() {
                break;
            }
        }
        let state = app.world().resource::<crate::dfsph::state::SolverState>();
        let errors: Vec<f32> = state.walls.start_errors().map(|(_, e)| e).collect();
        let worst = errors.iter().copied().fold(0.0f32, |m, e| m.max(e.abs()));
        println!(
            "{} wall samples beside the fluid, largest |ρ_k/ρ0 − 1| {worst:.2e}",
            errors.len()
        );
        // Faces of 8×6, 8×7 and 6×7 samples on both sides, and the 4 × (8 + 6 + 7) edges.
        assert!(
            errors.len() >= 2 * (8 * 6 + 8 * 7 + 6 * 7) + 4 * (8 + 6 + 7),
            "{} samples",
            errors.len()
        );
        assert!(
            worst <= 1.0e-4,
            "a wall sample reads {worst} off the rest density"
        );
    }
}
