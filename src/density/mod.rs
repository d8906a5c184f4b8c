//! Density with fluid and boundary contributions (eq. 16) and the DFSPH factor αᵢ.

use bevy::math::{Vec3, Vec3A};

use crate::boundary::BoundarySamples;
use crate::kernel::Kernel;
use crate::neighbours::{Image, NeighbourLists, Neighbours, Periodic};

pub(crate) mod systems;

/// Geometry shared by every pass of one step: kernel, periodic images, rest volume.
#[derive(Clone, Copy, Debug)]
pub struct StepGeometry {
    /// The smoothing kernel ([`crate::SphConfig::kernel`]) at support h = 2Δ.
    pub kernel: Kernel,
    /// Minimum-image wrapping along the domain's periodic axes.
    pub periodic: Periodic,
    /// Rest volume of a fluid particle V = m/ρ0 (m³): Δ³ for the cubic B-spline.
    pub fluid_volume: f32,
    /// Smallest denominator of the DFSPH factor (1/m²), see [`density_and_factor`].
    pub min_factor_denominator: f32,
    /// The reported pressure's factor: the particle arrangement's gradient moment (with
    /// Wendland C2 the lattice's, [`crate::kernel::Kernel::lattice_gradient_moment`]; 1 with
    /// the cubic B-spline).
    pub pressure_moment: f32,
    /// Particle spacing Δ (m).
    pub spacing: f32,
    /// The existing compression ρ/ρ0 − 1 (fraction) up to which the density solve leaves a
    /// particle alone: what f32 positions resolve, see [`Self::with_position_extent`].
    pub compression_floor: f32,
}

/// What a pass of one step reads about the step itself: its neighbour lists and geometry,
/// its length and the fluid's rest density.
#[derive(Clone, Copy, Debug)]
pub struct StepView<'a> {
    /// Neighbour lists of the step.
    pub lists: &'a NeighbourLists,
    /// Kernel, periodic images, rest volume and spacing.
    pub geo: &'a StepGeometry,
    /// Time step (s).
    pub dt: f32,
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
}

impl StepView<'_> {
    /// Mass of a particle, ρ0·Δ³ (kg).
    pub fn particle_mass(&self) -> f32 {
        self.rest_density * self.geo.fluid_volume
    }
}

/// The fluid particles' state a pass reads: positions, velocities, densities.
#[derive(Clone, Copy, Debug)]
pub struct FluidView<'a> {
    /// Positions (m).
    pub x: &'a [Vec3],
    /// Velocities (m/s).
    pub v: &'a [Vec3],
    /// Densities (kg/m³).
    pub density: &'a [f32],
}

impl StepGeometry {
    /// For particles at `spacing` Δ (m), V = [`Kernel::particle_volume`] (Δ³ for the cubic
    /// B-spline).
    pub fn new(kernel: Kernel, periodic: Periodic, spacing: f32) -> Self {
        let fluid_volume = kernel.particle_volume(spacing);
        Self {
            kernel,
            periodic,
            fluid_volume,
            min_factor_denominator: min_factor_denominator(&kernel, spacing),
            pressure_moment: pressure_moment(&kernel, spacing),
            spacing,
            compression_floor: 0.0,
        }
    }

    /// The geometry for positions of magnitude up to `extent` (m; the domain's largest
    /// coordinate): sets [`Self::compression_floor`] to
    /// [`RESOLUTION_ROUNDINGS`]·ε·`extent`/Δ, ε = 2⁻²³ the f32 rounding. A density computed
    /// from f32 positions carries noise of that order (a few 1e-6 of ρ0 at 1 m and
    /// Δ = 0.1 m), and the density solve removes an existing compression within one step,
    /// with a stiffness ∝ 1/dt²: corrected, that noise becomes velocities of about
    /// ε·`extent`/dt, which a liquid at rest keeps (measured, a floor of water 1 m deep,
    /// Δ = 0.1 m, dt = 1e-4 s, Wendland C2: a median 0.28 mm/s from the first frames on and a
    /// surface rising 0.5 mm/s; 7.7 mm/s with the tank at x = z = 16 m; with the floor
    /// 0.01 mm/s at 0.6 s, from where a slower mode of the small step grows back to 0.3 mm/s
    /// by 2 s, and 0.14 mm/s at 16 m; see `docs/quiet_rest.md`, eleventh session). Not in
    /// Bender & Koschier 2017; SPlisHSPlasH has a double-precision build
    /// (`USE_DOUBLE_PRECISION`).
    pub fn with_position_extent(mut self, extent: f32) -> Self {
        self.compression_floor = RESOLUTION_ROUNDINGS * f32::EPSILON * extent.abs() / self.spacing;
        self
    }

