//! A water column at rest in a closed tank: hydrostatic pressure, density error, height drift.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::*;

const DX: f32 = 0.05;
const H: f32 = 1.0;
/// Settling time of the start lattice (s) before drift is measured.
const SETTLE: f64 = 3.0;

fn column_app() -> App {
    let tank = Vec3::new(0.5, 1.5, 0.5);
    let config = SphConfig {
        spacing: DX,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    };
    let mut app = build_app(config);
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(tank.x, H, tank.z),
        FluidMaterial::newtonian(1000.0, 0.05),
    ));
    app
}

/// The interior pressure slope: particles at least `h` from the walls and the surface.
fn pressure_slope(p: &FluidParticles, h: f32) -> f64 {
    let (slope, inside) = bevy_viscous_sph::testing::pressure_slope(
        p,
        Vec3::splat(h),
        Vec3::new(0.5 - h, H - h, 0.5 - h),
    );
    assert!(inside > 20, "{inside} particles inside the column");
    slope
}

fn mean_height(p: &FluidParticles) -> f64 {
    p.positions().iter().map(|x| x.y as f64).sum::<f64>() / p.len() as f64
}

/// A 1 m column of a viscous liquid (ν = 0.05 m²/s, so the settling of the cubic start
/// lattice is damped) in a closed tank with lattice walls. After settling for 3 s and then
/// 3 s more: the interior pressure slope, averaged over those 3 s, within 3 % of ρ0·g,
/// mean density error of the run ≤ 0.1 %, mean height drift over the first 2 s ≤ 0.1 % of the
/// column height, speeds below 3 % of √(gH), and particle count and mass unchanged.
#[test]
fn hydrostatic_column_at_rest() {
    let mut app = column_app();
    start(&mut app);
    let p0 = particles(&app);
    // The cubic start lattice settles into the wall lattice's hollows in the first second
    // (a one-off drop of about 0.4 spacing at the floor); drift is measured after that.
    run_until(&mut app, SETTLE);
    let h0 = mean_height(&particles(&app));
    let config = app.world().resource::<SphConfig>().clone();

    // Least-squares slope of p against y over particles at least h from every wall and from
    // the surface, averaged over every frame of the 3 s after settling. DFSPH pressures
    // carry step-to-step noise at the 0.1 % tolerance: one frame's slope lies within ±5 %,
    // and a mean over one second moved by 1.5 % with the rounding of the density sums.
    let h = config.support_radius();
    let mut slopes = Vec::new();
    let mut drift = None;
    while diagnostics(&app).simulated_seconds < SETTLE + 3.0 - 1e-9 {
        app.update();
        slopes.push(pressure_slope(&particles(&app), h));
        if drift.is_none() && diagnostics(&app).simulated_seconds >= SETTLE + 2.0 - 1e-9 {
            drift = Some(((mean_height(&particles(&app)) - h0) / H as f64).abs());
        }
    }
    let drift = drift.unwrap();
    let slope = slopes.iter().sum::<f64>() / slopes.len() as f64;
    let spread = slopes.iter().map(|s| (s - slope).abs()).fold(0.0, f64::max);
    let d = diagnostics(&app);
    let p = particles(&app);
    assert_eq!(p.len(), p0.len());
    assert_eq!(p.total_mass(&config), p0.total_mass(&config));
    let expected = -1000.0 * 9.81;
    let slope_err = ((slope - expected) / expected).abs();
    println!(
        "pressure slope {slope:.1} Pa/m over {} frames (expected {expected:.1}, error {:.2} %, largest frame deviation {spread:.0}), avg density error {:.4} %, max {:.4} %, height drift {:.4} %, max speed {:.2e} m/s, avg iterations {:.2}",
        slopes.len(),
        slope_err * 100.0,
        d.avg_density_error() * 100.0,
        d.max_density_error * 100.0,
        drift * 100.0,
        d.last.max_speed,
        d.avg_pressure_iterations()
    );
    // The column is not at rest (issue 16: speeds of 3–5 cm/s), and the mean slope depends on
    // the packing its start lattice settles into: 0.89 % to 2.77 % across variants of the
    // viscous term that are equal for a fluid at rest (with and without the stress's (∇v)ᵀ
    // part at fluid and wall pairs, docs/design.md). The quiet-rest issue asks for 1 %.
    assert!(slope_err < 0.03, "pressure slope {slope} vs {expected}");
    assert!(
        d.avg_density_error() <= 1.0e-3,
        "avg density error {}",
        d.avg_density_error()
    );
    assert!(drift <= 1.0e-3, "height drift {drift}");
    assert!(
        d.last.max_speed < 0.03 * (9.81f32 * H).sqrt(),
        "speed {}",
        d.last.max_speed
    );
    assert_clean(&app);
}

/// Water `depth` deep (m) at rest in a closed tank of lattice walls `tank` large from the
/// domain's lower corner, started: the app and the tank's entity (which records its `FluidForces`).
fn water_tank(config: SphConfig, tank: Vec3, depth: f32) -> (App, Entity) {
    liquid_tank(config, tank, depth, (FluidMaterial::water(), 0.0))
}

