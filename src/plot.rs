//! Layer 9 (plot) — may use: math, plotters, resvg.
//!
//! Figures as SVG (and PNG, rendered from the SVG), from records the numerics produced:
//! [`RegionFigure`] (regions overlaid with the projected feet, the CoM and its margin — thesis
//! Fig. 5-3, 5-6, 5-8), [`SlicesFigure`] (a volume's slices per height and its areas — Fig.
//! 5-10) and [`LineChart`] (`max |λ|` against stance time — Fig. 3-4's role — and design-study
//! charts: a result against a sweep axis, one line per value of another axis). An edge
//! module: it consumes values and is never called from the numerics.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// What a region layer is: its colour, the same in every figure (`plot regions`, `plot rows`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerKind {
    Reachable,
    Friction,
    Actuation,
    Feasible,
    /// Global regions and volume slices.
    Global,
    /// The convex hull of a global region (the thesis's `G`).
    GlobalHull,
    /// A global region's inner and outer bounds (the uncertainty band between them).
    Bound,
    Other,
}

impl LayerKind {
    /// The kind of a dataset row's `analysis`.
    pub(crate) fn of_analysis(analysis: &str) -> LayerKind {
        match analysis {
            "friction" => LayerKind::Friction,
            "actuation" => LayerKind::Actuation,
            "feasible" => LayerKind::Feasible,
            "reachable" => LayerKind::Reachable,
            a if a.starts_with("global") || a.starts_with("volume") => LayerKind::Global,
            _ => LayerKind::Other,
        }
    }
    fn colour(self) -> RGBColor {
        match self {
            LayerKind::Reachable => RGBColor(127, 127, 127),
            LayerKind::Friction => RGBColor(31, 119, 180),
            LayerKind::Actuation => RGBColor(44, 160, 44),
            LayerKind::Feasible => RGBColor(255, 127, 14),
            LayerKind::Global => RGBColor(148, 103, 189),
            LayerKind::GlobalHull => RGBColor(90, 60, 120),
            LayerKind::Bound => RGBColor(200, 170, 230),
            LayerKind::Other => RGBColor(140, 86, 75),
        }
    }
    /// The layers that fix the view: the ones a reader looks at.
    fn in_focus(self) -> bool {
        matches!(
            self,
            LayerKind::Friction | LayerKind::Feasible | LayerKind::Global
        )
    }
}

/// One region of a [`RegionFigure`].
#[derive(Clone, Debug, PartialEq)]
pub struct RegionLayer {
    pub label: String,
    pub polygon: Vec<[f64; 2]>,
    pub kind: LayerKind,
    /// Drawn dashed: a result that is not final (a SIP region that did not converge).
    pub dashed: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RegionFigure {
    pub title: String,
    /// Drawn in order (the first at the back).
    pub layers: Vec<RegionLayer>,
    /// Footholds projected on the ground plane.
    pub feet: Vec<[f64; 2]>,
    pub com: Option<[f64; 2]>,
    /// The CoM's margin (m) and the region it is measured in: drawn as a circle about the
    /// CoM when positive.
    pub margin: Option<(f64, String)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Sweep values with no result (an empty region has no margin), and the status:
    /// drawn as gap markers on the x axis.
    pub missing: Vec<(f64, String)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// A horizontal reference line and its label (e.g. `|λ| = 1`).
    pub reference: Option<(f64, String)>,
    /// Points only, no lines (a scatter of samples).
    pub scatter: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub height: f64,
    pub status: String,
    pub area: f64,
    pub polygon: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SlicesFigure {
    pub title: String,
    pub slices: Vec<Slice>,
    pub volume: f64,
}

const SIZE: (u32, u32) = (800, 600);
/// Region figures: the plot area (760 × 720) is about square, so metres are equal on both
/// axes; the legend is a panel to its right, never over the data.
const REGION_SIZE: (u32, u32) = (1080, 720);
const REGION_PLOT_WIDTH: u32 = 760;
/// Volume figures: the slices, the legend of heights, the areas.
const SLICES_SIZE: (u32, u32) = (1100, 600);
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// A figure that could not be drawn or encoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlotError(pub String);

fn e<E: std::fmt::Debug>(x: E) -> PlotError {
    PlotError(format!("drawing: {x:?}"))
}

/// Bounds of points with a relative pad, square when `equal`.
fn bounds(
    pts: impl Iterator<Item = (f64, f64)>,
    pad: f64,
    equal: bool,
) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let (mut w, mut h) = ((x1 - x0).max(1e-6), (y1 - y0).max(1e-6));
    if equal {
        let s = w.max(h);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        w = s;
        h = s;
        x0 = cx - 0.5 * s;
        x1 = cx + 0.5 * s;
        y0 = cy - 0.5 * s;
        y1 = cy + 0.5 * s;
    }
    ((x0 - pad * w, x1 + pad * w), (y0 - pad * h, y1 + pad * h))
}

fn closed(p: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = p.iter().map(|q| (q[0], q[1])).collect();
    if let Some(&f) = v.first() {
        v.push(f);
    }
    v
}

/// Axis tick text: at most 3 decimals, trailing zeros dropped, never "-0".
fn tick(v: &f64) -> String {
    let t = format!("{:.3}", v);
    let t = if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    };
    if t == "-0" {
        "0".into()
    } else {
        t
    }
}