    /// The part of an existing compression `c` = ρ/ρ0 − 1 (already capped) that the density
    /// solve removes: `c` less [`Self::compression_floor`] when compressed, `c` otherwise.
    #[inline(always)]
    pub fn correctable(&self, c: f32) -> f32 {
        c - c.clamp(0.0, self.compression_floor)
    }
}

/// How many units ε·L/Δ [`StepGeometry::compression_floor`] spans (measured in the rest case
/// of [`StepGeometry::with_position_extent`], L = 1.5 m: with a floor of 1e-6 of ρ0, 0.56
/// units, the median is back to 0.22 mm/s at 0.6 s; with 1e-5, 5.6 units, it is 0.01 mm/s
/// there).
pub const RESOLUTION_ROUNDINGS: f32 = 8.0;

/// The reported pressure's factor: the lattice gradient moment
/// ([`crate::kernel::Kernel::lattice_gradient_moment`]) with Wendland C2, whose pressurised
/// cubic lattice is a rest state, so that resting particles stay on it (measured: water at
/// rest reads ρ0·g·depth within 0.5 % with it, 5.3 % high without); 1 with the cubic
/// B-spline, whose lattice buckles under pressure into a packing with another moment
/// (measured on the viscous column of `tests/hydrostatic.rs`: the slope 2.7 % high without the
/// lattice's 1.020, 4.7 % with it).
fn pressure_moment(kernel: &Kernel, dx: f32) -> f32 {
    match kernel.shape() {
        crate::kernel::KernelShape::WendlandC2 => kernel.lattice_gradient_moment(dx),
        crate::kernel::KernelShape::CubicSpline => 1.0,
    }
}

/// A quarter of Σⱼ |V∇Wᵢⱼ|² over a full lattice of spacing Δ (1/m²).
fn min_factor_denominator(kernel: &Kernel, dx: f32) -> f32 {
    let volume = kernel.particle_volume(dx);
    let sum: f64 = kernel
        .lattice_offsets(dx)
        .filter(|d| *d != Vec3::ZERO)
        .map(|d| (kernel.grad(d) * volume).length_squared() as f64)
        .sum();
    (0.25 * sum) as f32
}

/// What [`density_and_factor`] can also compute, in the same sweep, for the solves that
/// follow it in the step (so that they need no sweep of their own to start).
pub struct StartRates<'a> {
    /// Fluid velocities at the start of the step (m/s); the samples' are theirs.
    pub v: &'a [Vec3],
    /// Gravity (m/s²), the step (s) and the density solve's cap on the existing
    /// compression ([`crate::SphConfig::max_density_correction`]).
    pub gravity: Vec3,
    /// Time step (s).
    pub dt: f32,
    /// Cap on the existing compression ρ/ρ0 − 1 that one density solve removes (fraction).
    pub max_correction: f32,
    /// Out: Dρᵢ/Dt/ρ0 = Σⱼ V(vᵢ − vⱼ)·∇Wᵢⱼ + Σ_k V_k(vᵢ − v_k)·∇W_ik at `v` (1/s): the
    /// divergence solve's start error.
    pub rate: &'a mut [f32],
    /// Out: min(ρᵢ/ρ0 − 1, cap) + dt²·g·Σ_k V_k∇W_ik: the density solve's start error, less
    /// dt × the density rate, for velocities that have gained dt·g (gravity changes the rate
    /// only against the boundary) and whatever else the rate says.
    pub gate_base: &'a mut [f32],
}

