//! Coulomb friction boundary condition, eq. 22, as a bound on the wall's tangential impulse.

use bevy::math::Vec3;

use crate::boundary::BoundarySamples;
use crate::coupling::BodyLoads;
use crate::density::StepView;

/// What a particle sees of the Coulomb-friction walls (samples of bodies with μ > 0) in its
/// support: the kernel-weighted wall normal (unit, into the fluid), wall velocity (m/s) and
/// μ, and the wall's normal velocity change on it in the step (m/s; negative: no contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// Wall normal (unit, into the fluid).
    pub normal: Vec3,
    /// Wall velocity (m/s).
    pub velocity: Vec3,
    /// Friction coefficient μ.
    pub mu: f32,
    /// Normal velocity change the wall gave the particle in the step (m/s), ≥ 0; −1 when no
    /// friction sample is in its support.
    pub push: f32,
}

impl Default for WallContact {
    fn default() -> Self {
        Self {
            normal: Vec3::ZERO,
            velocity: Vec3::ZERO,
            mu: 0.0,
            push: -1.0,
        }
    }
}

/// Eq. 22 with a given bound: the normal part of `u` (velocity relative to the wall, `n` the
/// unit wall normal into the fluid) is kept; the tangential part uₜ changes by at most `bound`
/// (m/s) against its direction: it stops (static friction, zero relative slip) when
/// |uₜ| ≤ bound, else it is scaled by 1 − bound/|uₜ| (kinetic friction).
#[inline]
pub fn coulomb_friction(u: Vec3, n: Vec3, bound: f32) -> Vec3 {
    let un = u.dot(n);
    let ut = u - un * n;
    let t = ut.length();
    if t <= 1e-12 || bound.is_nan() || bound <= 0.0 {
        return u;
    }
    if t <= bound {
        un * n
    } else {
        un * n + ut * (1.0 - bound / t)
    }
}

/// The Coulomb law on a fluid particle at a wall with friction coefficient `mu`, as Bridson
/// et al. 2002 (the paper's ref. 26) apply it: the wall's tangential velocity change in a step
/// is at most μ times its normal one, Δvₙ = `dv_n` (what the wall pushed the particle away
/// with in the step, ≥ 0) plus any approach −u·n still to be stopped. `u` is the velocity relative to the wall after
/// the pressure solve. Returns the new relative velocity and the next step's grip.
///
/// The state is each particle's grip s ∈ [0, 1], the share of the no-slip viscous wall term
/// it feels (inside the viscosity solve, so a held layer holds the fluid above it without a
/// splitting lag); `drag` is the tangential change that term gave it this step, and the grip
/// of the next step is returned:
/// - |dragₜ| ≤ μΔvₙ: static friction; the rest of the bound, μΔvₙ − |dragₜ|, stops any slip
///   left ([`coulomb_friction`]); the grip grows back towards 1 (s·μΔvₙ/|dragₜ|);
/// - |dragₜ| > μΔvₙ: the wall cannot hold the fluid; it slips, and the grip becomes
///   s·μΔvₙ/|dragₜ|, so that the next step's drag comes near μΔvₙ. A particle already
///   sliding (s < 1) gets the excess of this step's drag back, so the wall's tangential change
///   is exactly μΔvₙ (kinetic friction). At the step a held particle lets go (s = 1) the
///   excess stands: it is the no-slip hold on all the fluid above, which an implicit solve
///   spread over it, and giving it back to the wall layer alone made that layer run ahead of
///   the fluid (a sheet with μ > tan θ never came to rest).
///
/// Departure from the text, which bounds the change by μ|u·n|, the approach speed left after
/// the pressure projection: the pressure removes that approach first, so fluid that the
/// pressure holds against a wall felt almost no friction, and the bound depended on the solver
/// tolerance and the step rather than on μ.
#[inline]
pub fn wall_friction(u: Vec3, n: Vec3, mu: f32, dv_n: f32, drag: Vec3, grip: f32) -> (Vec3, f32) {
    let bound = mu * (dv_n.max(0.0) + (-u.dot(n)).max(0.0));
    if !bound.is_finite() {
        return (u, grip);
    }
    let drag_t = drag - drag.dot(n) * n;
    let d = drag_t.length();
    if d <= bound {
        // Static: the rest of the bound stops what slip is left; the grip recovers.
        let grip = if d > 0.0 {
            (grip * bound / d).min(1.0)
        } else {
            1.0
        };
        (coulomb_friction(u, n, bound - d), grip)
    } else {
        // The no-slip drag exceeds μΔvₙ: the wall lets the fluid slip, and its grip shrinks
        // so that the next step's drag meets the bound.
        // Sliding already (grip < 1): the excess of the lagged drag is given back, so the
        // wall's tangential change is μΔvₙ. Not at the step a held particle lets go, when the
        // full no-slip drag of the fluid above would be returned to it alone.
        let u = if grip < 1.0 {
            u + drag_t * (bound / d - 1.0)
        } else {
            u
        };
        (u, grip * bound / d)
    }
}

