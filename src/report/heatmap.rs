//! Heat maps of a scalar over a square grid, with curves drawn over them (singularity loci,
//! limit boundaries, region outlines) and a colour bar. Output: SVG and PNG.
//!
//! Cells are coloured on a perceptual blue-green-yellow scale between the finite minimum and
//! maximum of the values; undefined (NaN) cells are light grey. Runs of cells of one colour
//! level along a row are drawn as one rectangle, which keeps SVG files small.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::{ensure_fonts, FAMILY};
use super::plot::Scale;
use super::{render_png, render_svg, write_atomic, Render, ReportError};

/// Number of colour levels.
const LEVELS: usize = 64;

/// A curve family drawn over a heat map.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Legend name.
    pub name: String,
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Dashed when true.
    pub dashed: bool,
    /// Polylines of (x, y) points in axis units.
    pub curves: Vec<Vec<(f64, f64)>>,
}

/// A heat map of an N×N grid over [lo, hi]² (x: rows of `values`, y: columns).
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    title: String,
    x_label: String,
    y_label: String,
    bar_label: String,
    range: (f64, f64),
    n: usize,
    values: Vec<f64>,
    overlays: Vec<Overlay>,
}

impl HeatMap {
    /// A heat map of `values` (row-major, N×N, row index along x) over [lo, hi]² in axis
    /// units.
    pub fn new(
        title: &str,
        (x_label, y_label, bar_label): (&str, &str, &str),
        range: (f64, f64),
        n: usize,
        values: Vec<f64>,
    ) -> HeatMap {
        HeatMap {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            bar_label: bar_label.to_string(),
            range,
            n,
            values,
            overlays: Vec::new(),
        }
    }
    /// Adds curves drawn over the map.
    pub fn overlay(mut self, overlay: Overlay) -> HeatMap {
        self.overlays.push(overlay);
        self
    }
    /// The map as SVG text.
    pub fn to_svg_string(&self) -> Result<String, ReportError> {
        render_svg(self)
    }
    /// The map as PNG bytes.
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, ReportError> {
        render_png(self)
    }
    /// Writes `<stem>.svg` and `<stem>.png` (atomically).
    pub fn save_both(&self, stem: &Path) -> Result<(), ReportError> {
        write_atomic(
            &stem.with_extension("svg"),
            self.to_svg_string()?.as_bytes(),
        )?;
        write_atomic(&stem.with_extension("png"), &self.to_png_bytes()?)
    }

