//! [`SphConfig`]: resolution, domain, solver tolerances and time stepping, with validation.

use bevy::math::Vec3;
use bevy::prelude::ReflectResource;
use bevy::prelude::Resource;
use bevy::reflect::Reflect;

use crate::error::{SphError, non_negative, positive};
use crate::kernel::{Kernel, KernelShape};

/// Axis-aligned simulation domain (m). Fluid particles more than h beyond it are removed and counted
/// as escaped; along a periodic axis they wrap around instead.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub struct Domain {
    /// Lowest corner (m).
    pub min: Vec3,
    /// Highest corner (m).
    pub max: Vec3,
    /// Periodic along x, y, z.
    pub periodic: [bool; 3],
}

impl Domain {
    /// The box `min..max` (m), not periodic.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self {
            min,
            max,
            periodic: [false; 3],
        }
    }

    /// The same domain, periodic along the axes given `true`.
    pub fn with_periodic(mut self, x: bool, y: bool, z: bool) -> Self {
        self.periodic = [x, y, z];
        self
    }

    /// Side lengths `max − min` (m).
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// Whether `p` lies in the box, faces included.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// How the viscous term (eq. 11) is integrated in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum ViscositySolver {
    /// Explicit where that is cheap, implicit where it is not: a step is solved implicitly
    /// when the CFL step is more than 10 times the explicit limit C·h²/ν0,max (2 times with
    /// [`PressureStart::ForceBalance`], whose carried pressure keeps the walls from taking up
    /// the weight in the implicit solve), so a very viscous fluid runs at the velocity-CFL
    /// step.
    #[default]
    Auto,
    /// Always explicit; the time step obeys dt ≤ C·h²/ν0,max.
    Explicit,
    /// Always implicit (backward Euler, conjugate gradients); no viscous time-step limit.
    Implicit,
}

/// Where each step's density (pressure) solve starts (eq. 28–33, Bender & Koschier 2017).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum PressureStart {
    /// SPlisHSPlasH's warm start: half of the last step's stiffness κ, kept only for the
    /// particles that are compressed at the step's start. Default. Fewest iterations where a
    /// large pressure persists from step to step (a deep column, a dam break).
    #[default]
    HalfWhereCompressed,
    /// κ = 0 at every step's start: each step's pressure is solved from its own density error
    /// alone. No stale pressure carries over, which keeps slow shear flows quiet: in a closed
    /// plane channel the warm start's κ, switched on and off by the sign of density errors far
    /// below the tolerance, feeds cross-stream velocity noise that grows as the lattice layers
    /// slide, and with it the measured shear rate of a Cross fluid. Costs more iterations where
    /// the pressure is large (see `docs/quiet_rest.md`, eighth session, for both).
    Cold,
    /// Starts from the stiffness κᶠ that balances the non-pressure forces (gravity,
    /// viscosity: in a resting liquid the hydrostatic pressure), carried whole from step to
    /// step. After the first sweep it adds half of what the last step's κ had above κᶠ where
    /// the particle is compressed now (the part that removed compression and divergence,
    /// carried as [`Self::HalfWhereCompressed`] carries the whole κ; nothing when the last
    /// solve needed only its fewest iterations), and sweeps again. κᶠ is refined once per
    /// step by a projected Jacobi step of its own system (the non-pressure forces and κᶠ
    /// together compress nothing), relaxed by ½, from the solve's first sweep, where the
    /// residual would compress the particle by more than 10⁻³θ within the step (elsewhere
    /// κᶠ is kept: refined at every residual it made rest unstable at small steps); when more
    /// than a tenth of the particles are new (a block is added) it is settled with the
    /// particles held (up to 2 000 sweeps, once). κᶠ does not depend on the time step. The
    /// implicit viscosity solve carries κᶠ's push beside gravity, so that at rest no viscous
    /// wall drag takes up the weight. With [`crate::KernelShape::WendlandC2`] and
    /// `wall_constraints` a resting tank stays at rest (water 1 m deep, Δ = 0.05 m: median
    /// 0.6 mm/s), where the ½ warm start rebuilds half of the hydrostatic pressure every step
    /// and the water rings; the dam break needs about as many sweeps (4.1 iterations and the
    /// carry's sweep, against 4.5 iterations). See `docs/quiet_rest.md`, tenth session.
    ///
    /// A particle expanded beyond θ (ρ < (1 − θ)ρ0) takes no more κᶠ, as the density solve
    /// counts compression only above ρ0; otherwise κᶠ would hold a liquid open where a gap
    /// closes.
    ForceBalance,
}

