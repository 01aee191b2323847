//! Line drawings of the mechanism: a 3D sketch of a configuration, seen along a chosen view
//! direction with an orthographic projection, and sheets of several configurations drawn
//! at one common scale (every assembly mode of a forward-kinematics problem, every working
//! mode of an inverse one, key frames of a trajectory).
//!
//! A sketch shows the base circle and triangle B₁B₂B₃ with the base-frame axes, each leg's
//! lower link B_i → E_i and upper link E_i → S_i (in different colours), the joints as dots,
//! the platform triangle S₁S₂S₃ lightly filled, and the platform normal w at O7. With
//! radial_i = Z(α_i)·(1, 0, 0) (SPEC §2.1):
//!
//! ```text
//!   E_i = B_i + l1 (cos θ_i radial_i − sin θ_i ẑ),   S_i = E_i + l2 (cos φ_i radial_i − sin φ_i ẑ)
//! ```
//!
//! Projection: the viewer looks from azimuth a (about z, from x) and elevation e (above the
//! xy plane), i.e. from the direction d = (cos e cos a, cos e sin a, sin e). The screen axes
//! are right = (−sin a, cos a, 0) and up = d × right = (−sin e cos a, −sin e sin a, cos e);
//! a point P is drawn at (P·right, P·up) and P·d is its nearness to the viewer, used to draw
//! far parts first.

use std::path::Path;

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::font::{ensure_fonts, FAMILY};
use super::plot::{text_width, Scale};
use super::{render_png, render_svg, write_atomic, Render, ReportError};
use crate::analysis::trajectory::KeyFrames;
use crate::kinematics::forward::FkSolutions;
use crate::model::Model;
use crate::state::{Configuration, JointConfiguration, WorkingMode};

/// A configuration's usual label: "mode ooo, z = 0.900 m, ψ = (−10.0°, 15.0°, 1.3°)".
pub fn pose_label(config: &Configuration) -> String {
    let p = &config.pose;
    let mode = WorkingMode::of(&config.joints.theta, &config.joints.phi)
        .map(|m| m.to_string())
        .unwrap_or_else(|| "singular".to_string());
    let deg = |a: f64| signed(a.to_degrees(), 1);
    format!(
        "mode {mode}, z = {} m, ψ = ({}°, {}°, {}°)",
        signed(p.o7.z, 3),
        deg(p.psi_x),
        deg(p.psi_y),
        deg(p.psi_z())
    )
}

/// A number with `decimals` and a true minus sign.
fn signed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s.replacen('-', "\u{2212}", 1)
    }
}

/// The direction the mechanism is seen from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Azimuth about the base z axis, from x (rad).
    pub azimuth: f64,
    /// Elevation above the base xy plane (rad).
    pub elevation: f64,
}

impl Default for View {
    /// Azimuth 30°, elevation 20°.
    fn default() -> Self {
        View {
            azimuth: 30f64.to_radians(),
            elevation: 20f64.to_radians(),
        }
    }
}

impl View {
    /// (right, up, towards the viewer) unit vectors of the screen, in the base frame.
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        let (sa, ca) = self.azimuth.sin_cos();
        let (se, ce) = self.elevation.sin_cos();
        [
            Vector3::new(-sa, ca, 0.0),
            Vector3::new(-se * ca, -se * sa, ce),
            Vector3::new(ce * ca, ce * sa, se),
        ]
    }
}

/// Colours of the sketch.
mod ink {
    use plotters::style::RGBColor;
    pub const LOWER: RGBColor = RGBColor(31, 119, 180);
    pub const UPPER: RGBColor = RGBColor(230, 115, 0);
    pub const PLATFORM: RGBColor = RGBColor(44, 140, 44);
    pub const NORMAL: RGBColor = RGBColor(148, 60, 189);
    pub const BASE: RGBColor = RGBColor(120, 120, 120);
    pub const JOINT: RGBColor = RGBColor(40, 40, 40);
    pub const SPHERE: RGBColor = RGBColor(200, 30, 30);
    pub const AXIS: [RGBColor; 3] = [
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(31, 80, 200),
    ];
}

