use bevy::math::Vec3;
use rayon::prelude::*;

use crate::density::StepView;
use crate::neighbours::{CHUNK, NeighbourLists, PairValues, ordered_sum, ordered_sum2};

use super::acceleration::{ViscousState, WallTerm};
use super::coarse::{CoarseCorrection, sum};
use super::laplacian::pair_factor;
use super::{LAG_STABILISATION, WallGrip, fluid_coefficient, transposed_times};
use crate::boundary::BoundarySamples;

/// Jacobi-scaled stiffness max Dᵢ = 1 + dt·Σcᵢⱼ above which the solve adds the coarse
/// correction of [`CoarseCorrection`] (below it Jacobi converges in a few iterations and the
/// factorisation would cost more than it saves).
pub const COARSE_STIFFNESS: f32 = 20.0;

/// Reused buffers of [`implicit_viscosity`] (one entry per particle; resized, never shrunk).
#[derive(Clone, Debug, Default)]
pub struct ImplicitScratch {
    diagonal: Vec<f32>,
    b: Vec<Vec3>,
    r: Vec<Vec3>,
    z: Vec<Vec3>,
    p: Vec<Vec3>,
    q: Vec<Vec3>,
    /// cᵢⱼ of every fluid pair, computed once per solve.
    coefficients: PairValues,
    /// Two-level preconditioner of stiff solves.
    coarse: CoarseCorrection,
}

/// What the implicit viscosity solve is asked: the body forces of the right-hand side and
/// when the conjugate gradients stop.
#[derive(Clone, Copy, Debug)]
pub struct ImplicitSolve<'a> {
    /// Gravity (m/s²), part of the right-hand side v + dt·g.
    pub gravity: Vec3,
    /// Per particle, dt times an acceleration that a later pass applies (m/s): the carried
    /// force-balance pressure of [`crate::PressureStart::ForceBalance`], dt·a(κᶠ). It enters
    /// the right-hand side beside gravity, and the solved velocities include it: the caller
    /// takes it out again (the density solve applies κᶠ itself). Empty: none.
    pub balance: &'a [Vec3],
    /// Relative residual ‖r‖/‖r0‖ at which the iterations stop.
    pub tolerance: f32,
    /// Most iterations.
    pub max_iterations: u32,
    /// Whether stiff solves may use the two-level preconditioner.
    pub coarse_correction: bool,
}

/// Outcome of one implicit viscosity solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImplicitResult {
    /// Conjugate-gradient iterations.
    pub iterations: u32,
    /// Final ‖r‖/‖r0‖.
    pub residual: f32,
    /// Whether the residual reached the tolerance within the iteration cap.
    pub converged: bool,
    /// Whether the solve started from the last solve's viscous change.
    pub warm_started: bool,
    /// Whether the coarse correction preconditioned it (max Dᵢ above [`COARSE_STIFFNESS`]).
    pub coarse: bool,
}

/// Where [`implicit_viscosity`] writes: the viscous velocity change per particle (m/s; read
/// as the next solve's warm start, so it persists between steps) and the new velocities.
pub struct ImplicitOutput<'a> {
    /// Viscous velocity change (m/s), in and out.
    pub change: &'a mut Vec<Vec3>,
    /// New velocities (m/s).
    pub v_new: &'a mut [Vec3],
}

