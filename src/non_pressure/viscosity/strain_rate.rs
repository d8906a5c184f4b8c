use bevy::math::{Mat3, Mat3A, Vec3, Vec3A};
use rayon::prelude::*;

use crate::boundary::BoundarySamples;
use crate::density::StepView;
use crate::fluid::FluidMaterial;
use crate::neighbours::{Image, fill_lanes};

/// The step's fluid state as the viscous passes' hot loops read it: positions and velocities
/// as glam's [`Vec3A`] (one SSE or NEON register each) and 1/ρ per particle, so that a pair
/// costs no division for the neighbour's volume m/ρⱼ.
#[derive(Clone, Copy, Debug)]
pub struct FluidLanes<'a> {
    /// Positions (m).
    pub x: &'a [Vec3A],
    /// Velocities (m/s).
    pub v: &'a [Vec3A],
    /// 1/ρ (m³/kg).
    pub inv_density: &'a [f32],
}

impl FluidLanes<'_> {
    /// Fills `v_out` with `v` as [`Vec3A`] and `inv_out` with 1/ρ of `density`: the parts of
    /// [`FluidLanes`] besides the positions (the neighbour search's copy).
    pub fn fill(v: &[Vec3], density: &[f32], v_out: &mut Vec<Vec3A>, inv_out: &mut Vec<f32>) {
        fill_lanes(v, v_out);
        inv_out.resize(density.len(), 0.0);
        inv_out
            .par_iter_mut()
            .zip(density.par_iter())
            .for_each(|(o, &rho)| *o = 1.0 / rho);
    }
}

/// What sets each particle's viscosity besides its shear rate: its material and temperature.
#[derive(Clone, Copy, Debug)]
pub struct Rheology<'a> {
    /// Index into `materials`, per particle.
    pub material: &'a [u16],
    /// The materials.
    pub materials: &'a [FluidMaterial],
    /// Temperature per particle (K).
    pub temperature: &'a [f32],
}

use super::mirror_factor;

/// Shear rate, Cross viscosity and velocity gradient ∇v of every particle.
///
/// Eq. 10 with the sign that makes it a gradient: ∇vᵢ = Σⱼ (mⱼ/ρⱼ)(vⱼ − vᵢ) ⊗ ∇Wᵢⱼ +
/// Σ_k V_k β(v_k − vᵢ) ⊗ ∇W_ik, β the wall mirror factor of [`mirror_factor`] as in the
/// viscous term, so the wall shear rate is not underestimated (the text's vᵢ − vⱼ gives −∇v,
/// harmless for M but wrong as a gradient). Eq. 3 reads "trace(M)²"; the shear rate meant is M = √(½ tr(M·M)) with
/// M = ∇v + ∇vᵀ, which equals |u′| in simple shear. Then ν = ν(M) by eq. 4.
///
/// Departure from the text: the gradient is renormalised (Bonet & Lok 1999),
/// ∇vᵢ ← ∇vᵢ·Kᵢ⁻¹ with Kᵢ = Σ V (xⱼ − xᵢ) ⊗ ∇Wᵢⱼ over fluid and boundary neighbours, so a
/// linear velocity field gives its exact gradient however the particles are arranged. Without
/// it M depended on the arrangement: a Cross Poiseuille flow at 15 particles across ran 20 %
/// slow (too high a viscosity) while 10 and 20 across were within 2 %. Where Kᵢ is nearly
/// singular the plain sum is kept: a sparse neighbourhood (tr Kᵢ ≤ 0.75, a quarter of a full
/// one's 3) or a flat one (det Kᵢ ≤ ¼(tr Kᵢ/3)³, a sheet or a filament). A particle on a flat
/// free surface has Kᵢ ≈ ½I (det ⅛) and is renormalised; with an absolute det > 0.25 it was
/// not, its gradient of a rigid rotation was ΩKᵢ instead of Ω, and the stress's (∇v)ᵀ part
/// then braked a spinning blob (ω 0.5 → 0.06 rad/s in 1 s).
///
/// A material with a [`crate::ThermalModel`] has its ν scaled by f(Tᵢ) (not in the paper).
///
/// `gradient` receives ∇vᵢ (column j = ∂v/∂x_j, renormalised where Kᵢ allows): the viscous
/// term's (∇v)ᵀ part ([`super::viscous_acceleration`]) reads it.
///
/// `gradient_t` receives (∇vᵢ)ᵀ as [`Mat3A`], which [`super::viscous_acceleration`] reads per
/// pair.
#[allow(clippy::too_many_arguments)]
pub fn strain_rate(
    step: StepView<'_>,
    fluid: FluidLanes<'_>,
    rheology: Rheology<'_>,
    samples: &BoundarySamples,
    shear_rate: &mut [f32],
    viscosity: &mut [f32],
    gradient: &mut [Mat3],
    gradient_t: &mut [Mat3A],
) {
    let StepView {
        lists,
        geo,
        rest_density,
        ..
    } = step;
    let FluidLanes { x, v, inv_density } = fluid;
    let Rheology {
        material,
        materials,
        temperature,
    } = rheology;
    let spacing = geo.spacing;
    let (xb, vb, volb, normalb, depthb) = (
        &samples.position_a[..],
        &samples.velocity[..],
        &samples.volume[..],
        &samples.normal[..],
        &samples.depth[..],
    );
    let mass = rest_density * geo.fluid_volume;
    // Checked once, read per pair without a bounds check.
    let (xj, vj, inv_rho_j) = (
        lists.fluid_view(x),
        lists.fluid_view(v),
        lists.fluid_view(inv_density),
    );
    let (xk, vk, volk, normalk, depthk) = (
        lists.boundary_view(xb),
        lists.boundary_view(vb),
        lists.boundary_view(volb),
        lists.boundary_view(normalb),
        lists.boundary_view(depthb),
    );
    lists.par_map4((shear_rate, viscosity, gradient, gradient_t), |i, nb| {
        let (xi, vi) = (x[i], v[i]);
        let mut grad = Mat3A::ZERO;
        let mut k = Mat3A::ZERO;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let d = geo.periodic.delta_a(xi, xj.get(j));
            let gw = d * (g * mass * inv_rho_j.get(j));
            grad += outer(vj.get(j) - vi, gw);
            k -= outer(d, gw);
        }
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let d = geo.periodic.delta_a(xi, xk.get(b));
            let beta = mirror_factor(d.into(), normalk.get(b), depthk.get(b), 0.25 * spacing);
            let gw = d * (g * volk.get(b));
            grad += outer((Vec3A::from(vk.get(b)) - vi) * beta, gw);
            k -= outer(d, gw);
        }
        let trace = k.x_axis.x + k.y_axis.y + k.z_axis.z;
        if trace > 0.75 && k.determinant() > 0.25 * (trace / 3.0).powi(3) {
            grad *= k.inverse();
        }
        let m = grad + grad.transpose();
        let mm = m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared();
        let rate = (0.5 * mm).sqrt();
        let nu = materials[material[i] as usize].viscosity(rate, temperature[i]);
        (rate, nu, Mat3::from(grad), grad.transpose())
    });
}

/// a ⊗ b (column j = a·b_j).
#[inline(always)]
fn outer(a: Vec3A, b: Vec3A) -> Mat3A {
    Mat3A::from_cols(a * b.x, a * b.y, a * b.z)
}