/// [`water_tank`] with a liquid of `material`, the block settling for `settle` seconds
/// (`FluidBlock::settled`).
fn liquid_tank(
    config: SphConfig,
    tank: Vec3,
    depth: f32,
    (material, settle): (FluidMaterial, f32),
) -> (App, Entity) {
    let origin = config.domain.min;
    let mut app = build_app(config);
    let walls = bevy_viscous_sph::testing::liquid_in_tank_at(
        &mut app,
        origin,
        tank,
        depth,
        (material, settle),
    );
    start(&mut app);
    (app, walls)
}

/// The median and the largest particle speed (m/s).
fn median_and_largest_speed(p: &FluidParticles) -> (f32, f32) {
    let mut speeds: Vec<f32> = p.velocities().iter().map(|v| v.length()).collect();
    speeds.sort_by(f32::total_cmp);
    (speeds[speeds.len() / 2], speeds[speeds.len() - 1])
}

/// Water (ν = 1e-6 m²/s) 1 m deep at rest in a closed 1 × 1.5 × 1 m tank of lattice walls,
/// Δ = 0.1 m, dt = 5 ms, for 2 s: the speeds (median of each frame, then its largest and its
/// mean over 0.5–2 s), the free surface's drift and the tank's load.
fn water_at_rest(wall_constraints: bool) -> (f32, f32, f32, f32) {
    let (dx, depth) = (0.1f32, 1.0f32);
    let tank = Vec3::new(1.0, 1.5, 1.0);
    let config = SphConfig {
        spacing: dx,
        domain: Domain::new(Vec3::ZERO, tank),
        min_dt: 5.0e-3,
        max_dt: 5.0e-3,
        wall_constraints,
        ..default()
    };
    let (mut app, walls) = water_tank(config, tank, depth);
    let top = |p: &FluidParticles| p.positions().iter().map(|x| x.y).fold(f32::MIN, f32::max);
    let surface0 = top(&particles(&app));
    let (mut max_median, mut sum_median, mut frames, mut drift) = (0.0f32, 0.0f32, 0, 0.0f32);
    let mut load = 0.0f32;
    while diagnostics(&app).simulated_seconds < 2.0 - 1e-9 {
        app.update();
        if diagnostics(&app).simulated_seconds < 0.5 {
            continue;
        }
        let p = particles(&app);
        let (median, _) = median_and_largest_speed(&p);
        max_median = max_median.max(median);
        sum_median += median;
        frames += 1;
        drift = drift.max((top(&p) - surface0).abs());
        load += -app.world().get::<FluidForces>(walls).unwrap().force.y;
    }
    let p = particles(&app);
    let weight = p.len() as f32 * dx.powi(3) * 1000.0 * 9.81;
    assert_clean(&app);
    (
        max_median,
        sum_median / frames as f32,
        drift,
        (load / frames as f32 - weight) / weight,
    )
}

/// Lattice wall samples as density constraints (`SphConfig::wall_constraints`) against
/// Akinci's mirrored wall term, on water at rest (issue 16, cause A of docs/quiet_rest.md):
/// with them the particles beside the walls are held and the column does not sink into the
/// walls. Measured: the median speed over 0.5–2 s 281 → 86 mm/s on average (largest 324 →
/// 100 mm/s), the surface drift 53 → 19 mm, the tank's load +0.02 % and +0.05 % of the
/// weight. Asserted: the mean median speed at most half of the mirrored term's, the surface
/// drift at most half, the tank's load the water's weight within 0.5 % both ways (with the
/// constraints their reaction is part of it). The
/// still-moving column is issue 16's open part (the cubic lattice under pressure buckles,
/// cause B), so no absolute bound on the speeds here.
#[test]
fn wall_constraints_keep_water_at_rest_better_than_the_mirrored_wall() {
    let (max_a, mean_a, drift_a, load_a) = water_at_rest(false);
    let (max_c, mean_c, drift_c, load_c) = water_at_rest(true);
    println!(
        "water at rest, 0.5–2 s: median speed largest {:.1} → {:.1} mm/s, mean {:.1} → {:.1} mm/s; surface drift {:.1} → {:.1} mm; tank load {:+.3} % → {:+.3} % of the weight (mirrored wall term → wall constraints)",
        max_a * 1e3,
        max_c * 1e3,
        mean_a * 1e3,
        mean_c * 1e3,
        drift_a * 1e3,
        drift_c * 1e3,
        load_a * 100.0,
        load_c * 100.0
    );
    assert!(
        mean_c <= 0.5 * mean_a,
        "median speed {mean_c} against {mean_a}"
    );
    assert!(
        drift_c <= 0.5 * drift_a,
        "surface drift {drift_c} against {drift_a}"
    );
    assert!(load_a.abs() <= 5.0e-3, "tank load {load_a}");
    assert!(load_c.abs() <= 5.0e-3, "tank load {load_c}");
}

