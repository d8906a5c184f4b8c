//! The stability suite: `cargo run --release --example stability [-- --case KEY ... --out FILE.md]`.
//! Runs the stiff and extreme cases of `examples/stability_suite/mod.rs` headless and prints a
//! markdown table with each case's figures and pass/fail; exits non-zero if any case fails.

mod stability_suite;
use stability_suite as stability;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut only = Vec::new();
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--case" => only.extend(it.next().cloned()),
            "--out" => out = it.next().cloned(),
            "--headless" => {}
            "--list" => {
                for (k, d) in stability::case_list() {
                    println!("{k:16} {d}");
                }
                return;
            }
            other => {
                eprintln!(
                    "unknown argument {other}\nusage: stability [--case KEY]... [--out FILE.md] [--list]"
                );
                std::process::exit(2);
            }
        }
    }
    let outcomes = stability::run_all(&only, |o| {
        eprintln!(
            "{:16} {:5.1} s  {}",
            o.key,
            o.wall_seconds,
            if o.passed() {
                "pass".to_string()
            } else {
                format!("FAIL: {}", o.failures.join("; "))
            }
        )
    });
    let table = stability::table(&outcomes);
    println!("{table}");
    if let Some(path) = out
        && let Err(e) = std::fs::write(&path, &table)
    {
        eprintln!("cannot write {path}: {e}");
        std::process::exit(1);
    }
    if outcomes.iter().any(|o| !o.passed()) {
        std::process::exit(1);
    }
}
