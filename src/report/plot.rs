//! Line plots: a [`Figure`] of one or more [`Panel`]s (stacked, or in a grid), each with a
//! title, axis labels with units, a grid, a legend beside the plot area and several named
//! [`Series`] in distinct colours. Output: SVG (file or string, for HTML) and PNG.
//!
//! ```no_run
//! use rrs3::report::plot::{Figure, Panel};
//! let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
//! let y: Vec<f64> = t.iter().map(|t| (6.0 * t).sin()).collect();
//! Figure::new("Actuator torques")
//!     .panel(Panel::new("Leg 1", "t (s)", "τ (N·m)").series("τ₁ virtual work", &t, &y))
//!     .save_svg(std::path::Path::new("torques.svg"))
//!     .unwrap();
//! ```
//!
//! Long series are thinned for drawing to at most [`MAX_DRAWN_POINTS`] points with a
//! min/max-per-bucket rule that keeps every peak, so files stay small and lines look the
//! same. Non-finite points are skipped.

use std::path::Path;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
#[cfg(test)]
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::font::{ensure_fonts, FAMILY};
use super::{render_png, render_rgb, render_svg, write_atomic, Render, ReportError};

/// Series longer than this are thinned (min/max per bucket) before drawing.
pub const MAX_DRAWN_POINTS: usize = 4000;

/// The line colours, in order (the Tableau 10 palette: distinct, colour-blind tolerant).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A solid line.
    Line,
    /// A dashed line in a darker shade of its colour (e.g. a second method over the first).
    Dashed,
    /// Dots at the points, no line.
    Markers,
}

/// One named curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    style: SeriesStyle,
    colour: Option<usize>,
}

impl Series {
    /// A solid line through `points` (x, y), labelled `name` in the legend.
    pub fn new(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.to_string(),
            points,
            style: SeriesStyle::Line,
            colour: None,
        }
    }
    /// A series from separate x and y slices (the shorter length is used).
    pub fn from_xy(name: &str, xs: &[f64], ys: &[f64]) -> Series {
        Series::new(name, xs.iter().copied().zip(ys.iter().copied()).collect())
    }
    /// Draw dashed.
    pub fn dashed(mut self) -> Series {
        self.style = SeriesStyle::Dashed;
        self
    }
    /// Draw as dots.
    pub fn markers(mut self) -> Series {
        self.style = SeriesStyle::Markers;
        self
    }
    /// Use palette colour `index` (mod 10) instead of the next one, e.g. to pair a dashed
    /// series with a solid one.
    pub fn colour(mut self, index: usize) -> Series {
        self.colour = Some(index);
        self
    }
    /// The name shown in the legend.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The points as given.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

/// One plot: title, axis labels (with units), series, optional fixed ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    log_y: bool,
}

impl Panel {
    /// A panel titled `title` with axis labels such as "t (s)" and "τ (N·m)".
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        Panel {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            x_range: None,
            y_range: None,
            log_y: false,
        }
    }
    /// Adds a solid line from x and y slices.
    pub fn series(self, name: &str, xs: &[f64], ys: &[f64]) -> Panel {
        self.with(Series::from_xy(name, xs, ys))
    }
    /// Adds a solid line from (x, y) points.
    pub fn series_points(self, name: &str, points: Vec<(f64, f64)>) -> Panel {
        self.with(Series::new(name, points))
    }
    /// Adds a dashed line from x and y slices.
    pub fn dashed(self, name: &str, xs: &[f64], ys: &[f64]) -> Panel {
        self.with(Series::from_xy(name, xs, ys).dashed())
    }
    /// Adds a series built with [`Series`].
    pub fn with(mut self, series: Series) -> Panel {
        self.series.push(series);
        self
    }
    /// Fixes the x range instead of fitting it to the data.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Panel {
        self.x_range = Some((lo, hi));
        self
    }
    /// Fixes the y range instead of fitting it to the data.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Panel {
        self.y_range = Some((lo, hi));
        self
    }
    /// A logarithmic y axis (non-positive values are skipped), e.g. for errors.
    pub fn log_y(mut self) -> Panel {
        self.log_y = true;
        self
    }
    /// The series of this panel.
    pub fn series_list(&self) -> &[Series] {
        &self.series
    }
}

/// A figure: a title over panels laid out in `columns` columns (default 1: stacked).
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    title: String,
    panels: Vec<Panel>,
    width: u32,
    panel_height: u32,
    columns: usize,
}

/// Pixel sizes of the layout (at scale 1).
mod layout {
    pub const TITLE_HEIGHT: f64 = 46.0;
    pub const TITLE_FONT: f64 = 24.0;
    pub const CAPTION_FONT: f64 = 17.0;
    pub const AXIS_FONT: f64 = 15.0;
    pub const TICK_FONT: f64 = 13.0;
    pub const LEGEND_FONT: f64 = 14.0;
    pub const LEGEND_ROW: f64 = 22.0;
    pub const SWATCH: f64 = 30.0;
    pub const LINE_WIDTH: f64 = 2.0;
    pub const X_LABEL_AREA: f64 = 46.0;
    pub const Y_LABEL_AREA: f64 = 82.0;
}

/// Multiplies layout sizes by the drawing scale ([`SVG_SCALE`] for SVG, [`SUPERSAMPLE`] for
/// PNG); the flag is true for the bitmap backend.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scale(pub f64, pub bool);

impl Scale {
    pub(crate) fn i(self, v: f64) -> i32 {
        (v * self.0).round() as i32
    }
    pub(crate) fn u(self, v: f64) -> u32 {
        (v * self.0).round().max(1.0) as u32
    }
    pub(crate) fn f(self, v: f64) -> f64 {
        v * self.0
    }
}