/// Water filling a closed 1 × 1.5 × 1 m tank of lattice walls to its lid (no free surface),
/// Δ = 0.1 m, wall constraints on, dt = 2.5 ms, θ = 1e-5 for both solves (so the solve's
/// residual is not what moves it), 1.5 s: the largest median and the largest speed of a frame
/// after 0.5 s, and the tank's load against the weight.
fn full_tank_at_rest(kernel: KernelShape) -> (f32, f32, f32) {
    let (dx, tank) = (0.1f32, Vec3::new(1.0, 1.5, 1.0));
    let config = SphConfig {
        spacing: dx,
        domain: Domain::new(Vec3::ZERO, tank),
        min_dt: 2.5e-3,
        max_dt: 2.5e-3,
        density_tolerance: 1.0e-5,
        divergence_tolerance: 1.0e-5,
        wall_constraints: true,
        kernel,
        ..default()
    };
    let [median, largest, load, ..] =
        rest_measures(config, (tank, tank.y), FluidMaterial::water(), (0.0, 1.5));
    (median, largest, load)
}

/// Issue 16, cause B (`docs/quiet_rest.md`): the cubic start lattice under pressure is a rest
/// state with the Wendland C2 kernel and not with the cubic B-spline. With the cubic spline,
/// neighbouring columns slide past each other (a motion no density sees, pushed on by the
/// pressure force's curvature); with Wendland C2 every such motion has a positive stiffness.
/// Measured: Wendland C2 largest median 2.4 mm/s and largest speed 48 mm/s after 0.5 s (3.1
/// and 19 before the wall's edge samples were constraints, 2.6 and 37 without the compression
/// floor: single-frame spikes of this tight case at dt = 2.5 ms; at the CFL step with
/// `ForceBalance` 1.70 and 25.6 against 1.72 and 28.4), the cubic spline 103 mm/s and
/// 0.39 m/s; the load is the weight within 0.03 % for both.
/// Asserted: Wendland C2 at most 6 mm/s median and 60 mm/s anywhere, the cubic spline above
/// 30 mm/s median (the same run sees the buckling), the load within 0.5 % for both.
#[test]
fn a_full_tank_rests_with_the_wendland_kernel_where_the_cubic_spline_buckles() {
    let (median_w, max_w, load_w) = full_tank_at_rest(KernelShape::WendlandC2);
    let (median_c, max_c, load_c) = full_tank_at_rest(KernelShape::CubicSpline);
    println!(
        "full tank, 0.5–1.5 s: Wendland C2 median {:.2} mm/s, largest {:.1} mm/s, load {:+.3} %; cubic spline {:.1} mm/s, {:.1} mm/s, {:+.3} %",
        median_w * 1e3,
        max_w * 1e3,
        load_w * 100.0,
        median_c * 1e3,
        max_c * 1e3,
        load_c * 100.0
    );
    assert!(
        median_w <= 6.0e-3,
        "Wendland C2: median speed {median_w} m/s"
    );
    assert!(max_w <= 60.0e-3, "Wendland C2: largest speed {max_w} m/s");
    assert!(
        median_c >= 30.0e-3,
        "cubic spline: median speed {median_c} m/s"
    );
    assert!(load_w.abs() <= 5.0e-3, "Wendland C2: tank load {load_w}");
    assert!(load_c.abs() <= 5.0e-3, "cubic spline: tank load {load_c}");
}

/// Water 1 m deep at rest in the closed 1 × 1.5 × 1 m tank, Δ = 0.1 m, with `max_dt` and
/// `min_dt` as given, for 2 s: the mean pressure the particles report (`FluidParticles`) within
/// 0.75Δ of y = 0.3 and 0.7 m, at least h from the side walls, over the last second, each
/// against the same particles' mean ρ0·g·(depth − y) (fractions).
fn reported_pressure_error(min_dt: f32, max_dt: f32) -> (f64, f64) {
    let (dx, depth, tank) = (0.1f32, 1.0f32, Vec3::new(1.0, 1.5, 1.0));
    let config = SphConfig {
        spacing: dx,
        domain: Domain::new(Vec3::ZERO, tank),
        min_dt,
        max_dt,
        ..default()
    };
    let (mut app, _) = water_tank(config, tank, depth);
    let slab = |p: &FluidParticles, y: f32| {
        let (side_min, side_max) = (2.0 * dx, tank.x - 2.0 * dx);
        let slab = (
            Vec3::new(side_min, y - 0.75 * dx, side_min),
            Vec3::new(side_max, y + 0.75 * dx, side_max),
        );
        let (reported, expected, n) =
            bevy_viscous_sph::testing::slab_pressure(p, slab, depth, 9.81);
        assert!(n > 0, "no particle within 0.75Δ of y = {y}");
        (reported, expected)
    };
    let (mut low, mut high) = ((0.0, 0.0), (0.0, 0.0));
    while diagnostics(&app).simulated_seconds < 2.0 - 1e-9 {
        app.update();
        if diagnostics(&app).simulated_seconds < 1.0 - 1e-9 {
            continue;
        }
        let p = particles(&app);
        let (l, h) = (slab(&p, 0.3), slab(&p, 0.7));
        low = (low.0 + l.0, low.1 + l.1);
        high = (high.0 + h.0, high.1 + h.1);
    }
    assert_clean(&app);
    (low.0 / low.1 - 1.0, high.0 / high.1 - 1.0)
}

