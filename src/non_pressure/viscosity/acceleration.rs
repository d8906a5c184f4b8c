use bevy::math::{Mat3, Mat3A, Vec3, Vec3A};

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::{StepGeometry, StepView};
use crate::neighbours::{ByNeighbour, Image, NeighbourLists};

use super::laplacian::pair_factor;
use super::{FluidLanes, WallGrip, transposed_times, wall_coefficients};

/// Predicted velocity v* = v + dt·(g + (1/ρ)∇·φ) (eq. 25), written to `v_star`.
///
/// The viscous term is eq. 11, (1/ρ)∇·φ with φ = μ(∇v + ∇vᵀ), μ = ρν(M) (eq. 2, 4), for
/// variable viscosity, in the pairwise form of Morris et al. (1997) extended by the
/// transposed gradient:
///
/// aᵢ = −Σⱼ cᵢⱼ [vᵢⱼ + ½(∇vᵢ + ∇vⱼ)ᵀ·xᵢⱼ] − Σ_k c_ik [β(vᵢ − v_k) + (∇vᵢ)ᵀ·x_ik]
///
/// with the pair coefficient cᵢⱼ of [`super::fluid_coefficient`], the wall coefficient and
/// mirror factor β of [`super::wall_coefficients`] (the transposed part of a wall pair without
/// β: it is a gradient, not a difference across the wall) and ∇v the renormalised velocity
/// gradient of [`super::strain_rate`]; with the correction tensors of
/// [`super::laplacian_correction`] in `state` ([`crate::ViscousLaplacian::TensorCorrected`])
/// cᵢⱼ is scaled by xᵢⱼᵀ½(Cᵢ + Cⱼ)xᵢⱼ/|xᵢⱼ|² and a wall pair's Morris part by
/// x_ikᵀCᵢx_ik/|x_ik|², which makes the sum exact for quadratic fields. Expanded for smooth fields, −Σⱼ cᵢⱼvᵢⱼ is ∇·(μ∇v) and
/// the transposed sum is ∇·(μ∇vᵀ) = (∇v)ᵀ·∇μ + μ∇(∇·v): together the divergence of the whole
/// stress. Morris's term alone drops (∇v)ᵀ·∇μ, which in a rotating flow of a shear-thinning
/// fluid is a spurious force of the size of μ′ω. The μ∇(∇·v) part is zero for the
/// incompressible flow the solver enforces and damps the discrete divergence left over.
/// Taking it out (∇v − (∇·v)I in place of ∇v) made the one-sided sum at a free surface push
/// expanding surface particles outwards: a spinning blob of ν = 1 m²/s blew apart.
///
/// Properties, pair by pair: each pair term is odd in i ↔ j, so fluid–fluid viscosity
/// conserves linear momentum exactly; under a rigid rotation (∇v = Ω antisymmetric, which
/// the renormalised gradient reproduces exactly, tr Ω = 0) vᵢⱼ + Ωᵀxᵢⱼ = Ωxᵢⱼ − Ωxᵢⱼ = 0, so a rigid
/// spin is an exact steady state at free surfaces and co-rotating walls too, and no global
/// rotation correction is needed. At a free surface the one-sided sum leaves a term along
/// μ(∇v + ∇vᵀ)·n, which is zero where the traction-free condition holds (Morris's form
/// alone leaves μ∇v·n, which brakes a spinning blob).
///
/// Departure (angular momentum): the pair force is not central, so angular momentum is
/// conserved exactly for rigid motion and, to the order of the expansion, for linear flows
/// (x × Sx summed over an isotropic neighbourhood vanishes), not pair by pair in general.
/// The central form (vᵢⱼ·xᵢⱼ)xᵢⱼ (Monaghan 1997, Weiler et al. 2018) conserves it pair by
/// pair, but its shear viscosity depends on the fourth moment of the neighbourhood, which the
/// cubic lattice (h = 2Δ) makes anisotropic: 70 % of ν for a lattice-aligned shear, 144 % at
/// 45° (`docs/design.md`), against Morris's 99 % for both; a viscous flow keeps its lattice
/// for the whole run, so this form would misstate every channel flow.
///
/// `lanes` holds the same state as `state` in the hot loop's form ([`FluidLanes`], and
/// (∇v)ᵀ per particle from [`super::strain_rate`]): the pair coefficient is
/// [`super::fluid_coefficient`] written as −m g r²/(r² + η²)·(νᵢ/ρⱼ + νⱼ/ρᵢ), and the
/// transposed sum as ½[(∇vᵢ)ᵀ Σⱼ cᵢⱼxᵢⱼ + Σⱼ cᵢⱼ(∇vⱼ)ᵀxᵢⱼ].
pub fn viscous_acceleration(
    step: StepView<'_>,
    gravity: Vec3,
    state: ViscousState<'_>,
    (lanes, gradient_t): (FluidLanes<'_>, &[Mat3A]),
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
    v_star: &mut [Vec3],
) {
    let StepView { lists, geo, dt, .. } = step;
    let wall = WallTerm::new(geo, samples, geo.spacing, state.correction);
    let mass = step.particle_mass();
    let ViscousState {
        position: x,
        velocity: v,
        viscosity: nu,
        gradient,
        correction,
        ..
    } = state;
    debug_assert!(lanes.v.len() == v.len() && gradient_t.len() == v.len());
    let (xj, vj, inv_rho_j, nu_j, grad_t_j) = (
        lists.fluid_view(lanes.x),
        lists.fluid_view(lanes.v),
        lists.fluid_view(lanes.inv_density),
        lists.fluid_view(nu),
        lists.fluid_view(gradient_t),
    );
    let correction_j = state.correction_by_neighbour(lists);
    let gravity = Vec3A::from(gravity);
    lists.par_map(v_star, |i, nb| {
        let (xi, vi, nui, inv_rho_i) = (lanes.x[i], lanes.v[i], nu[i], lanes.inv_density[i]);
        // Morris's sum and the (∇v)ᵀ sum kept apart (the implicit solve sums them the same
        // way); the latter as Σ c x (for (∇vᵢ)ᵀ) and Σ c (∇vⱼ)ᵀx.
        let (mut morris, mut cx, mut transposed) = (Vec3A::ZERO, Vec3A::ZERO, Vec3A::ZERO);
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let d = geo.periodic.delta_a(xi, xj.get(j));
            let r2 = d.length_squared();
            let mut c = -mass * g * r2 / (r2 + wall.eta2)
                * (nui * inv_rho_j.get(j) + nu_j.get(j) * inv_rho_i);
            if let Some(cj) = &correction_j {
                c *= pair_factor((correction[i] + cj.get(j)) * 0.5, d.into());
            }
            morris += (vi - vj.get(j)) * c;
            let dc = d * c;
            cx += dc;
            transposed += grad_t_j.get(j) * dc;
        }
        let transposed = (gradient_t[i] * cx + transposed) * 0.5;
        let mut acc = -morris - transposed;
        let (xi, vi, gi) = (x[i], v[i], gradient[i]);
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            acc += Vec3A::from(wall.acceleration(i, b, g, xi, vi, gi, nui)) * grip.factor(i, b);
        }
        Vec3::from(lanes.v[i] + dt * (gravity + acc))
    });
}

