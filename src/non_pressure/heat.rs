//! Heat conduction for fluids with a [`crate::ThermalModel`] (butter on a hot plate): an explicit
//! SPH Laplacian between fluid particles and from solids held at a fixed temperature, sub-cycled
//! inside the fluid step so that it never limits the step.
//!
//! Not in the paper (its melting butter, experiment 5, gives no heat model); the form is
//! Cleary & Monaghan (1999), "Conduction modelling using smoothed particle hydrodynamics",
//! eq. 7 in diffusivity form for a fluid of uniform ρc_p. Assumed: no heat exchange with the
//! air (the free surface is insulated), perfect contact with heated solids, insulated solids
//! without a temperature, no latent heat.

use crate::boundary::BoundarySamples;
use crate::density::{FluidView, StepView};
use crate::fluid::FluidMaterial;
use crate::non_pressure::viscosity::{fluid_coefficient, wall_coefficient};

/// η² = `ETA2_FACTOR`·h² keeps 1/(r² + η²) finite for close pairs (Cleary & Monaghan).
pub const ETA2_FACTOR: f32 = 0.01;

/// Explicit stability limit of the heat sub-steps: Δt_heat ≤ `HEAT_DT_FACTOR`·h²/a_max.
pub const HEAT_DT_FACTOR: f32 = 0.1;

/// Most heat sub-steps in one fluid step (then the sub-step is longer than the limit: a
/// warning-free cap that keeps a mis-set diffusivity from stalling the step).
pub const MAX_HEAT_SUBSTEPS: u32 = 64;

/// Number of heat sub-steps for a fluid step `dt` (s) at support `h` (m) and largest
/// diffusivity `a_max` (m²/s); at least 1.
pub fn heat_substeps(dt: f32, h: f32, a_max: f32) -> u32 {
    if a_max.is_nan() || a_max <= 0.0 {
        return 1;
    }
    let limit = HEAT_DT_FACTOR * h * h / a_max;
    ((dt / limit).ceil() as u32).clamp(1, MAX_HEAT_SUBSTEPS)
}

/// Per-particle diffusivity a (m²/s; 0 without a thermal model) into `out`.
pub fn diffusivities(material: &[u16], materials: &[FluidMaterial], out: &mut Vec<f32>) {
    out.clear();
    out.extend(
        material
            .iter()
            .map(|&m| materials[m as usize].thermal.map_or(0.0, |t| t.diffusivity)),
    );
}

/// One explicit step of length `dt` (s) of ∂T/∂t = ∇·(a∇T) (Cleary & Monaghan 1999, eq. 7):
///
/// dTᵢ/dt = Σⱼ (mρ0/(ρᵢρⱼ))·2aᵢⱼ(Tᵢ − Tⱼ)·gᵢⱼrᵢⱼ²/(rᵢⱼ² + η²)
///        + Σ_k (V_kρ0/ρᵢ)·2aᵢ(Tᵢ − T_k)·g_ik r_ik²/(r_ik² + η²)
///
/// with g = W′(r)/r (< 0), so xᵢⱼ·∇ᵢWᵢⱼ = g r², a = k/(ρ0c_p), aᵢⱼ = 2aᵢaⱼ/(aᵢ + aⱼ) (the
/// harmonic mean: continuous flux between fluids of different diffusivity; 0 if either is 0),
/// and the second sum over boundary samples whose body has a temperature
/// (`sample_temperature[k]` finite; NaN: insulated), T_k extrapolated through the wall as
/// the viscous term does with the wall velocity (Morris et al. 1997:
/// Tᵢ − T_k → β(Tᵢ − T_k), β = [`crate::non_pressure::viscosity::mirror_factor`]), so the wall's temperature holds at its
/// surface (without it the layer beside a hot plate lagged by 10 % of the difference). The fluid pair weight is symmetric, so
/// the fluid's heat Σ mT changes only through heated solids. Reads `t`, writes `t_new` (K).
///
/// These are the viscous coefficients of Morris et al. (1997) with the conductivity over the
/// heat capacity, ρ0a, in place of μ = ρν: [`fluid_coefficient`] with νᵢ = ρ0aᵢⱼ/ρᵢ,
/// νⱼ = ρ0aᵢⱼ/ρⱼ, and [`wall_coefficient`] with ν = aᵢ times ρ0/ρᵢ.
pub fn conduct_heat(
    step: StepView<'_>,
    fluid: FluidView<'_>,
    diffusivity: &[f32],
    t: &[f32],
    samples: &BoundarySamples,
    sample_temperature: &[f32],
    t_new: &mut [f32],
) {
    let StepView {
        lists,
        geo,
        dt,
        rest_density,
    } = step;
    let FluidView { x, density, .. } = fluid;
    let spacing = geo.spacing;
    let (xb, volb, normalb, depthb) = (
        &samples.position[..],
        &samples.volume[..],
        &samples.normal[..],
        &samples.depth[..],
    );
    let h = geo.kernel.support();
    let eta2 = ETA2_FACTOR * h * h;
    let mass = rest_density * geo.fluid_volume;
    let (xv, rho, a, tv) = (
        lists.fluid_view(x),
        lists.fluid_view(density),
        lists.fluid_view(diffusivity),
        lists.fluid_view(t),
    );
    lists.par_map(t_new, |i, nb| {
        let (xi, ai, ti) = (x[i], diffusivity[i], t[i]);
        if ai == 0.0 {
            return ti;
        }
        let mut rate = 0.0f32;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let aj = a.get(j);
            if aj == 0.0 {
                continue;
            }
            let (d, rho_i, rho_j) = (geo.periodic.delta(xi, xv.get(j)), density[i], rho.get(j));
            let k = rest_density * 2.0 * ai * aj / (ai + aj);
            let c = fluid_coefficient(d, g, (rho_i, k / rho_i), (rho_j, k / rho_j), mass, eta2);
            rate -= c * (ti - tv.get(j));
        }
        if !nb.boundary.is_empty() {
            let to_volume = rest_density / density[i];
            let (xbv, vbv, tb) = (
                lists.boundary_view(xb),
                lists.boundary_view(volb),
                lists.boundary_view(sample_temperature),
            );
            let (nbv, dbv) = (lists.boundary_view(normalb), lists.boundary_view(depthb));
            for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                let tk = tb.get(b);
                if tk.is_nan() {
                    continue;
                }
                let d = geo.periodic.delta(xi, xbv.get(b));
                let (n, depth) = (nbv.get(b), dbv.get(b));
                let c = wall_coefficient(d, g, ai, vbv.get(b), (n, depth), 0.25 * spacing, eta2);
                rate -= to_volume * c * (ti - tk);
            }
        }
        ti + dt * rate
    });
}