impl Figure {
    /// An empty figure, 1200 px wide with panels 330 px high.
    pub fn new(title: &str) -> Figure {
        Figure {
            title: title.to_string(),
            panels: Vec::new(),
            width: 1200,
            panel_height: 330,
            columns: 1,
        }
    }
    /// Adds a panel.
    pub fn panel(mut self, panel: Panel) -> Figure {
        self.panels.push(panel);
        self
    }
    /// Sets the width (px) and the height of one panel row (px).
    pub fn size(mut self, width: u32, panel_height: u32) -> Figure {
        self.width = width;
        self.panel_height = panel_height;
        self
    }
    /// Lays the panels out in `n` columns (row by row).
    pub fn columns(mut self, n: usize) -> Figure {
        self.columns = n.max(1);
        self
    }
    /// The panels.
    pub fn panels(&self) -> &[Panel] {
        &self.panels
    }
    /// The title.
    pub fn title(&self) -> &str {
        &self.title
    }

    /// Width and height of the picture (px).
    pub fn dimensions(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.columns).max(1) as u32;
        (
            self.width,
            layout::TITLE_HEIGHT as u32 + rows * self.panel_height,
        )
    }

    fn check(&self) -> Result<(), ReportError> {
        let bad = |why: &str| ReportError::BadInput {
            what: format!("figure '{}'", self.title),
            why: why.to_string(),
        };
        if self.panels.is_empty() {
            return Err(bad("it has no panels"));
        }
        let (w, h) = self.dimensions();
        if !(200..=10000).contains(&w) || !(100..=20000).contains(&h) {
            return Err(bad(&format!("size {w}x{h} px is out of range")));
        }
        ensure_fonts()
    }

    /// The figure as SVG text (for embedding in HTML).
    pub fn to_svg_string(&self) -> Result<String, ReportError> {
        render_svg(self)
    }

    /// Writes the figure as SVG to `path` (atomically).
    pub fn save_svg(&self, path: &Path) -> Result<(), ReportError> {
        let svg = self.to_svg_string()?;
        write_atomic(path, svg.as_bytes())
    }

    /// The figure as PNG bytes (anti-aliased by supersampling), e.g. for a data URI.
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, ReportError> {
        render_png(self)
    }

    /// Writes the figure as PNG to `path` (atomically).
    pub fn save_png(&self, path: &Path) -> Result<(), ReportError> {
        write_atomic(path, &self.to_png_bytes()?)
    }

    /// Writes `<stem>.svg` and `<stem>.png`.
    pub fn save_both(&self, stem: &Path) -> Result<(), ReportError> {
        self.save_svg(&stem.with_extension("svg"))?;
        self.save_png(&stem.with_extension("png"))
    }

    /// Renders into an RGB buffer (3 bytes per pixel, row-major) of [`Figure::dimensions`],
    /// without anti-aliasing.
    pub fn render_rgb(&self) -> Result<Vec<u8>, ReportError> {
        render_rgb(self, 1)
    }

    /// The legend layout of every panel in cells of `cell_w`×`cell_h` px at drawing scale
    /// `sc`: at most half a cell wide.
    pub(crate) fn legend_layouts(&self, cell_w: f64, cell_h: f64, sc: f64) -> Vec<LegendLayout> {
        self.panels
            .iter()
            .map(|p| {
                let names: Vec<&str> = p.series.iter().map(|s| s.name.as_str()).collect();
                LegendLayout::new(&names, (cell_w / 2.0).floor(), cell_h, sc)
            })
            .collect()
    }

    #[cfg(test)]
    /// Every legend frame in pixels of the picture at scale 1 (left, top, right, bottom).
    pub(crate) fn legend_frames(&self) -> Vec<[f64; 4]> {
        let (w, h) = self.dimensions();
        let rows = self.panels.len().div_ceil(self.columns).max(1);
        let cell_w = f64::from(w) / self.columns as f64;
        let cell_h = (f64::from(h) - layout::TITLE_HEIGHT) / rows as f64;
        let layouts = self.legend_layouts(cell_w.floor(), cell_h.floor(), 1.0);
        let mut legend_w = vec![0.0f64; self.columns];
        for (k, lay) in layouts.iter().enumerate() {
            legend_w[k % self.columns] = legend_w[k % self.columns].max(lay.width().ceil());
        }
        layouts
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.panels[*k].series.is_empty())
            .map(|(k, lay)| {
                let (col, row) = (k % self.columns, k / self.columns);
                let x = col as f64 * cell_w + cell_w.floor() - legend_w[col];
                let y = layout::TITLE_HEIGHT + row as f64 * cell_h;
                let [a, b, c, d] = lay.frame;
                [x + a, y + b, x + c, y + d]
            })
            .collect()
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        sc: Scale,
    ) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let (top, body) = root.split_vertically(sc.i(layout::TITLE_HEIGHT));
        let (w, _) = top.dim_in_pixel();
        let title_style = TextStyle::from((FAMILY, sc.f(layout::TITLE_FONT)).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center))
            .color(&BLACK);
        top.draw_text(
            &self.title,
            &title_style,
            (w as i32 / 2, sc.i(layout::TITLE_HEIGHT / 2.0 + 2.0)),
        )
        .map_err(err)?;
        let rows = self.panels.len().div_ceil(self.columns);
        let cells = body.split_evenly((rows, self.columns));
        // One legend width per column, so that the x axes of stacked panels line up.
        let (cell_w, cell_h) = cells[0].dim_in_pixel();
        let layouts = self.legend_layouts(f64::from(cell_w), f64::from(cell_h), sc.0);
        let mut legend_w = vec![0u32; self.columns];
        for (k, lay) in layouts.iter().enumerate() {
            let col = &mut legend_w[k % self.columns];
            *col = (*col).max(lay.width().ceil() as u32);
        }
        for (k, (panel, cell)) in self.panels.iter().zip(cells.iter()).enumerate() {
            let lw = legend_w[k % self.columns].min(cell_w / 2);
            draw_panel(panel, cell, lw, &layouts[k], sc)?;
        }
        root.present().map_err(err)
    }
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The finite points of a series, thinned to at most [`MAX_DRAWN_POINTS`]: the x range is cut
/// into buckets and each keeps its first, lowest, highest and last point in x order.
pub fn thin(points: &[(f64, f64)], log_y: bool) -> Vec<(f64, f64)> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!log_y || *y > 0.0))
        .collect();
    if finite.len() <= MAX_DRAWN_POINTS {
        return finite;
    }
    let buckets = MAX_DRAWN_POINTS / 4;
    let per = finite.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(MAX_DRAWN_POINTS);
    for chunk in finite.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = k;
            }
            if p.1 > chunk[hi].1 {
                hi = k;
            }
        }
        let mut keep = [0, lo.min(hi), lo.max(hi), chunk.len() - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(chunk[k]);
                last = k;
            }
        }
    }
    out
}

