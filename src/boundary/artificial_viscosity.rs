//! Boundary friction from artificial viscosity, eq. 18 in its consistent form (Akinci et al.
//! 2012, eq. 11–12).

use bevy::math::Vec3;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::{FluidView, StepView};

/// Adds to `v` the velocity change of one step `dt` from the boundary friction
/// aᵢ = −Σ_k Ψ_k Π_ik ∇W_ik, Π_ik = −ν min(v_ik·x_ik, 0)/(|x_ik|² + εh²),
/// ν = 2δ h c_s/(ρᵢ + ρ0), ε = 0.01, Ψ_k = ρ0 V_k, with v_ik the velocity relative to the
/// sample (the solid's point velocity) and δ the sample's body coefficient. Acts only while
/// the particle approaches the sample (v_ik·x_ik < 0).
///
/// Departure from the text: eq. 18 multiplies a pressure term by Π and eq. 19 adds 1 to it,
/// which has no consistent units; this is the artificial-viscosity friction the paper builds
/// on (Akinci 2012), with Monaghan's ν = 2δhc_s/(ρᵢ + ρⱼ) and ρⱼ = ρ0 at the wall. The
/// reaction −mᵢaᵢ of each pair goes to `loads`.
pub fn boundary_artificial_viscosity(
    step: StepView<'_>,
    sound_speed: f32,
    fluid: FluidView<'_>,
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
    let h = geo.kernel.support();
    let eps_h2 = 0.01 * h * h;
    let mass = rest_density * geo.fluid_volume;
    let accel = |i: usize, b: usize, g: f32| -> Vec3 {
        let delta = samples.bodies[samples.body[b] as usize].artificial_viscosity;
        if delta <= 0.0 {
            return Vec3::ZERO;
        }
        let d = geo.periodic.delta(x[i], samples.position[b]);
        let vd = (v[i] - samples.velocity[b]).dot(d);
        if vd >= 0.0 {
            return Vec3::ZERO;
        }
        let nu = 2.0 * delta * h * sound_speed / (density[i] + rest_density);
        let pi = -nu * vd / (d.length_squared() + eps_h2);
        // −Ψ Π ∇W with ∇W = g·d.
        d * (-(rest_density * samples.volume[b]) * pi * g)
    };
    lists.par_map(v_out, |i, nb| {
        let mut a = Vec3::ZERO;
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            a += accel(i, b as usize, g);
        }
        v[i] + dt * a
    });
    loads.add_pairs(lists, samples, |i, nb, sink| {
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let a = accel(i, b as usize, g);
            if a != Vec3::ZERO {
                sink.add(b as usize, a * -mass);
            }
        }
    });
}