/// Issue 16, item 3: the pressure a particle reports is the pressure of the last substep, so
/// a frame split into unequal substeps reported that of a short one, whose density solve
/// removes the compression left by the longer step before as a stiffness ∝ 1/dt². With the
/// frame split into equal substeps the readout is the hydrostatic pressure at the CFL step
/// and at a fixed step that divides the frame. Measured here (water, Δ = 0.1 m, no wall
/// constraints), at y = 0.3 and 0.7 m: CFL step +29.5 % and +31.2 % before, −2.0 % and −3.9 %
/// after; dt = 2.5 ms (a 25 ms frame is ten steps in exact arithmetic, but was nine and two
/// halves in f32) +245 % and +263 % before, −2.5 % and −1.7 % after. Asserted: within 8 % at
/// both heights in both cases (the rest
/// of the error is issue 16's open part: the water still moves at ≈ 0.3 m/s median).
#[test]
fn the_reported_pressure_is_hydrostatic_at_the_cfl_step_and_at_a_fixed_step() {
    let cfl = reported_pressure_error(1.0e-7, 1.0);
    let fixed = reported_pressure_error(2.5e-3, 2.5e-3);
    println!(
        "reported pressure against ρ0·g·depth at y = 0.3, 0.7 m: CFL step {:+.2} %, {:+.2} %; dt = 2.5 ms {:+.2} %, {:+.2} %",
        cfl.0 * 100.0,
        cfl.1 * 100.0,
        fixed.0 * 100.0,
        fixed.1 * 100.0
    );
    for (case, (low, high)) in [("CFL step", cfl), ("dt = 2.5 ms", fixed)] {
        assert!(low.abs() <= 0.08, "{case}: p(0.3) {:+.2} %", low * 100.0);
        assert!(high.abs() <= 0.08, "{case}: p(0.7) {:+.2} %", high * 100.0);
    }
}

/// Water (ν = 1e-6 m²/s) 1 m deep at rest in the closed 1 × 1.5 × 1 m tank of lattice walls
/// (periodic along x and z when `periodic`: a floor and a lid only), wall constraints on,
/// Wendland C2, the CFL step (`max_dt` 1 s), density solve started as `start`, for `seconds`:
/// [`rest_measures`].
fn resting_water(start: PressureStart, dx: f32, periodic: bool, seconds: f64) -> [f32; 7] {
    let tank = Vec3::new(1.0, 1.5, 1.0);
    let domain = Domain::new(Vec3::ZERO, tank).with_periodic(periodic, false, periodic);
    let config = quiet_config(dx, domain, start);
    rest_measures(config, (tank, 1.0), FluidMaterial::water(), (0.0, seconds))
}

/// The configuration the resting-water tests run: spacing `dx` (m), `domain`, Wendland C2,
/// wall constraints, the density solve's `start`, the CFL step (`max_dt` 1 s).
fn quiet_config(dx: f32, domain: Domain, start: PressureStart) -> SphConfig {
    SphConfig {
        spacing: dx,
        domain,
        max_dt: 1.0,
        max_substeps: 100_000,
        wall_constraints: true,
        kernel: KernelShape::WendlandC2,
        pressure_start: start,
        ..default()
    }
}

/// The closed 1 × 1.5 × 1 m tank at the domain's origin and [`quiet_config`] for it with
/// `ForceBalance`, spacing `dx` (m).
fn force_balance_tank(dx: f32) -> (Vec3, SphConfig) {
    let tank = Vec3::new(1.0, 1.5, 1.0);
    let config = quiet_config(
        dx,
        Domain::new(Vec3::ZERO, tank),
        PressureStart::ForceBalance,
    );
    (tank, config)
}