/// A padded data range [lo, hi) of `values`, never empty.
fn fit_range(values: impl Iterator<Item = f64>, pad: f64, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let span = (h - l).max(1.0);
        return (
            10f64.powf(l - pad * span),
            10f64.powf(h + pad * span).max(10f64.powf(l + 1.0)),
        );
    }
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span <= 1e-12 * scale.max(1e-300) {
        // A constant: show it in the middle of a small band.
        let half = if scale > 0.0 { 0.1 * scale } else { 1.0 };
        return (lo - half, hi + half);
    }
    (lo - pad * span, hi + pad * span)
}

/// Largest magnitude of an axis end: beyond it the tick generator's steps overflow.
const AXIS_LIMIT: f64 = 1e150;

/// `range` made safe for the tick generator, which loops for ever when a step is infinite or
/// too small to move a value: both ends finite within ±[`AXIS_LIMIT`] (positive on a log
/// axis), and a span of at least 1e-9 of the ends' magnitude. Data outside is clipped by
/// the chart.
fn tickable_range((lo, hi): (f64, f64), log: bool) -> (f64, f64) {
    let clamp = |v: f64, fallback: f64| {
        if v.is_nan() {
            fallback
        } else {
            v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
        }
    };
    if log {
        let lo = clamp(lo, 0.1).max(1.0 / AXIS_LIMIT);
        let hi = clamp(hi, 10.0).max(lo * 10.0).min(AXIS_LIMIT);
        let lo = lo.min(hi / 10.0);
        return (lo, hi);
    }
    let (lo, hi) = (clamp(lo, 0.0), clamp(hi, 1.0));
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    let scale = lo.abs().max(hi.abs()).max(1e-150);
    if hi - lo >= 1e-9 * scale {
        return (lo, hi);
    }
    let mid = 0.5 * (lo + hi);
    let half = 0.1 * scale;
    (mid - half, mid + half)
}

/// The number of decimals that shows every tick value exactly (up to 8).
fn decimals_for(ticks: &[f64]) -> usize {
    let span = ticks
        .iter()
        .fold(0.0f64, |m, t| m.max(t.abs()))
        .max(f64::MIN_POSITIVE);
    (0..=8)
        .find(|&d| {
            let f = 10f64.powi(d as i32);
            ticks
                .iter()
                .all(|t| ((t * f).round() / f - t).abs() <= 1e-9 * span)
        })
        .unwrap_or(8)
}

/// A tick value that is round-off next to the axis's largest tick `scale` (such as the
/// −4e−28 a range from −1 to 1 puts where 0 belongs) is 0.
fn snap_zero(v: f64, scale: f64) -> f64 {
    if v.abs() <= 1e-9 * scale {
        0.0
    } else {
        v
    }
}

/// Formats a tick value with `decimals`, with a true minus sign, no "−0" and a plain "0"
/// (not "0e0") in scientific form.
fn format_tick(v: f64, decimals: usize, scientific: bool) -> String {
    if scientific && v == 0.0 {
        return "0".to_string();
    }
    let s = if scientific {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    } else {
        format!("{v:.decimals$}")
    };
    let negative_zero = s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.');
    if negative_zero {
        s[1..].to_string()
    } else {
        s.replace('-', "\u{2212}")
    }
}

/// One axis as drawn: its range and the positions of its labelled ticks and of its light
/// grid lines. Linear ticks are whole multiples of a 1, 2 or 5 × 10ᵏ step (so a tick at
/// zero is exactly 0); log ticks are decades (every decade when at most [`Axis::MAX_DECADES`]
/// are shown, every k-th from the bottom otherwise) and, over at most two decades, also 2
/// and 5 times a decade.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Axis {
    /// Lower end of the drawn range.
    pub lo: f64,
    /// Upper end of the drawn range.
    pub hi: f64,
    /// Logarithmic (both ends positive).
    pub log: bool,
    /// Labelled tick positions, increasing, all within [lo, hi].
    pub ticks: Vec<f64>,
    /// Light grid line positions.
    pub minor: Vec<f64>,
}

/// The smallest step 1, 2 or 5 × 10ᵏ with at most `max_ticks` multiples in a span.
fn nice_step(span: f64, max_ticks: usize) -> f64 {
    let rough = span / (max_ticks.max(2) - 1) as f64;
    let base = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * base)
        .find(|&s| span / s <= (max_ticks - 1) as f64 + 1e-9)
        .unwrap_or(10.0 * base)
}

/// The multiples of `step` within [lo, hi] (with a tolerance of 1e-9 step at the ends).
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil();
    let last = (hi / step + 1e-9).floor();
    let n = (last - first).clamp(-1.0, 1000.0) as i64;
    (0..=n).map(|j| (first + j as f64) * step).collect()
}

impl Axis {
    /// At most this many decades are all labelled on a log axis.
    pub const MAX_DECADES: i32 = 8;

