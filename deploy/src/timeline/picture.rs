//! The timeline as a picture, like the paper's Fig. 18a: one row per robot, its
//! states as bars against robot time, each authorization as a tick mark at the
//! start it allowed, and each robot's wait before a synchronization as a hatched
//! bar labelled with its length, as SVG and PNG (labels need a TrueType font on the
//! machine; without one the bars are drawn unlabelled).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Timeline;

const ROW_H: i32 = 60;
const LEFT: i32 = 120;
const TOP: i32 = 40;
const WIDTH: u32 = 1100;

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(76, 114, 176),
        RGBColor(221, 132, 82),
        RGBColor(85, 168, 104),
        RGBColor(196, 78, 82),
        RGBColor(129, 114, 179),
        RGBColor(147, 120, 96),
        RGBColor(218, 139, 195),
        RGBColor(140, 140, 140),
    ];
    C[i % C.len()]
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    t: &Timeline,
    text: bool,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (w, _) = root.dim_in_pixel();
    let plot_w = w as i32 - LEFT - 30;
    let end = t.end_s.max(0.1);
    let x = |s: f64| LEFT + ((s / end) * plot_w as f64) as i32;
    let row = |robot: &str| t.robots.iter().position(|r| r == robot).unwrap_or(0) as i32;
    let font = ("sans-serif", 13).into_font();
    let small = ("sans-serif", 11).into_font();
    // States: a name per distinct state, coloured in first-seen order.
    let mut names: Vec<&str> = Vec::new();
    for s in &t.spans {
        if !names.contains(&s.state.as_str()) {
            names.push(&s.state);
        }
    }
    for (i, r) in t.robots.iter().enumerate() {
        let y = TOP + i as i32 * ROW_H;
        root.draw(&PathElement::new(
            vec![(LEFT, y + ROW_H / 2), (LEFT + plot_w, y + ROW_H / 2)],
            RGBColor(220, 220, 220),
        ))
        .map_err(e)?;
        if text {
            root.draw(&Text::new(r.clone(), (8, y + ROW_H / 2 - 7), font.clone()))
                .map_err(e)?;
        }
    }
    for s in &t.spans {
        let y = TOP + row(&s.robot) * ROW_H;
        let c = palette(names.iter().position(|n| *n == s.state).unwrap_or(0));
        let (x0, x1) = (
            x(s.start_s),
            x(s.end_s.unwrap_or(end)).max(x(s.start_s) + 2),
        );
        root.draw(&Rectangle::new(
            [(x0, y + 12), (x1, y + ROW_H - 12)],
            c.mix(0.85).filled(),
        ))
        .map_err(e)?;
        root.draw(&Rectangle::new([(x0, y + 12), (x1, y + ROW_H - 12)], BLACK))
            .map_err(e)?;
        if text && x1 - x0 > 40 {
            root.draw(&Text::new(
                s.state.clone(),
                (x0 + 3, y + ROW_H / 2 - 6),
                small.clone(),
            ))
            .map_err(e)?;
        }
    }
    for sync in &t.syncs {
        for w in &sync.waits {
            let y = TOP + row(&w.robot) * ROW_H;
            let (x0, x1) = (x(w.ready_s), x(w.start_s));
            if w.waited_s > 0.005 && x1 > x0 {
                root.draw(&Rectangle::new(
                    [(x0, y + 22), (x1, y + ROW_H - 22)],
                    RGBColor(120, 120, 120).mix(0.35).filled(),
                ))
                .map_err(e)?;
                if text && w.waited_s >= 0.1 {
                    root.draw(&Text::new(
                        format!("wait {:.2} s", w.waited_s),
                        (x0 + 2, y + ROW_H - 20),
                        small.clone(),
                    ))
                    .map_err(e)?;
                }
            }
            // The authorization: a red tick at the start it allowed.
            let xa = x(w.start_s);
            root.draw(&PathElement::new(
                vec![(xa, y + 4), (xa, y + ROW_H - 4)],
                RED.stroke_width(2),
            ))
            .map_err(e)?;
        }
    }
    // Time axis.
    let bottom = TOP + t.robots.len() as i32 * ROW_H + 8;
    root.draw(&PathElement::new(
        vec![(LEFT, bottom), (LEFT + plot_w, bottom)],
        BLACK,
    ))
    .map_err(e)?;
    // A round step giving at most a dozen ticks, whatever the run's length.
    let raw = end / 10.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| end / s <= 12.0)
        .unwrap_or(10.0 * mag);
    let mut s = 0.0;
    while s <= end + 1e-9 {
        root.draw(&PathElement::new(
            vec![(x(s), bottom), (x(s), bottom + 5)],
            BLACK,
        ))
        .map_err(e)?;
        if text {
            root.draw(&Text::new(
                format!("{s:.1}"),
                (x(s) - 8, bottom + 8),
                small.clone(),
            ))
            .map_err(e)?;
        }
        s += step;
    }
    if text {
        root.draw(&Text::new(
            "robot time (s); red: authorization, grey: waiting at a synchronization",
            (LEFT, 12),
            font.clone(),
        ))
        .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Writes `timeline.svg` and `timeline.png` into `dir`.
pub fn write(t: &Timeline, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let height = (TOP + t.robots.len().max(1) as i32 * ROW_H + 40) as u32;
    let text = manyhands_world::plot::register_font();
    let svg = dir.join("timeline.svg");
    draw(
        SVGBackend::new(&svg, (WIDTH, height)).into_drawing_area(),
        t,
        text,
    )?;
    let png = dir.join("timeline.png");
    draw(
        BitMapBackend::new(&png, (WIDTH, height)).into_drawing_area(),
        t,
        text,
    )?;
    Ok(vec![svg, png])
}
