//! DFSPH pressure solvers (paper §4.3, eq. 23–33; Bender & Koschier 2017).
//!
//! Both solvers iterate a Jacobi update of a per-particle stiffness κ on the velocities:
//! Δvᵢ = −dt [Σⱼ V(κᵢ + κⱼ)∇Wᵢⱼ + Σ_k V_k κᵢ∇W_ik] (eq. 26–29 in volume form; the boundary
//! mirrors κᵢ, Akinci et al. 2012). The pressure is pᵢ = κᵢρᵢ²/ρ0. Only compression is
//! corrected (κ ≥ 0): a free surface keeps zero pressure (eq. 12) and no negative pressure
//! pulls surface particles into clumps.
//!
//! | solver | target | error |
//! |---|---|---|
//! | [`solve_density`] | ρ*/ρ0 = 1 (eq. 28, 31–33) | mean of max(ρ*/ρ0 − 1, 0) |
//! | [`solve_divergence`] | Dρ/Dt = 0 | mean of max(Dρ/Dt/ρ0, 0)·dt |
//!
//! How each starts ([`Start`]) decides how many sweeps over the neighbour lists a step takes
//! (one iteration = an update sweep and an error sweep). The plugin starts the divergence
//! solve cold, with its start errors computed by the density pass
//! ([`crate::density::StartRates`]), and the density solve warm, from an estimate of its
//! start errors (the divergence solve's last rates plus gravity) instead of a sweep.
//!
//! With [`crate::SphConfig::wall_constraints`] the samples of static lattice walls are
//! constraints of both solves too, each with its own κ_k, and the wall term of a pair becomes
//! (V_kκᵢ + Vκ_k)∇W_ik ([`walls`]).

mod readout;
mod solvers;
pub mod state;
pub(crate) mod systems;
pub mod walls;

pub use readout::{PRESSURE_SMOOTHING_PASSES, pressure_reaction, pressures, smooth_pressures};

pub use solvers::{
    SettleBuffers, SolveVelocities, SolverBuffers, SolverInput, Start, carried_pressure_step,
    settle_force_balance, solve_density, solve_divergence,
};
