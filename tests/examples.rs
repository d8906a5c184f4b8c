//! The three showcase examples run as users run them: each binary `--headless` for a short
//! simulated time (coarser than its default spacing, to keep CI short) and its JSON report
//! checked; and `butter` once in a real window under `xvfb-run` (Debian's `xvfb`, `xauth`,
//! `mesa-vulkan-drivers`; `.ci/run` installs them), whose screenshot must not be blank. Without
//! `xvfb-run` that test prints why and skips, except under CI (`CI` set), where it fails.
//!
//! `cargo test --release` builds the example binaries before it runs the tests; they are found
//! beside this test's binary (`target/release/examples/`).

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>");
    let path = dir.join("examples").join(name);
    assert!(
        path.exists(),
        "{} not built (run through `cargo test`, which builds the examples)",
        path.display()
    );
    path
}

/// Runs `name` headless with `args` and returns its report.
fn run_headless(name: &str, args: &[&str]) -> Value {
    let report = std::env::temp_dir().join(format!("bevy_viscous_sph_test_{name}.json"));
    let _ = std::fs::remove_file(&report);
    let out = Command::new(example(name))
        .args(["--headless", "--report"])
        .arg(&report)
        .args(args)
        .output()
        .expect("example runs");
    assert!(
        out.status.success(),
        "{name} failed: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&report).expect("report written");
    serde_json::from_str(&text).expect("report is JSON")
}

/// No NaN, no escape, no solver error, mean density error within 0.5 %, all time simulated.
fn assert_sound(name: &str, r: &Value, seconds: f64) {
    assert_eq!(r["nan_count"], 0, "{name}: {r}");
    assert_eq!(r["escaped_particles"], 0, "{name}: escaped");
    assert!(r["error"].is_null(), "{name}: {}", r["error"]);
    let e = r["avg_density_error"].as_f64().unwrap();
    assert!(e < 5e-3, "{name}: mean density error {e}");
    let t = r["simulated_seconds"].as_f64().unwrap();
    assert!(t >= seconds - 1e-6, "{name}: simulated {t} s");
    assert!(
        r["particles"].as_u64().unwrap() > 1000,
        "{name}: particles {}",
        r["particles"]
    );
}

/// Honey at 0.27 m spacing for 0.6 s: the spoon feels the honey (torque about the bowl's axis
/// above 100 N·m at its peak: the fluid's drag on a 0.7 m wide spoon at 2 m/s).
#[test]
fn honey_runs_headless_and_loads_the_spoon() {
    let r = run_headless("honey", &["--seconds", "0.6", "--spacing", "0.27"]);
    assert_sound("honey", &r, 0.6);
    let torque = r["extra"]["peak_spoon_torque_Nm"].as_f64().unwrap();
    assert!(torque > 100.0, "peak spoon torque {torque} N·m");
}

/// Butter at its default spacing for 1 s: heat has reached the block (some of it melted, the
/// hottest particle above the melting point, the coldest still near 278 K) and the block still
/// stands (height above 85 % of its start).
#[test]
fn butter_runs_headless_and_starts_to_melt() {
    let r = run_headless("butter", &["--seconds", "1.0"]);
    assert_sound("butter", &r, 1.0);
    let x = &r["extra"];
    let melted = x["melted_fraction"].as_f64().unwrap();
    assert!(melted > 0.01 && melted < 0.5, "melted fraction {melted}");
    let (h0, h1) = (
        x["initial_height_m"].as_f64().unwrap(),
        x["final_height_m"].as_f64().unwrap(),
    );
    assert!(h1 > 0.85 * h0 && h1 <= h0 + 0.05, "height {h0} -> {h1} m");
    let last = x["rows"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .as_array()
        .unwrap()
        .clone();
    let (lo, hi) = (last[4].as_f64().unwrap(), last[5].as_f64().unwrap());
    assert!(lo < 285.0 && hi > 305.0, "temperatures {lo}..{hi} K");
}

/// The debris flow at 0.26 m spacing for 6 s: at least one car is carried more than 0.2 m or
/// turned more than 5° (measured: car 1 carried 0.34 m and turned 7.4°).
#[test]
fn debris_flow_runs_headless_and_moves_a_car() {
    let r = run_headless("debris_flow", &["--seconds", "6.0", "--spacing", "0.26"]);
    assert_sound("debris_flow", &r, 6.0);
    let moved = r["extra"]["vehicles_moved"].as_u64().unwrap();
    assert!(moved >= 1, "no car moved: {}", r["extra"]);
}

/// A windowed example started as a user would, without `--headless`, on a machine with no
/// display (DISPLAY and WAYLAND_DISPLAY unset): it says so in one line, runs headless instead
/// of panicking in winit, and writes its report.
#[test]
fn windowed_example_without_a_display_runs_headless() {
    let report = std::env::temp_dir().join("bevy_viscous_sph_test_no_display.json");
    let _ = std::fs::remove_file(&report);
    let out = Command::new(example("dam_break"))
        .args(["--seconds", "0.05", "--report"])
        .arg(&report)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("example runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "dam_break failed: {}\n{stderr}",
        out.status
    );
    assert!(
        stderr.contains("no display") && stderr.contains("running headless"),
        "no one-line notice: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report written"))
        .expect("report is JSON");
    assert!(
        r["simulated_seconds"].as_f64().unwrap() >= 0.05 - 1e-6,
        "{r}"
    );
}

/// `butter` in a real window (xvfb + lavapipe) for 0.2 s: the screenshot exists, has the
/// window's size and is not blank (many distinct colours, not one flat fill), and the fluid is
/// there in butter's look: `SphRenderPlugin`'s surface in pale yellow covers a share of it.
#[test]
fn butter_window_screenshot_is_not_blank() {
    let shot = std::env::temp_dir().join("bevy_viscous_sph_test_butter.png");
    let _ = std::fs::remove_file(&shot);
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        // A fresh machine with only the Rust toolchain has no virtual display: skip there.
        // CI (CI set, as `.ci/run` runs, which installs it) must run this test.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the windowed test: .ci/run installs Debian's xvfb, xauth and mesa-vulkan-drivers"
        );
        println!(
            "skipped: xvfb-run not found (install Debian's xvfb, xauth and mesa-vulkan-drivers, as .ci/run does, to run the windowed screenshot test)"
        );
        return;
    }
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(example("butter"))
        .args(["--seconds", "0.2", "--screenshot"])
        .arg(&shot)
        .output()
        .expect("the virtual display starts");
    assert!(
        out.status.success() && shot.exists(),
        "windowed butter failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    assert!(
        info.width >= 640 && info.height >= 360,
        "{}x{}",
        info.width,
        info.height
    );
    let channels = info.line_size / info.width as usize;
    let mut colours = std::collections::HashSet::new();
    let (mut pixels, mut butter) = (0usize, 0usize);
    for px in buf[..info.buffer_size()].chunks(channels) {
        colours.insert((px[0] >> 3, px[1] >> 3, px[2] >> 3));
        let [r, g, b] = [px[0], px[1], px[2]].map(f32::from);
        pixels += 1;
        // Pale yellow, lit or in shade: red bright, green close to it, blue well below both
        // (the floor and the plate are grey, a moving body brick red, the sky dark).
        if r > 90.0 && g > 0.7 * r && b < 0.75 * g {
            butter += 1;
        }
    }
    assert!(
        colours.len() > 50,
        "screenshot nearly flat: {} colours",
        colours.len()
    );
    let share = butter as f64 / pixels as f64;
    println!(
        "butter-coloured pixels: {:.2} % of the screenshot",
        share * 100.0
    );
    assert!(
        share > 0.005,
        "the fluid in butter's look covers {:.3} % of the screenshot",
        share * 100.0
    );
}

/// Lean by default: the library's normal dependencies with its default features, and with
/// none, hold no renderer or window crate (winit, wgpu); with `render` they hold wgpu and
/// splashsurf_lib but still no winit (the app brings its window). Read from `cargo tree`.
#[test]
fn default_features_pull_no_renderer_or_window() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let tree = |args: &[&str]| {
        let out = Command::new(&cargo)
            .args(["tree", "-e", "normal", "--prefix", "none", "--offline"])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("cargo tree runs");
        assert!(
            out.status.success(),
            "cargo tree {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let has = |name: &str| text.lines().any(|l| l.split(' ').next() == Some(name));
        (
            has("winit"),
            has("wgpu"),
            has("splashsurf_lib"),
            has("bevy_rapier3d"),
        )
    };
    assert_eq!(tree(&[]), (false, false, false, true), "default features");
    assert_eq!(
        tree(&["--no-default-features"]),
        (false, false, false, true),
        "no default features"
    );
    assert_eq!(
        tree(&["--features", "render"]),
        (false, true, true, true),
        "render"
    );
}
