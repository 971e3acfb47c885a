//! The timeline as a picture, like the paper's Fig. 18a: one row per robot, its
//! states as bars against robot time, each authorization as a numbered tick at the
//! start it allowed, each robot's wait before a synchronization as a grey bar
//! labelled with its length, the fleet's holds as bands across every row, faults and
//! resynchronisations as marks, states resumed after a fault hatched, and a support
//! robot's hold after its last state as a pale bar — with a legend of every state
//! colour and mark below. As SVG and PNG (labels need a TrueType font on the machine;
//! without one the bars are drawn unlabelled).
//!
//! A state's colour comes from its name alone (a fixed palette indexed by a stable
//! hash of the name, a repeat's " (2)" left out), so `pull_out` has one colour in
//! every run and every picture.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{MarkKind, Span, SpanKind, Timeline};

const ROW_H: i32 = 60;
const LEFT: i32 = 120;
const TOP: i32 = 46;
const WIDTH: u32 = 1100;
const LEGEND_ROW_H: i32 = 18;
const LEGEND_COL_W: i32 = 240;

/// Twenty colours (Tableau's twenty, its red pair swapped for teal and olive so no
/// bar hides the red authorization ticks and fault marks).
const PALETTE: [RGBColor; 20] = [
    RGBColor(31, 119, 180),
    RGBColor(174, 199, 232),
    RGBColor(255, 127, 14),
    RGBColor(255, 187, 120),
    RGBColor(44, 160, 44),
    RGBColor(152, 223, 138),
    RGBColor(0, 128, 128),
    RGBColor(128, 128, 0),
    RGBColor(148, 103, 189),
    RGBColor(197, 176, 213),
    RGBColor(140, 86, 75),
    RGBColor(196, 156, 148),
    RGBColor(227, 119, 194),
    RGBColor(247, 182, 210),
    RGBColor(127, 127, 127),
    RGBColor(199, 199, 199),
    RGBColor(188, 189, 34),
    RGBColor(219, 219, 141),
    RGBColor(23, 190, 207),
    RGBColor(158, 218, 229),
];
/// Salt of the name hash, chosen once so that the states of the four paper programs
/// and the names `teacher segment` proposes (19 names) get 19 different colours.
const SALT: &[u8] = b"42163:";
const AUTH_RED: RGBColor = RGBColor(200, 30, 30);
const FAULT_RED: RGBColor = RGBColor(150, 0, 0);
const RESYNC_BLUE: RGBColor = RGBColor(20, 60, 200);
const HOLD_ORANGE: RGBColor = RGBColor(255, 150, 30);
const WAIT_GREY: RGBColor = RGBColor(120, 120, 120);

/// A state's name without the " (2)" that numbers a repeat within one robot.
pub fn base_name(state: &str) -> &str {
    match state.rsplit_once(" (") {
        Some((base, n)) if n.ends_with(')') && n[..n.len() - 1].parse::<u32>().is_ok() => base,
        _ => state,
    }
}

/// The colour of a state, from its name: FNV-1a over the salt and the base name.
pub fn colour_of(state: &str) -> RGBColor {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in SALT.iter().chain(base_name(state).as_bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    PALETTE[(h % PALETTE.len() as u64) as usize]
}

/// Every state's colour as `#rrggbb`, by base name (written into `timeline.json`).
pub fn colours(t: &Timeline) -> BTreeMap<String, String> {
    state_names(t)
        .into_iter()
        .map(|n| {
            let RGBColor(r, g, b) = colour_of(n);
            (n.to_string(), format!("#{r:02x}{g:02x}{b:02x}"))
        })
        .collect()
}

/// The base names of the states drawn, in first-seen order.
fn state_names(t: &Timeline) -> Vec<&str> {
    let mut names: Vec<&str> = Vec::new();
    for s in t
        .spans
        .iter()
        .filter(|s| matches!(s.kind, SpanKind::State | SpanKind::Resumed))
    {
        let n = base_name(&s.state);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    names
}

type Area<'a, DB> = DrawingArea<DB, plotters::coord::Shift>;

/// Pixel geometry of one picture.
struct Frame<'a> {
    t: &'a Timeline,
    plot_w: i32,
    end: f64,
    text: bool,
}

impl Frame<'_> {
    fn x(&self, s: f64) -> i32 {
        LEFT + ((s / self.end) * self.plot_w as f64) as i32
    }
    fn row_y(&self, robot: &str) -> i32 {
        TOP + self.t.robots.iter().position(|r| r == robot).unwrap_or(0) as i32 * ROW_H
    }
    fn rows_bottom(&self) -> i32 {
        TOP + self.t.robots.len() as i32 * ROW_H
    }
}

