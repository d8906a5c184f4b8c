use bevy::math::{Vec3, Vec3A};
use rayon::prelude::*;

use crate::density::StepGeometry;
use crate::dfsph::walls::{WallPairs, WallSolve};
use crate::neighbours::{
    CHUNK, Image, Lanes, NeighbourLists, Neighbours, Open, fill_lanes, ordered_sum_max,
};

/// What both solvers read: geometry, boundary samples, α factors, tolerances.
pub struct SolverInput<'a> {
    /// Neighbour lists of the step.
    pub lists: &'a NeighbourLists,
    /// Kernel, periodic images and rest volume of the step.
    pub geo: &'a StepGeometry,
    /// Time step (s).
    pub dt: f32,
    /// Fluid positions (m), as the step's [`Vec3A`] copy
    /// ([`crate::dfsph::state::SolverState`] fills it after the neighbour search).
    pub x: &'a [Vec3A],
    /// ρᵢ/ρ0 is density/rest_density.
    pub density: &'a [f32],
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
    /// DFSPH factors αᵢ (m²), see [`crate::density`].
    pub factor: &'a [f32],
    /// Boundary-sample positions (m), as [`Vec3A`].
    pub xb: &'a [Vec3A],
    /// Boundary-sample velocities (m/s).
    pub vb: &'a [Vec3],
    /// Boundary-sample volumes V_k (m³), eq. 14.
    pub volb: &'a [f32],
    /// Mean error at which the solve stops (fraction).
    pub tolerance: f32,
    /// Largest per-particle error allowed at convergence (fraction).
    pub max_tolerance: f32,
    /// Fewest iterations.
    pub min_iterations: u32,
    /// Most iterations; the solve stops there even above the tolerance.
    pub max_iterations: u32,
    /// Density solve: largest existing compression ρ/ρ0 − 1 one step removes (fraction).
    pub max_correction: f32,
    /// Relaxation ω of the iterations that run with the mean error already within
    /// `tolerance` (for `min_iterations` or `max_tolerance`): their update is ω times the
    /// Jacobi one. 1: Bender & Koschier's update throughout.
    pub relaxation: f32,
}

impl<'a> SolverInput<'a> {
    /// The density solve's input for a step of `dt`: the particles' positions, densities
    /// (with ρ0) and α factors, the samples, and the tolerances, iteration bounds, cap and
    /// relaxation of `config`'s density solve.
    pub fn density_solve(
        config: &crate::SphConfig,
        (lists, geo, dt): (&'a NeighbourLists, &'a StepGeometry, f32),
        (x, density, rest_density, factor): (&'a [Vec3A], &'a [f32], f32, &'a [f32]),
        boundary: &'a crate::boundary::BoundarySamples,
    ) -> Self {
        Self {
            lists,
            geo,
            dt,
            x,
            density,
            rest_density,
            factor,
            xb: &boundary.position_a,
            vb: &boundary.velocity,
            volb: &boundary.volume,
            tolerance: config.density_tolerance,
            max_tolerance: config.max_error_factor * config.density_tolerance,
            min_iterations: config.min_pressure_iterations,
            max_iterations: config.max_pressure_iterations,
            max_correction: config.max_density_correction,
            relaxation: config.pressure_relaxation,
        }
    }
}

/// Outcome of one solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverResult {
    /// Iterations run.
    pub iterations: u32,
    /// Mean error at the end (fraction).
    pub avg_error: f32,
    /// Largest per-particle error at the end (fraction).
    pub max_error: f32,
    /// The density solve's mean error at the end with the whole existing compression, where
    /// the solve's error caps it at `max_correction` (fraction; `avg_error` for the
    /// divergence solve).
    pub avg_error_uncapped: f32,
    /// The largest per-particle error at the end with the whole existing compression.
    pub max_error_uncapped: f32,
}

/// Dρᵢ/Dt / ρ0 = Σⱼ V(vᵢ − vⱼ)·∇Wᵢⱼ + Σ_k V_k(vᵢ − v_k)·∇W_ik (1/s), the rate behind eq. 28.
///
/// The products are summed per axis in one [`Vec3A`] and added up at the end: a vector
/// multiply and add per pair (SSE, NEON) instead of a chain of dependent scalar ones.
#[inline(always)]
fn density_rate<I: Image, V: Lanes>(
    img: I,
    inp: &SolverInput<'_>,
    i: usize,
    nb: Neighbours<'_>,
    v: &[V],
) -> f32 {
    let (xi, vi) = (inp.x[i], v[i].a());
    let (x, v) = (inp.lists.fluid_view(inp.x), inp.lists.fluid_view(v));
    let mut sum = Vec3A::ZERO;
    for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
        sum += (vi - v.get(j).a()) * img.delta_a(xi, x.get(j)) * g;
    }
    let mut rate = sum.element_sum() * inp.geo.fluid_volume;
    if !nb.boundary.is_empty() {
        let (xb, vb, volb) = (
            inp.lists.boundary_view(inp.xb),
            inp.lists.boundary_view(inp.vb),
            inp.lists.boundary_view(inp.volb),
        );
        let mut sum = Vec3A::ZERO;
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            sum += (vi - vb.get(b).a()) * img.delta_a(xi, xb.get(b)) * (g * volb.get(b));
        }
        rate += sum.element_sum();
    }
    rate
}

