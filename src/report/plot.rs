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

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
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
        let legend_style =
            TextStyle::from((FAMILY, sc.f(layout::LEGEND_FONT)).into_font()).color(&BLACK);
        let mut legend_w = vec![0u32; self.columns];
        for (k, panel) in self.panels.iter().enumerate() {
            for s in &panel.series {
                let (tw, _) = root
                    .estimate_text_size(&s.name, &legend_style)
                    .map_err(err)?;
                let col = &mut legend_w[k % self.columns];
                *col = (*col).max(tw + sc.u(layout::SWATCH + 34.0));
            }
        }
        for (k, (panel, cell)) in self.panels.iter().zip(cells.iter()).enumerate() {
            let (cell_w, _) = cell.dim_in_pixel();
            let lw = legend_w[k % self.columns].min(cell_w / 2);
            draw_panel(panel, cell, lw, &legend_style, sc)?;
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

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    cell: &DrawingArea<DB, Shift>,
    legend_w: u32,
    legend_style: &TextStyle,
    sc: Scale,
) -> Result<(), String> {
    let thinned: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| thin(&s.points, panel.log_y))
        .collect();
    let (xr, yr) = {
        let xs = thinned.iter().flatten().map(|p| p.0);
        let x = panel.x_range.unwrap_or_else(|| fit_range(xs, 0.0, false));
        let ys = thinned.iter().flatten().map(|p| p.1);
        let y = panel
            .y_range
            .unwrap_or_else(|| fit_range(ys, 0.06, panel.log_y));
        (x, y)
    };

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
    let x_range = xr.0..xr.1;
    if panel.log_y {
        let chart = builder
            .build_cartesian_2d(x_range, (yr.0..yr.1).log_scale())
            .map_err(err)?;
        finish_chart(panel, chart, &thinned, true, sc)?;
    } else {
        let chart = builder
            .build_cartesian_2d(x_range, yr.0..yr.1)
            .map_err(err)?;
        finish_chart(panel, chart, &thinned, false, sc)?;
    }
    draw_legend(panel, &legend_area, legend_style, sc)
}

fn finish_chart<DB: DrawingBackend, Y>(
    panel: &Panel,
    mut chart: ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    thinned: &[Vec<(f64, f64)>],
    log_y: bool,
    sc: Scale,
) -> Result<(), String>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    const X_LABELS: usize = 10;
    const Y_LABELS: usize = 7;
    let x_ticks = chart.as_coord_spec().x_spec().key_points(X_LABELS);
    let y_ticks = chart.as_coord_spec().y_spec().key_points(Y_LABELS);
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
        .x_labels(X_LABELS)
        .y_labels(Y_LABELS)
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

fn draw_legend<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
    style: &TextStyle,
    sc: Scale,
) -> Result<(), String> {
    if panel.series.is_empty() {
        return Ok(());
    }
    let row = sc.i(layout::LEGEND_ROW);
    let sw = sc.i(layout::SWATCH);
    let (w, _) = area.dim_in_pixel();
    let top = sc.i(34.0);
    let n = panel.series.len() as i32;
    area.draw(&Rectangle::new(
        [
            (sc.i(2.0), top - sc.i(8.0)),
            (w as i32 - sc.i(8.0), top + n * row - sc.i(2.0)),
        ],
        RGBColor(200, 200, 200).stroke_width(sc.u(1.0)),
    ))
    .map_err(err)?;
    let text_style = style.pos(Pos::new(HPos::Left, VPos::Center));
    for (k, s) in panel.series.iter().enumerate() {
        let colour = series_colour(s, k);
        let y = top + k as i32 * row + row / 2 - sc.i(5.0);
        let (x0, x1) = (sc.i(10.0), sc.i(10.0) + sw);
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
        area.draw_text(&s.name, &text_style, (x1 + sc.i(8.0), y))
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
    fn ranges_are_never_empty() {
        assert_eq!(fit_range([2.0, 2.0].into_iter(), 0.05, false), (1.8, 2.2));
        assert_eq!(fit_range([0.0].into_iter(), 0.05, false), (-1.0, 1.0));
        assert_eq!(fit_range(std::iter::empty(), 0.05, false), (0.0, 1.0));
        let (lo, hi) = fit_range([1e-9, 1e-3].into_iter(), 0.05, true);
        assert!(lo < 1e-9 && hi > 1e-3);
    }
}