/// Viscous velocity update solved implicitly (backward Euler):
/// (I + dt·L) v′ = v + dt·g + dt·Σ_k c_ik v_k, written to `v_new`. With
/// [`ImplicitSolve::balance`] (`ForceBalance`) the right-hand side also carries dt·a(κᶠ),
/// the push of the carried pressure that the density solve applies after: at rest
/// g + a(κᶠ) ≈ 0, so the solve sees no net force; with gravity alone in it the no-slip walls'
/// drag took part of dt·g and held part of a resting liquid's weight (honey read −11 %
/// pressure and did not rest, `docs/quiet_rest.md`, eleventh and twelfth sessions). This
/// departs from SPlisHSPlasH's order (viscosity on v, then gravity), whose fixed point for a
/// channel that gravity drives along a wall is off by dt·g.
///
/// L is the viscous operator of [`super::viscous_acceleration`] (Morris et al. 1997, eq. 11 in
/// pairwise form) with the per-particle Cross viscosity νᵢ frozen at the start of the step
/// (linearised per step, eq. 4 evaluated by [`super::strain_rate`]):
/// (L v)ᵢ = Σⱼ cᵢⱼ(vᵢ − vⱼ) + Σ_k c_ik vᵢ with cᵢⱼ = m(μᵢ + μⱼ)/(ρᵢρⱼ)·|xᵢⱼ·∇Wᵢⱼ|/(|xᵢⱼ|² + 0.01h²)
/// (symmetric, ≥ 0; scaled by the Laplacian correction where `state` carries one, as in
/// [`super::viscous_acceleration`]) and the wall coefficient c_ik = 2νᵢV_kβ|x·∇W|/(|x|² + 0.01h²) of a boundary
/// sample moving with v_k (known, so it goes to the right-hand side). The matrix is symmetric
/// and diagonally dominant, hence positive definite: preconditioned conjugate gradients on
/// the three velocity components at once (Jacobi; plus the coarse correction of
/// [`CoarseCorrection`] when `coarse_correction` is on and max Dᵢ > [`COARSE_STIFFNESS`]:
/// butter, ν up to 2000 m²/s, 60 → 31 iterations per step), with the pair coefficients computed once per
/// solve and kept beside the neighbour lists ([`PairValues`], one f32 per pair; recomputing
/// them in every product made a butter step 77 ms instead of 51), starting from the last
/// solve's viscous acceleration `warm` (m/s², per particle, permuted with the particles;
/// overwritten with this solve's) times dt, or from one Jacobi step off the inviscid velocity where that start's residual
/// is no smaller, and stopping at ‖r‖ ≤ `tolerance`·‖r0‖, r0 the inviscid velocity's residual
/// (dt times the explicit viscous acceleration; relative to ‖b‖ instead, a thin fluid's whole
/// viscous change sat below the tolerance and was skipped), f64 sums, or after
/// `max_iterations`, where the last iterate is kept.
///
/// The (∇v)ᵀ part of [`super::viscous_acceleration`]'s stress, −L_T v, is taken from the
/// step's start velocities (an implicit-explicit split: implicit, the discrete (∇v)ᵀ operator
/// is neither symmetric nor the same per component, so conjugate gradients would not apply).
/// For constant μ it is μ∇(∇·v), as strong on compressive modes as the fluid–fluid Morris
/// operator L_F; the plain split's amplification there is (1 − λ_T)/(1 + λ), λ = dt·ν·k²,
/// which tends to −1 for stiff fluids and passed it as soon as the discrete λ_T exceeded λ (a
/// ν = 10 m²/s sheet, λ ≈ 14, blew up within 0.7 s). The solve therefore carries the
/// stabilising term σ·L_F both implicitly and explicitly,
/// (I + dt(L + σL_F))v′ = v + dt(g + walls − L_T v + σL_F v), σ = [`super::LAG_STABILISATION`]
/// = ½: compressive modes of a stiff fluid are damped by (σ − 1)/(σ + 1) = −⅓ per step and
/// stay bounded while the discrete λ_T < (1 + 2σ)λ; a steady state (v′ = v) is exactly the
/// whole operator's; a smooth mode (λ ≪ 1) relaxes at the backward-Euler rate to first order;
/// gravity and wall terms are untouched. −L_T v + σL_F v is summed in the pass that builds
/// the matrix, with the gradients of [`super::strain_rate`] in `state`. A rigid spin, for which L v = −L_T v, stays an exact
/// steady state up to the solve's tolerance. (σ = 1 slowed the sliding sheet of the Coulomb
/// incline test to 2.18 m/s² and let its floor read 0.347 for μ = 0.3; σ = ¼ and ½ both give
/// 2.31 m/s² and 0.303–0.305, as without the (∇v)ᵀ part.)
///
/// Departure from Weiler et al. (2018): they discretise ∇²v with the
/// (vᵢⱼ·xᵢⱼ)∇Wᵢⱼ form, a 3×3 block per pair; the Morris form used here makes L the same
/// scalar matrix for each component, consistent with the explicit path, which therefore agrees
/// with it to first order in dt.
pub fn implicit_viscosity(
    step: StepView<'_>,
    state: ViscousState<'_>,
    samples: &BoundarySamples,
    grip: WallGrip<'_>,
    solve: ImplicitSolve<'_>,
    s: &mut ImplicitScratch,
    out: ImplicitOutput<'_>,
) -> ImplicitResult {
    let ImplicitOutput {
        change: warm,
        v_new,
    } = out;
    let StepView {
        lists,
        geo,
        dt,
        rest_density,
    } = step;
    let ImplicitSolve {
        gravity,
        balance,
        tolerance,
        max_iterations,
        coarse_correction,
    } = solve;
    let spacing = geo.spacing;
    let ViscousState {
        position: x,
        velocity: v,
        density,
        viscosity: nu,
        gradient,
        correction,
    } = state;
    let n = v.len();
    assert!(balance.is_empty() || balance.len() == n);
    // The velocity without viscosity: v + dt·g, plus the carried pressure's change.
    let inviscid = |i: usize| {
        let vi = v[i] + dt * gravity;
        if balance.is_empty() {
            vi
        } else {
            vi + balance[i]
        }
    };
    warm.resize(n, Vec3::ZERO);
    let walls = WallTerm::new(geo, samples, spacing, correction);
    let eta2 = walls.eta2;
    let mass = rest_density * geo.fluid_volume;
    let sigma = LAG_STABILISATION;
    let scale = 1.0 + sigma;
    s.diagonal.resize(n, 1.0);
    for buf in [&mut s.b, &mut s.r, &mut s.z, &mut s.p, &mut s.q] {
        buf.resize(n, Vec3::ZERO);
    }
    // Diagonal D = 1 + dt(Σⱼ (1 + σ)cᵢⱼ + Σ_k c_ik) and right-hand side b, with the terms
    // taken from the start velocities: −L_T v + σL_F v (the Morris sum and the (∇v)ᵀ sum kept
    // apart, as in [`super::viscous_acceleration`]). The pair coefficients are kept for the
    // products of the iterations.
    let s = &mut *s;
    let (xj, vj, rho_j, nu_j, grad_j) = state.by_neighbour(lists);
    let correction_j = state.correction_by_neighbour(lists);
    lists.par_map2_pairs(
        &mut s.diagonal,
        &mut s.b,
        &mut s.coefficients,
        |i, nb, cs| {
            let (xi, vi, nui, rho_i, gi) = (x[i], v[i], nu[i], density[i], gradient[i]);
            let mut sum = 0.0f32;
            let (mut morris, mut transposed) = (Vec3::ZERO, Vec3::ZERO);
            for ((&j, &g), slot) in nb.fluid.iter().zip(nb.fluid_g).zip(cs) {
                let d = geo.periodic.delta(xi, xj.get(j));
                let mut c =
                    fluid_coefficient(d, g, (rho_i, nui), (rho_j.get(j), nu_j.get(j)), mass, eta2);
                if let Some(cj) = &correction_j {
                    c *= pair_factor((correction[i] + cj.get(j)) * 0.5, d);
                }
                morris += (vi - vj.get(j)) * c;
                transposed += transposed_times(gi + grad_j.get(j), d) * (0.5 * c);
                let c = scale * c;
                *slot = c;
                sum += c;
            }
            let mut lagged = morris * sigma - transposed;
            let mut wall = Vec3::ZERO;
            for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                let b = b as usize;
                let (d, c, plain) = walls.coefficients(i, b, g, xi, nui);
                let grip = grip.factor(i, b);
                lagged -= transposed_times(gi, d) * (plain * grip);
                let c = c * grip;
                sum += c;
                wall += samples.velocity[b] * c;
            }
            (1.0 + dt * sum, inviscid(i) + dt * (wall + lagged))
        },
    );
    // x_nv: the velocity without viscosity; its residual r0 = b − A·x_nv is dt times the
    // explicit viscous acceleration, the scale of what the solve has to find.
    v_new
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, vn)| *vn = inviscid(i));
    let coefficients = &s.coefficients;
    // r = b − A·x and ‖r‖ in one pass.
    let residual = |x: &[Vec3], r: &mut [Vec3], diagonal: &[f32], b: &[Vec3]| {
        product(lists, coefficients, dt, x, diagonal, r, |i, ax| {
            let ri = b[i] - ax;
            (ri, ri.dot(ri) as f64)
        })
        .sqrt()
    };
    let r0 = residual(v_new, &mut s.r, &s.diagonal, &s.b);
    let scale = r0.max(1e-30);
    let mut result = ImplicitResult {
        iterations: 0,
        residual: 0.0,
        converged: r0 <= 1e-30,
        warm_started: false,
        coarse: false,
    };
    if result.converged {
        warm.fill(Vec3::ZERO);
        return result;
    }
    // Start from the last solve's viscous acceleration, x0 = x_nv + dt·a_prev (a slowly changing,
    // creeping flow needs few iterations from there), unless its residual is no smaller than
    // the inviscid one; then from one Jacobi step, x0 = x_nv + D⁻¹r0 (never overshoots,
    // unlike the explicit step when ν·dt/h² is large).
    let mut r_norm = f64::INFINITY;
    if warm.iter().any(|w| *w != Vec3::ZERO) {
        v_new
            .par_iter_mut()
            .zip(warm.par_iter())
            .for_each(|(x, w)| *x += *w * dt);
        r_norm = residual(v_new, &mut s.r, &s.diagonal, &s.b);
        if r_norm >= r0 {
            v_new
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, x)| *x = inviscid(i));
            residual(v_new, &mut s.r, &s.diagonal, &s.b);
        } else {
            result.warm_started = true;
        }
    }
    if !result.warm_started {
        v_new
            .par_iter_mut()
            .zip(s.r.par_iter().zip(s.diagonal.par_iter()))
            .for_each(|(x, (r, d))| *x += *r / *d);
        r_norm = residual(v_new, &mut s.r, &s.diagonal, &s.b);
    }
    result.residual = (r_norm / scale) as f32;
    if r_norm <= tolerance as f64 * scale {
        result.converged = true;
        keep_change(v_new, inviscid, dt, warm);
        return result;
    }
    let stiffness = s.diagonal.par_iter().copied().reduce(|| 0.0, f32::max);
    result.coarse = coarse_correction
        && stiffness > COARSE_STIFFNESS
        && s.coarse.factor(lists, coefficients, &s.diagonal, dt);
    let mut rz = if result.coarse {
        s.coarse.restrict_into(&s.r);
        s.coarse.apply(&s.r, &s.diagonal, &mut s.z)
    } else {
        precondition(&s.r, &s.diagonal, &mut s.z)
    };
    s.p.copy_from_slice(&s.z);
    // Three passes per iteration with Jacobi: q = A·p with p·q; x, r and z = D⁻¹r with r·r
    // and r·z; p = z + βp. Unfused, the eight passes made butter's step 28.5 ms instead of
    // 21.6 (for 5 202 particles the passes' start-up cost counts). Keeping A·p by the
    // recurrence A·z + β·A·p_old, which would fold the last pass into the first, gave no
    // more. With the coarse correction the second pass sums Pᵀr instead of making z, and
    // z = D⁻¹r + P·A_c⁻¹Pᵀr with r·z is a pass of its own.
    while result.iterations < max_iterations {
        let p = &s.p;
        let pq = product(lists, coefficients, dt, p, &s.diagonal, &mut s.q, |i, q| {
            (q, p[i].dot(q) as f64)
        });
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        let alpha = (rz / pq) as f32;
        let (rr, rz_new) = if result.coarse {
            let size = s.coarse.size();
            let rr = ordered_sum(
                v_new
                    .par_chunks_mut(size)
                    .zip(s.r.par_chunks_mut(size))
                    .zip(s.p.par_chunks(size).zip(s.q.par_chunks(size)))
                    .zip(s.coarse.restricted_mut().par_iter_mut())
                    .with_min_len(CHUNK / size)
                    .map(|(((x, r), (p, q)), rc)| {
                        let mut rr = 0.0f64;
                        for (((x, r), p), q) in x.iter_mut().zip(r.iter_mut()).zip(p).zip(q) {
                            *x += *p * alpha;
                            *r -= *q * alpha;
                            rr += r.dot(*r) as f64;
                        }
                        *rc = sum(r);
                        rr
                    }),
            );
            (rr, s.coarse.apply(&s.r, &s.diagonal, &mut s.z))
        } else {
            ordered_sum2(
                v_new
                    .par_chunks_mut(CHUNK)
                    .zip(s.r.par_chunks_mut(CHUNK).zip(s.z.par_chunks_mut(CHUNK)))
                    .zip(
                        s.p.par_chunks(CHUNK)
                            .zip(s.q.par_chunks(CHUNK).zip(s.diagonal.par_chunks(CHUNK))),
                    )
                    .map(|((x, (r, z)), (p, (q, d)))| {
                        let (mut rr, mut rz) = (0.0f64, 0.0f64);
                        for (((x, r), z), ((p, q), d)) in x
                            .iter_mut()
                            .zip(r.iter_mut())
                            .zip(z.iter_mut())
                            .zip(p.iter().zip(q).zip(d))
                        {
                            *x += *p * alpha;
                            *r -= *q * alpha;
                            *z = *r / *d;
                            rr += r.dot(*r) as f64;
                            rz += r.dot(*z) as f64;
                        }
                        (rr, rz)
                    }),
            )
        };
        result.iterations += 1;
        r_norm = rr.sqrt();
        result.residual = (r_norm / scale) as f32;
        if r_norm <= tolerance as f64 * scale {
            result.converged = true;
            break;
        }
        let beta = (rz_new / rz) as f32;
        rz = rz_new;
        s.p.par_iter_mut()
            .zip(s.z.par_iter())
            .for_each(|(p, z)| *p = *z + *p * beta);
    }
    keep_change(v_new, inviscid, dt, warm);
    result
}