/// v_new = v − s·dt[Σⱼ V(κᵢ+κⱼ)∇Wᵢⱼ + Σ_k (V_kκᵢ + Vκ_k)∇W_ik] (`scale` s), eq. 29 with the wall term
/// of [`crate::dfsph::walls`] (κ_k = 0 for samples that are no constraint, and all of them
/// when `kappa_b` is `None`: Akinci's mirrored term alone).
fn apply_stiffness<I: Image, V: Lanes>(
    img: I,
    inp: &SolverInput<'_>,
    (kappa, kappa_b): (&[f32], Option<&[f32]>),
    scale: f32,
    v: &[V],
    v_new: &mut [V],
) {
    let (x, k) = (inp.lists.fluid_view(inp.x), inp.lists.fluid_view(kappa));
    let (xb, volb) = (
        inp.lists.boundary_view(inp.xb),
        inp.lists.boundary_view(inp.volb),
    );
    let vol = inp.geo.fluid_volume;
    let kb = kappa_b.map(|kb| inp.lists.boundary_view(kb));
    inp.lists.par_map(v_new, |i, nb| {
        let (xi, ki) = (inp.x[i], kappa[i]);
        let mut dv = Vec3A::ZERO;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            dv += img.delta_a(xi, x.get(j)) * ((ki + k.get(j)) * g);
        }
        dv *= vol;
        match &kb {
            Some(kb) => {
                for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                    let s = ki * volb.get(b) + kb.get(b) * vol;
                    dv += img.delta_a(xi, xb.get(b)) * (s * g);
                }
            }
            None if ki != 0.0 => {
                for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                    dv += img.delta_a(xi, xb.get(b)) * (ki * g * volb.get(b));
                }
            }
            None => {}
        }
        V::from_a(v[i].a() - (inp.dt * scale) * dv)
    });
}

/// v_out = v + dt·a_κᶠ: the velocity `v` after one step of the carried force-balance
/// pressure alone, a_κᶠ = −[Σⱼ V(κᶠᵢ+κᶠⱼ)∇Wᵢⱼ + Σ_k (V_kκᶠᵢ + Vκᶠ_k)∇W_ik], the same
/// operator (eq. 29 with the wall term of [`crate::dfsph::walls`]) that the density solve
/// applies to κᶠ at its start ([`Start::ForceBalance`]). `kappa_b` holds the wall
/// constraints' κᶠ_k per sample, `None` without constraints (Akinci's mirrored term). Read by
/// the implicit viscosity, whose right-hand side carries the net of gravity and this
/// pressure (see [`crate::non_pressure::viscosity::implicit_viscosity`]).
pub fn carried_pressure_step(
    inp: &SolverInput<'_>,
    (kappa, kappa_b): (&[f32], Option<&[f32]>),
    v: &[Vec3],
    v_out: &mut [Vec3],
) {
    if inp.geo.periodic.is_periodic() {
        apply_stiffness(inp.geo.periodic, inp, (kappa, kappa_b), 1.0, v, v_out)
    } else {
        apply_stiffness(Open, inp, (kappa, kappa_b), 1.0, v, v_out)
    }
}

/// How a solve starts: which stiffness it carries over from the last step and whether the
/// error at the start is already known.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// κ = 0, and `errors` holds each particle's error at the start (computed by an earlier
    /// pass with the same velocities), so the first error sweep is saved.
    ColdGiven,
    /// κ = 0; a sweep computes the errors at the start.
    Cold,
    /// κ = ½κ of the last step where `estimate[i] > 0`, the caller's estimate of the error at
    /// the start: SPlisHSPlasH's warm start (which keeps ½κ where the start error, found by
    /// a sweep, is positive) without that sweep. Wall constraints keep ½κ_k.
    WarmWhere(&'a [f32]),
    /// The density solve starts from the carried force-balance stiffness κᶠ
    /// ([`SolverBuffers::force`], and the wall constraints' own), whole and everywhere, and
    /// refines κᶠ by one projected Jacobi step from the solve's first sweep. With `carry`,
    /// it then adds half of what the last step's κ had above κᶠ where `estimate` (as for
    /// [`Start::WarmWhere`]) is positive and sweeps the errors again. `start_rate` holds each
    /// particle's density rate before the step's non-pressure forces (1/s): what the first
    /// sweep's rate less it leaves is the compression the non-pressure forces and κᶠ
    /// together cause per unit time ([`crate::PressureStart::ForceBalance`]).
    ForceBalance {
        /// Density rate per particle before the non-pressure forces (1/s).
        start_rate: &'a [f32],
        /// The caller's estimate of each particle's error at the start (fraction).
        estimate: &'a [f32],
        /// Whether the transient is carried at all (the plugin carries it when the last
        /// solve ran more than its fewest iterations).
        carry: bool,
    },
}