    /// A linear axis over `(lo, hi)` with at most `max_ticks` labelled ticks; with `snap`
    /// the ends are moved out to the nearest ticks, so the axis starts and ends at a tick.
    pub fn linear((lo, hi): (f64, f64), max_ticks: usize, snap: bool) -> Axis {
        let (mut lo, mut hi) = (lo, hi);
        let mut step = nice_step(hi - lo, max_ticks);
        if snap {
            // Snapping widens the span, which may call for a coarser step: snap the data's
            // ends again with it until the step stays (it only grows, a few rounds at most).
            let (data_lo, data_hi) = (lo, hi);
            for _ in 0..6 {
                let (l, h) = (
                    (data_lo / step + 1e-9).floor() * step,
                    (data_hi / step - 1e-9).ceil() * step,
                );
                let s = nice_step(h - l, max_ticks);
                (lo, hi) = (l, h);
                if s <= step {
                    break;
                }
                step = s;
            }
        }
        let ticks = multiples(lo, hi, step);
        if snap && ticks.len() >= 2 {
            // The ends are ticks (exactly, where round-off far from zero moved one).
            (lo, hi) = (lo.min(ticks[0]), hi.max(ticks[ticks.len() - 1]));
        }
        let minor = multiples(lo, hi, step / 5.0);
        Axis {
            lo,
            hi,
            log: false,
            ticks,
            minor,
        }
    }

    /// A log axis over `(lo, hi)` (both positive), widened to whole decades so that the
    /// bottom and the top carry labels.
    pub fn log((lo, hi): (f64, f64)) -> Axis {
        let d0 = (lo.log10() + 1e-9).floor() as i32;
        let mut d1 = ((hi.log10() - 1e-9).ceil() as i32).max(d0 + 1);
        let every = (d1 - d0 + Axis::MAX_DECADES - 1) / Axis::MAX_DECADES;
        d1 = d0 + (d1 - d0 + every - 1) / every * every;
        let mut ticks = Vec::new();
        let mut minor = Vec::new();
        for d in d0..=d1 {
            let v = 10f64.powi(d);
            if (d - d0) % every == 0 {
                ticks.push(v);
            } else {
                minor.push(v);
            }
            if d < d1 && every == 1 {
                for m in [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0] {
                    if d1 - d0 <= 2 && (m == 2.0 || m == 5.0) {
                        ticks.push(m * v);
                    } else {
                        minor.push(m * v);
                    }
                }
            }
        }
        ticks.sort_by(f64::total_cmp);
        Axis {
            lo: 10f64.powi(d0),
            hi: 10f64.powi(d1),
            log: true,
            ticks,
            minor,
        }
    }

    fn unit(&self, v: f64) -> f64 {
        if self.log {
            (v.max(f64::MIN_POSITIVE).log10() - self.lo.log10())
                / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }
}

impl Ranged for Axis {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let u = self.unit(*value).clamp(-10.0, 11.0);
        (f64::from(limit.0) + u * f64::from(limit.1 - limit.0)).round() as i32
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The range of the data in `series` along x (`x`) or y, over the points drawn.
fn data_range(points: &[Vec<(f64, f64)>], x: bool) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for &(px, py) in points.iter().flatten() {
        let v = if x { px } else { py };
        r = Some(r.map_or((v, v), |(a, b)| (a.min(v), b.max(v))));
    }
    r
}

/// A fixed range widened where the data reaches or passes an end, by `pad` of the span
/// beyond the extreme value (in decades on a log axis), so that no point sits on the edge.
fn cover(fixed: (f64, f64), data: Option<(f64, f64)>, pad: f64, log: bool) -> (f64, f64) {
    let Some((dlo, dhi)) = data else {
        return fixed;
    };
    let f = |v: f64| if log { v.log10() } else { v };
    let g = |v: f64| if log { 10f64.powf(v) } else { v };
    let (lo, hi) = (f(fixed.0), f(fixed.1));
    let (dlo, dhi) = (f(dlo), f(dhi));
    let span = (hi.max(dhi) - lo.min(dlo)).max(f64::MIN_POSITIVE);
    let lo = if dlo <= lo + 1e-9 * span {
        dlo - pad * span
    } else {
        lo
    };
    let hi = if dhi >= hi - 1e-9 * span {
        dhi + pad * span
    } else {
        hi
    };
    (g(lo), g(hi))
}

/// The two axes of a panel: x from the data (or the fixed range) without padding (a little
/// for markers) and starting and ending at a tick; y padded by 6 % of the span beyond the
/// extremes (a fixed range is widened only where the data reaches it); a log y axis in whole
/// decades.
pub(crate) fn panel_axes(panel: &Panel, thinned: &[Vec<(f64, f64)>]) -> (Axis, Axis) {
    const X_TICKS: usize = 11;
    const Y_TICKS: usize = 8;
    let markers = panel.series.iter().any(|s| s.style == SeriesStyle::Markers);
    let x_pad = if markers { 0.03 } else { 0.0 };
    let xd = data_range(thinned, true);
    let yd = data_range(thinned, false);
    let x = match panel.x_range {
        Some(r) => cover(r, xd, x_pad, false),
        None => fit_range(xd.into_iter().flat_map(|(a, b)| [a, b]), x_pad, false),
    };
    let y = match panel.y_range {
        Some(r) => cover(r, yd, 0.03, panel.log_y),
        None => fit_range(yd.into_iter().flat_map(|(a, b)| [a, b]), 0.06, panel.log_y),
    };
    let x = Axis::linear(tickable_range(x, false), X_TICKS, true);
    let y = tickable_range(y, panel.log_y);
    let y = if panel.log_y {
        Axis::log(y)
    } else {
        Axis::linear(y, Y_TICKS, false)
    };
    (x, y)
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    cell: &DrawingArea<DB, Shift>,
    legend_w: u32,
    legend: &LegendLayout,
    sc: Scale,
) -> Result<(), String> {
    let thinned: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| thin(&s.points, panel.log_y))
        .collect();
    let (x_axis, y_axis) = panel_axes(panel, &thinned);

