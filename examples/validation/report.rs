//! Writing the suite's results: the markdown table, the JSON file and the plots.

use std::path::Path;

use super::Case;

/// File name of a case's plot.
pub fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    s.split('_')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// The table: one row per run.
pub fn markdown(cases: &[Case]) -> String {
    let mut s = String::from(
        "| case | error measure | resolution | particles | steps | wall time (s) | error | mean density error |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        for p in &c.points {
            s += &format!(
                "| {} | {} | {} | {} | {} | {:.2} | {:.3} % | {:.3} % |\n",
                c.name,
                c.error_measure.replace('|', "\\|"),
                p.resolution,
                p.particles,
                p.steps,
                p.wall_seconds,
                p.error * 100.0,
                p.density_error * 100.0
            );
        }
    }
    s
}

pub fn write_outputs(dir: &Path, cases: &[Case]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, text: String| {
        std::fs::write(dir.join(name), text).map_err(|e| format!("cannot write {name}: {e}"))
    };
    write("validation.md", markdown(cases))?;
    write(
        "validation.json",
        serde_json::to_string_pretty(cases).map_err(|e| e.to_string())?,
    )?;
    plot::register_font()?;
    for c in cases {
        plot::error_against_time(&dir.join(format!("{}.png", slug(&c.name))), &c.name, &[c])?;
    }
    let all: Vec<&Case> = cases.iter().collect();
    plot::error_against_time(&dir.join("all_cases.png"), "All cases", &all)?;
    Ok(())
}

mod plot {
    use std::path::Path;

    use plotters::prelude::*;

    use crate::validation::Case;

    static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

    /// plotters' pure-Rust text draws nothing until a font is registered.
    pub fn register_font() -> Result<(), String> {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "cannot register the plot font".to_string())
    }

    /// Log-log plot of error (%) against wall time (s), one line per case.
    pub fn error_against_time(path: &Path, title: &str, cases: &[&Case]) -> Result<(), String> {
        draw(path, title, cases).map_err(|e| format!("plot {}: {e}", path.display()))
    }

    fn draw(path: &Path, title: &str, cases: &[&Case]) -> Result<(), Box<dyn std::error::Error>> {
        let pts: Vec<(f64, f64)> = cases
            .iter()
            .flat_map(|c| c.points.iter())
            .filter(|p| p.error.is_finite() && p.error > 0.0)
            .map(|p| (p.wall_seconds.max(1e-3), p.error * 100.0))
            .collect();
        let (t0, t1) = bounds(pts.iter().map(|p| p.0));
        let (e0, e1) = bounds(pts.iter().map(|p| p.1));
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 26))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("wall time (s)")
            .y_desc("error (%)")
            .label_style(("sans-serif", 16))
            .draw()?;
        for (k, c) in cases.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let line: Vec<(f64, f64)> = c
                .points
                .iter()
                .filter(|p| p.error.is_finite() && p.error > 0.0)
                .map(|p| (p.wall_seconds.max(1e-3), p.error * 100.0))
                .collect();
            chart
                .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))?
                .label(c.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(line.iter().map(|&p| Circle::new(p, 5, colour.filled())))?;
            chart.draw_series(
                c.points
                    .iter()
                    .filter(|p| p.error.is_finite() && p.error > 0.0)
                    .map(|p| {
                        Text::new(
                            p.resolution.clone(),
                            (p.wall_seconds.max(1e-3), p.error * 100.0),
                            ("sans-serif", 13),
                        )
                    }),
            )?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()?;
        root.present()?;
        Ok(())
    }

    /// A log-scale range around the values (a decade if there is only one).
    fn bounds(v: impl Iterator<Item = f64>) -> (f64, f64) {
        let (lo, hi) = v.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
        if !lo.is_finite() || hi <= 0.0 {
            return (0.1, 10.0);
        }
        (lo / 1.6, hi * 1.6)
    }
}