/// Relaxation of the force-balance update of [`Start::ForceBalance`]: the Jacobi step of the
/// density solve's operator overshoots on modes 3–6 spacings long (its symbol relative to the
/// diagonal reaches 2.82 on the cubic lattice, `docs/experiments/jacobi_symbol.py`), so a
/// stiffness that is iterated across steps without a restart needs ω < 2/2.82.
pub const FORCE_BALANCE_RELAXATION: f32 = 0.5;

/// Where [`Start::ForceBalance`] leaves the carried κᶠ as it is: at a particle (or wall
/// constraint) whose force-balance residual r would compress it by less than this fraction of
/// the solve's tolerance θ within one step (dt²|r| ≤ band·θ), the step's transient κ takes
/// that share, which is negligible against what it removes anyway. Refined at every residual,
/// κᶠ tracked the current positions' balance within a few steps whatever the step's length,
/// and at small steps that made rest unstable: water at rest (Δ = 0.1 m, dt = 1e-4 s) grew
/// from 1.4 s on and its surface rose, honey (explicit viscosity) within 0.2 s, with the
/// relaxation ω anywhere in 0.005–0.5 (`docs/quiet_rest.md`, twelfth session). Scaled by
/// 1/dt², the band is 0.078 1/s² at the CFL step of Δ = 0.1 m (refined as before where
/// anything flows) and 100 1/s² at dt = 1e-4 s (about g/Δ: κᶠ then keeps the balance it was
/// settled with, as the density solve removes each step's compression within the step).
const FORCE_BALANCE_BAND: f32 = 1.0e-3;

/// The share of last step's κ above the carried κᶠ that [`Start::ForceBalance`] starts
/// from (SPlisHSPlasH's ½ of the whole κ).
const TRANSIENT_CARRY: f32 = 0.5;

/// Per-particle buffers of a solve: the stiffness κ (kept between steps for a warm start),
/// its increment, the raw errors (in: the start errors for [`Start::ColdGiven`]; out: the
/// errors at the end, before clamping to ≥ 0 and before leaving out the free surface), and
/// a velocity buffer.
pub struct SolverBuffers<'a> {
    /// Stiffness κᵢ (m²/s²), kept between steps for the warm start.
    pub kappa: &'a mut [f32],
    /// Increment of κᵢ in the current iteration (m²/s²).
    pub delta: &'a mut [f32],
    /// Raw error of each particle (fraction): the start errors in, the errors at the end out.
    pub errors: &'a mut [f32],
    /// The velocities the iterations update, and scratch (m/s).
    pub velocities: &'a mut SolveVelocities,
    /// The wall constraints of the step with this solve's stiffnesses, if any sample is one.
    pub walls: Option<WallSolve<'a>>,
    /// Per active wall sample: the increment of the iteration (scratch).
    pub wall_scratch: &'a mut Vec<f32>,
    /// The carried force-balance stiffness κᶠ per particle (m²/s²), read and refined by
    /// [`Start::ForceBalance`]; `None` with the other starts.
    pub force: Option<&'a mut [f32]>,
}

/// The velocities a solve iterates on, as [`Vec3A`] (copied in from the particles' `Vec3` at
/// its start and back at its end), and a second buffer: reused from step to step.
#[derive(Clone, Debug, Default)]
pub struct SolveVelocities {
    v: Vec<Vec3A>,
    tmp: Vec<Vec3A>,
}

/// What a solve drives to zero: `error(i, nb, v)` gives a particle's raw error and
/// `counted(nb)` whether it takes part; δκ = max(error, 0)·αᵢ·`to_kappa`, and the error
/// norms are of the errors times `error_scale` (fractions). A wall sample's raw error is its
/// density rate, or, when `existing` is set, its existing compression (capped at
/// `max_correction`) plus dt times the rate (the density solve's error).
struct Residual<E, C> {
    error: E,
    counted: C,
    to_kappa: f32,
    error_scale: f32,
    existing: bool,
}

