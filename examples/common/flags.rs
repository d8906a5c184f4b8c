//! The common flags of every example (lexopt), `--help`.

use super::*;

/// Example-specific results for the report's `extra` field, kept up to date by the example.
#[derive(Resource, Clone, Debug, Default)]
pub struct ReportExtras(pub serde_json::Value);

/// `--headless`, `--seconds S`, `--spacing M`, `--report PATH`, `--screenshot PATH`, and for
/// the examples that take them, `--export DIR` and positional arguments (a scene file).
#[derive(Clone, Debug, Resource)]
pub struct Flags {
    pub headless: bool,
    /// `--seconds`, or the example's default.
    pub seconds: f64,
    /// Whether `--seconds` was given.
    pub seconds_given: bool,
    pub spacing: Option<f32>,
    pub report: Option<PathBuf>,
    pub screenshot: Option<PathBuf>,
    pub export: Option<PathBuf>,
    /// `--window WxH`: the window's size in logical pixels (default 1280×720, or 800×450 on
    /// a software renderer, see `window::fit_to_renderer`).
    pub window: Option<(u32, u32)>,
    /// `--gizmos`: the render plugin's debug gizmos on from the start (`G` toggles them).
    pub gizmos: bool,
    pub positional: Vec<String>,
}

/// `--help` of every example.
const HELP: &str = "flags (every example; `scene` also takes FILE and --export DIR):
  --headless          no window, no GPU; a progress line on the terminal
  --seconds S         simulated seconds, then exit
  --spacing M         particle spacing (m)
  --report PATH       write a JSON report
  --screenshot PATH   windowed: save a PNG at the end, then exit
  --window WxH        windowed: the window's size
  --gizmos            windowed: debug gizmos on (domain, boundary samples, body loads)
  --export DIR        scene only: VTK particle frames every 1/20 s
  -h, --help          this text";

impl Flags {
    /// Parses the command line (with lexopt); `default_seconds` applies without `--seconds`. Positional
    /// arguments and `--export` are refused (see [`Self::parse_with_extras`]).
    pub fn parse(default_seconds: f64) -> Result<Self, String> {
        let f = Self::parse_with_extras(default_seconds)?;
        if let Some(p) = f.positional.first() {
            return Err(format!("unexpected argument {p}"));
        }
        if f.export.is_some() {
            return Err("this example does not take --export".into());
        }
        Ok(f)
    }

    /// Like [`Self::parse`], also accepting positional arguments and `--export DIR`.
    pub fn parse_with_extras(default_seconds: f64) -> Result<Self, String> {
        let mut f = Flags {
            headless: false,
            seconds: default_seconds,
            seconds_given: false,
            spacing: None,
            report: None,
            screenshot: None,
            export: None,
            window: None,
            gizmos: false,
            positional: Vec::new(),
        };
        use lexopt::prelude::*;
        let mut parser = lexopt::Parser::from_env();
        let err = |e: lexopt::Error| e.to_string();
        while let Some(arg) = parser.next().map_err(err)? {
            match arg {
                Long("headless") => f.headless = true,
                Long("seconds") => {
                    f.seconds = parser
                        .value()
                        .map_err(err)?
                        .parse()
                        .map_err(|e| format!("--seconds: {e}"))?;
                    f.seconds_given = true;
                }
                Long("spacing") => {
                    f.spacing = Some(
                        parser
                            .value()
                            .map_err(err)?
                            .parse()
                            .map_err(|e| format!("--spacing: {e}"))?,
                    )
                }
                Long("report") => f.report = Some(parser.value().map_err(err)?.into()),
                Long("screenshot") => f.screenshot = Some(parser.value().map_err(err)?.into()),
                Long("export") => f.export = Some(parser.value().map_err(err)?.into()),
                Long("gizmos") => f.gizmos = true,
                Long("window") => {
                    let v: String = parser.value().map_err(err)?.string().map_err(err)?;
                    let size = v
                        .split_once('x')
                        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                        .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0);
                    f.window = Some(size.ok_or(format!("--window: WxH expected, got {v}"))?);
                }
                Short('h') | Long("help") => {
                    println!("{HELP}");
                    std::process::exit(0);
                }
                Value(v) => f.positional.push(v.string().map_err(err)?),
                _ => return Err(arg.unexpected().to_string()),
            }
        }
        if !(f.seconds.is_finite() && f.seconds > 0.0) {
            return Err(format!("--seconds must be > 0, got {}", f.seconds));
        }
        if let Some(s) = f.spacing
            && !(s.is_finite() && s > 0.0)
        {
            return Err(format!("--spacing must be > 0, got {s}"));
        }
        // winit panics without a display: say so once and run headless instead.
        if !f.headless
            && std::env::var_os("DISPLAY").is_none()
            && std::env::var_os("WAYLAND_DISPLAY").is_none()
        {
            eprintln!("no display (neither DISPLAY nor WAYLAND_DISPLAY is set): running headless");
            f.headless = true;
        }
        Ok(f)
    }
}
