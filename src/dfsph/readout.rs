//! What the solves leave behind: the pressure of each particle and the solves' push on the
//! boundary samples (the reaction the bodies receive).

use bevy::math::Vec3;
use rayon::prelude::*;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::StepView;

/// Eq. 17's reaction (eq. 19) of both solves: they changed vᵢ by
/// −dt Σ_k ((κᵢ + κᵛᵢ)V_k + (κ_k + κᵛ_k)V)∇W_ik through the samples (with this step's
/// positions `x`), so sample k carries mᵢ((κᵢ + κᵛᵢ)V_k + (κ_k + κᵛ_k)V)∇W_ik, added to
/// `loads`. `kappa` is (κ, κᵛ) per particle, `wall_kappa` κ_k + κᵛ_k per sample (empty, or
/// zero for samples that are no constraint) (m²/s²).
pub fn pressure_reaction(
    step: StepView<'_>,
    x: &[Vec3],
    kappa: (&[f32], &[f32]),
    wall_kappa: &[f32],
    boundary: &BoundarySamples,
    loads: &mut BodyLoads,
) {
    let (kappa, kappa_v) = kappa;
    let mass = step.particle_mass();
    let (geo, vol) = (step.geo, step.geo.fluid_volume);
    // Without wall constraints the sum as it always was (the same rounding, so results stay
    // bit-identical); with them every pair may carry a sample's κ_k.
    if wall_kappa.len() != boundary.len() {
        loads.add_pairs(step.lists, boundary, |i, nb, sink| {
            let k = mass * (kappa[i] + kappa_v[i]);
            if k != 0.0 {
                for (&s, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                    let s = s as usize;
                    let d = geo.periodic.delta(x[i], boundary.position[s]);
                    sink.add(s, d * (k * boundary.volume[s] * g));
                }
            }
        });
        return;
    }
    loads.add_pairs(step.lists, boundary, |i, nb, sink| {
        let k = kappa[i] + kappa_v[i];
        for (&s, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let s = s as usize;
            let d = geo.periodic.delta(x[i], boundary.position[s]);
            let pair = k * boundary.volume[s] + wall_kappa[s] * vol;
            if pair != 0.0 {
                sink.add(s, d * (mass * pair * g));
            }
        }
    });
}

/// Pressures pᵢ = c(κᵢ + κᵛᵢ)ρᵢ²/ρ0 (Pa) into `out`: both solvers apply
/// Δv = −dt Σ V(κᵢ + κⱼ)∇W in one step, so the pressure is their sum. `c` is the gradient
/// moment of the particle arrangement ([`crate::density::StepGeometry::pressure_moment`]:
/// with Wendland C2 the kernel's [`crate::kernel::Kernel::lattice_gradient_moment`]). On the
/// rest lattice that force is c times the gradient of κ, so the κ that holds a resting liquid
/// is ρ0·g·depth/(cρ), and the pressure it stands for is c times κρ². (The solves are
/// incompressible: scaling the gradient by 1/c would change κ by c and nothing else, so the
/// moment is accounted for in the readout.)
pub fn pressures(
    (kappa, kappa_v): (&[f32], &[f32]),
    density: &[f32],
    rest_density: f32,
    c: f32,
    out: &mut [f32],
) {
    let scale = c / rest_density;
    out.par_iter_mut()
        .zip(kappa.par_iter().zip(kappa_v.par_iter()))
        .zip(density.par_iter())
        .for_each(|((pr, (k, kv)), rho)| *pr = (k + kv) * rho * rho * scale);
}