    let (cell_w, _) = cell.dim_in_pixel();
    let (plot_area, legend_area) = cell.split_horizontally((cell_w - legend_w) as i32);
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .caption(
            &panel.title,
            (FAMILY, sc.f(layout::CAPTION_FONT))
                .into_font()
                .color(&BLACK),
        )
        .margin_top(sc.i(4.0))
        .margin_bottom(sc.i(6.0))
        .margin_left(sc.i(10.0))
        .margin_right(sc.i(14.0))
        .x_label_area_size(sc.i(layout::X_LABEL_AREA))
        .y_label_area_size(sc.i(layout::Y_LABEL_AREA));
    let log_y = y_axis.log;
    let chart = builder.build_cartesian_2d(x_axis, y_axis).map_err(err)?;
    finish_chart(panel, chart, &thinned, log_y, sc)?;
    draw_legend(panel, &legend_area, legend, sc)
}

fn finish_chart<DB: DrawingBackend>(
    panel: &Panel,
    mut chart: ChartContext<'_, DB, Cartesian2d<Axis, Axis>>,
    thinned: &[Vec<(f64, f64)>],
    log_y: bool,
    sc: Scale,
) -> Result<(), String> {
    let x_ticks = chart.as_coord_spec().x_spec().ticks.clone();
    let y_ticks = chart.as_coord_spec().y_spec().ticks.clone();
    let x_dec = decimals_for(&x_ticks);
    let y_scale = y_ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let y_sci = log_y || y_scale >= 1e5 || (y_scale > 0.0 && y_scale < 1e-3);
    let y_dec = decimals_for(&y_ticks);
    let x_scale = x_ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let x_fmt = move |v: &f64| format_tick(snap_zero(*v, x_scale), x_dec, false);
    let y_fmt = move |v: &f64| {
        let v = if log_y { *v } else { snap_zero(*v, y_scale) };
        format_tick(v, y_dec, y_sci)
    };
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(x_ticks.len() + 1)
        .y_labels(y_ticks.len() + 1)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .axis_desc_style((FAMILY, sc.f(layout::AXIS_FONT)).into_font().color(&BLACK))
        .label_style(
            (FAMILY, sc.f(layout::TICK_FONT))
                .into_font()
                .color(&RGBColor(60, 60, 60)),
        )
        .set_all_tick_mark_size(sc.i(5.0))
        .bold_line_style(RGBColor(222, 222, 222).stroke_width(sc.u(1.0)))
        .light_line_style(RGBColor(244, 244, 244).stroke_width(sc.u(1.0)))
        .max_light_lines(4)
        .axis_style(RGBColor(110, 110, 110).stroke_width(sc.u(1.0)))
        .draw()
        .map_err(err)?;
    for (k, (series, points)) in panel.series.iter().zip(thinned).enumerate() {
        let colour = series_colour(series, k);
        let style = colour.stroke_width(sc.u(layout::LINE_WIDTH));
        match series.style {
            SeriesStyle::Line if sc.1 => {
                // The bitmap backend joins thick polylines with unlimited miters, which shoot
                // spikes out of sharp turns (a log plot's dips). Draw the segments apart and
                // fill round joins instead.
                chart
                    .draw_series(
                        points
                            .windows(2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                    )
                    .map_err(err)?;
                let r = (f64::from(style.stroke_width) / 2.0).floor() as i32;
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, r, colour.filled())))
                    .map_err(err)?;
            }
            SeriesStyle::Line => {
                chart
                    .draw_series(LineSeries::new(points.iter().copied(), style))
                    .map_err(err)?;
            }
            SeriesStyle::Dashed => {
                chart
                    .draw_series(DashedLineSeries::new(
                        points.iter().copied(),
                        sc.i(9.0),
                        sc.i(6.0),
                        style,
                    ))
                    .map_err(err)?;
            }
            SeriesStyle::Markers => {
                let r = sc.i(3.0);
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, r, colour.filled())))
                    .map_err(err)?;
            }
        }
    }
    Ok(())
}

/// The colour of series number `k`: its palette entry, darkened for dashed lines so that a
/// dashed series drawn over a solid one of the same colour (two methods that agree) stays
/// visible.
fn series_colour(series: &Series, k: usize) -> RGBColor {
    let c = PALETTE[series.colour.unwrap_or(k) % PALETTE.len()];
    match series.style {
        SeriesStyle::Dashed => {
            let dark = |v: u8| (f64::from(v) * 0.5).round() as u8;
            RGBColor(dark(c.0), dark(c.1), dark(c.2))
        }
        _ => c,
    }
}

/// Width (px) of `text` in the figure font at `px` pixels.
pub(crate) fn text_width(text: &str, px: f64) -> f64 {
    (FAMILY, px)
        .into_font()
        .box_size(text)
        .map_or(0.6 * px * text.chars().count() as f64, |(w, _)| {
            f64::from(w)
        })
}

/// Where a panel's legend goes in its legend area (px at the drawing scale, from the area's
/// top-left corner): entries in `rows` rows by `cols` columns, column-major.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegendLayout {
    /// Font size (px).
    pub font: f64,
    /// Rows and columns of entries.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Width of one column (px).
    pub col_w: f64,
    /// Height of one row (px).
    pub row_h: f64,
    /// The frame: left, top, right, bottom (px).
    pub frame: [f64; 4],
    /// The names as drawn (shortened with "…" when nothing else fits).
    pub names: Vec<String>,
}

