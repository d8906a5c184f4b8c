//! Validation suite: every reference case at several resolutions, reported as error against
//! wall time. `cargo run --release --example validate -- [--out DIR] [--quick]` writes
//! `DIR/validation.md` (table), `DIR/validation.json` (the same numbers), one
//! `DIR/<case>.png` plot per case and `DIR/all_cases.png` (default DIR: `validation/`).
//! `--quick` runs coarser and shorter versions (what CI runs); `--case KEY` runs one case
//! (`hydrostatic`, `poiseuille`, `couette`, `power_law`, `cross`, `dam_break`, `floating`).

mod validation;

use std::path::PathBuf;

use validation::Mode;
use validation::report::{markdown, write_outputs};

fn main() {
    let mut out = PathBuf::from("validation");
    let mut mode = Mode::Full;
    let mut only = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => {
                out = args
                    .next()
                    .map(PathBuf::from)
                    .unwrap_or_else(|| fail("--out needs a folder"))
            }
            "--quick" => mode = Mode::Quick,
            "--case" => only = Some(args.next().unwrap_or_else(|| fail("--case needs a name"))),
            other => fail(&format!(
                "unknown argument {other}; flags: --out DIR --quick --case NAME"
            )),
        }
    }
    let cases = validation::run_cases(mode, only.as_deref(), |s| println!("{s}"));
    match write_outputs(&out, &cases) {
        Ok(()) => println!("wrote {}", out.display()),
        Err(e) => fail(&e),
    }
    print!("{}", markdown(&cases));
}

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    std::process::exit(2)
}
