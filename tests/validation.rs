//! The validation suite in its reduced form (`validate --quick`): every case runs at three
//! resolutions, each error is finite and within the stated tolerance at the finest of them,
//! and the table, the JSON file and the plots are written.

#[path = "../examples/validation/mod.rs"]
mod validation;

use validation::{Mode, report};

/// (case, largest error allowed at the finest quick resolution, as a fraction).
const TOLERANCES: [(&str, f64); 8] = [
    ("Hydrostatic column", 0.05),
    ("Poiseuille start-up (Newtonian)", 0.03),
    ("Couette start-up", 0.02),
    ("Poiseuille, power law (Cross ν∞ = 0)", 0.03),
    ("Poiseuille, Cross model", 0.04),
    ("Poiseuille, Cross model, implicit viscosity", 0.04),
    ("Dam break front (Martin & Moyce 1952)", 0.25),
    ("Floating box draft (Archimedes)", 0.05),
];

#[test]
fn quick_validation_suite() {
    let cases = validation::run_all(Mode::Quick, |s| println!("{s}"));
    assert_eq!(cases.len(), TOLERANCES.len());
    for (case, (name, tol)) in cases.iter().zip(TOLERANCES) {
        assert_eq!(case.name, name);
        assert!(
            case.points.len() >= 3,
            "{name}: {} resolutions",
            case.points.len()
        );
        for p in &case.points {
            assert!(
                p.error.is_finite(),
                "{name} at {}: error {}",
                p.resolution,
                p.error
            );
            assert!(p.wall_seconds > 0.0 && p.particles > 0);
        }
        let finest = case.points.last().unwrap();
        assert!(
            finest.error < tol,
            "{name} at {}: error {:.3} % over {:.1} %",
            finest.resolution,
            finest.error * 100.0,
            tol * 100.0
        );
    }
    let dir = std::env::temp_dir().join(format!(
        "bevy_viscous_sph_validation_{}",
        std::process::id()
    ));
    report::write_outputs(&dir, &cases).expect("outputs written");
    let table = std::fs::read_to_string(dir.join("validation.md")).unwrap();
    assert_eq!(
        table.lines().count(),
        2 + cases.iter().map(|c| c.points.len()).sum::<usize>()
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("validation.json")).unwrap())
            .unwrap();
    assert_eq!(json.as_array().unwrap().len(), cases.len());
    for c in &cases {
        let png = dir.join(format!("{}.png", report::slug(&c.name)));
        let size = std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0);
        // A blank 900 × 600 PNG compresses to about 3 kB; axes, labels and lines add more.
        assert!(size > 12_000, "{}: {size} bytes", png.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}