/// The Jacobi step of one wall constraint: (δκ, error counted) for raw error `e` and inverse
/// diagonal `alpha_to_kappa` (only compression is corrected).
#[inline(always)]
fn wall_increment(e: f32, alpha_to_kappa: f32) -> (f32, f32) {
    let e = e.max(0.0);
    (e * alpha_to_kappa, e)
}

/// One sweep over the wall constraints: each active sample's increment into `scratch` (by
/// slot) and then `walls.delta` (by sample); returns (Σ residual, max residual, count) and
/// (Σ, max) of the residuals with the whole existing compression (the same when not
/// `existing`).
fn wall_sweep(
    inp: &SolverInput<'_>,
    (to_kappa, error_scale, existing): (f32, f32, bool),
    v: &[Vec3A],
    walls: &mut WallSolve<'_>,
    scratch: &mut Vec<f32>,
) -> ((f64, f32, usize), (f64, f32)) {
    let pairs: WallPairs<'_> = walls.pairs;
    let (dt, vol) = (inp.dt, inp.geo.fluid_volume);
    scratch.resize(pairs.len(), 0.0);
    let (sum, max, count, sum_u, max_u) = scratch
        .par_iter_mut()
        .enumerate()
        .map(|(s, out)| {
            let k = pairs.sample(s);
            if !pairs.takes_part(s) {
                *out = 0.0;
                return (0.0f64, 0.0f32, 0usize, 0.0f64, 0.0f32);
            }
            let rate = pairs.rate(s, v, inp.vb[k], vol);
            let (e, uncapped) = if existing {
                let excess = pairs.excess(s);
                (
                    inp.geo.correctable(excess.min(inp.max_correction)) + dt * rate,
                    excess + dt * rate,
                )
            } else {
                (rate, rate)
            };
            let (d, r) = wall_increment(e, to_kappa / pairs.diag(s));
            *out = d;
            let r = r * error_scale;
            let u = uncapped.max(0.0) * error_scale;
            (r as f64, r, 1usize, u as f64, u)
        })
        .reduce(
            || (0.0, 0.0, 0, 0.0, 0.0),
            |a, b| (a.0 + b.0, a.1.max(b.1), a.2 + b.2, a.3 + b.3, a.4.max(b.4)),
        );
    for (s, &d) in scratch.iter().enumerate() {
        walls.delta[pairs.sample(s)] = d;
    }
    ((sum, max, count), (sum_u, max_u))
}