/// Layout sizes (px at scale 1).
mod size {
    pub const TITLE_HEIGHT: f64 = 46.0;
    pub const TITLE_FONT: f64 = 22.0;
    pub const LABEL_FONT: f64 = 14.0;
    pub const LABEL_LINE: f64 = 19.0;
    pub const LEGEND_HEIGHT: f64 = 34.0;
    pub const MARGIN: f64 = 22.0;
    pub const LOWER_WIDTH: f64 = 4.0;
    pub const UPPER_WIDTH: f64 = 3.0;
}

/// The width (px) at which the HTML report shows a picture at most: its column of 1240 px
/// less 2 × 32 px of padding. A wider sheet is shrunk to it, so its text is drawn larger
/// in proportion to stay readable.
pub const REPORT_WIDTH: f64 = 1176.0;

/// The entries of a sheet's legend: name, colour and kind (0 line, 1 square, 2 ring, 3 dot).
const LEGEND_ENTRIES: [(&str, RGBColor, u8); 7] = [
    ("lower link", ink::LOWER, 0),
    ("upper link", ink::UPPER, 0),
    ("platform", ink::PLATFORM, 0),
    ("normal w", ink::NORMAL, 0),
    ("active joint", ink::JOINT, 1),
    ("elbow", ink::JOINT, 2),
    ("sphere", ink::SPHERE, 3),
];

/// The text of a sheet's cell labels (px at scale 1): the font, the line height and each
/// cell's lines, wrapped after ", " where a line is wider than the cell.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Labels {
    /// Font size (px).
    pub font: f64,
    /// Distance between the baselines of two lines (px).
    pub line_h: f64,
    /// The lines of every cell.
    pub lines: Vec<Vec<String>>,
}

/// The pieces of `line` that end with ", " outside parentheses (the last one ends the line).
fn pieces(line: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut start) = (0i32, 0);
    let bytes = line.as_bytes();
    for (k, &c) in bytes.iter().enumerate() {
        match c {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b',' if depth == 0 && bytes.get(k + 1) == Some(&b' ') => {
                out.push(&line[start..k + 2]);
                start = k + 2;
            }
            _ => {}
        }
    }
    out.push(&line[start..]);
    out
}

/// Splits `line` after a ", " outside parentheses into lines no wider than `width` px at
/// `font` px where it can.
fn wrap(line: &str, width: f64, font: f64) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for piece in pieces(line) {
        let joined = format!("{current}{piece}");
        if !current.is_empty() && text_width(joined.trim_end(), font) > width {
            out.push(current.trim_end().to_string());
            current = piece.to_string();
        } else {
            current = joined;
        }
    }
    out.push(current.trim_end().to_string());
    out
}

/// A sheet of sketches of one model, one per cell, at a common scale.
#[derive(Debug, Clone)]
pub struct Sheet<'a> {
    model: &'a Model,
    title: String,
    /// Label, configuration and the model it belongs to (the sheet's, or another at the same
    /// scale).
    cells: Vec<(String, Configuration, &'a Model)>,
    view: View,
    columns: usize,
    cell_size: (u32, u32),
}

/// The 3D primitives of one sketch.
struct Scene {
    /// Base radius of the cell's model (m).
    base_radius: f64,
    legs: [[Vector3<f64>; 3]; 3],
    platform: [Vector3<f64>; 3],
    o7: Vector3<f64>,
    normal_tip: Vector3<f64>,
}

/// The projection shared by the cells of a sheet.
struct Fit {
    right: Vector3<f64>,
    up: Vector3<f64>,
    /// Pixels per metre.
    scale: f64,
    /// Screen coordinates (m) drawn at the centre of a cell's drawing area.
    centre: (f64, f64),
    /// Height of the label band at the top of a cell (px).
    label_h: f64,
}

impl Fit {
    /// Pixel position of `p` within a cell of `cell` px.
    fn to_cell(&self, p: &Vector3<f64>, cell: (f64, f64)) -> (f64, f64) {
        let (u, v) = (p.dot(&self.right), p.dot(&self.up));
        let cx = cell.0 / 2.0;
        let cy = self.label_h + (cell.1 - self.label_h) / 2.0;
        (
            cx + (u - self.centre.0) * self.scale,
            cy - (v - self.centre.1) * self.scale,
        )
    }
}

