//! Cross-model viscosity: strain rate (eq. 10, 3), ν(M) (eq. 4) and the viscous
//! acceleration (eq. 2 and 11).
//!
//! | function | equation |
//! |---|---|
//! | [`strain_rate`] | ∇v (eq. 10), M = ∇v + ∇vᵀ, shear rate M = √(½ M:M) (eq. 3), ν (eq. 4) |
//! | [`viscous_acceleration`] | (1/ρ)∇·φ with φ = ρν(M)M (eq. 2, 11), plus gravity |

mod acceleration;
mod strain_rate;

pub use acceleration::viscous_acceleration;
pub use strain_rate::strain_rate;