/// The particle state the viscous term reads, per particle, at the step's start.
#[derive(Clone, Copy)]
pub struct ViscousState<'a> {
    /// Positions (m).
    pub position: &'a [Vec3],
    /// Velocities (m/s).
    pub velocity: &'a [Vec3],
    /// Densities (kg/m³).
    pub density: &'a [f32],
    /// Kinematic viscosities ν (m²/s).
    pub viscosity: &'a [f32],
    /// Velocity gradients ∇v (1/s) of [`super::strain_rate`].
    pub gradient: &'a [Mat3],
    /// Laplacian correction tensors Cᵢ of [`super::laplacian_correction`]
    /// ([`crate::ViscousLaplacian::TensorCorrected`]); empty: Morris's form.
    pub correction: &'a [Mat3],
}

/// A [`ViscousState`] read at neighbour indices: (x, v, ρ, ν, ∇v), each checked once against
/// the lists, read per pair without a bounds check.
pub(super) type NeighbourState<'a> = (
    ByNeighbour<'a, Vec3>,
    ByNeighbour<'a, Vec3>,
    ByNeighbour<'a, f32>,
    ByNeighbour<'a, f32>,
    ByNeighbour<'a, Mat3>,
);

impl<'a> ViscousState<'a> {
    /// The state as [`NeighbourState`] views for `lists`.
    pub(super) fn by_neighbour(&self, lists: &NeighbourLists) -> NeighbourState<'a> {
        (
            lists.fluid_view(self.position),
            lists.fluid_view(self.velocity),
            lists.fluid_view(self.density),
            lists.fluid_view(self.viscosity),
            lists.fluid_view(self.gradient),
        )
    }

    /// The correction tensors at neighbour indices, `None` without a correction.
    pub(super) fn correction_by_neighbour(
        &self,
        lists: &NeighbourLists,
    ) -> Option<ByNeighbour<'a, Mat3>> {
        (!self.correction.is_empty()).then(|| lists.fluid_view(self.correction))
    }
}

