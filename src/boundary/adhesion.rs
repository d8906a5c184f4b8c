//! Adhesion: the attraction of negative pressure kept at chosen solids (the paper's remark on
//! eq. 17: a negative pᵢ makes the boundary pressure force attractive).

use bevy::math::Vec3;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::{FluidView, StepView};

/// The DFSPH solves keep κ ≥ 0 (eq. 12: no negative pressure, no clumping at the free
/// surface), so the boundary pressure force of eq. 17 never attracts. At a body with adhesion
/// a ∈ (0, 1], an under-dense particle (ρᵢ < ρ0) gets the negative stiffness the density solve
/// would have applied, scaled by a, through that body's samples only:
/// κ⁻ᵢ = a·αᵢ(ρᵢ/ρ0 − 1)/dt², Δvᵢ = −dt·κ⁻ᵢ Σ_k V_k∇W_ik (towards the solid). The reaction
/// goes to `loads`. Writes the new velocities to `v_out`.
pub fn boundary_adhesion(
    step: StepView<'_>,
    fluid: FluidView<'_>,
    factor: &[f32],
    samples: &BoundarySamples,
    v_out: &mut [Vec3],
    loads: &mut BodyLoads,
) {
    let StepView {
        lists,
        geo,
        dt,
        rest_density,
    } = step;
    let FluidView { x, v, density } = fluid;
    let mass = rest_density * geo.fluid_volume;
    // −dt·κ⁻ᵢ·V_k∇W_ik for one pair (m/s), zero where nothing attracts.
    let kick = |i: usize, b: usize, g: f32| -> Vec3 {
        let a = samples.bodies[samples.body[b] as usize].adhesion;
        let deficit = density[i] / rest_density - 1.0;
        if a <= 0.0 || deficit >= 0.0 {
            return Vec3::ZERO;
        }
        let kappa = a * factor[i] * deficit / (dt * dt);
        let d = geo.periodic.delta(x[i], samples.position[b]);
        d * (-dt * kappa * samples.volume[b] * g)
    };
    lists.par_map(v_out, |i, nb| {
        let mut dv = Vec3::ZERO;
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            dv += kick(i, b as usize, g);
        }
        v[i] + dv
    });
    loads.add_pairs(lists, samples, |i, nb, sink| {
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let dv = kick(i, b as usize, g);
            if dv != Vec3::ZERO {
                sink.add(b as usize, dv * (-mass / dt));
            }
        }
    });
}