/// Shared Jacobi loop over the [`Residual`] `res`.
fn iterate<I: Image, E, C>(
    img: I,
    inp: &SolverInput<'_>,
    start: Start<'_>,
    res: Residual<E, C>,
    velocity: &mut [Vec3],
    buf: SolverBuffers<'_>,
) -> SolverResult
where
    E: Fn(usize, Neighbours<'_>, &[Vec3A]) -> f32 + Sync,
    C: Fn(Neighbours<'_>) -> bool + Sync,
{
    let SolverBuffers {
        kappa,
        delta,
        errors,
        velocities,
        mut walls,
        wall_scratch,
        mut force,
    } = buf;
    let n = velocity.len();
    assert!(kappa.len() == n && delta.len() == n && errors.len() == n);
    let SolveVelocities { v, tmp: v_tmp } = velocities;
    fill_lanes(velocity, v);
    v_tmp.resize(n, Vec3A::ZERO);
    // Warm start (as SPlisHSPlasH): half of the last step's stiffness, only for particles
    // that are compressed now; a particle that has left the compressed region keeps none.
    let mut given = false;
    match start {
        Start::ColdGiven | Start::Cold => {
            kappa.fill(0.0);
            if let Some(w) = walls.as_mut() {
                w.scale(0.0);
            }
            given = matches!(start, Start::ColdGiven);
        }
        Start::WarmWhere(estimate) => {
            assert_eq!(estimate.len(), n, "one warm-start estimate per particle");
            kappa
                .par_iter_mut()
                .zip(estimate.par_iter())
                .for_each(|(k, &e)| *k = if e > 0.0 { 0.5 * *k } else { 0.0 });
            if let Some(w) = walls.as_mut() {
                w.scale(0.5);
            }
            let kappas = (&*kappa, walls.as_ref().map(|w| &*w.kappa));
            apply_stiffness(img, inp, kappas, 1.0, v, v_tmp);
            std::mem::swap(v, v_tmp);
        }
        Start::ForceBalance {
            start_rate,
            estimate,
            ..
        } => {
            assert_eq!(start_rate.len(), n, "one start rate per particle");
            assert_eq!(estimate.len(), n, "one warm-start estimate per particle");
            let carried = force
                .as_deref()
                .expect("a force-balance start needs the carried stiffness");
            assert_eq!(carried.len(), n, "one carried stiffness per particle");
            // κᶠ first, whole: the first sweep then sees the forces and κᶠ alone, which is
            // what refines κᶠ. `kappa` still holds the last step's κ, for the carry below.
            let kappas = (carried, walls.as_ref().map(|w| &*w.force));
            apply_stiffness(img, inp, kappas, 1.0, v, v_tmp);
            std::mem::swap(v, v_tmp);
        }
    }
    let mut refine = match start {
        Start::ForceBalance { start_rate, .. } => Some(start_rate),
        _ => None,
    };
    let mut result = SolverResult::default();
    loop {
        let increment = |i: usize, nb: Neighbours<'_>, e: f32| {
            let e = if (res.counted)(nb) { e.max(0.0) } else { 0.0 };
            (e * inp.factor[i] * res.to_kappa, e * res.error_scale)
        };
        let (mut sum, mut max) = if given {
            given = false;
            let errors = &*errors;
            inp.lists
                .par_map_stats(delta, |i, nb| increment(i, nb, errors[i]))
        } else {
            inp.lists.par_map2_stats(delta, errors, |i, nb| {
                let e = (res.error)(i, nb, v);
                let (d, s) = increment(i, nb, e);
                (d, e, s)
            })
        };
        let mut count = n;
        let mut wall_uncapped = (0.0f64, 0.0f32);
        if let Some(w) = walls.as_mut() {
            let ((ws, wm, wc), uncapped) = wall_sweep(
                inp,
                (res.to_kappa, res.error_scale, res.existing),
                v,
                w,
                wall_scratch,
            );
            sum += ws;
            max = max.max(wm);
            count += wc;
            wall_uncapped = uncapped;
        }
        if let (Some(start_rate), Some(carried)) = (refine.take(), force.as_deref_mut()) {
            let Start::ForceBalance {
                estimate, carry, ..
            } = start
            else {
                unreachable!("refined only after a force-balance start")
            };
            if carry {
                // The carry: ½ max(κ_last − κᶠ, 0) where compressed now, what the last step
                // added to κᶠ to remove compression and divergence (SPlisHSPlasH carries ½ of
                // the whole κ), into `delta`; this sweep's increments are dropped and the
                // errors swept again after the carry.
                carry_above_force(kappa, carried, estimate, delta, walls.as_mut());
                refine_force_balance(inp, (start_rate, &*errors), v, carried, walls.as_mut());
                let deltas = (&*delta, walls.as_ref().map(|w| &*w.delta));
                apply_stiffness(img, inp, deltas, 1.0, v, v_tmp);
                std::mem::swap(v, v_tmp);
                continue;
            }
            // No carry: κ is κᶠ, and this sweep's increments stand.
            kappa.copy_from_slice(carried);
            if let Some(w) = walls.as_mut() {
                for s in 0..w.pairs.len() {
                    let k = w.pairs.sample(s);
                    w.kappa[k] = w.force[k];
                }
            }
            refine_force_balance(inp, (start_rate, &*errors), v, carried, walls.as_mut());
        }
        result.avg_error = if count > 0 {
            (sum / count as f64) as f32
        } else {
            0.0
        };
        result.max_error = max;
        if (result.iterations >= inp.min_iterations
            && result.avg_error <= inp.tolerance
            && result.max_error <= inp.max_tolerance)
            || result.iterations >= inp.max_iterations
        {
            (result.avg_error_uncapped, result.max_error_uncapped) = if res.existing {
                uncapped_error(inp, errors, wall_uncapped, count)
            } else {
                (result.avg_error, result.max_error)
            };
            break;
        }
        // Once the mean error is within the tolerance, the iterations still run (for the
        // fewest iterations or the worst particle) take ω times the Jacobi update: the full
        // update overshoots on particle-scale modes of the error (see
        // `SphConfig::pressure_relaxation`).
        let omega = if result.avg_error <= inp.tolerance {
            inp.relaxation
        } else {
            1.0
        };
        let deltas = (&*delta, walls.as_ref().map(|w| &*w.delta));
        apply_stiffness(img, inp, deltas, omega, v, v_tmp);
        std::mem::swap(v, v_tmp);
        kappa
            .par_iter_mut()
            .zip(delta.par_iter())
            .for_each(|(k, d)| *k += omega * d);
        if let Some(w) = walls.as_mut() {
            let pairs = w.pairs;
            for s in 0..pairs.len() {
                let k = pairs.sample(s);
                w.kappa[k] += omega * w.delta[k];
            }
        }
        result.iterations += 1;
    }
    velocity
        .par_iter_mut()
        .zip(v.par_iter())
        .for_each(|(o, &a)| *o = a.into());
    result
}

/// The transient carry of [`Start::ForceBalance`]: per particle
/// δ = ½max(κ_last − κᶠ, 0) where `estimate` > 0 (0 elsewhere), into `delta`, and κ = κᶠ + δ
/// into `kappa` (which holds κ_last on entry); the same for the wall constraints' samples
/// (ungated, as [`Start::WarmWhere`] keeps ½κ_k).
fn carry_above_force(
    kappa: &mut [f32],
    carried: &[f32],
    estimate: &[f32],
    delta: &mut [f32],
    walls: Option<&mut WallSolve<'_>>,
) {
    kappa
        .par_iter_mut()
        .zip(delta.par_iter_mut())
        .zip(carried.par_iter().zip(estimate.par_iter()))
        .for_each(|((k, d), (&f, &e))| {
            *d = if e > 0.0 {
                TRANSIENT_CARRY * (*k - f).max(0.0)
            } else {
                0.0
            };
            *k = f + *d;
        });
    if let Some(w) = walls {
        for s in 0..w.pairs.len() {
            let k = w.pairs.sample(s);
            let d = TRANSIENT_CARRY * (w.kappa[k] - w.force[k]).max(0.0);
            w.delta[k] = d;
            w.kappa[k] = w.force[k] + d;
        }
    }
}

/// One projected Jacobi step, relaxed by [`FORCE_BALANCE_RELAXATION`], of the carried
/// force-balance stiffness κᶠ (`carried`, and the wall constraints' `force`) on the system
/// "the non-pressure forces together with κᶠ compress nothing":
/// κᶠᵢ ← max(κᶠᵢ + ω αᵢ rᵢ, 0), rᵢ = (Dρᵢ/Dt/ρ0 at `v` − the start rate)/dt (1/s²), where
/// dt²|rᵢ| is above [`FORCE_BALANCE_BAND`]·θ (κᶠᵢ is kept elsewhere).
/// `v` is the velocity of the solve's first sweep (start velocities plus dt times the
/// non-pressure forces and κᶠ's push) and `errors` that sweep's raw errors, whose rate part
/// is recovered by removing the existing compression. Wall samples use their inverse
/// diagonal 1/S_k and the rates recorded before the forces.
///
/// A particle expanded beyond the tolerance (ρᵢ < (1 − θ)ρ0) takes no more κᶠ: there
/// rᵢ ← min(rᵢ, 0). The density solve counts a compression only where it would take the
/// particle above ρ0 (its error is max(ρ*/ρ0 − 1, 0)); counted at every density, the
/// compression of a closing gap or of a hole's settling roof raised κᶠ until it held the
/// liquid open, an equilibrium the ½ warm start (rebuilt each step from what gravity
/// compresses) does not have. The free surface's outer layer also reads its density low (its
/// kernel's missing half), so its κᶠ keeps what the settling gave it and may fall but not
/// rise. Measurements: `docs/quiet_rest.md`, thirteenth session.
fn refine_force_balance(
    inp: &SolverInput<'_>,
    (start_rate, errors): (&[f32], &[f32]),
    v: &[Vec3A],
    carried: &mut [f32],
    walls: Option<&mut WallSolve<'_>>,
) {
    let dt = inp.dt;
    let band = FORCE_BALANCE_BAND * inp.tolerance / (dt * dt);
    let expanded = inp.rest_density * (1.0 - inp.tolerance);
    carried.par_iter_mut().enumerate().for_each(|(i, k)| {
        let rate = (errors[i] - density_start_error(inp, i)) / dt;
        let mut r = (rate - start_rate[i]) / dt;
        if inp.density[i] < expanded {
            r = r.min(0.0);
        }
        if r.abs() > band {
            *k = force_step(*k, FORCE_BALANCE_RELAXATION * inp.factor[i] * r, r).0;
        }
    });
    if let Some(w) = walls {
        wall_force_steps(inp, v, w, band);
    }
}

/// One projected Jacobi step of a force-balance stiffness `k` by `step` (ω times the inverse
/// diagonal times the residual `r`, 1/s²): the new κᶠ and the residual that counts, |r| where
/// κᶠ > 0 and max(r, 0) where κᶠ = 0 (1/s²).
#[inline(always)]
fn force_step(k: f32, step: f32, r: f32) -> (f32, f32) {
    let left = if k > 0.0 { r.abs() } else { r.max(0.0) };
    ((k + step).max(0.0), left)
}

/// [`force_step`] for every wall constraint taking part, at fluid velocities `v` (samples
/// that take no part hold no κᶠ), each kept where its residual |r| is within `band` (1/s²);
/// returns Σ dt²·(residual that counts) and the count.
fn wall_force_steps<V: Lanes>(
    inp: &SolverInput<'_>,
    v: &[V],
    w: &mut WallSolve<'_>,
    band: f32,
) -> (f64, usize) {
    let (dt, vol) = (inp.dt, inp.geo.fluid_volume);
    let pairs = w.pairs;
    let (mut sum, mut count) = (0.0f64, 0usize);
    for s in 0..pairs.len() {
        let k = pairs.sample(s);
        if !pairs.takes_part(s) {
            w.force[k] = 0.0;
            continue;
        }
        let r = (pairs.rate(s, v, inp.vb[k], vol) - w.start_rate[k]) / dt;
        let step = FORCE_BALANCE_RELAXATION * r / pairs.diag(s);
        let (new, left) = force_step(w.force[k], step, r);
        if r.abs() > band {
            w.force[k] = new;
        }
        sum += (dt * dt * left) as f64;
        count += 1;
    }
    (sum, count)
}

/// The density solve's final (mean, max) error with the whole existing compression: each
/// particle's raw error `errors[i]` plus what the cap left out, max(ρᵢ/ρ0 − 1 − cap, 0),
/// clamped to ≥ 0; with the wall samples' (Σ, max) `walls` and `count` constraints in all.
fn uncapped_error(
    inp: &SolverInput<'_>,
    errors: &[f32],
    walls: (f64, f32),
    count: usize,
) -> (f32, f32) {
    let (sum, max) = ordered_sum_max(
        errors
            .par_chunks(CHUNK)
            .zip(inp.density.par_chunks(CHUNK))
            .map(|(e, rho)| {
                let (mut sum, mut max) = (0.0f64, 0.0f32);
                for (&e, &rho) in e.iter().zip(rho) {
                    let left_out = (rho / inp.rest_density - 1.0 - inp.max_correction).max(0.0);
                    let u = (e + left_out).max(0.0);
                    sum += u as f64;
                    max = max.max(u);
                }
                (sum, max)
            }),
    );
    let (sum, max) = (sum + walls.0, max.max(walls.1));
    let avg = if count > 0 {
        (sum / count as f64) as f32
    } else {
        0.0
    };
    (avg, max)
}

/// Density solve (eq. 28–33): iterate until the mean predicted density error
/// max(ρ*/ρ0 − 1, 0) is below the tolerance; ρ*/ρ0 = ρ/ρ0 + dt·Dρ/Dt/ρ0 (eq. 28, with the
/// actual ρ(t) rather than the text's assumption ρ(t) = ρ0). `kappa` persists between steps.
///
/// Departure: the existing compression ρ/ρ0 − 1 enters capped at `max_correction`, so
/// particles that start overlapping (or are pushed deep into each other) are separated over
/// several steps. Uncapped, removing a 100 % overlap in one step of length dt takes speeds
/// ~Δ/dt; the CFL step then shrinks and the next push is faster still (measured: 2.7 km/s
/// and escaping particles within 0.1 s of two overlapping blocks).
pub fn solve_density(
    inp: &SolverInput<'_>,
    start: Start<'_>,
    v: &mut [Vec3],
    buf: SolverBuffers<'_>,
) -> SolverResult {
    if inp.geo.periodic.is_periodic() {
        density_solve(inp.geo.periodic, inp, start, v, buf)
    } else {
        density_solve(Open, inp, start, v, buf)
    }
}

fn density_solve<I: Image>(
    img: I,
    inp: &SolverInput<'_>,
    start: Start<'_>,
    v: &mut [Vec3],
    buf: SolverBuffers<'_>,
) -> SolverResult {
    let dt = inp.dt;
    let res = Residual {
        error: |i, nb: Neighbours<'_>, v: &[Vec3A]| {
            density_start_error(inp, i) + dt * density_rate(img, inp, i, nb, v)
        },
        counted: |_: Neighbours<'_>| true,
        to_kappa: 1.0 / (dt * dt),
        error_scale: 1.0,
        existing: true,
    };
    iterate(img, inp, start, res, v, buf)
}

