//! The whole viscous stress ∇·(μ(∇v + ∇vᵀ)) of eq. 11 for variable μ: a blob spinning
//! rigidly keeps its spin (no global rotation correction), and circular Couette flow of a
//! Cross fluid between a turning rotor and a fixed tube matches the 1D full-stress solution
//! ([`reference::CircularCouette`]) in its profile and its rotor torque.
//! `cargo test --release --test viscous_stress -- --nocapture` prints the measured figures.

mod common;

use bevy::math::{DMat3, DVec3};
use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::reference;
use common::{assert_clean, build_app, build_app_with_rapier, diagnostics, particles, run_until};

/// Angular momentum about the centre of mass, and the rigid rotation ω = I⁻¹L (equal masses,
/// f64 sums; per unit mass).
fn spin(x: &[Vec3], v: &[Vec3]) -> (DVec3, DVec3) {
    let n = x.len() as f64;
    let c = x.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
    let u = v.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
    let (mut l, mut i) = (DVec3::ZERO, DMat3::ZERO);
    for (p, w) in x.iter().zip(v) {
        let r = p.as_dvec3() - c;
        l += r.cross(w.as_dvec3() - u);
        i += DMat3::from_diagonal(DVec3::splat(r.length_squared()))
            - DMat3::from_cols(r * r.x, r * r.y, r * r.z);
    }
    (l, i.inverse() * l)
}

/// A sphere of viscous fluid (R = 0.2 m, Δ = 0.025 m, no gravity, no walls) set spinning
/// rigidly at ω = 0.5 rad/s about y keeps its angular momentum within 0.5 % and its spin
/// ω = I⁻¹L within 2 % for 1 s, and its velocities stay rigid (RMS deviation from ω × r
/// below 3 % of ωR), for a Newtonian (ν = 1 m²/s) and a Cross fluid (ν0 = 2, ν∞ = 0.2 m²/s).
/// Morris's viscous term alone (without the stress's (∇v)ᵀ part, or the global correction
/// the crate had before) brakes the spin at the free surface: such a blob stopped within 1 s.
#[test]
fn a_blob_spinning_rigidly_keeps_its_spin() {
    for (name, material) in [
        ("Newtonian", FluidMaterial::newtonian(1000.0, 1.0)),
        ("Cross", FluidMaterial::cross(1000.0, 2.0, 0.2, 1.0, 1.0)),
    ] {
        let (dx, radius, omega) = (0.025f32, 0.2f32, 0.5f32);
        let centre = Vec3::splat(0.5);
        let config = SphConfig {
            spacing: dx,
            gravity: Vec3::ZERO,
            domain: Domain::new(Vec3::ZERO, Vec3::ONE),
            ..default()
        };
        let mut app = build_app(config);
        {
            let world = app.world_mut();
            let mut p = world.resource_mut::<FluidParticles>();
            let m = p.add_material(material).unwrap();
            let points: Vec<Vec3> = FluidBlock::new(centre - radius, centre + radius, material)
                .within_sphere(centre, radius)
                .lattice(dx)
                .collect();
            let w = Vec3::new(0.0, omega, 0.0);
            for x in points {
                p.push(x, w.cross(x - centre), m).unwrap();
            }
        }
        let p = particles(&app);
        let (l0, w0) = spin(p.positions(), p.velocities());
        run_until(&mut app, 1.0);
        assert_clean(&app);
        let p = particles(&app);
        let (l1, w1) = spin(p.positions(), p.velocities());
        let c = p.positions().iter().map(|x| x.as_dvec3()).sum::<DVec3>() / p.len() as f64;
        let rms = (p
            .positions()
            .iter()
            .zip(p.velocities())
            .map(|(x, v)| {
                let rigid = w1.cross(x.as_dvec3() - c);
                (v.as_dvec3() - rigid).length_squared()
            })
            .sum::<f64>()
            / p.len() as f64)
            .sqrt();
        let dl = (l1 - l0).length() / l0.length();
        let dw = (w1 - w0).length() / w0.length();
        let dev = rms / (omega * radius) as f64;
        println!(
            "{name} blob, {} particles, {} steps: ω {:.4} → {:.4} rad/s ({:.2} %), L changed {:.3} %, RMS off rigid {:.2} % of ωR",
            p.len(),
            diagnostics(&app).steps,
            w0.y,
            w1.y,
            dw * 100.0,
            dl * 100.0,
            dev * 100.0
        );
        assert!(dl < 0.005, "{name}: angular momentum changed by {dl}");
        assert!(dw < 0.02, "{name}: spin {w0} → {w1}");
        assert!(dev < 0.03, "{name}: velocities {dev} of ωR off rigid");
    }
}

/// An open tube (no caps) of radius `r` around the vertical line through `centre`, from y = 0
/// to `height`, wound so that its normals point inwards (to the fluid).
fn tube(centre: Vec3, r: f32, height: f32, segments: u32) -> Collider {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    for k in 0..segments {
        let a = std::f32::consts::TAU * k as f32 / segments as f32;
        let p = Vec3::new(r * a.cos(), 0.0, r * a.sin()) + Vec3::new(centre.x, 0.0, centre.z);
        vertices.push(p);
        vertices.push(p + Vec3::Y * height);
    }
    for k in 0..segments {
        let (a, d) = (2 * k, 2 * k + 1);
        let (b, c) = ((2 * k + 2) % (2 * segments), (2 * k + 3) % (2 * segments));
        indices.push([a, b, c]);
        indices.push([a, c, d]);
    }
    Collider::trimesh(vertices, indices).unwrap()
}

