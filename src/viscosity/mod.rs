//! Cross-model viscosity: strain rate (eq. 10, 3), ν(M) (eq. 4) and the viscous
//! acceleration (eq. 2 and 11).
//!
//! | function | equation |
//! |---|---|
//! | [`strain_rate`] | ∇v (eq. 10), M = ∇v + ∇vᵀ, shear rate M = √(½ M:M) (eq. 3), ν (eq. 4) |
//! | [`viscous_acceleration`] | (1/ρ)∇·φ with φ = ρν(M)M (eq. 2, 11; Morris et al. 1997 pairwise form), plus gravity |

mod acceleration;
mod strain_rate;

pub use acceleration::{viscous_acceleration, viscous_wall_loads};
pub use strain_rate::strain_rate;

use bevy::math::Vec3;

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