/// A liquid of `material` `depth` deep (m) at rest in a closed tank of lattice walls `tank`
/// large from the domain's lower corner (the domain of `config`, periodic or not), run for
/// `seconds`: the largest median speed of
/// a frame and the largest speed after 0.5 s (m/s), the tank's load against the weight, the
/// centre of mass's largest drift (m), and the mean reported pressure over the last second of
/// the particles within 0.75Δ of y = 0.3 and 0.7 m (at least 2Δ from side walls) against
/// their ρ0·g·(depth − y) (fractions); and the largest speed before that (m/s, from the
/// first frame on). With `settle` > 0 s the block settles that long (`FluidBlock::settled`)
/// and everything else is measured from `settle` + 0.5 s on, the centre of mass's drift from
/// there too.
fn rest_measures(
    config: SphConfig,
    (tank, depth): (Vec3, f32),
    material: FluidMaterial,
    (settle, seconds): (f64, f64),
) -> [f32; 7] {
    let (dx, volume) = (config.spacing, config.particle_volume());
    let (periodic, origin) = (config.domain.periodic[0], config.domain.min);
    let (mut app, walls) = liquid_tank(config, tank, depth, (material, settle as f32));
    let centre = |p: &FluidParticles| mean_height(p) as f32;
    let mut early = 0.0f32;
    let mut centre0 = (settle <= 0.0).then(|| centre(&particles(&app)));
    let (mut max_median, mut max_speed, mut load, mut frames, mut drift) =
        (0.0f32, 0.0f32, 0.0f32, 0, 0.0f32);
    let (side_min, side_max) = if periodic {
        (Vec3::splat(-1.0e9), Vec3::splat(1.0e9))
    } else {
        (
            origin + Vec3::splat(2.0 * dx),
            origin + tank - Vec3::splat(2.0 * dx),
        )
    };
    let slab = |p: &FluidParticles, y: f32| {
        let (reported, expected, n) = bevy_viscous_sph::testing::slab_pressure(
            p,
            (
                Vec3::new(side_min.x, y - 0.75 * dx, side_min.z),
                Vec3::new(side_max.x, y + 0.75 * dx, side_max.z),
            ),
            depth,
            9.81,
        );
        assert!(n > 0, "no particle within 0.75Δ of y = {y}");
        (reported, expected)
    };
    let (mut low, mut high) = ((0.0, 0.0), (0.0, 0.0));
    while diagnostics(&app).simulated_seconds < seconds - 1e-9 {
        app.update();
        let t = diagnostics(&app).simulated_seconds;
        if t < settle + 0.5 - 1e-9 {
            early = early.max(median_and_largest_speed(&particles(&app)).1);
            continue;
        }
        let p = particles(&app);
        let centre0 = *centre0.get_or_insert_with(|| centre(&p));
        if diagnostics(&app).simulated_seconds > seconds - 1.0 {
            let (l, h) = (slab(&p, 0.3), slab(&p, 0.7));
            low = (low.0 + l.0, low.1 + l.1);
            high = (high.0 + h.0, high.1 + h.1);
        }
        let (median, largest) = median_and_largest_speed(&p);
        max_median = max_median.max(median);
        max_speed = max_speed.max(largest);
        drift = drift.max((centre(&p) - centre0).abs());
        load += -app.world().get::<FluidForces>(walls).unwrap().force.y;
        frames += 1;
    }
    let weight = particles(&app).len() as f32 * volume * particles(&app).rest_density() * 9.81;
    assert_clean(&app);
    [
        max_median,
        max_speed,
        (load / frames as f32 - weight) / weight,
        drift,
        (low.0 / low.1 - 1.0) as f32,
        (high.0 / high.1 - 1.0) as f32,
        early,
    ]
}

/// Prints the figures of [`rest_measures`] under `label`.
fn show_rest(label: &str, r: &[f32; 7]) {
    println!(
        "{label}: median ≤ {:.3} mm/s, largest {:.3} mm/s (before: {:.2} mm/s), tank load {:+.3} %, centre of mass drift {:.3} mm, pressure at y = 0.3, 0.7 m {:+.2} %, {:+.2} %",
        r[0] * 1e3,
        r[1] * 1e3,
        r[6] * 1e3,
        r[2] * 100.0,
        r[3] * 1e3,
        r[4] * 100.0,
        r[5] * 100.0
    );
}

/// Issue 16 item 3 on [`rest_measures`]' figures: the reported pressure within 1 % at both
/// heights.
fn assert_pressure_within_one_percent(label: &str, r: &[f32; 7]) {
    assert!(
        r[4].abs() <= 0.01 && r[5].abs() <= 0.01,
        "{label}: pressure {r:?}"
    );
}