impl<'a> Sheet<'a> {
    /// An empty sheet for `model`, viewed from [`View::default`], 4 columns of 420×400 px.
    pub fn new(model: &'a Model, title: &str) -> Sheet<'a> {
        Sheet {
            model,
            title: title.to_string(),
            cells: Vec::new(),
            view: View::default(),
            columns: 4,
            cell_size: (420, 400),
        }
    }
    /// Adds a cell; `label` may have several lines separated by '\n'.
    pub fn cell(mut self, label: &str, config: Configuration) -> Sheet<'a> {
        let model = self.model;
        self.cells.push((label.to_string(), config, model));
        self
    }
    /// Adds a cell of another model (e.g. another design), drawn at the sheet's common scale.
    pub fn cell_of(mut self, label: &str, model: &'a Model, config: Configuration) -> Sheet<'a> {
        self.cells.push((label.to_string(), config, model));
        self
    }
    /// Sets the view direction.
    pub fn view(mut self, view: View) -> Sheet<'a> {
        self.view = view;
        self
    }
    /// Sets the number of columns (at most the number of cells is used).
    pub fn columns(mut self, n: usize) -> Sheet<'a> {
        self.columns = n.max(1);
        self
    }
    /// Sets the size of one cell (px).
    pub fn cell_size(mut self, width: u32, height: u32) -> Sheet<'a> {
        self.cell_size = (width, height);
        self
    }

    /// How much larger than its nominal size text is drawn, so that it is shown at its
    /// nominal size when the sheet is shrunk to [`REPORT_WIDTH`] (1 for narrower sheets).
    pub fn text_scale(&self) -> f64 {
        let (_, cols) = self.grid();
        (cols as f64 * f64::from(self.cell_size.0) / REPORT_WIDTH).max(1.0)
    }

    /// The cell labels as drawn (at scale 1): [`size::LABEL_FONT`] × [`Sheet::text_scale`]
    /// px, lines wrapped to the cell width, and the font made smaller only if a piece that
    /// cannot be wrapped is still too wide.
    pub(crate) fn labels(&self) -> Labels {
        let width = f64::from(self.cell_size.0) - 24.0;
        let mut font = size::LABEL_FONT * self.text_scale();
        loop {
            let lines: Vec<Vec<String>> = self
                .cells
                .iter()
                .map(|(l, _, _)| l.lines().flat_map(|line| wrap(line, width, font)).collect())
                .collect();
            let widest = lines
                .iter()
                .flatten()
                .map(|l| text_width(l, font))
                .fold(0.0, f64::max);
            if widest <= width || font <= 8.0 {
                return Labels {
                    font,
                    line_h: (font * size::LABEL_LINE / size::LABEL_FONT).ceil(),
                    lines,
                };
            }
            font = (font * 0.95).max(8.0);
        }
    }

    /// The legend's font (px at scale 1): 13 px × [`Sheet::text_scale`], smaller if the row
    /// of entries would be wider than the sheet less 20 px.
    pub(crate) fn legend_font(&self) -> f64 {
        let (w, _) = self.dimensions();
        let mut font = 13.0 * self.text_scale();
        while self.legend_row_width(font) > f64::from(w) - 20.0 && font > 7.0 {
            font *= 0.95;
        }
        font
    }

    /// Width (px at scale 1) of the legend row at `font` px.
    pub(crate) fn legend_row_width(&self, font: f64) -> f64 {
        LEGEND_ENTRIES
            .iter()
            .map(|(name, _, _)| text_width(name, font) + 60.0 * font / 13.0)
            .sum()
    }

    fn grid(&self) -> (usize, usize) {
        let cols = self.columns.min(self.cells.len()).max(1);
        (self.cells.len().div_ceil(cols).max(1), cols)
    }

    /// Width and height of the sheet (px).
    pub fn dimensions(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        (
            cols as u32 * self.cell_size.0,
            (size::TITLE_HEIGHT + size::LEGEND_HEIGHT) as u32 + rows as u32 * self.cell_size.1,
        )
    }

    fn check(&self) -> Result<(), ReportError> {
        let bad = |why: String| ReportError::BadInput {
            what: format!("sheet '{}'", self.title),
            why,
        };
        if self.cells.is_empty() {
            return Err(bad("it has no configurations".to_string()));
        }
        let (w, h) = self.cell_size;
        if !(150..=4000).contains(&w) || !(150..=4000).contains(&h) || self.cells.len() > 400 {
            return Err(bad(format!(
                "{} cells of {w}x{h} px is out of range",
                self.cells.len()
            )));
        }
        for (k, (label, c, model)) in self.cells.iter().enumerate() {
            let finite = c
                .joints
                .theta
                .iter()
                .chain(&c.joints.phi)
                .all(|v| v.is_finite())
                && c.pose.o7.iter().all(|v| v.is_finite());
            let gap = c.closure_error(model);
            if !finite || gap.is_nan() || gap > 1e-6 {
                return Err(bad(format!(
                    "cell {} ('{label}'): the legs do not close on the platform (gap {gap:.3e} m)",
                    k + 1
                )));
            }
        }
        ensure_fonts()
    }

    fn scenes(&self) -> Vec<Scene> {
        self.cells
            .iter()
            .map(|(_, c, model)| Scene {
                base_radius: model.b(),
                legs: c.leg_points(model),
                platform: c.pose.sphere_centres(),
                o7: c.pose.o7,
                normal_tip: c.pose.o7 + c.pose.w() * (0.5 * model.p()),
            })
            .collect()
    }

    fn axis_length(&self) -> f64 {
        0.6 * self.model.b()
    }

    /// Every 3D point that must fit in a cell (for the common scale).
    fn extent_points(&self, scene: &Scene) -> Vec<Vector3<f64>> {
        let mut pts: Vec<Vector3<f64>> = scene.legs.iter().flatten().copied().collect();
        pts.extend(scene.platform);
        pts.push(scene.normal_tip);
        let a = self.axis_length() * 1.15;
        pts.extend([Vector3::x() * a, Vector3::y() * a, Vector3::z() * a]);
        for k in 0..16 {
            let t = k as f64 * std::f64::consts::TAU / 16.0;
            pts.push(Vector3::new(t.cos(), t.sin(), 0.0) * scene.base_radius);
        }
        pts
    }

    /// The common projection of every cell: one scale that fits the largest projected
    /// extent of any configuration into a cell of `cell` px (at drawing scale `sc`).
    fn fit(&self, scenes: &[Scene], sc: Scale, cell: (f64, f64)) -> Fit {
        let [right, up, _] = self.view.axes();
        let labels = self.labels();
        let label_lines = labels.lines.iter().map(Vec::len).max().unwrap_or(1) as f64;
        let label_h = sc.f(labels.line_h * label_lines + 14.0);
        let margin = sc.f(size::MARGIN);
        let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for s in scenes {
            for p in self.extent_points(s) {
                let (u, v) = (p.dot(&right), p.dot(&up));
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
        }
        let avail_w = cell.0 - 2.0 * margin;
        let avail_h = cell.1 - 2.0 * margin - label_h;
        Fit {
            right,
            up,
            scale: (avail_w / (u1 - u0)).min(avail_h / (v1 - v0)),
            centre: ((u0 + u1) / 2.0, (v0 + v1) / 2.0),
            label_h,
        }
    }

    /// Where the base-frame point `p` (m) is drawn in cell `cell` (0-based), in pixels of the
    /// SVG sheet from its top-left corner; `None` if there is no such cell or the sheet
    /// cannot be drawn. Every cell shares one scale and centring, so a point fixed to the
    /// base (B_i) falls at the same place within every cell.
    pub fn project(&self, cell: usize, p: &Vector3<f64>) -> Option<(f64, f64)> {
        if cell >= self.cells.len() || self.check().is_err() {
            return None;
        }
        let (_, cols) = self.grid();
        let (cw, ch) = (f64::from(self.cell_size.0), f64::from(self.cell_size.1));
        let fit = self.fit(&self.scenes(), Scale(1.0, false), (cw, ch));
        let (x, y) = fit.to_cell(p, (cw, ch));
        let (col, row) = ((cell % cols) as f64, (cell / cols) as f64);
        Some((col * cw + x, size::TITLE_HEIGHT + row * ch + y))
    }

    /// The sheet as SVG text.
    pub fn to_svg_string(&self) -> Result<String, ReportError> {
        render_svg(self)
    }

    /// Writes the sheet as SVG (atomically).
    pub fn save_svg(&self, path: &Path) -> Result<(), ReportError> {
        write_atomic(path, self.to_svg_string()?.as_bytes())
    }

    /// The sheet as PNG bytes (anti-aliased by supersampling).
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, ReportError> {
        render_png(self)
    }

    /// Writes the sheet as PNG (atomically).
    pub fn save_png(&self, path: &Path) -> Result<(), ReportError> {
        write_atomic(path, &self.to_png_bytes()?)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        sc: Scale,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w, _) = root.dim_in_pixel();
        let ts = self.text_scale();
        let title_style = TextStyle::from((FAMILY, sc.f(size::TITLE_FONT * ts)).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center))
            .color(&BLACK);
        root.draw_text(
            &self.title,
            &title_style,
            (w as i32 / 2, sc.i(size::TITLE_HEIGHT / 2.0 + 2.0)),
        )
        .map_err(e)?;
        let (_, body) = root.split_vertically(sc.i(size::TITLE_HEIGHT));
        let (_, body_h) = body.dim_in_pixel();
        let (grid, legend) = body.split_vertically(body_h as i32 - sc.i(size::LEGEND_HEIGHT));
        let labels = self.labels();
        let (rows, cols) = self.grid();
        let cells = grid.split_evenly((rows, cols));

        let scenes = self.scenes();
        let (cw, ch) = cells[0].dim_in_pixel();
        let fit = self.fit(&scenes, sc, (f64::from(cw), f64::from(ch)));

        for (lines, (scene, cell)) in labels.lines.iter().zip(scenes.iter().zip(&cells)) {
            let (cw, ch) = cell.dim_in_pixel();
            let to_px = |p: &Vector3<f64>| -> (i32, i32) {
                let (x, y) = fit.to_cell(p, (f64::from(cw), f64::from(ch)));
                (x.round() as i32, y.round() as i32)
            };
            cell.draw(&Rectangle::new(
                [
                    (sc.i(3.0), sc.i(3.0)),
                    (cw as i32 - sc.i(3.0), ch as i32 - sc.i(3.0)),
                ],
                RGBColor(215, 215, 215).stroke_width(sc.u(1.0)),
            ))
            .map_err(e)?;
            let label_style = TextStyle::from((FAMILY, sc.f(labels.font)).into_font())
                .pos(Pos::new(HPos::Center, VPos::Top))
                .color(&BLACK);
            for (k, line) in lines.iter().enumerate() {
                cell.draw_text(
                    line,
                    &label_style,
                    (
                        cw as i32 / 2,
                        sc.i(10.0) + (k as f64 * sc.f(labels.line_h)) as i32,
                    ),
                )
                .map_err(e)?;
            }
            self.draw_scene(cell, scene, &to_px, sc).map_err(e)?;
        }
        self.draw_legend(&legend, sc).map_err(e)?;
        root.present().map_err(e)
    }

    fn draw_scene<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        scene: &Scene,
        to_px: &dyn Fn(&Vector3<f64>) -> (i32, i32),
        sc: Scale,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let [_, _, towards] = self.view.axes();
        let b = scene.base_radius;
        // Base circle and triangle.
        let circle: Vec<(i32, i32)> = (0..=72)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 72.0;
                to_px(&Vector3::new(b * t.cos(), b * t.sin(), 0.0))
            })
            .collect();
        area.draw(&PathElement::new(
            circle,
            ink::BASE.mix(0.6).stroke_width(sc.u(1.0)),
        ))?;
        let base: Vec<(i32, i32)> = (0..4).map(|k| to_px(&scene.legs[k % 3][0])).collect();
        area.draw(&PathElement::new(base, ink::BASE.stroke_width(sc.u(1.5))))?;
        // Base-frame axes with their names.
        let ts = self.text_scale();
        let small = TextStyle::from((FAMILY, sc.f(12.0 * ts)).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        let origin = to_px(&Vector3::zeros());
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            let dir = Vector3::ith(k, 1.0);
            let tip = dir * self.axis_length();
            arrow(
                area,
                &to_px(&Vector3::zeros()),
                &to_px(&tip),
                ink::AXIS[k],
                sc,
                1.5,
            )?;
            let at = to_px(&(dir * self.axis_length() * 1.13));
            area.draw_text(name, &small.color(&ink::AXIS[k]), at)?;
        }
        area.draw(&Circle::new(origin, sc.i(2.0), ink::BASE.filled()))?;

        // Far parts first: legs and the platform ordered by nearness to the viewer.
        let mut items: Vec<(f64, Option<usize>)> = (0..3)
            .map(|i| {
                let mid = (scene.legs[i][0] + scene.legs[i][1] + scene.legs[i][2]) / 3.0;
                (mid.dot(&towards), Some(i))
            })
            .collect();
        items.push((scene.o7.dot(&towards), None));
        items.sort_by(|a, b| a.0.total_cmp(&b.0));
        let leg_font = TextStyle::from((FAMILY, sc.f(12.0 * ts)).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center))
            .color(&ink::JOINT);
        for (_, item) in items {
            match item {
                Some(i) => {
                    let [bp, ep, sp] = scene.legs[i].map(|p| to_px(&p));
                    area.draw(&PathElement::new(
                        vec![bp, ep],
                        ink::LOWER.stroke_width(sc.u(size::LOWER_WIDTH)),
                    ))?;
                    area.draw(&PathElement::new(
                        vec![ep, sp],
                        ink::UPPER.stroke_width(sc.u(size::UPPER_WIDTH)),
                    ))?;
                    area.draw(&Rectangle::new(
                        [
                            (bp.0 - sc.i(4.0), bp.1 - sc.i(4.0)),
                            (bp.0 + sc.i(4.0), bp.1 + sc.i(4.0)),
                        ],
                        ink::JOINT.filled(),
                    ))?;
                    area.draw(&Circle::new(ep, sc.i(4.0), WHITE.filled()))?;
                    area.draw(&Circle::new(
                        ep,
                        sc.i(4.0),
                        ink::JOINT.stroke_width(sc.u(1.5)),
                    ))?;
                    area.draw(&Circle::new(sp, sc.i(4.0), ink::SPHERE.filled()))?;
                    // Leg number just outside its base joint.
                    let out = scene.legs[i][0] * 1.28 - Vector3::z() * (0.04 * b);
                    area.draw_text(&format!("{}", i + 1), &leg_font, to_px(&out))?;
                }
                None => {
                    let tri: Vec<(i32, i32)> = scene.platform.iter().map(to_px).collect();
                    area.draw(&Polygon::new(tri.clone(), ink::PLATFORM.mix(0.22).filled()))?;
                    let mut edge = tri.clone();
                    edge.push(tri[0]);
                    area.draw(&PathElement::new(
                        edge,
                        ink::PLATFORM.stroke_width(sc.u(2.0)),
                    ))?;
                    for p in &tri {
                        area.draw(&Circle::new(*p, sc.i(4.0), ink::SPHERE.filled()))?;
                    }
                    let o = to_px(&scene.o7);
                    arrow(area, &o, &to_px(&scene.normal_tip), ink::NORMAL, sc, 2.0)?;
                    area.draw(&Circle::new(o, sc.i(3.0), ink::NORMAL.filled()))?;
                }
            }
        }
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        sc: Scale,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let (w, h) = area.dim_in_pixel();
        let y = h as i32 / 2;
        // The row of entries at 13 px × the text scale, smaller if the sheet is too narrow.
        let font = sc.f(self.legend_font());
        let text = TextStyle::from((FAMILY, font).into_font())
            .pos(Pos::new(HPos::Left, VPos::Center))
            .color(&BLACK);
        let entries = LEGEND_ENTRIES;
        let k = self.legend_font() / 13.0;
        // Measure, then centre the row.
        let widths: Vec<i32> = entries
            .iter()
            .map(|(name, _, _)| {
                area.estimate_text_size(name, &text)
                    .map(|(tw, _)| tw as i32 + sc.i(60.0 * k))
            })
            .collect::<Result<_, _>>()?;
        let total: i32 = widths.iter().sum();
        let mut x = (w as i32 - total) / 2;
        for ((name, colour, kind), width) in entries.iter().zip(widths) {
            let c = (x + sc.i(14.0 * k), y);
            match kind {
                0 => area.draw(&PathElement::new(
                    vec![(x, y), (x + sc.i(28.0 * k), y)],
                    colour.stroke_width(sc.u(3.0 * k)),
                ))?,
                1 => area.draw(&Rectangle::new(
                    [
                        (c.0 - sc.i(4.0 * k), c.1 - sc.i(4.0 * k)),
                        (c.0 + sc.i(4.0 * k), c.1 + sc.i(4.0 * k)),
                    ],
                    colour.filled(),
                ))?,
                2 => area.draw(&Circle::new(
                    c,
                    sc.i(4.0 * k),
                    colour.stroke_width(sc.u(1.5 * k)),
                ))?,
                _ => area.draw(&Circle::new(c, sc.i(4.0 * k), colour.filled()))?,
            }
            area.draw_text(name, &text, (x + sc.i(36.0 * k), y))?;
            x += width;
        }
        Ok(())
    }
}