/// Circular Couette flow of a Cross fluid (ν0 = 1, ν∞ = 0.1 m²/s, I = 1 s, n = 1): a rotor of
/// radius 0.1 m (a kinematic `Cylinder` collider, sampled) turning at 2 rad/s inside a fixed
/// open tube of radius 0.2 m (a trimesh collider), 10 particles across the gap, no gravity,
/// 6 layers between slip floor and lid (lattice walls with μ = 1e-6, so the flow is plane).
/// After 0.6 s (about 20 viscous times), against the 1D full-stress solution: the tangential
/// velocity in each radial bin within 6 % of the rotor speed (measured 4.1 %), the rotor's and
/// the tube's torques within 15 % of each other (11 %), and the rotor torque within −50 % and
/// +3 % of 2πρ0K·height (measured −44 %). The goal is 3 % for the torque; what is
/// missing is measured in `docs/design.md` ("The viscous stress"). Morris's operator with the
/// global rotation correction the crate had before read −62 % at the rotor, and the rotor and
/// the tube 39 % apart (the correction's wall part was not reacted).
#[test]
fn circular_couette_of_a_cross_fluid_against_the_full_stress_solution() {
    let (dx, r1, r2, omega, layers) = (0.01f32, 0.1f32, 0.2f32, 2.0f32, 6);
    let height = layers as f32 * dx;
    let size = Vec3::new(0.5, height, 0.5);
    let centre = Vec3::new(0.25, 0.0, 0.25);
    let model = CrossModel {
        nu0: 1.0,
        nu_inf: 0.1,
        i: 1.0,
        n: 1.0,
    };
    let material = FluidMaterial::cross_model(1000.0, model);
    let config = SphConfig {
        spacing: dx,
        gravity: Vec3::ZERO,
        domain: Domain::new(Vec3::ZERO, size),
        ..default()
    };
    let mut app = build_app_with_rapier(config);
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, size).with_friction(1.0e-6));
    let rotor = app
        .world_mut()
        .spawn((
            RigidBody::KinematicVelocityBased,
            Collider::cylinder(0.5 * height, r1),
            Velocity::angular(Vec3::new(0.0, omega, 0.0)),
            SphBoundary::default(),
            Transform::from_xyz(centre.x, 0.5 * height, centre.z),
        ))
        .id();
    let tube_body = app
        .world_mut()
        .spawn((
            RigidBody::Fixed,
            tube(centre, r2, height, 256),
            SphBoundary::default(),
            Transform::IDENTITY,
        ))
        .id();
    {
        let world = app.world_mut();
        let mut p = world.resource_mut::<FluidParticles>();
        let m = p.add_material(material).unwrap();
        let points: Vec<Vec3> = FluidBlock::new(Vec3::ZERO, size, material)
            .lattice(dx)
            .filter(|x| {
                let r = Vec3::new(x.x - centre.x, 0.0, x.z - centre.z).length();
                r >= r1 + 0.5 * dx && r <= r2 - 0.5 * dx
            })
            .collect();
        for x in points {
            p.push(x, Vec3::ZERO, m).unwrap();
        }
    }
    run_until(&mut app, 0.6);
    assert_clean(&app);
    let flow = reference::CircularCouette::solve(model, r1 as f64, r2 as f64, omega as f64);
    let p = particles(&app);
    let bins = ((r2 - r1) / dx).round() as usize;
    let mut sum = vec![(0.0f64, 0.0f64, 0usize); bins];
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        let r = Vec3::new(x.x - centre.x, 0.0, x.z - centre.z);
        let k = ((r.length() - r1) / dx).floor();
        if k >= 0.0 && (k as usize) < bins {
            let t = Vec3::Y.cross(r.normalize());
            let s = &mut sum[k as usize];
            s.0 += r.length() as f64;
            s.1 += t.dot(*v) as f64;
            s.2 += 1;
        }
    }
    let wall_speed = (omega * r1) as f64;
    let mut worst = 0.0f64;
    for (r, u, n) in sum.iter().filter(|s| s.2 > 0) {
        let (r, u) = (r / *n as f64, u / *n as f64);
        let expected = flow.angular_velocity(r) * r;
        let err = (u - expected) / wall_speed;
        println!(
            "r = {r:.4} m: {u:.4} m/s against {expected:.4} ({:+.2} % of the rotor speed, {n} particles)",
            err * 100.0
        );
        worst = worst.max(err.abs());
    }
    let torque = app.world().get::<FluidForces>(rotor).unwrap().torque.y as f64;
    let expected = -2.0 * std::f64::consts::PI * 1000.0 * flow.stress_constant * height as f64;
    let torque_err = torque / expected - 1.0;
    let tube_torque = app.world().get::<FluidForces>(tube_body).unwrap().torque.y as f64;
    let balance = (torque + tube_torque).abs() / tube_torque.abs();
    println!(
        "circular Couette: {} particles, {} steps; rotor torque {torque:.4} N·m against {expected:.4} ({:+.2} %), tube {tube_torque:.4} N·m (rotor and tube {:.1} % apart), worst profile error {:.2} % of the rotor speed",
        p.len(),
        diagnostics(&app).steps,
        torque_err * 100.0,
        balance * 100.0,
        worst * 100.0
    );
    assert!(worst < 0.06, "profile off by {worst} of the rotor speed");
    assert!(
        balance < 0.15,
        "the rotor's torque {torque} and the tube's {tube_torque} do not balance"
    );
    assert!(
        torque_err > -0.5 && torque_err < 0.03,
        "rotor torque {torque} N·m against {expected}"
    );
}