/// Issue 16, cause E (`docs/quiet_rest.md`, tenth session): with the ½ warm start each step
/// rebuilds half of the hydrostatic pressure in two or three iterations, and the water falls
/// until its compression carries the rest, which rings undamped. With
/// `PressureStart::ForceBalance` the pressure that balances gravity is carried whole (and
/// settled when the block is added), so rest is a fixed point of the step. Measured (Δ = 0.1 m,
/// CFL step, 3 s, after 0.5 s): median 1.30 mm/s and largest 12.9 mm/s against 39.8 and
/// 263 mm/s with the ½ warm start (1.52 and 11.7 before expanded particles stopped taking
/// more κᶠ: the largest is a top-layer particle in the lattice start's motion, see the settled
/// block below, and the surface layer reads its density low, so its κᶠ may no longer rise);
/// a floor only (periodic along x and z) 0.02 and 0.09 mm/s; Δ = 0.05 m 0.40 and 6.1 mm/s
/// (0.41 and 5.8 before). The loads are the weight within 0.01 %, and the reported pressure
/// (with the gradient moment, `dfsph::pressures`) ρ0·g·depth within 0.8 %. Summed per axis in
/// SIMD registers (the same sums in another order), the largest at Δ = 0.1 m reads 13.1 mm/s
/// and the median 1.29.
/// Asserted: at Δ = 0.1 m median ≤ 2 mm/s and largest ≤ 14 mm/s against a median ≥ 15 mm/s
/// with the ½ warm start; the floor only ≤ 0.1 and 1 mm/s; Δ = 0.05 m ≤ 1 and 10 mm/s (issue
/// 16 item 1's bounds); loads within 0.5 %, the centre of mass within 1 mm, the pressure
/// within 1 % (item 3).
#[test]
fn water_rests_when_the_force_balance_is_carried() {
    let carried = resting_water(PressureStart::ForceBalance, 0.1, false, 3.0);
    let half = resting_water(PressureStart::HalfWhereCompressed, 0.1, false, 3.0);
    let floor = resting_water(PressureStart::ForceBalance, 0.1, true, 3.0);
    let fine = resting_water(PressureStart::ForceBalance, 0.05, false, 3.0);

    show_rest("force balance, Δ = 0.1 m", &carried);
    show_rest("½ warm start, Δ = 0.1 m", &half);
    show_rest("force balance, floor only", &floor);
    show_rest("force balance, Δ = 0.05 m", &fine);
    assert!(carried[0] <= 2.0e-3 && carried[1] <= 14.0e-3, "{carried:?}");
    assert!(half[0] >= 15.0e-3, "the ½ warm start rests too: {half:?}");
    assert!(floor[0] <= 0.1e-3 && floor[1] <= 1.0e-3, "{floor:?}");
    assert!(fine[0] <= 1.0e-3 && fine[1] <= 10.0e-3, "{fine:?}");
    for r in [carried, half, floor, fine] {
        assert!(r[2].abs() <= 5.0e-3, "tank load {}", r[2]);
    }
    for r in [carried, floor, fine] {
        assert!(r[3] <= 1.0e-3, "centre of mass drift {}", r[3]);
        assert_pressure_within_one_percent("force balance", &r);
    }
}

/// Issue 16 item 1 at a fixed small step, away from the world's origin (`docs/quiet_rest.md`,
/// eleventh session): f32 positions resolve a density to about ε·L/Δ (ε = 2⁻²³, L the
/// coordinates' size), and the density solve removes an existing compression within one step
/// with a stiffness ∝ 1/dt², so the rounding noise became velocities of about ε·L/dt that the
/// water kept, and the one-sided solve pushed its surface up. The solve now leaves alone the
/// compression the positions do not resolve (`StepGeometry::compression_floor`). Water 1 m
/// deep on a floor (periodic along x and z; Wendland C2, wall constraints, `ForceBalance`)
/// 16 m from the origin along x and z, dt = 1e-4 s, 1.5 s: measured a median 0.14 mm/s,
/// largest 0.7 mm/s and a surface drift of 0.02 mm after 0.5 s, against 7.7 mm/s, 15 mm/s
/// and 2.2 mm within 0.25 s without the floor. Asserted: median ≤ 1 mm/s and largest ≤
/// 2 mm/s (issue 16 item 1's bounds are 1 and 10), the centre of mass within 0.1 mm, the
/// pressure within 1 %.
#[test]
fn water_rests_at_a_small_fixed_step_away_from_the_origin() {
    let tank = Vec3::new(1.0, 1.5, 1.0);
    let origin = Vec3::new(16.0, 0.0, 16.0);
    let domain = Domain::new(origin, origin + tank).with_periodic(true, false, true);
    let config = SphConfig {
        max_dt: 1.0e-4,
        min_dt: 1.0e-4,
        ..quiet_config(0.1, domain, PressureStart::ForceBalance)
    };
    let r = rest_measures(config, (tank, 1.0), FluidMaterial::water(), (0.0, 1.5));
    show_rest("dt = 1e-4 s, 16 m from the origin", &r);
    assert!(r[0] <= 1.0e-3 && r[1] <= 2.0e-3, "{r:?}");
    assert!(r[3] <= 0.1e-3, "centre of mass drift {}", r[3]);
    assert_pressure_within_one_percent("", &r);
}