/// The `k`-th layer of one kind: the kind's colour, alternately darker and lighter, so that
/// two rows of one analysis differ (the dash pattern differs too).
fn shade(base: RGBColor, k: usize) -> RGBColor {
    if k == 0 {
        return base;
    }
    // Steps of 18 % towards black or white, cycling after three each way.
    let step = 0.18 * ((k.div_ceil(2) - 1) % 3 + 1) as f64;
    let towards = if k % 2 == 1 { 0.0 } else { 255.0 };
    let mix = |c: u8| (c as f64 + (towards - c as f64) * step).round() as u8;
    RGBColor(mix(base.0), mix(base.1), mix(base.2))
}

/// A chart in metres on both axes.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A path in data coordinates, solid or dashed (`(dash, gap)` in pixels).
fn stroke(
    c: &mut Chart,
    pts: Vec<(f64, f64)>,
    style: ShapeStyle,
    dash: Option<(u32, u32)>,
) -> Result<(), PlotError> {
    match dash {
        Some((d, g)) => c.draw_series(std::iter::once(DashedPathElement::new(pts, d, g, style))),
        None => c.draw_series(std::iter::once(PathElement::new(pts, style))),
    }
    .map(|_| ())
    .map_err(e)
}

/// A legend swatch's path in pixels, solid or dashed.
fn stroke_px(
    area: &DrawingArea<SVGBackend, Shift>,
    pts: Vec<(i32, i32)>,
    colour: RGBColor,
    dashed: bool,
) -> Result<(), PlotError> {
    let style = colour.stroke_width(2);
    if dashed {
        area.draw(&DashedPathElement::new(pts, 4, 3, style))
    } else {
        area.draw(&PathElement::new(pts, style))
    }
    .map_err(e)
}

/// What a legend entry shows beside its text.
enum Marker {
    Area { colour: RGBColor, dashed: bool },
    Line { colour: RGBColor, dashed: bool },
    Dot,
    Cross,
    Ring,
}