/// What pushed each particle against the walls in the step: the stiffnesses of both solves
/// (κᵢ, κᵛᵢ and the samples' κ_k, κᵛ_k; their push through a sample k is
/// −dt((κᵢ + κᵛᵢ)V_k + (κ_k + κᵛ_k)V)∇W_ik, eq. 17) and the viscous wall drag of the viscosity
/// pass (m/s).
pub struct WallPush<'a> {
    /// κᵢ of the density solve (m²/s²).
    pub kappa: &'a [f32],
    /// κᵛᵢ of the divergence solve (m²/s²).
    pub kappa_v: &'a [f32],
    /// The viscous wall drag's velocity change (m/s).
    pub drag: &'a [Vec3],
    /// κ_k + κᵛ_k of each wall sample that is a density constraint (0 for the others; empty:
    /// none), see [`crate::dfsph::walls`] (m²/s²).
    pub wall_kappa: &'a [f32],
}

/// Each particle's [`WallContact`] with the friction walls (samples with μ > 0) in its support,
/// into `out` (resized; no allocation once it has the capacity): kernel-weighted normal, wall
/// velocity and μ, and the wall's normal velocity change in the step, the pressure push of
/// both solves plus the normal part of the viscous wall drag (which carries much of the load
/// under a held, very viscous sheet: counting the pressure alone gave half the normal load
/// and a sheet that crept at 30 mm/s with μ > tan θ).
pub fn wall_contacts(
    step: StepView<'_>,
    x: &[Vec3],
    push: &WallPush<'_>,
    boundary: &BoundarySamples,
    out: &mut Vec<WallContact>,
) {
    let (geo, dt) = (step.geo, step.dt);
    out.resize(x.len(), WallContact::default());
    step.lists.par_map(out, |i, nb| {
        let (mut n, mut vw, mut mu, mut wsum) = (Vec3::ZERO, Vec3::ZERO, 0.0f32, 0.0f32);
        let (mut through, mut through_walls) = (Vec3::ZERO, Vec3::ZERO);
        for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
            let b = b as usize;
            let m = boundary.friction_of(b);
            if m > 0.0 {
                n += boundary.normal[b] * w;
                vw += boundary.velocity[b] * w;
                mu += m * w;
                wsum += w;
                let d = geo.periodic.delta(x[i], boundary.position[b]);
                through += d * (boundary.volume[b] * g);
                if let Some(&kb) = push.wall_kappa.get(b) {
                    through_walls += d * (kb * g);
                }
            }
        }
        if wsum <= 0.0 || n.length_squared() < 1e-12 {
            return WallContact::default();
        }
        let n = n.normalize();
        let normal_change = (through * (-dt * (push.kappa[i] + push.kappa_v[i]))).dot(n)
            + (through_walls * (-dt * geo.fluid_volume)).dot(n)
            + push.drag[i].dot(n).max(0.0);
        WallContact {
            normal: n,
            velocity: vw / wsum,
            mu: mu / wsum,
            push: normal_change.max(0.0),
        }
    });
}

/// The velocities and grips the friction pass starts from.
pub struct FrictionState<'a> {
    /// Velocities after the pressure solve (m/s).
    pub v: &'a [Vec3],
    /// The viscous wall drag's velocity change (m/s).
    pub drag: &'a [Vec3],
    /// Each particle's grip s ∈ [0, 1] (the share of the no-slip wall term it felt).
    pub grip: &'a [f32],
}