fn err<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

fn label<DB: DrawingBackend>(
    root: &Area<'_, DB>,
    f: &Frame<'_>,
    s: &str,
    at: (i32, i32),
    size: u32,
) -> Result<(), String> {
    if f.text {
        root.draw(&Text::new(
            s.to_string(),
            at,
            ("sans-serif", size).into_font(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Diagonal lines over a rectangle: a state resumed after a fault, a catch-up.
fn hatch<DB: DrawingBackend>(
    root: &Area<'_, DB>,
    (x0, y0): (i32, i32),
    (x1, y1): (i32, i32),
) -> Result<(), String> {
    // Lines rising at 45° from (x, y1), clipped to the rectangle's sides.
    let h = y1 - y0;
    let on_line = |x: i32, at: i32| (at, y1 - (at - x));
    let mut x = x0 - h;
    while x < x1 {
        let (a, b) = (on_line(x, x.max(x0)), on_line(x, (x + h).min(x1)));
        root.draw(&PathElement::new(vec![a, b], BLACK.mix(0.55)))
            .map_err(err)?;
        x += 7;
    }
    Ok(())
}

fn draw_holds<DB: DrawingBackend>(root: &Area<'_, DB>, f: &Frame<'_>) -> Result<(), String> {
    for h in &f.t.holds {
        let (x0, x1) = (
            f.x(h.from_s),
            f.x(h.to_s.unwrap_or(f.end)).max(f.x(h.from_s) + 3),
        );
        root.draw(&Rectangle::new(
            [(x0, TOP - 4), (x1, f.rows_bottom())],
            HOLD_ORANGE.mix(0.25).filled(),
        ))
        .map_err(err)?;
        label(root, f, "held", (x0 + 2, TOP - 14), 11)?;
    }
    Ok(())
}

fn draw_span<DB: DrawingBackend>(
    root: &Area<'_, DB>,
    f: &Frame<'_>,
    s: &Span,
) -> Result<(), String> {
    let y = f.row_y(&s.robot);
    let (x0, x1) = (
        f.x(s.start_s),
        f.x(s.end_s.unwrap_or(f.end)).max(f.x(s.start_s) + 2),
    );
    let (top, bottom) = (y + 12, y + ROW_H - 12);
    let (fill, name) = match s.kind {
        SpanKind::SupportHold => (colour_of("support").mix(0.35), "holding (support)"),
        SpanKind::CatchUp => (WAIT_GREY.mix(0.25), s.state.as_str()),
        SpanKind::State | SpanKind::Resumed => (colour_of(&s.state).mix(0.85), s.state.as_str()),
    };
    root.draw(&Rectangle::new([(x0, top), (x1, bottom)], fill.filled()))
        .map_err(err)?;
    root.draw(&Rectangle::new([(x0, top), (x1, bottom)], BLACK))
        .map_err(err)?;
    match (s.kind, s.resumed_at_s) {
        (SpanKind::CatchUp, _) => hatch(root, (x0, top), (x1, bottom))?,
        (_, Some(at)) => hatch(root, (f.x(at).clamp(x0, x1), top), (x1, bottom))?,
        _ => {}
    }
    if x1 - x0 > 40 {
        label(root, f, name, (x0 + 3, y + ROW_H / 2 - 6), 11)?;
    }
    Ok(())
}

fn draw_syncs<DB: DrawingBackend>(root: &Area<'_, DB>, f: &Frame<'_>) -> Result<(), String> {
    // Where each row's last number went, so close ticks do not print over each other.
    let mut last_number: BTreeMap<&str, i32> = BTreeMap::new();
    for sync in &f.t.syncs {
        for w in &sync.waits {
            let y = f.row_y(&w.robot);
            let (x0, x1) = (f.x(w.ready_s), f.x(w.start_s));
            if w.waited_s > 0.005 && x1 > x0 {
                root.draw(&Rectangle::new(
                    [(x0, y + 22), (x1, y + ROW_H - 22)],
                    WAIT_GREY.mix(0.35).filled(),
                ))
                .map_err(err)?;
                if w.waited_s >= 0.1 && x1 - x0 > 50 {
                    label(
                        root,
                        f,
                        &format!("wait {:.2} s", w.waited_s),
                        (x0 + 2, y + ROW_H - 20),
                        11,
                    )?;
                }
            }
            // The authorization: a red tick at the start it allowed, numbered.
            let xa = f.x(w.start_s);
            root.draw(&PathElement::new(
                vec![(xa, y + 4), (xa, y + ROW_H - 4)],
                AUTH_RED.stroke_width(2),
            ))
            .map_err(err)?;
            if last_number
                .get(w.robot.as_str())
                .is_none_or(|l| xa - l >= 18)
            {
                label(root, f, &sync.n.to_string(), (xa + 2, y - 2), 10)?;
                last_number.insert(&w.robot, xa);
            }
        }
    }
    Ok(())
}

fn fault_marker(x: i32, y: i32) -> Polygon<(i32, i32)> {
    Polygon::new(
        vec![(x - 6, y), (x + 6, y), (x, y + 10)],
        FAULT_RED.filled(),
    )
}

fn undone_marker(x: i32, y: i32) -> Polygon<(i32, i32)> {
    Polygon::new(vec![(x - 7, y), (x + 7, y), (x, y + 12)], BLACK.filled())
}

fn resync_marker(x: i32, y: i32) -> Circle<(i32, i32), i32> {
    Circle::new((x, y), 5, RESYNC_BLUE.filled())
}

fn draw_marks<DB: DrawingBackend>(root: &Area<'_, DB>, f: &Frame<'_>) -> Result<(), String> {
    for m in &f.t.marks {
        let x = f.x(m.at_s);
        let y = match &m.robot {
            Some(r) if f.t.robots.contains(r) => f.row_y(r) + 2,
            _ => TOP - 12,
        };
        match m.kind {
            MarkKind::Fault => root.draw(&fault_marker(x, y)).map_err(err)?,
            MarkKind::Resync => root.draw(&resync_marker(x, y + ROW_H - 10)).map_err(err)?,
            MarkKind::Undone => root.draw(&undone_marker(x, TOP - 12)).map_err(err)?,
        }
    }
    Ok(())
}

fn draw_axis<DB: DrawingBackend>(root: &Area<'_, DB>, f: &Frame<'_>) -> Result<i32, String> {
    let bottom = f.rows_bottom() + 8;
    root.draw(&PathElement::new(
        vec![(LEFT, bottom), (LEFT + f.plot_w, bottom)],
        BLACK,
    ))
    .map_err(err)?;
    // A round step giving at most a dozen ticks, whatever the run's length.
    let raw = f.end / 10.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| f.end / s <= 12.0)
        .unwrap_or(10.0 * mag);
    let mut s = 0.0;
    while s <= f.end + 1e-9 {
        root.draw(&PathElement::new(
            vec![(f.x(s), bottom), (f.x(s), bottom + 5)],
            BLACK,
        ))
        .map_err(err)?;
        label(root, f, &format!("{s:.1}"), (f.x(s) - 8, bottom + 8), 11)?;
        s += step;
    }
    label(
        root,
        f,
        "robot time (s)",
        (LEFT + f.plot_w - 90, bottom + 20),
        11,
    )?;
    Ok(bottom + 40)
}

/// The legend's entries after the states' colours, in drawing order.
const MARK_ENTRIES: [&str; 8] = [
    "authorization (synchronization point n)",
    "waiting at a synchronization",
    "fleet held by the master",
    "fault",
    "resynchronised after a fault",
    "resumed after a fault / catch-up",
    "support keeps its hold",
    "the task came undone (the world's predicate stopped holding)",
];

/// The legend: every state's colour, then what each mark means.
fn draw_legend<DB: DrawingBackend>(
    root: &Area<'_, DB>,
    f: &Frame<'_>,
    top: i32,
) -> Result<(), String> {
    label(root, f, "legend", (8, top), 13)?;
    let per_row = legend_per_row();
    let cell = |i: usize| {
        (
            LEFT + (i % per_row) as i32 * LEGEND_COL_W,
            top + (i / per_row) as i32 * LEGEND_ROW_H,
        )
    };
    let mut i = 0;
    for name in state_names(f.t) {
        let (x, y) = cell(i);
        root.draw(&Rectangle::new(
            [(x, y), (x + 22, y + 12)],
            colour_of(name).mix(0.85).filled(),
        ))
        .map_err(err)?;
        root.draw(&Rectangle::new([(x, y), (x + 22, y + 12)], BLACK))
            .map_err(err)?;
        label(root, f, name, (x + 28, y), 11)?;
        i += 1;
    }
    i = i.div_ceil(per_row) * per_row;
    for (k, what) in MARK_ENTRIES.iter().enumerate() {
        let (x, y) = cell(i + k);
        match k {
            0 => root
                .draw(&PathElement::new(
                    vec![(x + 11, y - 2), (x + 11, y + 14)],
                    AUTH_RED.stroke_width(2),
                ))
                .map_err(err)?,
            1 => root
                .draw(&Rectangle::new(
                    [(x, y + 2), (x + 22, y + 10)],
                    WAIT_GREY.mix(0.35).filled(),
                ))
                .map_err(err)?,
            2 => root
                .draw(&Rectangle::new(
                    [(x, y), (x + 22, y + 12)],
                    HOLD_ORANGE.mix(0.25).filled(),
                ))
                .map_err(err)?,
            3 => root.draw(&fault_marker(x + 11, y + 1)).map_err(err)?,
            4 => root.draw(&resync_marker(x + 11, y + 6)).map_err(err)?,
            5 => {
                root.draw(&Rectangle::new([(x, y), (x + 22, y + 12)], BLACK))
                    .map_err(err)?;
                hatch(root, (x, y), (x + 22, y + 12))?;
            }
            6 => root
                .draw(&Rectangle::new(
                    [(x, y), (x + 22, y + 12)],
                    colour_of("support").mix(0.35).filled(),
                ))
                .map_err(err)?,
            _ => root.draw(&undone_marker(x + 11, y)).map_err(err)?,
        }
        label(root, f, what, (x + 28, y), 11)?;
    }
    Ok(())
}

fn legend_per_row() -> usize {
    ((WIDTH as i32 - LEFT) / LEGEND_COL_W).max(1) as usize
}

fn legend_rows(t: &Timeline) -> i32 {
    let per_row = legend_per_row();
    (state_names(t).len().div_ceil(per_row) + MARK_ENTRIES.len().div_ceil(per_row)) as i32
}

fn draw<DB: DrawingBackend>(root: Area<'_, DB>, t: &Timeline, text: bool) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let f = Frame {
        t,
        plot_w: w as i32 - LEFT - 30,
        end: t.end_s.max(0.1),
        text,
    };
    label(
        &root,
        &f,
        "who did what when (robot time), and who waited for whom",
        (LEFT, 6),
        13,
    )?;
    draw_holds(&root, &f)?;
    for r in &t.robots {
        let y = f.row_y(r);
        root.draw(&PathElement::new(
            vec![(LEFT, y + ROW_H / 2), (LEFT + f.plot_w, y + ROW_H / 2)],
            RGBColor(220, 220, 220),
        ))
        .map_err(err)?;
        label(&root, &f, r, (8, y + ROW_H / 2 - 7), 13)?;
    }
    for s in &t.spans {
        draw_span(&root, &f, s)?;
    }
    draw_syncs(&root, &f)?;
    draw_marks(&root, &f)?;
    let legend_top = draw_axis(&root, &f)?;
    draw_legend(&root, &f, legend_top)?;
    root.present().map_err(err)
}

/// Writes `timeline.svg` and `timeline.png` into `dir`.
pub fn write(t: &Timeline, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let height =
        (TOP + t.robots.len().max(1) as i32 * ROW_H + 48 + (legend_rows(t) + 1) * LEGEND_ROW_H + 8)
            as u32;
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

#[cfg(test)]
mod tests {
    use super::*;

    const PULL_OUT: RGBColor = PALETTE[17];
    const SUPPORT: RGBColor = PALETTE[4];

    #[test]
    fn a_state_has_one_colour_whatever_the_run() {
        assert_eq!(base_name("Keep State (2)"), "Keep State");
        assert_eq!(base_name("hold (left)"), "hold (left)");
        assert_eq!(colour_of("Keep State"), colour_of("Keep State (2)"));
        // The hash and the palette are fixed: these stay as they are in every run and
        // every build (change them and every earlier picture's colours move).
        assert_eq!(colour_of("pull_out"), PULL_OUT);
        assert_eq!(colour_of("support"), SUPPORT);
        let names = [
            "approach",
            "grasp",
            "flip",
            "release",
            "support approach",
            "support grasp",
            "support",
            "lift",
            "hold",
            "searching horizontal",
            "found",
            "hold vertical",
            "Keep State",
            "pull_out",
            "searching vertical",
            "pull",
            "lower",
            "push",
            "Idle",
        ];
        let distinct: std::collections::BTreeSet<(u8, u8, u8)> = names
            .iter()
            .map(|n| {
                let RGBColor(r, g, b) = colour_of(n);
                (r, g, b)
            })
            .collect();
        assert_eq!(distinct.len(), names.len(), "each gets its own colour");
    }
}
