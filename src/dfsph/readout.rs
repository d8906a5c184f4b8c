//! What the solves leave behind: the pressure of each particle and the solves' push on the
//! boundary samples (the reaction the bodies receive).

use bevy::math::{DMat3, DVec3, Vec3, Vec3A, Vec3Swizzles};
use rayon::prelude::*;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::{StepGeometry, StepView};
use crate::neighbours::{Image, NeighbourLists};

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

/// Passes of [`smooth_pressures`] that [`crate::SphSystems::Pressure`] runs on the readout.
pub const PRESSURE_SMOOTHING_PASSES: u32 = 2;

/// One pass of a first-order moving-least-squares fit over each particle's fluid
/// neighbourhood (itself included, weights W): `values` holds pᵢ in and out, `scratch` a
/// buffer of the same length. pᵢ becomes the value at xᵢ of the plane fitted to the
/// neighbours' values, which keeps every linear field exactly (at free surfaces and walls
/// too, where a plain Shepard average would read a hydrostatic pressure high at the surface
/// and low at the floor); a neighbourhood too flat for a plane (a sheet, a lone particle)
/// takes the Shepard average, a particle without neighbours keeps its value.
///
/// Why the reported pressure is smoothed: with the symmetric pair force (κᵢ + κⱼ)∇Wᵢⱼ a κ
/// alternating from one lattice layer to the next exerts no force (every pair across a layer
/// sums to the mean), and the resting solution carries such a layer-to-layer alternation,
/// set by the floor's one-sided balance (`docs/quiet_rest.md`, twelfth session: ±30–56 Pa at
/// Δ = 0.1 m, ±65 Pa at Δ = 0.04 m in water 1 m deep). One pass scales it by 0.51 on the
/// lattice (Wendland C2, h = 2Δ; the cubic spline 0.40), two by 0.26.
pub fn smooth_pressures(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    x: &[Vec3A],
    values: &mut Vec<f32>,
    scratch: &mut Vec<f32>,
) {
    scratch.resize(values.len(), 0.0);
    let w0 = geo.kernel.w_inside(0.0);
    let inv_h = 1.0 / geo.kernel.support();
    {
        let (xj, pj) = (lists.fluid_view(x), lists.fluid_view(values));
        let p = &**values;
        lists.par_map(scratch, |i, nb| {
            if nb.fluid.is_empty() {
                return p[i];
            }
            // Sums in f32 over offsets in units of h (|d| < 1), the fit's algebra in f64.
            let (mut s0, mut s1, mut sp) = (w0, Vec3A::ZERO, w0 * p[i]);
            let (mut diag, mut off, mut sxp) = (Vec3A::ZERO, Vec3A::ZERO, Vec3A::ZERO);
            for (&j, &w) in nb.fluid.iter().zip(nb.fluid_w) {
                let d = geo.periodic.delta_a(xj.get(j), x[i]) * inv_h;
                let pv = pj.get(j);
                let wd = d * w;
                s0 += w;
                s1 += wd;
                sp += w * pv;
                diag += wd * d;
                off += wd * d.yzx();
                sxp += wd * pv;
            }
            let (s0, s1, sp) = (s0 as f64, s1.as_dvec3(), sp as f64);
            let (diag, off, sxp) = (diag.as_dvec3(), off.as_dvec3(), sxp.as_dvec3());
            let m = DMat3::from_cols(
                DVec3::new(diag.x, off.x, off.z),
                DVec3::new(off.x, diag.y, off.y),
                DVec3::new(off.z, off.y, diag.z),
            );
            let shepard = sp / s0;
            // The plane's slope from the Schur complement, then its value at xᵢ.
            let c = m - DMat3::from_cols(s1 * s1.x, s1 * s1.y, s1 * s1.z) / s0;
            let scale = (c.x_axis.x + c.y_axis.y + c.z_axis.z) / 3.0;
            let det = c.determinant();
            if det.is_nan() || det <= 1.0e-3 * scale * scale * scale {
                return shepard as f32;
            }
            let b = c.inverse() * (sxp - s1 * shepard);
            (shepard - s1.dot(b) / s0) as f32
        });
    }
    std::mem::swap(values, scratch);
}