/// Stores the solve's viscous acceleration (v′ − `inviscid`)/dt as the next solve's start
/// (an acceleration, so that the start suits a step of another length: a frame's substeps
/// differ).
fn keep_change(
    v_new: &[Vec3],
    inviscid: impl Fn(usize) -> Vec3 + Sync,
    dt: f32,
    warm: &mut [Vec3],
) {
    let inv = 1.0 / dt;
    warm.par_iter_mut()
        .zip(v_new.par_iter())
        .enumerate()
        .for_each(|(i, (w, vn))| *w = (*vn - inviscid(i)) * inv);
}

/// out_i, sum_i = finish(i, (A·x)_i) over all particles, A = I·D − dt·C with the pair
/// coefficients C kept beside `lists`; returns the sum of the second values (a dot product
/// fused into the pass that makes its terms).
fn product(
    lists: &NeighbourLists,
    coefficients: &PairValues,
    dt: f32,
    x: &[Vec3],
    diagonal: &[f32],
    out: &mut [Vec3],
    finish: impl Fn(usize, Vec3) -> (Vec3, f64) + Sync,
) -> f64 {
    let inx = lists.fluid_view(x);
    lists.par_map_with_pairs_sum(out, coefficients, |i, nb, cs| {
        let mut off = Vec3::ZERO;
        for (&j, &c) in nb.fluid.iter().zip(cs) {
            off += inx.get(j) * c;
        }
        finish(i, x[i] * diagonal[i] - off * dt)
    })
}

/// z = D⁻¹r, returning r·z (f64) from the same pass.
fn precondition(r: &[Vec3], diagonal: &[f32], z: &mut [Vec3]) -> f64 {
    ordered_sum(
        z.par_chunks_mut(CHUNK)
            .zip(r.par_chunks(CHUNK).zip(diagonal.par_chunks(CHUNK)))
            .map(|(z, (r, d))| {
                let mut rz = 0.0f64;
                for ((z, r), d) in z.iter_mut().zip(r).zip(d) {
                    *z = *r / *d;
                    rz += r.dot(*z) as f64;
                }
                rz
            }),
    )
}
