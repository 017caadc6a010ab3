//! Layer 9 (plot) — may use: math, plotters, resvg.
//!
//! Figures as SVG (and PNG, rendered from the SVG), from records the numerics produced:
//! [`RegionFigure`] (regions overlaid with the projected feet, the CoM and its margin — thesis
//! Fig. 5-3, 5-6, 5-8), [`SlicesFigure`] (a volume's slices per height and its areas — Fig.
//! 5-10) and [`LineChart`] (`max |λ|` against stance time — Fig. 3-4's role — and design-study
//! charts: a result against a sweep axis, one line per value of another axis). An edge
//! module: it consumes values and is never called from the numerics.

use plotters::coord::Shift;
use plotters::prelude::*;

/// One region of a [`RegionFigure`].
#[derive(Clone, Debug, PartialEq)]
pub struct RegionLayer {
    pub label: String,
    pub polygon: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RegionFigure {
    pub title: String,
    /// Drawn in order (the first at the back).
    pub layers: Vec<RegionLayer>,
    /// Footholds projected on the ground plane.
    pub feet: Vec<[f64; 2]>,
    pub com: Option<[f64; 2]>,
    /// The CoM's margin (m): drawn as a circle about the CoM when positive.
    pub margin: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// A horizontal reference line and its label (e.g. `|λ| = 1`).
    pub reference: Option<(f64, String)>,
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
/// Region figures: the plot area is about square, so metres are equal on both axes.
const REGION_SIZE: (u32, u32) = (760, 720);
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

fn draw_regions(root: &DrawingArea<SVGBackend, Shift>, f: &RegionFigure) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let pts = f
        .layers
        .iter()
        .flat_map(|l| l.polygon.iter().map(|p| (p[0], p[1])))
        .chain(f.feet.iter().map(|p| (p[0], p[1])))
        .chain(f.com.iter().map(|p| (p[0], p[1])));
    let ((x0, x1), (y0, y1)) = bounds(pts, 0.08, true);
    let mut c = ChartBuilder::on(root)
        .caption(&f.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    for (i, l) in f.layers.iter().enumerate() {
        let col = COLORS[i % COLORS.len()];
        if l.polygon.len() >= 3 {
            c.draw_series(std::iter::once(Polygon::new(
                l.polygon.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                col.mix(0.18),
            )))
            .map_err(e)?;
        }
        c.draw_series(std::iter::once(PathElement::new(
            closed(&l.polygon),
            col.stroke_width(2),
        )))
        .map_err(e)?
        .label(&l.label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.mix(0.5).filled()));
    }
    if !f.feet.is_empty() {
        c.draw_series(
            f.feet
                .iter()
                .map(|p| Circle::new((p[0], p[1]), 6, BLACK.filled())),
        )
        .map_err(e)?
        .label("feet (projected)")
        .legend(|(x, y)| Circle::new((x + 7, y), 5, BLACK.filled()));
    }
    if let Some(com) = f.com {
        c.draw_series(std::iter::once(Cross::new(
            (com[0], com[1]),
            8,
            RED.stroke_width(3),
        )))
        .map_err(e)?
        .label(match f.margin {
            Some(m) => format!("CoM (margin {:.1} cm)", 100.0 * m),
            None => "CoM".to_string(),
        })
        .legend(|(x, y)| Cross::new((x + 7, y), 6, RED.stroke_width(3)));
        if let Some(m) = f.margin.filter(|m| *m > 0.0) {
            let circle: Vec<(f64, f64)> = (0..=72)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / 72.0;
                    (com[0] + m * t.cos(), com[1] + m * t.sin())
                })
                .collect();
            c.draw_series(std::iter::once(PathElement::new(circle, RED.mix(0.6))))
                .map_err(e)?;
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    Ok(())
}

fn draw_lines(root: &DrawingArea<SVGBackend, Shift>, f: &LineChart) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(e)?;
    let x_any = f
        .series
        .iter()
        .flat_map(|s| s.points.first())
        .map(|p| p.0)
        .next()
        .unwrap_or(0.0);
    let pts = f
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(f.reference.iter().map(|r| (x_any, r.0)));
    let ((x0, x1), (y0, y1)) = bounds(pts, 0.05, false);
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
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    for (i, s) in f.series.iter().enumerate() {
        let col = COLORS[i % COLORS.len()];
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
    let (left, right) = root.split_horizontally(SIZE.0 * 11 / 20);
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
        .x_desc("x (m)")
        .y_desc("y (m)")
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    let n = f.slices.len().max(2) as f64 - 1.0;
    for (i, s) in f.slices.iter().enumerate() {
        if s.polygon.len() < 2 {
            continue;
        }
        let col = HSLColor(0.7 * (1.0 - i as f64 / n), 0.8, 0.42);
        c.draw_series(std::iter::once(PathElement::new(
            closed(&s.polygon),
            col.stroke_width(2),
        )))
        .map_err(e)?
        .label(format!("{:.3} m", s.height))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()
        .map_err(e)?;
    let hs: Vec<(f64, f64)> = f.slices.iter().map(|s| (s.height, s.area)).collect();
    let ((h0, h1), (a0, a1)) = bounds(
        hs.iter()
            .copied()
            .chain(std::iter::once((hs.first().map_or(0.0, |p| p.0), 0.0))),
        0.06,
        false,
    );
    let mut c = ChartBuilder::on(&right)
        .caption(
            "area per height (× : the region vanishes)",
            ("sans-serif", 15),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(h0..h1, a0..a1)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("trunk height (m)")
        .y_desc("area (m²)")
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    c.draw_series(LineSeries::new(
        hs.iter().copied(),
        COLORS[0].stroke_width(2),
    ))
    .map_err(e)?;
    let mut last_status = "ok";
    for s in &f.slices {
        if s.status == "ok" {
            c.draw_series(std::iter::once(Circle::new(
                (s.height, s.area),
                4,
                COLORS[0].filled(),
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
    svg(SIZE, |r| draw_slices(r, f))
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