/// Issue 16 items 1 and 2 (`docs/quiet_rest.md`, eleventh session): what is left at the CFL
/// step (median 1.3 mm/s at Δ = 0.1 m) is the start. The lattice block is not quite the
/// step's equilibrium where the top layer meets the side walls: the top-layer particles one
/// spacing in from the vertical edges are pushed toward the middle and those two in are
/// lifted (5–8 mm/s at 0.05–0.075 s), a motion no density resists. A block that settles for
/// 1 s (`FluidBlock::settled`) starts at rest and stays there (Wendland C2, wall constraints,
/// `ForceBalance`). Measured: a median 0.14 mm/s and largest 1.32 mm/s over 1.5–4 s (0.16 and
/// 1.17 before expanded particles stopped taking more κᶠ), and at
/// most 4.2 mm/s in the first 1.5 s (1.52 and 11.7 mm/s without the settle, about 12 mm/s in
/// the first 0.5 s; 0.12 and 0.71 mm/s settled with κᶠ refined at every residual, which is
/// unstable at small steps); at Δ = 0.0625 m 0.040 and 1.32 mm/s, 3.9 mm/s while settling,
/// the pressure +0.06 / +0.13 %. Asserted at both spacings:
/// median ≤ 0.5 mm/s and largest ≤ 2 mm/s after the settle, at most 10 mm/s before (item 2),
/// the centre of mass within 0.1 mm, the pressure within 1 %, the load within 0.5 %.
#[test]
fn a_settled_block_starts_at_rest_and_stays_there() {
    let tank = Vec3::new(1.0, 1.5, 1.0);
    for dx in [0.1, 0.0625] {
        let domain = Domain::new(Vec3::ZERO, tank);
        let config = quiet_config(dx, domain, PressureStart::ForceBalance);
        let r = rest_measures(config, (tank, 1.0), FluidMaterial::water(), (1.0, 4.0));
        show_rest(&format!("Δ = {dx} m, settled 1 s, then 1.5–4 s"), &r);
        assert!(r[0] <= 0.5e-3 && r[1] <= 2.0e-3, "Δ = {dx} m: {r:?}");
        assert!(r[6] <= 10.0e-3, "Δ = {dx} m: speed while settling {}", r[6]);
        assert!(r[2].abs() <= 5.0e-3, "Δ = {dx} m: tank load {}", r[2]);
        assert!(r[3] <= 0.1e-3, "Δ = {dx} m: centre of mass drift {}", r[3]);
        assert_pressure_within_one_percent(&format!("Δ = {dx} m"), &r);
    }
}

/// Issue 16 item 1 for a Cross fluid (`docs/quiet_rest.md`, twelfth session): honey
/// (ρ0 = 1420, ν0 = 2 m²/s, ν∞ = 0.2, I = 1 s, n = 0.5; `Auto`, so implicit at the CFL step)
/// 1 m deep at rest in the closed tank, Wendland C2, wall constraints, `ForceBalance`. The
/// implicit solve's right-hand side carried the step's gravity alone, so at the no-slip walls
/// it diffused part of dt·g away and the walls' drag held part of the weight (the pressure read
/// 11 % low at 0.1 s and the column never came to rest: 2.5 m/s within 3 s). It now carries
/// the net of gravity and the carried force-balance pressure, which vanishes at rest.
/// Measured (Δ = 0.1 m, 10 s, after 0.5 s): median 0.15 mm/s, largest 2.3 mm/s, pressure
/// +0.11 / +0.01 % over the last second (0.15, 1.5, +0.20 / +0.29 % before expanded particles
/// stopped taking more κᶠ); Δ = 0.05 m (5 s): 0.20 / 3.0 mm/s, −0.11 / −0.10 %.
/// Asserted at Δ = 0.1 m for 10 s: median ≤ 1 mm/s, largest ≤ 10 mm/s (item 1), the centre
/// of mass within 1 mm, the pressure within 1 % (item 3), the load within 0.5 %.
#[test]
fn honey_rests_in_a_closed_tank() {
    let (tank, config) = force_balance_tank(0.1);
    let honey = FluidMaterial::cross(1420.0, 2.0, 0.2, 1.0, 0.5);
    let r = rest_measures(config, (tank, 1.0), honey, (0.0, 10.0));
    show_rest("honey, Δ = 0.1 m, 10 s", &r);
    assert!(r[0] <= 1.0e-3 && r[1] <= 10.0e-3, "{r:?}");
    assert!(r[2].abs() <= 5.0e-3, "tank load {}", r[2]);
    assert!(r[3] <= 1.0e-3, "centre of mass drift {}", r[3]);
    assert_pressure_within_one_percent("", &r);
}

/// Issue 16 item 1 at a fixed small step in the closed tank (`docs/quiet_rest.md`, twelfth
/// session): refined at every residual, the carried force balance κᶠ tracked the current
/// positions' balance within a few steps, and at dt = 1e-4 s that made rest unstable (water
/// grew from 1.4 s on and its surface rose; honey, whose viscosity `Auto` takes explicitly at
/// this step, moved at 206 mm/s by 0.6 s; over this test's 3 s water reached 17.3 mm/s with
/// the pressure +1.3 / +3.4 %). κᶠ is now kept where its residual compresses less than 10⁻³θ
/// per step. Measured (Δ = 0.1 m, Wendland C2, wall constraints, `ForceBalance`,
/// after 0.5 s): water 3 s, median 1.16 mm/s (the lattice start's motion, as at the CFL step),
/// largest 10.6 mm/s, the centre of mass within 0.19 mm of the start; honey 1.5 s, 0.04 and
/// 0.4 mm/s. Asserted: water median ≤ 1.5 mm/s and largest ≤ 12 mm/s, honey ≤ 1 and 10 mm/s
/// (item 1), the centre of mass within 1 mm, the pressure within 1 %.
#[test]
fn water_and_honey_rest_at_a_small_fixed_step_in_a_closed_tank() {
    let tank = Vec3::new(1.0, 1.5, 1.0);
    let config = SphConfig {
        max_dt: 1.0e-4,
        min_dt: 1.0e-4,
        ..quiet_config(
            0.1,
            Domain::new(Vec3::ZERO, tank),
            PressureStart::ForceBalance,
        )
    };
    let honey = FluidMaterial::cross(1420.0, 2.0, 0.2, 1.0, 0.5);
    let cases = [
        ("water", FluidMaterial::water(), 3.0, (1.5e-3, 12.0e-3)),
        ("honey", honey, 1.5, (1.0e-3, 10.0e-3)),
    ];
    for (name, material, seconds, (median, largest)) in cases {
        let r = rest_measures(config.clone(), (tank, 1.0), material, (0.0, seconds));
        show_rest(&format!("{name}, dt = 1e-4 s, {seconds} s"), &r);
        assert!(r[0] <= median && r[1] <= largest, "{name}: {r:?}");
        assert!(r[3] <= 1.0e-3, "{name}: centre of mass drift {}", r[3]);
        assert_pressure_within_one_percent(name, &r);
    }
}