impl LegendLayout {
    /// The legend of `names` in an area at most `max_w` px wide and `height` px high, at
    /// drawing scale `sc`: the largest font from 14 down to 11 px (at scale 1) at which the
    /// entries fit, in as many columns as the height requires; names are shortened only
    /// when even 11 px does not fit.
    pub fn new(names: &[&str], max_w: f64, height: f64, sc: f64) -> LegendLayout {
        let n = names.len().max(1);
        let top = 34.0 * sc;
        let build = |font_1: f64, shorten: bool| {
            let font = font_1 * sc;
            let row_h = layout::LEGEND_ROW * font_1 / layout::LEGEND_FONT * sc;
            let rows_fit = (((height - top - 8.0 * sc) / row_h).floor() as usize).max(1);
            let cols = n.div_ceil(rows_fit);
            let rows = n.div_ceil(cols);
            let pad = (10.0 + layout::SWATCH + 8.0 + 12.0) * sc;
            let mut names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
            let text_max = (max_w - 10.0 * sc) / cols as f64 - pad;
            if shorten {
                for name in &mut names {
                    while text_width(name, font) > text_max && name.chars().count() > 1 {
                        let keep = name.chars().count() - 2;
                        *name = name.chars().take(keep).collect::<String>() + "…";
                    }
                }
            }
            let widest = names
                .iter()
                .map(|s| text_width(s, font))
                .fold(0.0, f64::max);
            let col_w = widest + pad;
            let frame = [
                2.0 * sc,
                top - 8.0 * sc,
                2.0 * sc + cols as f64 * col_w,
                top + rows as f64 * row_h - 2.0 * sc,
            ];
            LegendLayout {
                font,
                rows,
                cols,
                col_w,
                row_h,
                frame,
                names,
            }
        };
        [14.0, 13.0, 12.0, 11.0]
            .into_iter()
            .map(|f| build(f, false))
            .find(|l| l.width() <= max_w)
            .unwrap_or_else(|| build(11.0, true))
    }

    /// The width the legend area needs (px).
    pub fn width(&self) -> f64 {
        self.frame[2] + 6.0
    }
}

fn draw_legend<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
    lay: &LegendLayout,
    sc: Scale,
) -> Result<(), String> {
    if panel.series.is_empty() {
        return Ok(());
    }
    let [x0, y0, x1, y1] = lay.frame.map(|v| v.round() as i32);
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        RGBColor(200, 200, 200).stroke_width(sc.u(1.0)),
    ))
    .map_err(err)?;
    let text_style = TextStyle::from((FAMILY, lay.font).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let sw = sc.i(layout::SWATCH);
    let top = sc.f(34.0);
    for (k, (s, name)) in panel.series.iter().zip(&lay.names).enumerate() {
        let colour = series_colour(s, k);
        let (col, row) = (k / lay.rows, k % lay.rows);
        let y = (top + (row as f64 + 0.5) * lay.row_h).round() as i32 - sc.i(5.0);
        let x0 = (sc.f(2.0) + col as f64 * lay.col_w).round() as i32 + sc.i(8.0);
        let x1 = x0 + sw;
        let line = colour.stroke_width(sc.u(layout::LINE_WIDTH));
        match s.style {
            SeriesStyle::Line => area
                .draw(&PathElement::new(vec![(x0, y), (x1, y)], line))
                .map_err(err)?,
            SeriesStyle::Dashed => {
                for (a, b) in [(0.0, 9.0), (15.0, 24.0)] {
                    area.draw(&PathElement::new(
                        vec![(x0 + sc.i(a), y), (x0 + sc.i(b), y)],
                        line,
                    ))
                    .map_err(err)?;
                }
            }
            SeriesStyle::Markers => area
                .draw(&Circle::new(((x0 + x1) / 2, y), sc.i(4.0), colour.filled()))
                .map_err(err)?,
        }
        area.draw_text(name, &text_style, (x1 + sc.i(8.0), y))
            .map_err(err)?;
    }
    Ok(())
}