/// The part of the density solve's error that does not depend on the velocities:
/// min(ρᵢ/ρ0 − 1, `max_correction`), less what f32 positions do not resolve
/// ([`StepGeometry::correctable`]).
#[inline(always)]
fn density_start_error(inp: &SolverInput<'_>, i: usize) -> f32 {
    inp.geo
        .correctable((inp.density[i] / inp.rest_density - 1.0).min(inp.max_correction))
}

/// Divergence-free solve (Bender & Koschier 2017): iterate until the mean compressive
/// density rate times dt is below the tolerance. Particles with fewer than 20 neighbours
/// (the free surface) are left alone, as in SPlisHSPlasH. The raw errors are the density
/// rates Dρᵢ/Dt/ρ0 (1/s), of every particle.
pub fn solve_divergence(
    inp: &SolverInput<'_>,
    start: Start<'_>,
    v: &mut [Vec3],
    buf: SolverBuffers<'_>,
) -> SolverResult {
    if inp.geo.periodic.is_periodic() {
        divergence_solve(inp.geo.periodic, inp, start, v, buf)
    } else {
        divergence_solve(Open, inp, start, v, buf)
    }
}

fn divergence_solve<I: Image>(
    img: I,
    inp: &SolverInput<'_>,
    start: Start<'_>,
    v: &mut [Vec3],
    buf: SolverBuffers<'_>,
) -> SolverResult {
    let dt = inp.dt;
    let res = Residual {
        error: |i, nb: Neighbours<'_>, v: &[Vec3A]| density_rate(img, inp, i, nb, v),
        counted: |nb: Neighbours<'_>| nb.fluid.len() + nb.boundary.len() >= 20,
        to_kappa: 1.0 / dt,
        error_scale: dt,
        existing: false,
    };
    iterate(img, inp, start, res, v, buf)
}