/// A line from `a` to `b` (px) with an arrowhead at `b`.
fn arrow<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    a: &(i32, i32),
    b: &(i32, i32),
    colour: RGBColor,
    sc: Scale,
    width: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = colour.stroke_width(sc.u(width));
    area.draw(&PathElement::new(vec![*a, *b], style))?;
    let (dx, dy) = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
    let len = dx.hypot(dy);
    if len < 1.0 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = sc.f(9.0).min(0.5 * len);
    let half = 0.45 * head;
    let base = (f64::from(b.0) - ux * head, f64::from(b.1) - uy * head);
    let left = ((base.0 - uy * half) as i32, (base.1 + ux * half) as i32);
    let right = ((base.0 + uy * half) as i32, (base.1 - ux * half) as i32);
    area.draw(&Polygon::new(vec![*b, left, right], colour.filled()))
}

/// A sheet of a trajectory's key frames ([`KeyFrames`]), one cell per frame, labelled with
/// the time and the pose (e.g. "t = 2.20 s" over [`pose_label`]); the title says so when the
/// frames are a selection of the waypoints.
pub fn trajectory_sheet<'a>(model: &'a Model, frames: &KeyFrames, title: &str) -> Sheet<'a> {
    let n = frames.frames.len();
    let title = if n < frames.waypoints {
        format!(
            "{title} ({n} of {} waypoints, evenly spread)",
            frames.waypoints
        )
    } else {
        title.to_string()
    };
    let mut sheet = Sheet::new(model, &title);
    for (t, c) in &frames.frames {
        sheet = sheet.cell(&format!("t = {t:.2} s\n{}", pose_label(c)), *c);
    }
    sheet
}