/// A legend drawn in its own panel (outside the plot): one entry per line, long texts
/// wrapped at `wrap` characters.
fn legend(
    area: &DrawingArea<SVGBackend, Shift>,
    entries: &[(Marker, String)],
    wrap: usize,
) -> Result<(), PlotError> {
    // Compact when the entries would not fit the panel; the rest counted at the bottom.
    let height = area.dim_in_pixel().1 as i32;
    let lines: usize = entries.iter().map(|(_, t)| wrapped(t, wrap).len()).sum();
    let compact = 60 + 16 * lines as i32 + 22 * entries.len() as i32 > height;
    let (size, line_h, gap, wrap) = if compact {
        (11, 13, 16, wrap + wrap / 4)
    } else {
        (13, 16, 22, wrap)
    };
    let font = ("sans-serif", size).into_font();
    let (mut y, x) = (if compact { 30i32 } else { 60i32 }, 8i32);
    for (n, (m, text)) in entries.iter().enumerate() {
        let need = line_h * wrapped(text, wrap).len() as i32 + gap;
        if y + need + gap > height {
            area.draw(&Text::new(
                format!("… and {} more (narrow the selection)", entries.len() - n),
                (x, y),
                font.clone(),
            ))
            .map_err(e)?;
            break;
        }
        let (cx, cy) = (x + 8, y + 7);
        match m {
            Marker::Area { colour, dashed } => {
                area.draw(&Rectangle::new(
                    [(x, y), (x + 16, y + 14)],
                    colour.mix(0.25).filled(),
                ))
                .map_err(e)?;
                let edge = vec![(x, y), (x + 16, y), (x + 16, y + 14), (x, y + 14), (x, y)];
                stroke_px(area, edge, *colour, *dashed)?;
            }
            Marker::Line { colour, dashed } => {
                stroke_px(area, vec![(x, cy), (x + 18, cy)], *colour, *dashed)?;
            }
            Marker::Dot => area
                .draw(&Circle::new((cx, cy), 5, BLACK.filled()))
                .map_err(e)?,
            Marker::Cross => area
                .draw(&Cross::new((cx, cy), 6, RED.stroke_width(3)))
                .map_err(e)?,
            Marker::Ring => area
                .draw(&Circle::new((cx, cy), 7, RED.mix(0.6)))
                .map_err(e)?,
        }
        for (k, line) in wrapped(text, wrap).into_iter().enumerate() {
            if k > 0 {
                y += line_h;
            }
            area.draw(&Text::new(line, (x + 26, y), font.clone()))
                .map_err(e)?;
        }
        y += gap;
    }
    Ok(())
}

/// `text` in lines of at most `width` characters, broken after spaces or commas.
fn wrapped(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_inclusive([' ', ',']) {
        let cur = lines.last_mut().expect("one line");
        if !cur.is_empty() && cur.chars().count() + word.chars().count() > width {
            lines.push(word.trim_start().to_string());
        } else {
            cur.push_str(word);
        }
    }
    lines
        .into_iter()
        .map(|l| l.trim_end().to_string())
        .collect()
}

/// The view of a region figure: the layers in focus (friction, feasible, global), the feet
/// and the CoM; another layer widens it only when it is not far larger (a Go1's actuation
/// region would shrink the feasible region to a dot). Returns the view and, per layer,
/// whether it reaches beyond it.
/// The x and y ranges of a view.
type View = ((f64, f64), (f64, f64));

fn region_view(f: &RegionFigure) -> (View, Vec<bool>) {
    let pts_of = |l: &RegionLayer| l.polygon.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    let marks: Vec<(f64, f64)> = f
        .feet
        .iter()
        .chain(f.com.iter())
        .map(|p| (p[0], p[1]))
        .collect();
    let mut focus: Vec<(f64, f64)> = marks.clone();
    for l in f.layers.iter().filter(|l| l.kind.in_focus()) {
        focus.extend(pts_of(l));
    }
    if focus.is_empty() {
        focus = f.layers.iter().flat_map(pts_of).collect();
    }
    let ((x0, x1), (y0, y1)) = bounds(focus.iter().copied(), 0.0, false);
    let (w, h) = ((x1 - x0).max(1e-3), (y1 - y0).max(1e-3));
    let mut all = focus;
    let mut beyond = Vec::new();
    for l in &f.layers {
        let p = pts_of(l);
        let ((a0, a1), (b0, b1)) = bounds(p.iter().copied(), 0.0, false);
        let far = !l.kind.in_focus()
            && !p.is_empty()
            && (a0 < x0 - 0.6 * w || a1 > x1 + 0.6 * w || b0 < y0 - 0.6 * h || b1 > y1 + 0.6 * h);
        if !far {
            all.extend(p);
        }
        beyond.push(far);
    }
    (bounds(all.into_iter(), 0.08, true), beyond)
}