/// How far [`settle_force_balance`] reduces the mean compression its first sweep finds.
const SETTLE_REDUCTION: f32 = 1.0e-3;

/// Converges the carried force-balance stiffness κᶠ of [`Start::ForceBalance`] with the
/// particles held where they are: relaxed projected Jacobi steps (as in the per-step
/// refinement) on "the non-pressure forces together with κᶠ compress nothing", each step an
/// update sweep and a rate sweep, until the mean compression they leave per step,
/// dt²·|rᵢ| (only rᵢ > 0 where κᶠᵢ = 0), is [`SETTLE_REDUCTION`] of the first sweep's or
/// `max_iterations` ran. `v` holds the start velocities plus dt times the non-pressure forces (the density
/// solve's input, left unchanged), `start_rate` the density rates before those forces.
/// Used when particles are added, so that a new block starts with its hydrostatic pressure
/// instead of building it over hundreds of steps. Returns the iterations run and the mean
/// compression left.
pub fn settle_force_balance(
    inp: &SolverInput<'_>,
    (start_rate, v): (&[f32], &[Vec3]),
    buf: SettleBuffers<'_, '_>,
    max_iterations: u32,
) -> (u32, f32) {
    if inp.geo.periodic.is_periodic() {
        settle(inp.geo.periodic, inp, (start_rate, v), buf, max_iterations)
    } else {
        settle(Open, inp, (start_rate, v), buf, max_iterations)
    }
}