/// The discrete Laplacian of the viscous term (eq. 11's ∇·(μ∇v) part).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum ViscousLaplacian {
    /// Morris et al.'s (1997) pairwise form, cᵢⱼ(vᵢ − vⱼ) with
    /// cᵢⱼ ∝ |xᵢⱼ·∇Wᵢⱼ|/(|xᵢⱼ|² + 0.01h²). Default. Its factor on ∇²v depends on how the
    /// neighbours are arranged: about 0.99 on the particle lattice, 0.977 where a layer has slid
    /// half a spacing past the next, so a slow shear flow, whose layers keep sliding, feels a
    /// viscosity that changes along the run.
    #[default]
    Morris,
    /// Morris's form with each pair's coefficient scaled by xᵢⱼᵀC̄xᵢⱼ/|xᵢⱼ|², C̄ = ½(Cᵢ + Cⱼ)
    /// (Cᵢ for a wall sample), Cᵢ the symmetric tensor that makes the sum exact for quadratic
    /// fields in particle i's neighbourhood (fluid and wall); Morris's form where the
    /// neighbourhood is too sparse or one-sided (free surfaces). Applied in the explicit and
    /// the implicit viscous step, the friction pass's wall drag and the viscous loads on
    /// bodies alike. With `pressure_relaxation` ½ it keeps a sheared Cross channel within
    /// 1 % over 10 s, its error falling as the resolution grows, where Morris's form creeps by
    /// about 3 %. Costs one more pass over the neighbours per step (a 6 × 6 solve per
    /// particle; the dam break's viscosity pass about 2.4 times as long). Heat conduction keeps
    /// Morris's form.
    TensorCorrected,
}

