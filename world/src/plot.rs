//! The robots' trajectories as a picture, like the paper's Fig. 19: (a) each robot's
//! horizontal travel and (b) its lift height against time, as SVG and PNG (plotters'
//! text needs a TrueType font on the machine).

use std::path::Path;

use plotters::prelude::*;

use crate::sim::World;

/// Where PNG text can come from.
const FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// A robot's name with its path (x, y) and lift height against time.
type Series = (String, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn series(world: &World) -> (Vec<Series>, f64) {
    let mut out = Vec::new();
    let end = world.records.last().map(|r| r.t_s).unwrap_or(1.0).max(0.1);
    for (i, r) in world.robots.iter().enumerate() {
        let first = world
            .records
            .first()
            .map(|rec| rec.robots[i])
            .unwrap_or([0.0; 8]);
        let horiz: Vec<(f64, f64)> = world
            .records
            .iter()
            .map(|rec| {
                let x = rec.robots[i];
                let (c, s) = (first[2].cos(), first[2].sin());
                (
                    rec.t_s,
                    ((x[0] - first[0]) * c + (x[1] - first[1]) * s) as f64,
                )
            })
            .collect();
        let vert: Vec<(f64, f64)> = world
            .records
            .iter()
            .map(|rec| (rec.t_s, rec.robots[i][3] as f64))
            .collect();
        out.push((r.id.clone(), horiz, vert));
    }
    (out, end)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    world: &World,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (data, end) = series(world);
    let panels = root.split_evenly((2, 1));
    let titles = [
        "(a) horizontal: travel along the initial heading (m)",
        "(b) vertical: lift height (m)",
    ];
    for (k, area) in panels.iter().enumerate() {
        let values: Vec<f64> = data
            .iter()
            .flat_map(|(_, h, v)| if k == 0 { h.clone() } else { v.clone() })
            .map(|p| p.1)
            .collect();
        let lo = values.iter().copied().fold(0.0, f64::min) - 0.02;
        let hi = values.iter().copied().fold(0.05, f64::max) + 0.02;
        let mut chart = ChartBuilder::on(area)
            .caption(titles[k], ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..end, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .draw()
            .map_err(e)?;
        for (i, (id, h, v)) in data.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let pts = if k == 0 { h.clone() } else { v.clone() };
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?
                .label(id.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Registers a TrueType font from the machine for plotters' text, once; whether
/// one was found. Without it, text cannot be drawn (plotters' `ab_glyph` needs one).
pub fn register_font() -> bool {
    static FOUND: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FOUND.get_or_init(|| {
        FONTS
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .is_some_and(|font| {
                let font: &'static [u8] = Box::leak(font.into_boxed_slice());
                plotters::style::register_font("sans-serif", FontStyle::Normal, font).is_ok()
            })
    })
}

/// Writes `trajectories.svg` and `trajectories.png` into `dir` (with a font on the
/// machine; without one there is no picture, as its axes need labels). Returns the
/// paths written.
pub fn write(world: &World, dir: &Path) -> Result<Vec<std::path::PathBuf>, String> {
    if !register_font() {
        return Err(format!(
            "no TrueType font (looked for {})",
            FONTS.join(", ")
        ));
    }
    let svg = dir.join("trajectories.svg");
    draw(SVGBackend::new(&svg, (900, 700)).into_drawing_area(), world)?;
    let png = dir.join("trajectories.png");
    draw(
        BitMapBackend::new(&png, (900, 700)).into_drawing_area(),
        world,
    )?;
    Ok(vec![svg, png])
}