/// Eq. 16 divided by ρ0, with Ψ = ρ0·V_b (eq. 15):
/// ρᵢ/ρ0 = V·W(0) + Σⱼ V·Wᵢⱼ + Σ_k V_k·W_ik, and the DFSPH factor
/// αᵢ = 1 / max(|Σⱼ V∇Wᵢⱼ + Σ_k V_k∇W_ik|² + Σⱼ |V∇Wᵢⱼ|², D_min) (m²),
/// the paper's eq. 33 without the density error term (Bender & Koschier 2017, eq. 9, in
/// volume form; zero for a particle without neighbours).
///
/// Departure: the floor D_min ([`StepGeometry::min_factor_denominator`], a quarter of the
/// second sum over a full lattice) is not in Bender & Koschier (nor in SPlisHSPlasH). Without
/// it a particle whose only neighbours are walls on opposite sides (a gap under a car in the
/// debris flow, 1.6 Δ high) has a gradient sum that nearly cancels and a factor 25 times an
/// interior particle's: such a particle was shot down at 52 m/s, then 404 m/s, through the
/// ground. With it the factor is at most 4 times the interior one's; a particle with a fuller
/// neighbourhood (a denominator above a quarter of the interior one) is unaffected.
///
/// Writes `density` (kg/m³) and `factor`, and with `rates` the [`StartRates`] outputs.
pub fn density_and_factor(
    step: StepView<'_>,
    x: &[Vec3A],
    samples: &BoundarySamples,
    density: &mut [f32],
    factor: &mut [f32],
    rates: Option<StartRates<'_>>,
) {
    let StepView {
        lists,
        geo,
        rest_density,
        ..
    } = step;
    match rates {
        None => lists.par_map2(density, factor, |i, nb| {
            let t = terms::<false>(lists, geo, x, samples, &[], i, nb);
            ((t.rho * rest_density as f64) as f32, t.alpha)
        }),
        Some(r) => {
            let (g, dt, cap) = (r.gravity, r.dt, r.max_correction);
            lists.par_map4((density, factor, r.rate, r.gate_base), |i, nb| {
                let t = terms::<true>(lists, geo, x, samples, r.v, i, nb);
                let compression = geo.correctable((t.rho as f32 - 1.0).min(cap));
                (
                    (t.rho * rest_density as f64) as f32,
                    t.alpha,
                    t.rate,
                    compression + dt * dt * g.dot(t.boundary_gradient),
                )
            })
        }
    }
}

/// One particle's sums for [`density_and_factor`].
struct Terms {
    /// ρᵢ/ρ0.
    rho: f64,
    alpha: f32,
    rate: f32,
    /// Σ_k V_k∇W_ik (1/m).
    boundary_gradient: Vec3,
}