/// Global settings of the fluid solver. Insert it before adding [`crate::SphPlugin`]
/// (or let the plugin insert the default). SI units throughout.
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct SphConfig {
    /// Particle spacing Δ (m). The kernel support radius is h = 2Δ (paper, Table 1).
    pub spacing: f32,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Simulation domain.
    pub domain: Domain,
    /// CFL factor λ: dt ≤ λ·Δ / v_max, at most 2; above 0.5 a wall-contact limit keeps
    /// particles from crossing static walls (`src/boundary/contact.rs`).
    pub cfl: f32,
    /// Viscous limit factor C of the explicit step: dt ≤ C·h²/ν_max.
    pub viscous_dt_factor: f32,
    /// Explicit, implicit, or chosen per step ([`ViscositySolver::Auto`]).
    pub viscosity_solver: ViscositySolver,
    /// Implicit viscosity: conjugate gradients stop at ‖r‖ ≤ this × ‖r0‖ (r0: the inviscid
    /// velocity's residual, dt times the explicit viscous acceleration), or after
    /// `max_viscosity_iterations` (the step then goes on with the last iterate).
    pub viscosity_tolerance: f32,
    /// Implicit viscosity: most conjugate-gradient iterations per step; default 200.
    pub max_viscosity_iterations: u32,
    /// Implicit viscosity: add the two-level (coarse) preconditioner to stiff solves
    /// (`src/non_pressure/viscosity/coarse.rs`); off, Jacobi alone.
    pub viscosity_coarse_correction: bool,
    /// Largest time step (s); default 5 ms. Each frame is split into the fewest equal
    /// substeps no longer than this, the CFL step and (for explicit viscosity) the viscous
    /// step.
    pub max_dt: f32,
    /// Smallest time step (s); default 1e-7. The stable step is never taken below it, but a
    /// frame that is not a whole number of such steps is covered by equal, shorter ones.
    pub min_dt: f32,
    /// Longest frame time accepted (s); a longer frame (a spike) is clamped to this.
    pub max_frame_time: f32,
    /// Most substeps per frame; past it the fluid runs slower than real time.
    pub max_substeps: u32,
    /// Wall-clock seconds the fluid may spend per frame (`None`: no limit, the default, which
    /// tests and offline runs need). Once spent, after at least one substep, the rest of the
    /// frame's time is dropped (counted in `SphDiagnostics::dropped_seconds`): the fluid runs
    /// slower than real time instead of stretching the frame (an interactive window).
    pub frame_budget: Option<f32>,
    /// Density solver tolerance θ: average density error (fraction, paper: 0.1 %).
    pub density_tolerance: f32,
    /// Divergence solver on (Bender & Koschier's DFSPH) and its tolerance: average
    /// |Dρ/Dt|·dt/ρ0 (fraction).
    pub divergence_solver: bool,
    /// Divergence solver tolerance: average |Dρ/Dt|·dt/ρ0 (fraction); default 0.1 %.
    pub divergence_tolerance: f32,
    /// Both solvers also stop only once the largest per-particle error is below
    /// `max_error_factor` × their tolerance. The paper and SPlisHSPlasH stop on the mean
    /// alone; the default 100 (a 10 % cap per particle at θ = 0.1 %) only catches isolated
    /// outliers. A smaller factor (e.g. 10) tightens the worst particle at about 1.3 more
    /// iterations per step in the dam break (measured 5.17 against 3.83).
    pub max_error_factor: f32,
    /// Largest existing compression ρ/ρ0 − 1 (fraction) one step's density solve removes;
    /// deeper overlaps (particles spawned into each other, violent impacts) are relaxed over
    /// several steps instead of in one explosive push.
    pub max_density_correction: f32,
    /// Samples of static lattice walls ([`crate::StaticBoundary`] with
    /// [`crate::boundary::BoundarySampling::Lattice`]) take part in both pressure solves as
    /// density constraints of their own, with their own stiffness (Band et al. 2018's
    /// pressure boundaries in DFSPH form, see `src/dfsph/walls.rs`), instead of mirroring
    /// each fluid particle's (Akinci et al. 2012). Default off. Collider samples keep the
    /// mirrored term either way, and so do lattice walls with Coulomb friction (for now, see
    /// the module).
    pub wall_constraints: bool,
    /// Shape of the smoothing kernel W (support h = 2Δ either way). Default: the paper's
    /// cubic B-spline. [`KernelShape::WendlandC2`] makes the pressurised cubic lattice a
    /// stable rest state (see [`KernelShape`]); a particle's volume is then 0.967Δ³. Choose
    /// it before spawning: boundary sample volumes are computed when a body is sampled.
    pub kernel: KernelShape,
    /// Where each step's density solve starts; default [`PressureStart::HalfWhereCompressed`].
    pub pressure_start: PressureStart,
    /// Relaxation ω, 0 < ω ≤ 1, of the density solve's iterations that run with the mean
    /// error already within `density_tolerance` (those `min_pressure_iterations` or
    /// `max_error_factor` ask for): their stiffness update (eq. 29's Jacobi step
    /// δκᵢ = αᵢ(ρ*ᵢ/ρ0 − 1)/dt²) is taken ω times. Iterations above the tolerance always take
    /// the whole update. Default 1 (Bender & Koschier's solve); ½ for slow shear flows.
    ///
    /// Why ½ there: on the particle lattice (cubic B-spline, h = 2Δ) the solve's operator,
    /// relative to its Jacobi diagonal αᵢ, reaches 2.82 for density-error modes 3–6 Δ long,
    /// so the whole update amplifies them up to 1.8 times per iteration (Jacobi needs
    /// ω·2.82 < 2, ω < 0.71; `docs/experiments/jacobi_symbol.py`). In a slow shear flow the
    /// sliding lattice layers make such errors far below the tolerance, every step's mandatory
    /// iterations drive them, and the cross-stream noise grows and raises the measured shear
    /// rate of a shear-thinning fluid (a Cross channel ran up to 18 % fast; 0.75 still let it
    /// grow, ½ keeps it at 1e-3). Why not by default: at rest under gravity the warm start
    /// keeps ½κ and the relaxed mandatory iterations rebuild only part of the rest, so the
    /// stored pressure runs low; a tank's load read 8.9 % over the weight and a plate's 7.3 %
    /// under it (`docs/quiet_rest.md`, ninth session).
    pub pressure_relaxation: f32,
    /// The viscous term's discrete Laplacian; default [`ViscousLaplacian::Morris`].
    pub viscous_laplacian: ViscousLaplacian,
    /// Iteration bounds of both solvers.
    pub min_pressure_iterations: u32,
    /// Most iterations of the density solve; default 100.
    pub max_pressure_iterations: u32,
    /// Most iterations of the divergence solve; default 100.
    pub max_divergence_iterations: u32,
    /// Numerical speed of sound c_s (m/s) of the boundary artificial viscosity (eq. 18),
    /// used only by bodies with [`crate::SphBoundary::artificial_viscosity`] > 0.
    pub sound_speed: f32,
    /// Steps between z-order re-sorts of the particle arrays.
    pub sort_interval: u32,
    /// Worker threads of the fluid's own rayon pool (`None`, the default: rayon's global
    /// pool). Either way each frame's substeps run on a pool worker, so that the parallel
    /// passes split from inside the pool instead of each waking the pool from the outside
    /// (butter, 5 202 particles: 10.4 ms per step in a 2-thread pool against 14.4 called
    /// from the main thread). `Some(1)` leaves the other cores to the rest of the app, e.g.
    /// a software renderer.
    pub threads: Option<usize>,
}