/// A sheet of every assembly mode of the active joint angles `theta` (rad), one cell per
/// forward-kinematics solution, labelled with its number and pose ([`pose_label`]), and with
/// "(double, singular)", "(multiplicity m, singular)" or "(singular)" for such modes.
pub fn assembly_modes_sheet<'a>(
    model: &'a Model,
    theta: &[f64; 3],
    solutions: &FkSolutions,
    title: &str,
) -> Sheet<'a> {
    let mut sheet = Sheet::new(model, title).columns(4.min(solutions.len().max(1)));
    for (k, s) in solutions.iter().enumerate() {
        let config = Configuration::new(
            JointConfiguration::from_angles(*theta, s.joints.phi),
            s.pose,
        );
        // A multiple or singular mode says so in its title: "assembly mode #3 (double, singular)".
        let note = match (s.multiplicity, s.singular) {
            (1, false) => String::new(),
            (1, true) => " (singular)".to_string(),
            (2, _) => " (double, singular)".to_string(),
            (m, _) => format!(" (multiplicity {m}, singular)"),
        };
        sheet = sheet.cell(
            &format!("assembly mode #{}{note}\n{}", k + 1, pose_label(&config)),
            config,
        );
    }
    sheet
}

impl Render for Sheet<'_> {
    fn label(&self) -> String {
        format!("sheet '{}'", self.title)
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
    use crate::kinematics::inverse::inverse_kinematics;
    use crate::pose::Pose;

    /// The smallest text (px) as the report shows it.
    const MIN_SHOWN_FONT: f64 = 12.0;

    /// A sheet of `n` cells (the eight IK solutions of x = (0.9 m, −10°, 15°), repeated),
    /// labelled like the report's sheets, in `columns` columns.
    fn sheet(model: &Model, n: usize, columns: usize, assembly: bool) -> Sheet<'_> {
        let pose = Pose::new(model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
        let sols = inverse_kinematics(model, &pose).unwrap().configurations();
        let mut sheet =
            Sheet::new(model, "Inverse kinematics: the eight working modes").columns(columns);
        for k in 0..n {
            let s = sols[k % sols.len()];
            let c = Configuration::new(s, pose);
            let label = if assembly {
                format!(
                    "assembly mode #{} (multiplicity 2, singular)\n{}",
                    k + 1,
                    pose_label(&c)
                )
            } else {
                pose_label(&c)
            };
            sheet = sheet.cell(&label, c);
        }
        sheet
    }

    #[test]
    fn sheet_labels_are_readable_at_report_width_and_do_not_overlap() {
        ensure_fonts().unwrap();
        let model = Model::default();
        for (n, columns, assembly) in [(8, 4, false), (16, 4, true), (3, 3, true), (2, 2, false)] {
            let sheet = sheet(&model, n, columns, assembly);
            let (w, _) = sheet.dimensions();
            let shown = (REPORT_WIDTH / f64::from(w)).min(1.0);
            let labels = sheet.labels();
            let what = format!("{n} cells in {columns} columns");
            // Font size in pixels as the report shows the sheet.
            assert!(
                labels.font * shown >= MIN_SHOWN_FONT - 1e-9,
                "{what}: labels shown at {:.1} px",
                labels.font * shown
            );
            assert!(
                sheet.legend_font() * shown >= MIN_SHOWN_FONT - 1e-9,
                "{what}: legend shown at {:.1} px",
                sheet.legend_font() * shown
            );
            assert!(sheet.legend_row_width(sheet.legend_font()) <= f64::from(w) - 20.0);
            // Lines within the cell, one below the other, above the drawing.
            let cell_w = f64::from(sheet.cell_size.0);
            assert!(labels.line_h >= 1.2 * labels.font);
            let scenes = sheet.scenes();
            let cell = (cell_w, f64::from(sheet.cell_size.1));
            let fit = sheet.fit(&scenes, Scale(1.0, false), cell);
            for (lines, scene) in labels.lines.iter().zip(&scenes) {
                for line in lines {
                    assert!(
                        text_width(line, labels.font) <= cell_w - 24.0,
                        "{what}: {line}"
                    );
                }
                let band = 10.0 + lines.len() as f64 * labels.line_h;
                assert!(band <= fit.label_h, "{what}");
                for p in sheet.extent_points(scene) {
                    let (x, y) = fit.to_cell(&p, cell);
                    assert!(y > band && y < cell.1 && x > 0.0 && x < cell.0, "{what}");
                }
            }
        }
        // The pose part of a label wraps as a whole: the ψ triple stays on one line.
        let labels = sheet(&model, 8, 4, false).labels();
        assert_eq!(
            labels.lines[0],
            ["mode ooo, z = 0.900 m,", "ψ = (−10.0°, 15.0°, 1.3°)"]
        );
        assert!((labels.font - 14.0 * 1680.0 / REPORT_WIDTH).abs() < 1e-9);
    }

    #[test]
    fn wrapping_breaks_outside_parentheses_only() {
        ensure_fonts().unwrap();
        assert_eq!(pieces("a, b (c, d), e"), ["a, ", "b (c, d), ", "e"]);
        assert_eq!(wrap("a, b (c, d), e", 1e6, 14.0), ["a, b (c, d), e"]);
        assert_eq!(wrap("a, b (c, d), e", 1.0, 14.0), ["a,", "b (c, d),", "e"]);
    }
}