/// A convex polygon clipped to the box (Sutherland–Hodgman, one side at a time).
fn clip_to_box(p: &[[f64; 2]], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Vec<[f64; 2]> {
    let sides: [(usize, f64, bool); 4] =
        [(0, x0, true), (0, x1, false), (1, y0, true), (1, y1, false)];
    let mut out = p.to_vec();
    for (axis, v, keep_above) in sides {
        let inside = |q: &[f64; 2]| {
            if keep_above {
                q[axis] >= v
            } else {
                q[axis] <= v
            }
        };
        let input = std::mem::take(&mut out);
        for k in 0..input.len() {
            let (a, b) = (input[k], input[(k + 1) % input.len()]);
            if inside(&a) {
                out.push(a);
            }
            if inside(&a) != inside(&b) {
                let t = (v - a[axis]) / (b[axis] - a[axis]);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
    }
    out
}

fn draw_regions(root: &DrawingArea<SVGBackend, Shift>, f: &RegionFigure) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let (plot_area, legend_area) = root.split_horizontally(REGION_PLOT_WIDTH);
    let (((x0, x1), (y0, y1)), beyond) = region_view(f);
    let mut c = ChartBuilder::on(&plot_area)
        .caption(&f.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("CoM x (m)")
        .y_desc("CoM y (m)")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    let mut entries = Vec::new();
    let mut seen: Vec<LayerKind> = Vec::new();
    for (l, far) in f.layers.iter().zip(&beyond) {
        let k = seen.iter().filter(|s| **s == l.kind).count();
        seen.push(l.kind);
        let col = shade(l.kind.colour(), k);
        let dashed = l.dashed || k % 2 == 1;
        let poly = clip_to_box(&l.polygon, (x0, x1), (y0, y1));
        if poly.len() >= 3 {
            c.draw_series(std::iter::once(Polygon::new(
                poly.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                col.mix(0.18),
            )))
            .map_err(e)?;
        }
        // The outline inside the view: the clipped polygon's edges but those the clip made
        // along the view's sides.
        let on_side = |a: &[f64; 2], b: &[f64; 2]| {
            let tol = 1e-9 * (1.0 + (x1 - x0).abs() + (y1 - y0).abs());
            [(0, x0), (0, x1), (1, y0), (1, y1)]
                .iter()
                .any(|(k, v)| (a[*k] - v).abs() <= tol && (b[*k] - v).abs() <= tol)
        };
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            if poly.len() > 2 && on_side(&a, &b) {
                continue;
            }
            let dash = dashed.then_some((8, 5));
            stroke(
                &mut c,
                vec![(a[0], a[1]), (b[0], b[1])],
                col.stroke_width(2),
                dash,
            )?;
        }
        let label = if *far {
            format!("{} — extends beyond the view", l.label)
        } else {
            l.label.clone()
        };
        entries.push((
            Marker::Area {
                colour: col,
                dashed,
            },
            label,
        ));
    }
    if !f.feet.is_empty() {
        c.draw_series(
            f.feet
                .iter()
                .map(|p| Circle::new((p[0], p[1]), 6, BLACK.filled())),
        )
        .map_err(e)?;
        entries.push((Marker::Dot, "feet (projected on the ground)".into()));
    }
    if let Some(com) = f.com {
        c.draw_series(std::iter::once(Cross::new(
            (com[0], com[1]),
            8,
            RED.stroke_width(3),
        )))
        .map_err(e)?;
        entries.push((Marker::Cross, "CoM".into()));
        if let Some((m, region)) = &f.margin {
            if *m > 0.0 {
                let circle: Vec<(f64, f64)> = (0..=72)
                    .map(|k| {
                        let t = std::f64::consts::TAU * k as f64 / 72.0;
                        (com[0] + m * t.cos(), com[1] + m * t.sin())
                    })
                    .collect();
                c.draw_series(std::iter::once(PathElement::new(circle, RED.mix(0.6))))
                    .map_err(e)?;
                entries.push((
                    Marker::Ring,
                    format!(
                        "margin {:.1} cm (circle radius): distance from the CoM to the boundary of the {region} region",
                        100.0 * m
                    ),
                ));
            } else {
                entries.push((
                    Marker::Ring,
                    format!(
                        "margin {:.1} cm: the CoM is outside the {region} region",
                        100.0 * m
                    ),
                ));
            }
        }
    }
    legend(&legend_area, &entries, 38)
}

fn draw_lines(root: &DrawingArea<SVGBackend, Shift>, f: &LineChart) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    // A data point: where the reference line and the gap markers sit in the other axis.
    let (x_any, y_any) = f
        .series
        .iter()
        .flat_map(|s| s.points.first())
        .next()
        .copied()
        .unwrap_or((0.0, 0.0));
    let pts = f
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(f.reference.iter().map(|r| (x_any, r.0)))
        .chain(
            f.series
                .iter()
                .flat_map(|s| s.missing.iter().map(|m| (m.0, y_any))),
        );
    let ((x0, x1), (y0, mut y1)) = bounds(pts, 0.05, false);
    if f.scatter {
        // Samples fill the plot: a band above them holds the legend.
        y1 += 0.06 * (1 + f.series.len()) as f64 * (y1 - y0);
    }
    let mut c = ChartBuilder::on(root)
        .caption(&f.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc(&f.x_label)
        .y_desc(&f.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    for (i, s) in f.series.iter().enumerate() {
        let col = COLORS[i % COLORS.len()];
        if f.scatter {
            c.draw_series(s.points.iter().map(|p| Circle::new(*p, 3, col.filled())))
                .map_err(e)?
                .label(&s.label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, col.filled()));
            continue;
        }
        c.draw_series(LineSeries::new(
            s.points.iter().copied(),
            col.stroke_width(2),
        ))
        .map_err(e)?
        .label(&s.label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
        c.draw_series(s.points.iter().map(|p| Circle::new(*p, 3, col.filled())))
            .map_err(e)?;
    }
    // Sweep values without a result: a cross on the x axis in the line's colour.
    let mut statuses: Vec<&str> = f
        .series
        .iter()
        .flat_map(|s| s.missing.iter().map(|m| m.1.as_str()))
        .collect();
    statuses.sort();
    statuses.dedup();
    if !statuses.is_empty() {
        let y_gap = y0 + 0.02 * (y1 - y0);
        for (i, s) in f.series.iter().enumerate() {
            let col = COLORS[i % COLORS.len()];
            c.draw_series(
                s.missing
                    .iter()
                    .map(|m| Cross::new((m.0, y_gap), 6, col.stroke_width(2))),
            )
            .map_err(e)?;
        }
        c.draw_series(std::iter::empty::<Cross<(f64, f64), i32>>())
            .map_err(e)?
            .label(format!("no value: {}", statuses.join(", ")))
            .legend(|(x, y)| Cross::new((x + 7, y), 5, BLACK.stroke_width(2)));
    }
    if let Some((r, label)) = &f.reference {
        c.draw_series(std::iter::once(PathElement::new(
            vec![(x0, *r), (x1, *r)],
            BLACK.mix(0.6),
        )))
        .map_err(e)?
        .label(label)
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.mix(0.6)));
    }
    // The legend goes to the corner with the fewest data points.
    let corner = |fx: f64, fy: f64| {
        f.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| {
                let (u, v) = ((p.0 - x0) / (x1 - x0), (p.1 - y0) / (y1 - y0));
                (u - fx).abs() < 0.35 && (v - fy).abs() < 0.3
            })
            .count()
    };
    let pos = [
        (corner(0.0, 1.0), SeriesLabelPosition::UpperLeft),
        (corner(1.0, 1.0), SeriesLabelPosition::UpperRight),
        (corner(0.0, 0.0), SeriesLabelPosition::LowerLeft),
        (corner(1.0, 0.0), SeriesLabelPosition::LowerRight),
    ]
    .into_iter()
    .min_by_key(|p| p.0)
    .map(|p| p.1)
    .filter(|_| !f.scatter)
    .unwrap_or(SeriesLabelPosition::UpperLeft);
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(pos)
        .draw()
        .map_err(e)?;
    Ok(())
}

