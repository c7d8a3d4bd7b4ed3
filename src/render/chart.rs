//! The two chart forms every result plot is made of — an x–y chart (lines, points, bands, markers, reference lines,
//! linear or logarithmic axes) and a heat map with a colour bar — drawn with plotters' SVG backend (no fonts or
//! files needed: text stays text). Axis titles carry the quantity and its unit in brackets, `frequency [Hz]`.
//! Sizes and type are chosen to stay readable on an A4 print.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::RenderError;

pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (960, 600);

pub(super) fn err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

/// Text as plotters writes it into the SVG: markup characters replaced so that any label (a record's name, say)
/// keeps the document well-formed.
pub fn text(s: &str) -> String {
    s.replace('&', "+").replace('<', "‹").replace('>', "›").replace('"', "'")
}

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// A polyline of the given stroke width.
    Line(u32),
    /// Filled circles of the given radius.
    Points(u32),
    /// A shaded band between `points` (lower edge) and these upper values.
    Band(Vec<f64>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub mark: Mark,
    pub color: RGBColor,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Series { label: label.into(), points, mark: Mark::Line(2), color }
    }
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Series { label: label.into(), points, mark: Mark::Points(4), color }
    }
}

/// A labelled point (a peak, a chosen speed, an optimum).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub label: String,
    pub color: RGBColor,
}

/// A vertical or horizontal reference line across the plot, with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    pub at: f64,
    pub vertical: bool,
    pub label: String,
    pub color: RGBColor,
}

/// An x–y chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XyChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub y_log: bool,
    /// Same scale on both axes (an orbit).
    pub equal_aspect: bool,
    pub series: Vec<Series>,
    pub markers: Vec<Marker>,
    pub lines: Vec<RefLine>,
    /// Fixed y range (in the data's units); points outside are left out and lines broken there.
    pub y_range: Option<(f64, f64)>,
}

/// An axis span in data units (from, to).
type Span = (f64, f64);

/// A rectangle in value coordinates (x span, y span) with its label.
pub type Region = (Span, Span, String);