    fn bounds(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in self.values.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
            return (lo - 0.5, hi + 0.5);
        }
        (lo, hi)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        sc: Scale,
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = root.dim_in_pixel();
        let (plot_area, side) = root.split_horizontally(w as i32 - sc.i(190.0));
        let (lo, hi) = self.range;
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(&self.title, (FAMILY, sc.f(20.0)).into_font().color(&BLACK))
            .margin(sc.i(12.0))
            .x_label_area_size(sc.i(46.0))
            .y_label_area_size(sc.i(60.0))
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .axis_desc_style((FAMILY, sc.f(15.0)).into_font().color(&BLACK))
            .label_style(
                (FAMILY, sc.f(13.0))
                    .into_font()
                    .color(&RGBColor(60, 60, 60)),
            )
            .set_all_tick_mark_size(sc.i(5.0))
            .draw()
            .map_err(err)?;
        let (vmin, vmax) = self.bounds();
        let n = self.n;
        let h = (hi - lo) / (n - 1) as f64;
        let level = |v: f64| -> Option<usize> {
            v.is_finite()
                .then(|| (((v - vmin) / (vmax - vmin) * LEVELS as f64) as usize).min(LEVELS - 1))
        };
        let mut rects = Vec::new();
        for i in 0..n {
            let x0 = (lo + (i as f64 - 0.5) * h).max(lo);
            let x1 = (lo + (i as f64 + 0.5) * h).min(hi);
            let mut j = 0;
            while j < n {
                let l = level(self.values[i * n + j]);
                let start = j;
                while j + 1 < n && level(self.values[i * n + j + 1]) == l {
                    j += 1;
                }
                let y0 = (lo + (start as f64 - 0.5) * h).max(lo);
                let y1 = (lo + (j as f64 + 0.5) * h).min(hi);
                let colour = l.map_or(RGBColor(225, 225, 225), colour_of);
                rects.push(Rectangle::new([(x0, y0), (x1, y1)], colour.filled()));
                j += 1;
            }
        }
        chart.draw_series(rects).map_err(err)?;
        for ov in &self.overlays {
            let c = RGBColor(ov.colour.0, ov.colour.1, ov.colour.2);
            let style = c.stroke_width(sc.u(2.0));
            for curve in &ov.curves {
                if ov.dashed {
                    chart
                        .draw_series(
                            curve
                                .windows(2)
                                .step_by(2)
                                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                        )
                        .map_err(err)?;
                } else {
                    chart
                        .draw_series(
                            curve
                                .windows(2)
                                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                        )
                        .map_err(err)?;
                }
            }
        }
        // Colour bar and legend.
        let (sw, sh) = side.dim_in_pixel();
        let _ = sw;
        let bar_top = sc.i(60.0);
        let bar_h = (sh as i32 / 2).max(sc.i(100.0));
        let bar_x = sc.i(14.0);
        for k in 0..LEVELS {
            let y1 = bar_top + bar_h - (bar_h * k as i32) / LEVELS as i32;
            let y0 = bar_top + bar_h - (bar_h * (k as i32 + 1)) / LEVELS as i32;
            side.draw(&Rectangle::new(
                [(bar_x, y0), (bar_x + sc.i(22.0), y1)],
                colour_of(k).filled(),
            ))
            .map_err(err)?;
        }
        let font = (FAMILY, sc.f(13.0)).into_font().color(&BLACK);
        side.draw_text(
            &format_value(vmax),
            &font,
            (bar_x + sc.i(28.0), bar_top - sc.i(6.0)),
        )
        .map_err(err)?;
        side.draw_text(
            &format_value(vmin),
            &font,
            (bar_x + sc.i(28.0), bar_top + bar_h - sc.i(8.0)),
        )
        .map_err(err)?;
        side.draw_text(&self.bar_label, &font, (bar_x, sc.i(30.0)))
            .map_err(err)?;
        let mut y = bar_top + bar_h + sc.i(30.0);
        for ov in &self.overlays {
            let c = RGBColor(ov.colour.0, ov.colour.1, ov.colour.2);
            side.draw(&PathElement::new(
                vec![(bar_x, y), (bar_x + sc.i(24.0), y)],
                c.stroke_width(sc.u(3.0)),
            ))
            .map_err(err)?;
            side.draw_text(&ov.name, &font, (bar_x + sc.i(30.0), y - sc.i(7.0)))
                .map_err(err)?;
            y += sc.i(22.0);
        }
        root.present().map_err(err)
    }
}

fn format_value(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-2) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// Level k of the colour scale (dark blue → green → yellow).
fn colour_of(k: usize) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = (k as f64 + 0.5) / LEVELS as f64 * (ANCHORS.len() - 1) as f64;
    let a = (t.floor() as usize).min(ANCHORS.len() - 2);
    let f = t - a as f64;
    let mix = |x: f64, y: f64| (x + f * (y - x)).round() as u8;
    let (p, q) = (ANCHORS[a], ANCHORS[a + 1]);
    RGBColor(mix(p.0, q.0), mix(p.1, q.1), mix(p.2, q.2))
}

impl Render for HeatMap {
    fn label(&self) -> String {
        format!("heat map '{}'", self.title)
    }
    fn size(&self) -> (u32, u32) {
        (860, 700)
    }
    fn validate(&self) -> Result<(), ReportError> {
        if self.n < 2 || self.values.len() != self.n * self.n {
            return Err(ReportError::BadInput {
                what: self.label(),
                why: format!(
                    "{} values for a {}x{} grid",
                    self.values.len(),
                    self.n,
                    self.n
                ),
            });
        }
        ensure_fonts()
    }
    fn paint<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        scale: Scale,
    ) -> Result<(), String> {
        self.draw(root, scale)
    }
}