/// `v` (fluid velocities) is read only with `RATE`.
#[inline(always)]
fn terms<const RATE: bool>(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    x: &[Vec3A],
    samples: &BoundarySamples,
    v: &[Vec3],
    i: usize,
    nb: Neighbours<'_>,
) -> Terms {
    // Checked here, read per pair without a bounds check (`v` only with `RATE`).
    let xj = lists.fluid_view(x);
    let vj = RATE.then(|| lists.fluid_view(v));
    let (xb, volb, vb) = (
        lists.boundary_view(&samples.position_a),
        lists.boundary_view(&samples.volume),
        lists.boundary_view(if RATE {
            &samples.velocity
        } else {
            &samples.position
        }),
    );
    let k = &geo.kernel;
    let vol = geo.fluid_volume;
    let xi = x[i];
    let vi = if RATE { Vec3A::from(v[i]) } else { Vec3A::ZERO };
    let mut rho = vol as f64 * k.w_zero() as f64;
    let mut sum = Vec3A::ZERO;
    // Σ|∇W|² and the rate per axis, added up after the loop.
    let mut sum2 = Vec3A::ZERO;
    let mut sum_w = 0.0f32;
    let mut rate = Vec3A::ZERO;
    for ((&j, &w), &g) in nb.fluid.iter().zip(nb.fluid_w).zip(nb.fluid_g) {
        let grad = geo.periodic.delta_a(xi, xj.get(j)) * g;
        sum_w += w;
        sum += grad;
        sum2 += grad * grad;
        if let Some(vj) = &vj {
            rate += (vi - Vec3A::from(vj.get(j))) * grad;
        }
    }
    rho += (vol * sum_w) as f64;
    let mut sum = sum * vol;
    let sum2 = sum2.element_sum() * (vol * vol);
    let mut rate = rate.element_sum() * vol;
    let mut sum_b = 0.0f32;
    let mut boundary_gradient = Vec3A::ZERO;
    let mut rate_b = Vec3A::ZERO;
    for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
        let grad = geo.periodic.delta_a(xi, xb.get(b)) * g;
        let vk = volb.get(b);
        sum_b += vk * w;
        boundary_gradient += grad * vk;
        if RATE {
            rate_b += (vi - Vec3A::from(vb.get(b))) * grad * vk;
        }
    }
    rate += rate_b.element_sum();
    sum += boundary_gradient;
    rho += sum_b as f64;
    let denom = sum.length_squared() + sum2;
    let alpha = if denom > 1e-9 / (k.support() * k.support()) {
        1.0 / denom.max(geo.min_factor_denominator)
    } else {
        0.0
    };
    Terms {
        rho,
        alpha,
        rate,
        boundary_gradient: boundary_gradient.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Domain;
    use crate::neighbours::Grid;

    const DX: f32 = 0.1;

    fn domain() -> Domain {
        Domain::new(Vec3::ZERO, Vec3::splat(2.0))
    }

    /// Δ = 0.1 m, h = 2Δ, in a 2 m domain.
    fn geometry() -> StepGeometry {
        StepGeometry::new(Kernel::cubic(2.0 * DX), Periodic::new(&domain()), DX)
    }

    /// α of one particle among fluid particles `fluid` and boundary samples `walls` (volume
    /// Δ³ each).
    fn factor_of(particle: Vec3, fluid: &[Vec3], walls: &[Vec3]) -> f32 {
        let (dx, domain, geo) = (DX, domain(), geometry());
        let kernel = geo.kernel;
        let mut x = vec![particle];
        x.extend_from_slice(fluid);
        let (mut grid, mut wall_grid) = (
            Grid::new(&domain, kernel.support()),
            Grid::new(&domain, kernel.support()),
        );
        grid.build(&x);
        wall_grid.build(walls);
        let mut lists = NeighbourLists::default();
        lists.build(&x, &grid, &[&wall_grid], &kernel, &geo.periodic);
        let volumes = vec![dx * dx * dx; walls.len()];
        let (mut density, mut factor) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let samples = BoundarySamples {
            position: walls.to_vec(),
            position_a: walls.iter().map(|&p| p.into()).collect(),
            volume: volumes,
            ..Default::default()
        };
        density_and_factor(
            StepView {
                lists: &lists,
                geo: &geo,
                dt: 0.0,
                rest_density: 1000.0,
            },
            &x.iter().map(|&p| p.into()).collect::<Vec<Vec3A>>(),
            &samples,
            &mut density,
            &mut factor,
            None,
        );
        factor[0]
    }

    /// A particle whose only neighbours are two walls on opposite sides (0.72 Δ below, 0.92 Δ
    /// above: the gap under a car in the debris flow) keeps a factor at most 4 times that of a
    /// particle inside the fluid, which the floor leaves as it was. Without the floor the two
    /// walls' gradient sums nearly cancel: 25 times.
    #[test]
    fn factor_stays_bounded_between_two_walls() {
        let dx = DX;
        let plane = |y: f32| {
            (0..13).flat_map(move |i| {
                (0..13).map(move |k| Vec3::new(0.4 + i as f32 * dx, y, 0.4 + k as f32 * dx))
            })
        };
        let centre = Vec3::new(1.0, 1.0, 1.0);
        let walls: Vec<Vec3> = plane(1.0 - 0.72 * dx)
            .chain(plane(1.0 + 0.92 * dx))
            .collect();
        let gap = factor_of(centre, &[], &walls);
        // Interior reference: the same particle inside a lattice of fluid.
        let fluid: Vec<Vec3> = geometry()
            .kernel
            .lattice_offsets(dx)
            .filter(|d| *d != Vec3::ZERO)
            .map(|d| centre + d)
            .collect();
        let interior = factor_of(centre, &fluid, &[]);
        println!("factor between two walls {gap:.3e} m², inside the fluid {interior:.3e} m²");
        assert!(interior > 0.0 && gap > 0.0);
        assert!(
            gap <= 4.001 * interior,
            "gap {gap} against interior {interior}"
        );
        // The floor is a quarter of the interior particle's denominator.
        let ratio = interior * geometry().min_factor_denominator;
        assert!(
            (ratio - 0.25).abs() < 1e-3,
            "interior factor × floor = {ratio}"
        );
    }
}