/// Contiguous runs of points inside a y range (a line leaving the range is broken there).
fn runs(pts: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in pts {
        if p.1 >= lo && p.1 <= hi {
            if let Some(r) = out.last_mut() {
                r.push(*p);
            }
        } else if out.last().is_some_and(|r| !r.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn span(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

fn padded((lo, hi): (f64, f64), log: bool) -> (f64, f64) {
    if hi > lo {
        let pad = if log { 0.04 } else { 0.05 } * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let d = if log { 0.5 } else { 0.5 * lo.abs().max(1e-12) };
        (lo - d, hi + d)
    }
}

/// Tick label of a value: short, exponent form for very small or large magnitudes.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

impl XyChart {
    fn usable(&self, x: f64, y: f64) -> bool {
        x.is_finite() && y.is_finite() && (!self.y_log || y > 0.0)
    }

    /// The chart as an SVG document.
    pub fn svg(&self) -> Result<String, RenderError> {
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            self.draw(&root)?;
            root.present().map_err(err)?;
        }
        Ok(out)
    }

    /// The axis ranges in data units: padded, room above the data for the legend, equal scales for an orbit.
    fn ranges(&self) -> Result<(Span, Span), RenderError> {
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| self.usable(p.0, p.1)).map(|p| p.0))
            .chain(self.markers.iter().filter(|m| self.usable(m.x, m.y)).map(|m| m.x))
            .chain(self.lines.iter().filter(|l| l.vertical && l.at.is_finite()).map(|l| l.at));
        let mut ys: Vec<f64> = Vec::new();
        for s in &self.series {
            for (i, p) in s.points.iter().enumerate() {
                if self.usable(p.0, p.1) {
                    ys.push(p.1);
                }
                if let Mark::Band(upper) = &s.mark
                    && let Some(&u) = upper.get(i)
                    && self.usable(p.0, u)
                {
                    ys.push(u);
                }
            }
        }
        ys.extend(self.markers.iter().filter(|m| self.usable(m.x, m.y)).map(|m| m.y));
        ys.extend(self.lines.iter().filter(|l| !l.vertical && self.usable(1.0, l.at)).map(|l| l.at));
        let (mut x0, mut x1) = padded(span(xs).ok_or(RenderError::NoData)?, false);
        // a log axis is padded in decades
        let to = |v: f64| if self.y_log { v.log10() } else { v };
        let from = |v: f64| if self.y_log { 10f64.powf(v) } else { v };
        let (mut y0, mut y1) = match self.y_range {
            Some((a, b)) if self.usable(1.0, a) && self.usable(1.0, b) && b > a => (to(a), to(b)),
            _ => {
                let (lo, hi) = span(ys.into_iter().map(to)).ok_or(RenderError::NoData)?;
                let (lo, hi) = padded((lo, hi), self.y_log);
                // room above the data for the legend (upper right), so it never hides a peak
                let entries = self.series.iter().filter(|s| !s.label.is_empty()).count()
                    + self.lines.iter().filter(|l| !l.label.is_empty()).count();
                let room = if entries > 0 { 0.06 * entries as f64 + 0.06 } else { 0.0 };
                (lo, hi + room * (hi - lo))
            }
        };
        if self.equal_aspect && !self.y_log {
            // same units per pixel on both axes (plot area ≈ 830 × 490 px)
            let (w, h) = (830.0, 490.0);
            let scale = ((x1 - x0) / w).max((y1 - y0) / h);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            (x0, x1) = (cx - 0.5 * scale * w, cx + 0.5 * scale * w);
            (y0, y1) = (cy - 0.5 * scale * h, cy + 0.5 * scale * h);
        }
        Ok(((x0, x1), (from(y0), from(y1))))
    }

    fn draw(&self, root: &DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), RenderError> {
        let ((x0, x1), (y0, y1)) = self.ranges()?;
        let mut builder = ChartBuilder::on(root);
        builder.caption(text(&self.title), (FONT, 22)).margin(14).x_label_area_size(52).y_label_area_size(84);
        if self.y_log {
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(err)?;
            self.body(chart, (x0, x1), (y0, y1))
        } else {
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
            self.body(chart, (x0, x1), (y0, y1))
        }
    }

    fn body<'a, Y>(
        &self,
        mut chart: ChartContext<'a, SVGBackend<'a>, Cartesian2d<RangedCoordf64, Y>>,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
    ) -> Result<(), RenderError>
    where
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let fx = |v: &f64| tick(*v);
        let fy = |v: &f64| tick(*v);
        chart
            .configure_mesh()
            .x_desc(text(&self.x_label))
            .y_desc(text(&self.y_label))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let mut legend = false;
        for s in &self.series {
            let pts: Vec<(f64, f64)> = s.points.iter().filter(|p| self.usable(p.0, p.1)).copied().collect();
            if pts.is_empty() {
                continue;
            }
            let c = s.color;
            let labelled = !s.label.is_empty();
            let label = text(&s.label);
            match &s.mark {
                Mark::Line(w) => {
                    let w = *w;
                    for (k, run) in runs(&pts, y0, y1).into_iter().enumerate() {
                        let a = chart.draw_series(LineSeries::new(run, c.stroke_width(w))).map_err(err)?;
                        if labelled && k == 0 {
                            a.label(label.clone())
                                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w)));
                        }
                    }
                }
                Mark::Points(r) => {
                    let r = *r;
                    let inside = pts.iter().filter(|p| p.1 >= y0 && p.1 <= y1).map(|p| Circle::new(*p, r, c.filled()));
                    let a = chart.draw_series(inside).map_err(err)?;
                    if labelled {
                        a.label(label.clone()).legend(move |(x, y)| Circle::new((x + 10, y), r, c.filled()));
                    }
                }
                Mark::Band(upper) => {
                    let clip = |v: f64| v.clamp(y0, y1);
                    let both: Vec<((f64, f64), f64)> = s
                        .points
                        .iter()
                        .zip(upper)
                        .filter(|(p, u)| self.usable(p.0, p.1) && self.usable(p.0, **u))
                        .map(|(p, u)| ((p.0, clip(p.1)), clip(*u)))
                        .collect();
                    let mut poly: Vec<(f64, f64)> = both.iter().map(|(p, _)| *p).collect();
                    poly.extend(both.iter().rev().map(|(p, u)| (p.0, *u)));
                    let a = chart.draw_series(std::iter::once(Polygon::new(poly, c.mix(0.2).filled()))).map_err(err)?;
                    if labelled {
                        a.label(label.clone())
                            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.mix(0.2).filled()));
                    }
                }
            }
            legend |= labelled;
        }
        for l in &self.lines {
            let c = l.color;
            let seg = if l.vertical {
                if !self.usable(l.at, 1.0) {
                    continue;
                }
                vec![(l.at, y0), (l.at, y1)]
            } else {
                if !self.usable(1.0, l.at) {
                    continue;
                }
                vec![(x0, l.at), (x1, l.at)]
            };
            let anno = chart.draw_series(DashedLineSeries::new(seg, 8, 5, c.stroke_width(2))).map_err(err)?;
            if !l.label.is_empty() {
                anno.label(text(&l.label))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
                legend = true;
            }
        }
        for (k, m) in self.markers.iter().enumerate() {
            if !self.usable(m.x, m.y) || !(y0..=y1).contains(&m.y) {
                continue;
            }
            let c = m.color;
            // alternate labels above and below their marks, so neighbours do not overwrite each other
            let dy = if k % 2 == 0 { -20 } else { 8 };
            chart
                .draw_series([EmptyElement::at((m.x, m.y))
                    + TriangleMarker::new((0, 0), 8, c.filled())
                    + Text::new(text(&m.label), (10, dy), (FONT, 15).into_font().color(&c))])
                .map_err(err)?;
        }
        if legend {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}