/// What [`settle_force_balance`] writes: the carried κᶠ per particle (m²/s²), the wall
/// constraints with theirs, a velocity buffer and a per-particle scratch.
pub struct SettleBuffers<'a, 'w> {
    /// κᶠ per particle (m²/s²), refined in place.
    pub force: &'a mut [f32],
    /// The wall constraints of the step, if any sample is one.
    pub walls: Option<&'a mut WallSolve<'w>>,
    /// Velocity buffers (m/s).
    pub velocities: &'a mut SolveVelocities,
    /// Scratch, one per particle.
    pub next: &'a mut [f32],
}

fn settle<I: Image>(
    img: I,
    inp: &SolverInput<'_>,
    (start_rate, v): (&[f32], &[Vec3]),
    buf: SettleBuffers<'_, '_>,
    max_iterations: u32,
) -> (u32, f32) {
    let SettleBuffers {
        force,
        mut walls,
        velocities,
        next,
    } = buf;
    let n = v.len();
    assert!(force.len() == n && next.len() == n && start_rate.len() == n);
    let SolveVelocities {
        v: held,
        tmp: v_tmp,
    } = velocities;
    fill_lanes(v, held);
    let v = &held[..];
    v_tmp.resize(n, Vec3A::ZERO);
    let dt = inp.dt;
    let (mut mean, mut first) = (0.0f32, 0.0f32);
    for it in 0..max_iterations {
        let kappas = (&*force, walls.as_ref().map(|w| &*w.force));
        apply_stiffness(img, inp, kappas, 1.0, v, v_tmp);
        let pushed = &*v_tmp;
        let forces = &*force;
        let (mut sum, _) = inp.lists.par_map_stats(next, |i, nb| {
            let r = (density_rate(img, inp, i, nb, pushed) - start_rate[i]) / dt;
            let step = FORCE_BALANCE_RELAXATION * inp.factor[i] * r;
            let (k, left) = force_step(forces[i], step, r);
            (k, dt * dt * left)
        });
        let mut count = n;
        if let Some(w) = walls.as_mut() {
            let (ws, wc) = wall_force_steps(inp, pushed, w, 0.0);
            sum += ws;
            count += wc;
        }
        force.copy_from_slice(next);
        mean = if count > 0 {
            (sum / count as f64) as f32
        } else {
            0.0
        };
        if it == 0 {
            first = mean;
        }
        if mean <= SETTLE_REDUCTION * first {
            return (it + 1, mean);
        }
    }
    (max_iterations, mean)
}