/// Eq. 22 on every particle in contact ([`wall_friction`]), into `v_out` and `grip_out`
/// (resized): the bound is μ times the wall's normal velocity change kernel-averaged over the
/// contact layer, so that it follows the wall's normal stress rather than particle-to-particle
/// noise in the pressure (seen as a quarter of a wall layer below 30 % of the mean pressure).
pub fn bounded_friction(
    step: StepView<'_>,
    contact: &[WallContact],
    state: FrictionState<'_>,
    v_out: &mut Vec<Vec3>,
    grip_out: &mut Vec<f32>,
) {
    let FrictionState { v, drag, grip } = state;
    let w0 = step.geo.kernel.w_zero();
    v_out.resize(v.len(), Vec3::ZERO);
    grip_out.resize(v.len(), 1.0);
    step.lists.par_map2(v_out, grip_out, |i, nb| {
        let c = contact[i];
        if c.push < 0.0 {
            return (v[i], 1.0);
        }
        let (mut push, mut weight) = (c.push * w0, w0);
        for (&j, &w) in nb.fluid.iter().zip(nb.fluid_w) {
            let pj = contact[j as usize].push;
            if pj >= 0.0 {
                push += pj * w;
                weight += w;
            }
        }
        let (u, grip) = wall_friction(
            v[i] - c.velocity,
            c.normal,
            c.mu,
            push / weight,
            drag[i],
            grip[i],
        );
        (c.velocity + u, grip)
    });
}

/// Reaction of the friction impulse mᵢ(v_new − v_old) on the friction samples (μ > 0), shared
/// by the same kernel weights that averaged their normals, into `loads` (eq. 19's friction
/// part). No-op when no body reports its load.
pub fn friction_reaction(
    step: StepView<'_>,
    boundary: &BoundarySamples,
    v_old: &[Vec3],
    v_new: &[Vec3],
    loads: &mut BodyLoads,
) {
    if !loads.active {
        return;
    }
    let mass = step.particle_mass() / step.dt;
    let b = boundary;
    loads.add_pairs(step.lists, b, |i, nb, sink| {
        let dv = v_new[i] - v_old[i];
        if dv == Vec3::ZERO {
            return;
        }
        // The kernel weights W_ik stored in the lists, of friction samples only.
        let weight = |s: usize, w: f32| {
            if b.friction_of(s) > 0.0 { w } else { 0.0 }
        };
        let pairs = || nb.boundary.iter().zip(nb.boundary_w);
        let wsum: f32 = pairs().map(|(&s, &w)| weight(s as usize, w)).sum();
        if wsum > 0.0 {
            for (&s, &w) in pairs() {
                let s = s as usize;
                sink.add(s, dv * (-mass * weight(s, w) / wsum));
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangential_change_is_bounded_by_mu_times_the_normal_one() {
        let n = Vec3::Y;
        let slide = |u: Vec3, mu: f32, dv_n: f32| wall_friction(u, n, mu, dv_n, Vec3::ZERO, 1.0);
        // A push of 1 m/s, μ = 1: a slip of 0.5 m/s stops (static friction).
        assert_eq!(slide(Vec3::new(0.5, 0.0, 0.0), 1.0, 1.0), (Vec3::ZERO, 1.0));
        // A slip of 4 m/s loses μΔvₙ = 1 m/s.
        let (u, _) = slide(Vec3::new(4.0, 0.2, 0.0), 1.0, 1.0);
        assert!((u.x - 3.0).abs() < 1e-6 && (u.y - 0.2).abs() < 1e-6);
        // μ = 0.5, a push of 1 m/s and an approach of 1 m/s left: bound 1 m/s.
        let (u, _) = slide(Vec3::new(0.0, -1.0, 3.0), 0.5, 1.0);
        assert!((u.z - 2.0).abs() < 1e-6 && (u.y + 1.0).abs() < 1e-6);
        // No push, leaving the wall: untouched.
        let u = Vec3::new(4.0, 1.0, 0.0);
        assert_eq!(slide(u, 1.0, 0.0).0, u);
        // A viscous drag of 0.4 m/s against a bound of 1 m/s: the rest, 0.6 m/s, stops a slip
        // of 0.5 m/s; a drag of 4 m/s is over the bound: no change, the grip drops to ¼.
        let grip = |drag: f32| {
            wall_friction(
                Vec3::new(0.5, 0.0, 0.0),
                n,
                1.0,
                1.0,
                Vec3::new(-drag, 0.0, 0.0),
                1.0,
            )
        };
        assert_eq!(grip(0.4), (Vec3::ZERO, 1.0));
        assert_eq!(grip(4.0), (Vec3::new(0.5, 0.0, 0.0), 0.25));
    }
}