impl Default for SphConfig {
    fn default() -> Self {
        Self {
            spacing: 0.05,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            domain: Domain::new(Vec3::splat(-10.0), Vec3::splat(10.0)),
            cfl: 0.4,
            viscous_dt_factor: 0.005,
            viscosity_solver: ViscositySolver::Auto,
            viscosity_tolerance: 1.0e-4,
            max_viscosity_iterations: 200,
            viscosity_coarse_correction: true,
            max_dt: 5.0e-3,
            min_dt: 1.0e-7,
            max_frame_time: 0.1,
            max_substeps: 400,
            frame_budget: None,
            density_tolerance: 1.0e-3,
            divergence_solver: true,
            divergence_tolerance: 1.0e-3,
            max_error_factor: 100.0,
            max_density_correction: 0.05,
            wall_constraints: false,
            kernel: KernelShape::CubicSpline,
            pressure_start: PressureStart::HalfWhereCompressed,
            pressure_relaxation: 1.0,
            viscous_laplacian: ViscousLaplacian::Morris,
            min_pressure_iterations: 2,
            max_pressure_iterations: 100,
            max_divergence_iterations: 100,
            sort_interval: 16,
            threads: None,
            sound_speed: 20.0,
        }
    }
}

impl SphConfig {
    /// Kernel support radius h = 2Δ (m).
    pub fn support_radius(&self) -> f32 {
        2.0 * self.spacing
    }

    /// The smoothing kernel of [`Self::kernel`]'s shape with support h = 2Δ.
    pub fn smoothing_kernel(&self) -> Kernel {
        Kernel::new(self.kernel, self.support_radius())
    }

