//! Cross-model viscosity: strain rate (eq. 10, 3), ν(M) (eq. 4) and the viscous
//! acceleration (eq. 2 and 11).
//!
//! | function | equation |
//! |---|---|
//! | [`strain_rate`] | ∇v (eq. 10), M = ∇v + ∇vᵀ, shear rate M = √(½ M:M) (eq. 3), ν (eq. 4) |
//! | [`strain_rate`] also | the velocity gradient ∇v per particle, for the (∇v)ᵀ part of the stress |
//! | [`viscous_acceleration`] | (1/ρ)∇·φ with φ = μ(∇v + ∇vᵀ), μ = ρν(M) (eq. 2, 11; Morris et al. 1997 pairwise form plus the transposed gradient), plus gravity, explicit step |
//! | [`implicit_viscosity`] | the same operator: its ∇·(μ∇v) part backward Euler (conjugate gradients with the pair coefficients kept for the solve), its (∇v)ᵀ part from the step's start, stabilised (stiff fluids) |
//! | [`laplacian_correction`] | the per-particle tensor that makes Morris's pairwise Laplacian exact for quadratic fields ([`crate::ViscousLaplacian::TensorCorrected`]) |
//! | [`CoarseCorrection`] | two-level preconditioner of stiff implicit solves (aggregates of z-ordered particles, dense coarse Cholesky) |

mod acceleration;
mod coarse;
mod implicit;
mod laplacian;
mod strain_rate;

pub use acceleration::{
    ViscousState, friction_wall_drag, viscous_acceleration, viscous_wall_loads,
};
pub use implicit::{ImplicitOutput, ImplicitScratch, ImplicitSolve, implicit_viscosity};
pub use laplacian::laplacian_correction;
pub use strain_rate::{FluidLanes, Rheology, strain_rate};

use crate::boundary::BoundarySamples;

/// How much of the no-slip viscous wall term acts between a particle and a sample: all of it,
/// except at samples of bodies with Coulomb friction (μ > 0), where it is the particle's grip
/// (1: held by static friction, the wall is no-slip for it; 0: sliding, the wall is a slip
/// wall and eq. 22 gives the tangential stress; see [`crate::boundary::friction`]).
#[derive(Clone, Copy)]
pub struct WallGrip<'a> {
    /// Per particle; empty: every particle grips (no friction body).
    pub grip: &'a [f32],
    /// The boundary samples, for the friction μ of each sample's body.
    pub samples: &'a BoundarySamples,
}

impl WallGrip<'_> {
    /// The factor of the wall term between particle `i` and sample `k`.
    #[inline(always)]
    pub fn factor(&self, i: usize, k: usize) -> f32 {
        if self.grip.is_empty() || self.samples.friction_of(k) <= 0.0 {
            1.0
        } else {
            self.grip[i]
        }
    }
}

use bevy::math::{Mat3, Vec3};

/// Weight σ of the stabilising term of the implicit viscosity solve: the solve's matrix carries
/// (1 + σ) times the fluid–fluid Morris operator and its right-hand side σ times that operator
/// applied to the step's start velocities ([`implicit_viscosity`]).
pub const LAG_STABILISATION: f32 = 0.5;

/// (∇v)ᵀ·d for a velocity gradient `g` (column j = ∂v/∂x_j): component i is column i · d.
#[inline(always)]
pub fn transposed_times(g: Mat3, d: Vec3) -> Vec3 {
    Vec3::new(g.x_axis.dot(d), g.y_axis.dot(d), g.z_axis.dot(d))
}

/// Morris et al. (1997) mirror factor β for a fluid particle and a lattice wall sample: the
/// wall velocity seen by the particle is extrapolated linearly through the wall surface, so
/// vᵢ − v_k,mirrored = β(vᵢ − v_k) with β = 1 + d_k/dᵢ; `d` = xᵢ − x_k, `depth` = d_k (0 for
/// surface samples, giving β = 1), dᵢ = d·n_k − d_k floored at `d_floor`, β ≤ 2 for the
/// stability of the explicit step.
#[inline(always)]
pub fn mirror_factor(d: Vec3, normal: Vec3, depth: f32, d_floor: f32) -> f32 {
    if depth > 0.0 {
        let di = (d.dot(normal) - depth).max(d_floor);
        (1.0 + depth / di).min(2.0)
    } else {
        1.0
    }
}

/// Viscous coupling coefficient cᵢⱼ ≥ 0 (1/s) of two fluid particles in Morris et al.'s
/// (1997) pairwise form of eq. 11: aᵢ = −Σⱼ cᵢⱼ(vᵢ − vⱼ) with
/// cᵢⱼ = m(μᵢ + μⱼ)/(ρᵢρⱼ)·|xᵢⱼ·∇Wᵢⱼ|/(|xᵢⱼ|² + η²), μ = ρν; symmetric in i and j.
/// `d` = xᵢ − xⱼ, `g` = W′(r)/r (≤ 0), `i` and `j` the pair's (ρ, ν), `eta2` = 0.01h².
#[inline(always)]
pub fn fluid_coefficient(
    d: Vec3,
    g: f32,
    (rho_i, nu_i): (f32, f32),
    (rho_j, nu_j): (f32, f32),
    mass: f32,
    eta2: f32,
) -> f32 {
    let r2 = d.length_squared();
    // One division per pair (this runs for every pair of every viscosity and heat pass).
    -(rho_i * nu_i + rho_j * nu_j) * mass * g * r2 / (rho_i * rho_j * (r2 + eta2))
}

/// Viscous coefficient c_ik ≥ 0 (1/s) of a fluid particle and a wall sample of volume V_k:
/// aᵢ = −c_ik(vᵢ − v_k) with c_ik = 2νᵢV_kβ|x·∇W|/(|x|² + η²), β from [`mirror_factor`] of
/// the sample's `surface` (normal, depth) with the floor `d_floor`.
#[inline(always)]
pub fn wall_coefficient(
    d: Vec3,
    g: f32,
    nu: f32,
    vol: f32,
    surface: (Vec3, f32),
    d_floor: f32,
    eta2: f32,
) -> f32 {
    wall_coefficients(d, g, nu, vol, surface, d_floor, eta2).0
}

/// [`wall_coefficient`] and the same without the mirror factor (β = 1), the coefficient of
/// the wall pair's (∇v)ᵀ part in [`viscous_acceleration`].
#[inline(always)]
pub fn wall_coefficients(
    d: Vec3,
    g: f32,
    nu: f32,
    vol: f32,
    (normal, depth): (Vec3, f32),
    d_floor: f32,
    eta2: f32,
) -> (f32, f32) {
    let beta = mirror_factor(d, normal, depth, d_floor);
    let r2 = d.length_squared();
    let plain = -2.0 * nu * vol * g * r2 / (r2 + eta2);
    (plain * beta, plain)
}
