use bevy::math::Vec3;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::StepGeometry;
use crate::neighbours::NeighbourLists;

use super::{WallGrip, fluid_coefficient, wall_coefficient, wall_coefficients};

/// Predicted velocity v* = v + dt·(g + (1/ρ)∇·φ) (eq. 25), written to `v_star`.
///
/// The viscous term is eq. 11 in the pairwise form of Morris et al. (1997) for variable
/// viscosity, (1/ρ)∇·φᵢ ≈ Σⱼ mⱼ(μᵢ + μⱼ)/(ρᵢρⱼ) (xᵢⱼ·∇Wᵢⱼ)/(|xᵢⱼ|² + 0.01h²) vᵢⱼ with
/// μ = ρν (symmetric in i and j, so fluid–fluid viscosity conserves momentum exactly), νᵢ from
/// eq. 4 (φ = ρνM, eq. 2, and ∇·v = 0). Departure from the text's double sum of φ/ρ²: the
/// double sum has a 2h stencil that decouples odd-even modes and needs stresses at boundary
/// samples; the pairwise form has neither problem and reproduces ν∇²v to 1 % on a lattice with
/// h = 2Δ (Monaghan's form (vᵢⱼ·xᵢⱼ)∇W, tried first, gives only 70 % of it there).
///
/// Boundary samples are no-slip walls moving with the solid: vᵢ_k = β(vᵢ − v_k) with the
/// mirror factor β of [`super::mirror_factor`].
///
/// Departure (rigid rotation): Morris's form is not invariant under a rigid rotation of the
/// fluid, since its pair force is along vᵢⱼ, not xᵢⱼ; where a neighbourhood is one-sided (a
/// free surface) it brakes a rigid spin (a 0.25 m blob of ν = 1 m²/s spinning freely stopped
/// within 1 s). The fluid-fluid pairs therefore see vᵢⱼ − ω×xᵢⱼ, with `rotation` ω the fluid's
/// rigid rotation ([`super::rigid_rotation`]): that adds ω × Σⱼ cᵢⱼxᵢⱼ, and with the wall
/// samples completing the sum (β = 1) the term vanishes wherever the neighbourhood is full, so
/// channel flows and wall drag are unchanged while a rigid spin is an exact steady state.
#[allow(clippy::too_many_arguments)]
pub fn viscous_acceleration(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    rest_density: f32,
    spacing: f32,
    dt: f32,
    gravity: Vec3,
    x: &[Vec3],
    v: &[Vec3],
    density: &[f32],
    nu: &[f32],
    xb: &[Vec3],
    vb: &[Vec3],
    volb: &[f32],
    normalb: &[Vec3],
    depthb: &[f32],
    rotation: Vec3,
    grip: WallGrip<'_>,
    v_star: &mut [Vec3],
) {
    let h = geo.kernel.support();
    let eta2 = 0.01 * h * h;
    let mass = rest_density * geo.fluid_volume;
    let d_floor = 0.25 * spacing;
    lists.par_map(v_star, |i, nb| {
        let (xi, vi, nui, rho_i) = (x[i], v[i], nu[i], density[i]);
        let mut acc = Vec3::ZERO;
        // First moment S = Σ c x of the pair coefficients, walls completing it.
        let mut moment = Vec3::ZERO;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let j = j as usize;
            let d = geo.periodic.delta(xi, x[j]);
            let c = fluid_coefficient(d, g, rho_i, nui, density[j], nu[j], mass, eta2);
            acc -= (vi - v[j]) * c;
            moment += d * c;
        }
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            let d = geo.periodic.delta(xi, xb[b]);
            let (c, plain) =
                wall_coefficients(d, g, nui, volb[b], normalb[b], depthb[b], d_floor, eta2);
            acc -= (vi - vb[b]) * (c * grip.factor(i, b));
            moment += d * plain;
        }
        vi + dt * (gravity + acc + rotation.cross(moment))
    });
}

/// Acceleration of a fluid particle from one wall sample: −c_ik vᵢ_k with the wall
/// coefficient of [`wall_coefficient`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wall_term(
    d: Vec3,
    g: f32,
    v_rel: Vec3,
    nu: f32,
    vol: f32,
    normal: Vec3,
    depth: f32,
    d_floor: f32,
    eta2: f32,
) -> Vec3 {
    -v_rel * wall_coefficient(d, g, nu, vol, normal, depth, d_floor, eta2)
}

/// [`wall_term`] between a particle at `xi` with velocity `vi` and viscosity `nu` and
/// boundary sample `b` (kernel gradient factor `g`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sample_wall_term(
    geo: &StepGeometry,
    samples: &BoundarySamples,
    b: usize,
    g: f32,
    xi: Vec3,
    vi: Vec3,
    nu: f32,
    d_floor: f32,
    eta2: f32,
) -> Vec3 {
    wall_term(
        geo.periodic.delta(xi, samples.position[b]),
        g,
        vi - samples.velocity[b],
        nu,
        samples.volume[b],
        samples.normal[b],
        samples.depth[b],
        d_floor,
        eta2,
    )
}

/// The reaction of the viscous wall term on each sample (eq. 19 for friction from viscosity):
/// −mᵢ times the acceleration [`viscous_acceleration`] gives particle i through sample k,
/// with the same velocities (call it before v is replaced by v*).
#[allow(clippy::too_many_arguments)]
pub fn viscous_wall_loads(
    loads: &mut BodyLoads,
    lists: &NeighbourLists,
    geo: &StepGeometry,
    rest_density: f32,
    spacing: f32,
    x: &[Vec3],
    v: &[Vec3],
    nu: &[f32],
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
) {
    let h = geo.kernel.support();
    let eta2 = 0.01 * h * h;
    let mass = rest_density * geo.fluid_volume;
    let d_floor = 0.25 * spacing;
    loads.add_pairs(lists, samples, |i, nb, sink| {
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            let a = sample_wall_term(geo, samples, b, g, x[i], v[i], nu[i], d_floor, eta2);
            sink.add(b, a * (-mass * grip.factor(i, b)));
        }
    });
}

/// The velocity change dt·aᵢ that the viscous wall term of [`viscous_acceleration`] gives
/// each particle through the samples of bodies with Coulomb friction (μ > 0), with the
/// velocities `v` the wall term used: the part of the wall's tangential impulse that the
/// friction pass bounds by μ times the normal one ([`crate::boundary::friction`]).
#[allow(clippy::too_many_arguments)]
pub fn friction_wall_drag(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    spacing: f32,
    dt: f32,
    x: &[Vec3],
    v: &[Vec3],
    nu: &[f32],
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
    out: &mut [Vec3],
) {
    let h = geo.kernel.support();
    let eta2 = 0.01 * h * h;
    let d_floor = 0.25 * spacing;
    lists.par_map(out, |i, nb| {
        let mut dv = Vec3::ZERO;
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            if samples.friction_of(b) > 0.0 {
                dv += grip.factor(i, b)
                    * sample_wall_term(geo, samples, b, g, x[i], v[i], nu[i], d_floor, eta2);
            }
        }
        dv * dt
    });
}