    /// Rest volume of one particle (m³): Δ³ for the cubic B-spline, 1/ΣW over a full cubic
    /// lattice for Wendland C2 (see [`KernelShape`]).
    pub fn particle_volume(&self) -> f32 {
        self.smoothing_kernel().particle_volume(self.spacing)
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SphError> {
        positive("spacing", self.spacing)?;
        if !self.gravity.is_finite() {
            return Err(SphError::param(
                "gravity",
                f64::NAN,
                "every component must be finite",
            ));
        }
        let d = &self.domain;
        if !(d.min.is_finite() && d.max.is_finite()) {
            return Err(SphError::param("domain", f64::NAN, "bounds must be finite"));
        }
        let size = d.size();
        let min_size = size.min_element();
        if min_size < 2.0 * self.support_radius() {
            return Err(SphError::param(
                "domain",
                min_size as f64,
                "every side must be at least two kernel supports (4 × spacing) long",
            ));
        }
        let cells = crate::neighbours::Grid::cell_count(d, self.support_radius());
        if cells > 5.0e7 {
            return Err(SphError::param(
                "domain",
                cells,
                "too many grid cells for this spacing (at most 5e7): shrink the domain or coarsen the spacing",
            ));
        }
        positive("sound_speed", self.sound_speed)?;
        positive("cfl", self.cfl)?;
        if self.cfl > 2.0 {
            return Err(SphError::param("cfl", self.cfl as f64, "must be <= 2"));
        }
        positive("viscous_dt_factor", self.viscous_dt_factor)?;
        positive("viscosity_tolerance", self.viscosity_tolerance)?;
        if self.max_viscosity_iterations == 0 {
            return Err(SphError::param(
                "max_viscosity_iterations",
                0.0,
                "must be >= 1",
            ));
        }
        positive("max_dt", self.max_dt)?;
        positive("min_dt", self.min_dt)?;
        if self.min_dt > self.max_dt {
            return Err(SphError::param(
                "min_dt",
                self.min_dt as f64,
                "must not exceed max_dt",
            ));
        }
        positive("max_frame_time", self.max_frame_time)?;
        if let Some(b) = self.frame_budget {
            positive("frame_budget", b)?;
        }
        if self.threads == Some(0) {
            return Err(SphError::param(
                "threads",
                0.0,
                "must be >= 1 (None: the global pool)",
            ));
        }
        if self.max_substeps == 0 {
            return Err(SphError::param("max_substeps", 0.0, "must be >= 1"));
        }
        positive("density_tolerance", self.density_tolerance)?;
        positive("divergence_tolerance", self.divergence_tolerance)?;
        positive("max_error_factor", self.max_error_factor)?;
        positive("max_density_correction", self.max_density_correction)?;
        positive("pressure_relaxation", self.pressure_relaxation)?;
        if self.pressure_relaxation > 1.0 {
            return Err(SphError::param(
                "pressure_relaxation",
                self.pressure_relaxation as f64,
                "must be <= 1",
            ));
        }
        if self.max_error_factor < 1.0 {
            return Err(SphError::param(
                "max_error_factor",
                self.max_error_factor as f64,
                "must be >= 1 (the largest error cannot be below the mean)",
            ));
        }
        if self.max_pressure_iterations == 0 || self.max_divergence_iterations == 0 {
            return Err(SphError::param(
                "max_pressure_iterations",
                0.0,
                "iteration caps must be >= 1",
            ));
        }
        if self.min_pressure_iterations > self.max_pressure_iterations {
            return Err(SphError::param(
                "min_pressure_iterations",
                self.min_pressure_iterations as f64,
                "must not exceed max_pressure_iterations",
            ));
        }
        if self.sort_interval == 0 {
            return Err(SphError::param("sort_interval", 0.0, "must be >= 1"));
        }
        non_negative("gravity magnitude", self.gravity.length())?;
        Ok(())
    }
}

/// [`SphConfig::validate`] of the configuration as it is now: the plugin validates the
/// configuration once each time it changes (in [`crate::SphFrameSystems::Setup`], and again
/// before the substeps if it changed in between) and its systems read this instead.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct ConfigCheck {
    /// Why the configuration is invalid; `None` when it is valid.
    pub(crate) error: Option<SphError>,
}

impl ConfigCheck {
    /// Why the configuration is invalid; `None` when it is valid.
    pub fn error(&self) -> Option<&SphError> {
        self.error.as_ref()
    }

    /// Whether the configuration is valid.
    pub fn is_ok(&self) -> bool {
        self.error.is_none()
    }
}

/// Validates the configuration into [`ConfigCheck`]; runs when it changed.
pub(crate) fn check_config(
    config: bevy::prelude::Res<SphConfig>,
    mut check: bevy::prelude::ResMut<ConfigCheck>,
) {
    let error = config.validate().err();
    if check.error != error {
        check.error = error;
    }
}