impl Render for Figure {
    fn label(&self) -> String {
        format!("figure '{}'", self.title)
    }
    fn size(&self) -> (u32, u32) {
        self.dimensions()
    }
    fn validate(&self) -> Result<(), ReportError> {
        self.check()
    }
    fn paint<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        scale: Scale,
    ) -> Result<(), String> {
        self.draw(root, scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_extremes_and_order() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|k| {
                let x = k as f64 * 1e-4;
                (x, (x * 3.0).sin() + if k == 54_321 { 5.0 } else { 0.0 })
            })
            .collect();
        let t = thin(&pts, false);
        assert!(t.len() <= MAX_DRAWN_POINTS);
        assert!(t.windows(2).all(|w| w[1].0 > w[0].0));
        assert!(t.contains(&pts[54_321]), "the spike survives");
        assert_eq!(t[0], pts[0]);
        assert_eq!(*t.last().unwrap(), *pts.last().unwrap());
    }

    #[test]
    fn tick_labels() {
        assert_eq!(decimals_for(&[0.0, 0.5, 1.0]), 1);
        assert_eq!(decimals_for(&[-100.0, 0.0, 100.0]), 0);
        assert_eq!(decimals_for(&[0.25, 0.5]), 2);
        assert_eq!(format_tick(-2.5, 1, false), "\u{2212}2.5");
        assert_eq!(format_tick(-0.0001, 2, false), "0.00");
        assert_eq!(format_tick(-1e-7, 0, true), "\u{2212}1e\u{2212}7");
        // Zero in scientific form, and round-off where zero belongs.
        assert_eq!(format_tick(0.0, 0, true), "0");
        assert_eq!(format_tick(snap_zero(-4e-28, 2e-12), 0, true), "0");
        assert_eq!(
            format_tick(snap_zero(-1e-13, 2e-12), 0, true),
            "\u{2212}1e\u{2212}13"
        );
        assert_eq!(snap_zero(0.3, 1.0), 0.3);
    }

    #[test]
    fn tickable_ranges_terminate_the_tick_generator() {
        for r in [
            (0.0, 1e308),
            (-1e308, 1e308),
            (f64::MIN, f64::MAX),
            (1e6, 1e6 + 1e-10),
            (1.0, 1.0),
            (f64::NAN, f64::INFINITY),
            (5.0, -5.0),
            (1e-320, 2e-320),
        ] {
            let (lo, hi) = tickable_range(r, false);
            assert!(
                lo.is_finite() && hi.is_finite() && hi > lo,
                "{r:?} -> {lo}, {hi}"
            );
            let ticks = RangedCoordf64::from(lo..hi).key_points(10);
            assert!(!ticks.is_empty() && ticks.len() <= 11, "{r:?}: {ticks:?}");
            let (lo, hi) = tickable_range(r, true);
            assert!(
                lo > 0.0 && hi >= 10.0 * lo && hi.is_finite(),
                "{r:?} -> {lo}, {hi}"
            );
        }
    }

    /// Seeded pseudo-random numbers in [0, 1) (a 64-bit LCG).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// `v` is a whole multiple of `step`, up to the round-off of `v` itself.
    fn is_nice_multiple(v: f64, step: f64) -> bool {
        let q = v / step;
        (q - q.round()).abs() < 1e-6 + 1e-12 * q.abs()
    }

    #[test]
    fn linear_axes_start_at_a_tick_and_hold_the_data() {
        let mut seed = 7u64;
        for _ in 0..2000 {
            // Spans from 1e-7 to 1e7, centred up to 1e6 spans away from zero.
            let span = 10f64.powf(uniform(&mut seed) * 14.0 - 7.0);
            let centre = (uniform(&mut seed) - 0.5) * span * 10f64.powf(uniform(&mut seed) * 6.0);

            let (lo, hi) = (centre - span * uniform(&mut seed), centre + span);
            let ax = Axis::linear((lo, hi), 11, true);
            assert!(ax.lo <= lo && ax.hi >= hi, "{lo}..{hi} -> {ax:?}");
            assert!(ax.ticks.len() >= 2 && ax.ticks.len() <= 11, "{ax:?}");
            let first = ax.ticks[0];
            let last = *ax.ticks.last().unwrap();
            let step = ax.ticks[1] - ax.ticks[0];
            // The axis starts and ends at its first and last ticks.
            assert!((first - ax.lo).abs() <= 1e-9 * step, "{ax:?}");
            assert!((last - ax.hi).abs() <= 1e-9 * step, "{ax:?}");
            // Equal steps of 1, 2 or 5 × 10^k (up to the round-off of a difference of
            // ticks far from zero); a zero tick is exactly 0.
            let decade = 10f64.powf(step.log10().floor());
            let exact = [1.0, 2.0, 5.0, 10.0]
                .into_iter()
                .map(|m| m * decade)
                .min_by(|a, b| (a - step).abs().total_cmp(&(b - step).abs()))
                .unwrap();
            assert!(
                (exact - step).abs() < 1e-6 * exact + 1e-12 * last.abs(),
                "{step}"
            );
            assert!(ax
                .ticks
                .windows(2)
                .all(|w| ((w[1] - w[0]) - exact).abs() < 1e-6 * exact + 1e-12 * w[1].abs()));
            assert!(
                ax.ticks.iter().all(|t| is_nice_multiple(*t, exact)),
                "{lo}..{hi}: {ax:?}"
            );
            assert!(ax.ticks.iter().all(|t| *t != 0.0 || t.to_bits() == 0));
            // Snapping wastes at most one step at each end.
            assert!(lo - ax.lo < step * (1.0 + 1e-9) && ax.hi - hi < step * (1.0 + 1e-9));
        }
        // A time axis from 0: its first tick is 0, drawn at the left edge.
        let ax = Axis::linear((0.0, 9.0), 11, true);
        assert_eq!((ax.lo, ax.hi, ax.ticks[0]), (0.0, 9.0, 0.0));
        assert_eq!(ax.map(&0.0, (100, 1100)), 100);
        let ax = Axis::linear((0.0, 1.2), 11, true);
        assert_eq!(ax.ticks.len(), 7);
        assert_eq!(
            format_tick(ax.ticks[3], decimals_for(&ax.ticks), false),
            "0.6"
        );
    }

    #[test]
    fn log_axes_label_the_bottom_and_every_decade_of_a_small_range() {
        let mut seed = 11u64;
        for _ in 0..2000 {
            let lo = 10f64.powf(uniform(&mut seed) * 60.0 - 40.0);
            let hi = lo * 10f64.powf(uniform(&mut seed) * 30.0 + 0.01);
            let ax = Axis::log((lo, hi));
            assert!(
                ax.lo <= lo * (1.0 + 1e-9) && ax.hi >= hi * (1.0 - 1e-9),
                "{lo} {hi} {ax:?}"
            );
            // The lowest and highest ends are labelled decades.
            assert_eq!(ax.ticks[0], ax.lo);
            assert_eq!(*ax.ticks.last().unwrap(), ax.hi);
            let decades = (ax.hi / ax.lo).log10().round() as i32;
            let labelled_decades = ax
                .ticks
                .iter()
                .filter(|t| (t.log10() - t.log10().round()).abs() < 1e-9)
                .count() as i32;
            if decades <= Axis::MAX_DECADES {
                assert_eq!(labelled_decades, decades + 1, "{ax:?}");
            } else {
                assert!((5..=Axis::MAX_DECADES + 1).contains(&labelled_decades));
            }
            assert!(ax.ticks.windows(2).all(|w| w[1] > w[0]));
        }
        // Within two decades the 2 and 5 subdecades are labelled too.
        let ax = Axis::log((3e-9, 4e-8));
        assert_eq!(ax.lo, 1e-9);
        assert_eq!(ax.ticks.len(), 7, "{:?}", ax.ticks);
        assert_eq!(ax.map(&1e-9, (0, 200)), 0);
        assert_eq!(ax.map(&1e-8, (0, 200)), 100);
    }

    #[test]
    fn axes_of_huge_or_degenerate_ranges_stay_small() {
        for r in [
            (0.0, 1e308),
            (-1e308, 1e308),
            (1e6, 1e6 + 1e-10),
            (f64::NAN, 1.0),
        ] {
            let ax = Axis::linear(tickable_range(r, false), 11, true);
            assert!(ax.ticks.len() >= 2 && ax.ticks.len() <= 11, "{r:?}: {ax:?}");
            let ax = Axis::log(tickable_range(r, true));
            assert!(ax.ticks.len() >= 2 && ax.ticks.len() <= 30, "{r:?}: {ax:?}");
        }
    }

    #[test]
    fn no_point_lies_on_or_outside_the_plot_edge() {
        let t: Vec<f64> = (0..=900).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| 3.0 * (2.0 * t).sin() + 0.5).collect();
        let e: Vec<f64> = t.iter().map(|t| 1e-9 * (1.0 + 50.0 * t * t)).collect();
        let m: Vec<f64> = t.iter().map(|t| (t / 9.0).min(1.0)).collect();
        let panels = [
            Panel::new("a", "t (s)", "y").series("y", &t, &y),
            Panel::new("b", "t (s)", "e").series("e", &t, &e).log_y(),
            Panel::new("c", "t (s)", "m")
                .series("m", &t, &m)
                .y_range(0.0, 1.0),
            Panel::new("d", "x", "y")
                .with(Series::from_xy("dots", &y, &m).markers())
                .x_range(-3.0, 3.0),
        ];
        for p in &panels {
            let thinned: Vec<_> = p.series.iter().map(|s| thin(&s.points, p.log_y)).collect();
            let (x, yax) = panel_axes(p, &thinned);
            let markers = p.series[0].style == SeriesStyle::Markers;
            for &(px, py) in thinned.iter().flatten() {
                // 1000 px tall plot: 2 px line width needs > 1 px clearance; markers 3 px.
                let (v, lo, hi) = (yax.map(&py, (1000, 0)), 0, 1000);
                assert!(v > lo + 3 && v < hi - 3, "{}: y {py} at {v} px", p.title);
                let u = x.map(&px, (0, 1000));
                assert!((0..=1000).contains(&u), "{}: x {px}", p.title);
                if markers {
                    assert!(u > 3 && u < 997, "{}: marker x {px} at {u} px", p.title);
                }
            }
            assert!(x.ticks[0] == x.lo, "{}: x starts at a tick", p.title);
        }
    }

    #[test]
    fn legends_stay_inside_the_picture() {
        ensure_fonts().unwrap();
        let t: Vec<f64> = (0..50).map(|k| k as f64).collect();
        let cases: [(usize, &str, u32, u32, usize); 4] = [
            (3, "τ₁ virtual work", 1200, 330, 1),
            (30, "series with a long name number", 1200, 330, 1),
            (12, "x", 600, 200, 2),
            (
                4,
                "a very long legend entry that is wider than half of a small figure",
                400,
                260,
                1,
            ),
        ];
        for (n, stem, w, h, cols) in cases {
            let mut panel = Panel::new("p", "t (s)", "y");
            for k in 0..n {
                panel = panel.series(&format!("{stem} {k}"), &t, &t);
            }
            let fig = (0..cols).fold(Figure::new("f").size(w, h).columns(cols), |f, _| {
                f.panel(panel.clone())
            });
            let (fw, fh) = fig.dimensions();
            let frames = fig.legend_frames();
            assert_eq!(frames.len(), cols);
            for [l, t, r, b] in frames {
                assert!(
                    l >= 0.0 && t >= 0.0 && r <= f64::from(fw) && b <= f64::from(fh),
                    "{n} × '{stem}' in {w}x{h}: frame {l} {t} {r} {b} outside {fw}x{fh}"
                );
            }
            let rows = fig.panels().len().div_ceil(cols) as f64;
            let cell_h = (f64::from(fh) - layout::TITLE_HEIGHT) / rows;
            let cell_w = f64::from(fw) / cols as f64;
            for lay in fig.legend_layouts(cell_w, cell_h, 1.0) {
                // Every entry has a slot inside the frame, its text inside its column.
                assert!(lay.rows * lay.cols >= n);
                assert!(lay.frame[1] + lay.rows as f64 * lay.row_h <= cell_h);
                assert!(lay.width() <= (cell_w / 2.0).floor() + 1e-9, "{lay:?}");
                for name in &lay.names {
                    let tw = text_width(name, lay.font);
                    assert!(tw + (10.0 + layout::SWATCH + 8.0) <= lay.col_w, "{name}");
                }
                assert!(lay.font >= 11.0);
            }
        }
        // The usual legend keeps its 14 px font in one column.
        let fig = Figure::new("f").panel(Panel::new("p", "t", "y").series("τ₁", &t, &t));
        let lay = &fig.legend_layouts(1200.0, 330.0, 1.0)[0];
        assert_eq!((lay.font, lay.cols, lay.names[0].as_str()), (14.0, 1, "τ₁"));
        // A rendered figure keeps every legend pixel inside: the right-most column of the
        // picture is white.
        let fig = Figure::new("f").size(500, 260).panel(
            (0..20).fold(Panel::new("p", "t", "y"), |p, k| {
                p.series(&format!("a long series name {k}"), &t, &t)
            }),
        );
        let rgb = fig.render_rgb().unwrap();
        let (w, h) = fig.dimensions();
        let w = w as usize;
        for row in 0..h as usize {
            let px = &rgb[3 * (row * w + w - 1)..3 * (row * w + w)];
            assert_eq!(px, [255, 255, 255], "row {row}");
        }
    }

    #[test]
    fn ranges_are_never_empty() {
        assert_eq!(fit_range([2.0, 2.0].into_iter(), 0.05, false), (1.8, 2.2));
        assert_eq!(fit_range([0.0].into_iter(), 0.05, false), (-1.0, 1.0));
        assert_eq!(fit_range(std::iter::empty(), 0.05, false), (0.0, 1.0));
        let (lo, hi) = fit_range([1e-9, 1e-3].into_iter(), 0.05, true);
        assert!(lo < 1e-9 && hi > 1e-3);
    }
}