/// A heat map of z over a grid of x × y values (drawn as equal cells, labelled with the values), with a colour bar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Heatmap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub z_label: String,
    pub x_values: Vec<f64>,
    pub y_values: Vec<f64>,
    /// z[i][j] at (x_values[i], y_values[j]); non-finite cells are drawn grey.
    pub z: Vec<Vec<f64>>,
    /// Cells to mark: (i, j, label).
    pub marks: Vec<(usize, usize, String)>,
    /// A region in value coordinates (x from..to, y from..to), outlined with its label.
    pub region: Option<Region>,
}

/// A perceptually ordered colour map (viridis, 5 anchors, linear in between).
fn viridis(t: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let l = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
    RGBColor(l(A[i].0, A[i + 1].0), l(A[i].1, A[i + 1].1), l(A[i].2, A[i + 1].2))
}

/// Position of a value on a cell-index axis (cells centred on integers), by linear interpolation between values.
fn index_of(values: &[f64], v: f64) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let n = values.len();
    let k = (0..n - 1).find(|&k| v <= values[k + 1]).unwrap_or(n - 2);
    let (a, b) = (values[k], values[k + 1]);
    k as f64 + if b != a { (v - a) / (b - a) } else { 0.0 }
}

impl Heatmap {
    pub fn svg(&self) -> Result<String, RenderError> {
        let (nx, ny) = (self.x_values.len(), self.y_values.len());
        if nx == 0 || ny == 0 || self.z.len() != nx || self.z.iter().any(|r| r.len() != ny) {
            return Err(RenderError::NoData);
        }
        let (lo, hi) = span(self.z.iter().flatten().copied()).ok_or(RenderError::NoData)?;
        let scale = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let (main, bar) = root.split_horizontally(SIZE.0 - 130);
            let xv = self.x_values.clone();
            let yv = self.y_values.clone();
            let fx = move |v: &f64| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < xv.len() {
                    tick(xv[i as usize])
                } else {
                    String::new()
                }
            };
            let fy = move |v: &f64| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < yv.len() {
                    tick(yv[i as usize])
                } else {
                    String::new()
                }
            };
            let mut chart = ChartBuilder::on(&main)
                .caption(text(&self.title), (FONT, 22))
                .margin(14)
                .x_label_area_size(52)
                .y_label_area_size(84)
                .build_cartesian_2d(-0.5..(nx as f64 - 0.5), -0.5..(ny as f64 - 0.5))
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(nx.min(12) * 2 + 1)
                .y_labels(ny.min(12) * 2 + 1)
                .x_desc(text(&self.x_label))
                .y_desc(text(&self.y_label))
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .draw()
                .map_err(err)?;
            chart
                .draw_series((0..nx).flat_map(|i| {
                    let z = &self.z;
                    (0..ny).map(move |j| {
                        let v = z[i][j];
                        let c = if v.is_finite() { viridis(scale(v)) } else { RGBColor(200, 200, 200) };
                        let (x, y) = (i as f64, j as f64);
                        Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], c.filled())
                    })
                }))
                .map_err(err)?;
            if let Some(((xa, xb), (ya, yb), label)) = &self.region {
                let (x0, x1) = (index_of(&self.x_values, *xa), index_of(&self.x_values, *xb));
                let (y0, y1) = (index_of(&self.y_values, *ya), index_of(&self.y_values, *yb));
                let clip = |v: f64, n: usize| v.clamp(-0.5, n as f64 - 0.5);
                let (x0, x1, y0, y1) = (clip(x0, nx), clip(x1, nx), clip(y0, ny), clip(y1, ny));
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
                        WHITE.stroke_width(3),
                    )))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        text(label),
                        (x0, y1),
                        (FONT, 15).into_font().color(&WHITE),
                    )))
                    .map_err(err)?;
            }
            for (i, j, label) in &self.marks {
                let p = (*i as f64, *j as f64);
                chart
                    .draw_series([EmptyElement::at(p)
                        + Cross::new((0, 0), 9, RED.stroke_width(3))
                        + Text::new(text(label), (12, -8), (FONT, 15).into_font().color(&RED))])
                    .map_err(err)?;
            }
            // colour bar
            let mut cb = ChartBuilder::on(&bar)
                .margin_top(60)
                .margin_bottom(66)
                .margin_right(10)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..1.0, lo..if hi > lo { hi } else { lo + 1.0 })
                .map_err(err)?;
            cb.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(text(&self.z_label))
                .y_label_formatter(&|v: &f64| tick(*v))
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .draw()
                .map_err(err)?;
            let steps = 64;
            cb.draw_series((0..steps).map(|k| {
                let a = lo + (hi - lo) * k as f64 / steps as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
                Rectangle::new([(0.0, a), (1.0, b)], viridis((k as f64 + 0.5) / steps as f64).filled())
            }))
            .map_err(err)?;
            root.present().map_err(err)?;
        }
        Ok(out)
    }
}