/// The wall term of [`viscous_acceleration`] between fluid particles and the samples: what
/// it needs besides the pair (the step geometry, the samples and the term's two lengths).
pub(super) struct WallTerm<'a> {
    geo: &'a StepGeometry,
    samples: &'a BoundarySamples,
    /// Floor of the particle's distance to the wall in the mirror factor (m).
    d_floor: f32,
    /// η² = 0.01h² (m²).
    pub(super) eta2: f32,
    /// Laplacian correction tensor per particle (empty: Morris's form); it scales the wall
    /// pair's Morris part, not its (∇v)ᵀ part.
    correction: &'a [Mat3],
}

impl<'a> WallTerm<'a> {
    pub(super) fn new(
        geo: &'a StepGeometry,
        samples: &'a BoundarySamples,
        spacing: f32,
        correction: &'a [Mat3],
    ) -> Self {
        let h = geo.kernel.support();
        Self {
            geo,
            samples,
            d_floor: 0.25 * spacing,
            eta2: 0.01 * h * h,
            correction,
        }
    }

    /// xᵢ − x_k and the coefficients (with and without the mirror factor and the Laplacian
    /// correction) of sample `b` (kernel gradient factor `g`) for particle `i` at `xi` of
    /// viscosity `nu`.
    #[inline(always)]
    pub(super) fn coefficients(
        &self,
        i: usize,
        b: usize,
        g: f32,
        xi: Vec3,
        nu: f32,
    ) -> (Vec3, f32, f32) {
        let s = self.samples;
        let d = self.geo.periodic.delta(xi, s.position[b]);
        let (mut c, plain) = wall_coefficients(
            d,
            g,
            nu,
            s.volume[b],
            (s.normal[b], s.depth[b]),
            self.d_floor,
            self.eta2,
        );
        if !self.correction.is_empty() {
            c *= pair_factor(self.correction[i], d);
        }
        (d, c, plain)
    }

    /// Acceleration of particle `i` at `xi` with velocity `vi`, velocity gradient `gi` and
    /// viscosity `nu` from sample `b`: −c_ik β(vᵢ − v_k) − c_ik (∇vᵢ)ᵀ·x_ik.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn acceleration(
        &self,
        i: usize,
        b: usize,
        g: f32,
        xi: Vec3,
        vi: Vec3,
        gi: Mat3,
        nu: f32,
    ) -> Vec3 {
        let (d, c, plain) = self.coefficients(i, b, g, xi, nu);
        -(vi - self.samples.velocity[b]) * c - transposed_times(gi, d) * plain
    }
}

/// The reaction of the viscous wall term on each sample (eq. 19 for friction from viscosity):
/// −mᵢ times the acceleration [`viscous_acceleration`] gives particle i through sample k,
/// with the same velocities (call it before v is replaced by v*).
pub fn viscous_wall_loads(
    loads: &mut BodyLoads,
    step: StepView<'_>,
    state: ViscousState<'_>,
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
) {
    let StepView { lists, geo, .. } = step;
    let ViscousState {
        position: x,
        velocity: v,
        viscosity: nu,
        gradient,
        correction,
        ..
    } = state;
    let wall = WallTerm::new(geo, samples, geo.spacing, correction);
    let mass = step.particle_mass();
    loads.add_pairs(lists, samples, |i, nb, sink| {
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            let a = wall.acceleration(i, b, g, x[i], v[i], gradient[i], nu[i]);
            sink.add(b, a * (-mass * grip.factor(i, b)));
        }
    });
}

/// The velocity change dt·aᵢ that the viscous wall term of [`viscous_acceleration`] gives
/// each particle through the samples of bodies with Coulomb friction (μ > 0), with the
/// velocities `v` the wall term used: the part of the wall's tangential impulse that the
/// friction pass bounds by μ times the normal one ([`crate::boundary::friction`]).
pub fn friction_wall_drag(
    step: StepView<'_>,
    state: ViscousState<'_>,
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
    out: &mut [Vec3],
) {
    let StepView { lists, geo, dt, .. } = step;
    let ViscousState {
        position: x,
        velocity: v,
        viscosity: nu,
        gradient,
        correction,
        ..
    } = state;
    let wall = WallTerm::new(geo, samples, geo.spacing, correction);
    lists.par_map(out, |i, nb| {
        let mut dv = Vec3::ZERO;
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            if samples.friction_of(b) > 0.0 {
                dv +=
                    grip.factor(i, b) * wall.acceleration(i, b, g, x[i], v[i], gradient[i], nu[i]);
            }
        }
        dv * dt
    });
}