/// Issue 16 item 3 at Δ = 0.04 m (`docs/quiet_rest.md`, twelfth session): the resting
/// solution's κ alternates from one lattice layer to the next (±30–56 Pa at Δ = 0.1 m, ±65 Pa
/// here, in water 1 m deep), a pattern the symmetric pair force (κᵢ + κⱼ)∇Wᵢⱼ does not feel
/// and the floor's one-sided balance sets. At Δ = 0.04 m the slabs at y = 0.3 and 0.7 m each
/// hold a single layer, and the raw readout read +0.98 / +2.28 %. The readout is now smoothed
/// by two linear-exact least-squares passes at each frame's end (`dfsph::smooth_pressures`,
/// ±16 Pa left): measured +0.26 / +0.61 % (Wendland C2, wall constraints, `ForceBalance`, CFL
/// step, 1.5 s, the last second). Asserted: within 1 % at both heights, the load within 0.5 %.
#[test]
fn the_reported_pressure_is_hydrostatic_on_single_layer_slabs() {
    let (tank, config) = force_balance_tank(0.04);
    let r = rest_measures(config, (tank, 1.0), FluidMaterial::water(), (0.0, 1.5));
    show_rest("Δ = 0.04 m", &r);
    assert_pressure_within_one_percent("", &r);
    assert!(r[2].abs() <= 5.0e-3, "tank load {}", r[2]);
}

/// A liquid with a hole closes it (`docs/quiet_rest.md`, thirteenth session). Water in the
/// closed 1 × 1.5 × 1 m tank (Δ = 0.1 m, Wendland C2, wall constraints, `ForceBalance`, CFL
/// step) as two blocks with one lattice layer left out between them (y 0–0.5 m and
/// 0.6–1.0 m: the layers either side 2Δ = h apart, so the upper block rests on nothing). The
/// upper block falls onto the lower one and the liquid ends 0.9 m deep at ρ0: the centre of
/// mass drops from 0.493 to 0.45 m (nine layers from 0.05 to 0.85 m). The force balance used
/// to count the compression of the closing gap although the particles there were below ρ0,
/// and its κᶠ held the liquid open. Measured over 2.5–3 s: the centre of mass at 0.4517 m,
/// at most 70 of the 900 particles (7.8 %) below 0.98 ρ0 (most in the surface layer, whose
/// density reads low); before, 0.4543 m and rising, up to 18.9 % and rising. Asserted:
/// within 3 mm of 0.45 m, at most 10 % below 0.98 ρ0.
#[test]
fn the_force_balance_lets_a_gap_in_the_liquid_close() {
    let (tank, config) = force_balance_tank(0.1);
    let mut app = build_app(config);
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
    for (low, high) in [(0.0, 0.5), (0.6, 1.0)] {
        app.world_mut().spawn(FluidBlock::new(
            Vec3::new(0.0, low, 0.0),
            Vec3::new(tank.x, high, tank.z),
            FluidMaterial::water(),
        ));
    }
    start(&mut app);
    let start_height = mean_height(&particles(&app));
    let mut heights = Vec::new();
    let mut t = 0.5;
    while t < 3.0 + 1e-9 {
        run_until(&mut app, t);
        let p = particles(&app);
        let rho0 = p.rest_density();
        let under = p.densities().iter().filter(|&&r| r < 0.98 * rho0).count();
        println!(
            "t = {t:.1} s: centre of mass {:.4} m, {under} of {} particles below 0.98 ρ0",
            mean_height(&p),
            p.len()
        );
        if t >= 2.5 - 1e-9 {
            heights.push((mean_height(&p), under as f64 / p.len() as f64));
        }
        t += 0.1;
    }
    let height = heights.iter().map(|h| h.0).sum::<f64>() / heights.len() as f64;
    let under = heights.iter().map(|h| h.1).fold(0.0, f64::max);
    println!(
        "start {start_height:.4} m; over 2.5–3 s {height:.4} m, at most {:.1} % below 0.98 ρ0",
        under * 100.0
    );
    assert!(
        (height - 0.45).abs() < 3.0e-3,
        "the centre of mass is at {height} m"
    );
    assert!(under <= 0.1, "{under} of the liquid below 0.98 ρ0");
    assert_clean(&app);
}