fn draw_slices(root: &DrawingArea<SVGBackend, Shift>, f: &SlicesFigure) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let root = root
        .titled(
            &format!("{} — volume {:.4} m³", f.title, f.volume),
            ("sans-serif", 20),
        )
        .map_err(e)?;
    let (left, rest) = root.split_horizontally(520);
    let (legend_area, right) = rest.split_horizontally(170);
    let pts = f
        .slices
        .iter()
        .flat_map(|s| s.polygon.iter().map(|p| (p[0], p[1])));
    let ((x0, x1), (y0, y1)) = bounds(pts, 0.08, true);
    let mut c = ChartBuilder::on(&left)
        .caption("slices (CoM xy) per trunk height", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("CoM x (m)")
        .y_desc("CoM y (m)")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    // Adjacent heights differ in hue, in lightness and in dash.
    let n = f.slices.len().max(2) as f64 - 1.0;
    let colour = |i: usize| {
        let l = if i.is_multiple_of(2) { 0.36 } else { 0.56 };
        HSLColor(0.75 * (1.0 - i as f64 / n), 0.85, l)
    };
    let mut entries = Vec::new();
    for (i, s) in f.slices.iter().enumerate() {
        let col = colour(i);
        let dashed = i % 2 == 1;
        if s.polygon.len() >= 2 {
            let dash = dashed.then_some((7, 4));
            stroke(&mut c, closed(&s.polygon), col.stroke_width(2), dash)?;
        }
        let rgb = {
            let (r, g, b) = col.rgb();
            RGBColor(r, g, b)
        };
        let label = if s.polygon.len() >= 2 {
            format!("{} m", tick(&s.height))
        } else {
            format!("{} m: {}", tick(&s.height), s.status)
        };
        entries.push((
            Marker::Line {
                colour: rgb,
                dashed,
            },
            label,
        ));
    }
    legend(&legend_area, &entries, 18)?;
    let hs: Vec<(f64, f64)> = f.slices.iter().map(|s| (s.height, s.area)).collect();
    let ((h0, h1), (a0, a1)) = bounds(
        hs.iter()
            .copied()
            .chain(std::iter::once((hs.first().map_or(0.0, |p| p.0), 0.0))),
        0.06,
        false,
    );
    let mut c = ChartBuilder::on(&right)
        .caption("area per height (× : no region)", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(h0..h1, a0..a1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("trunk height (m)")
        .y_desc("area (m²)")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(
        hs.iter().copied(),
        COLORS[0].stroke_width(2),
    ))
    .map_err(e)?;
    let mut last_status = "ok";
    for (i, s) in f.slices.iter().enumerate() {
        if s.status == "ok" {
            c.draw_series(std::iter::once(Circle::new(
                (s.height, s.area),
                5,
                colour(i).filled(),
            )))
            .map_err(e)?;
        } else {
            c.draw_series(std::iter::once(Cross::new(
                (s.height, s.area),
                6,
                RED.stroke_width(2),
            )))
            .map_err(e)?;
        }
        if s.status != "ok" && s.status != last_status {
            c.draw_series(std::iter::once(Text::new(
                s.status.clone(),
                (s.height, s.area + 0.04 * (a1 - a0)),
                ("sans-serif", 11).into_font().color(&RED),
            )))
            .map_err(e)?;
        }
        last_status = &s.status;
    }
    Ok(())
}

fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(e)?;
    }
    Ok(s)
}

pub fn region_svg(f: &RegionFigure) -> Result<String, PlotError> {
    svg(REGION_SIZE, |r| draw_regions(r, f))
}

pub fn line_svg(f: &LineChart) -> Result<String, PlotError> {
    svg(SIZE, |r| draw_lines(r, f))
}

pub fn slices_svg(f: &SlicesFigure) -> Result<String, PlotError> {
    svg(SLICES_SIZE, |r| draw_slices(r, f))
}

/// Renders an SVG to PNG bytes (system fonts; `sans-serif` is DejaVu Sans, Liberation Sans or
/// whatever sans face is installed).
pub fn png(svg: &str) -> Result<Vec<u8>, PlotError> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    for fam in [
        "DejaVu Sans",
        "Liberation Sans",
        "Arial",
        "Helvetica",
        "Noto Sans",
    ] {
        if db.faces().any(|f| f.families.iter().any(|(n, _)| n == fam)) {
            db.set_sans_serif_family(fam);
            break;
        }
    }
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|x| PlotError(format!("SVG: {x}")))?;
    let size = tree.size().to_int_size();
    let mut pix = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| PlotError("empty figure".into()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pix.as_mut());
    pix.encode_png().map_err(|x| PlotError(format!("PNG: {x}")))
}
