//! Pictures and documents: time-series plots ([`plot`]), line drawings of the mechanism
//! ([`drawing`]) and self-contained HTML reports ([`html`]).
//!
//! Everything renders to SVG and PNG with plotters. The PNGs are drawn with the DejaVu Sans
//! font built into the crate ([`font`]), no system font; the SVGs name DejaVu Sans and a
//! viewer without it substitutes a similar sans-serif (the glyphs are not embedded in them).
//! No network. Files are written atomically: to a temporary file
//! beside the target, then renamed, so a failed run never leaves half a file.

pub mod design_figures;
pub mod drawing;
pub mod excitation_report;
pub mod font;
pub mod heatmap;
pub mod html;
pub mod identification_report;
pub mod mujoco;
pub mod paper;
pub mod plot;
pub mod simulation_figures;
pub mod trajectory_figures;
pub mod trajectory_files;
pub mod viewer;
pub mod workspace_figures;

use std::path::Path;

use thiserror::Error;

/// A picture or document that could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ReportError {
    /// A file could not be written.
    #[error("{path}: cannot write: {message}")]
    Io {
        /// The target file.
        path: String,
        /// Operating-system message.
        message: String,
    },
    /// The drawing backend failed.
    #[error("cannot render {what}: {message}")]
    Render {
        /// What was being drawn.
        what: String,
        /// The backend's message.
        message: String,
    },
    /// An output that rrs3 refuses to replace (a special file, a folder it did not write).
    #[error("{0}")]
    Output(String),
    /// The embedded font could not be registered.
    #[error("the embedded DejaVu Sans font could not be loaded")]
    FontUnavailable,
    /// The analysis behind a report failed (a trajectory out of the workspace, a singular
    /// state); the message says where and why.
    #[error("{0}")]
    Analysis(String),
    /// An input file the caller named cannot be used (missing, not regular, too large,
    /// malformed); the message names the file and says why.
    #[error("{0}")]
    Input(String),
    /// The input cannot be drawn (no data, sizes out of range).
    #[error("cannot render {what}: {why}")]
    BadInput {
        /// What was being drawn.
        what: String,
        /// Why.
        why: String,
    },
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl From<crate::atomic_file::WriteError> for ReportError {
    fn from(e: crate::atomic_file::WriteError) -> ReportError {
        match e.io_error() {
            Some(io) => io_error(e.target(), io),
            None => ReportError::Output(e.to_string()),
        }
    }
}

/// Ok if no field of the CSV `text` (with a header line) is a non-finite number; otherwise
/// an error naming `what`, the row (1-based after the header), the column and the value.
/// Every CSV rrs3 writes passes this before it is written.
pub fn check_finite_csv(text: &str, what: &str) -> Result<(), ReportError> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    for (row, line) in lines.enumerate() {
        for (k, field) in line.split(',').enumerate() {
            let f = field.trim().to_ascii_lowercase();
            if f.contains("nan") || f.contains("inf") {
                return Err(ReportError::Analysis(format!(
                    "{what}, row {}, column {}: {} is not a finite number (an input is too large for the analysis)",
                    row + 1,
                    header.get(k).copied().unwrap_or("?"),
                    field.trim()
                )));
            }
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically ([`crate::atomic_file::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    Ok(crate::atomic_file::write_atomic(path, bytes)?)
}

/// Supersampling factor of PNG output: pictures are drawn at this multiple of their size
/// and averaged down, which anti-aliases lines and text (the bitmap backend draws aliased).
pub const SUPERSAMPLE: u32 = 2;

/// Averages `factor`×`factor` blocks of an RGB buffer of `(w·factor) × (h·factor)` pixels
/// into a `w × h` image, and encodes it as PNG.
pub(crate) fn downsample_to_png(
    big: &[u8],
    (w, h): (u32, u32),
    factor: u32,
    what: &str,
) -> Result<Vec<u8>, ReportError> {
    let (w, h, f) = (w as usize, h as usize, factor as usize);
    let big_w = w * f;
    let mut small = vec![0u8; 3 * w * h];
    let norm = (f * f) as u32;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0u32; 3];
            for dy in 0..f {
                let row = (y * f + dy) * big_w;
                for dx in 0..f {
                    let k = 3 * (row + x * f + dx);
                    for c in 0..3 {
                        acc[c] += u32::from(big[k + c]);
                    }
                }
            }
            let k = 3 * (y * w + x);
            for c in 0..3 {
                small[k + c] = ((acc[c] + norm / 2) / norm) as u8;
            }
        }
    }
    let image = image::RgbImage::from_raw(w as u32, h as u32, small).ok_or_else(|| {
        ReportError::Render {
            what: what.to_string(),
            message: "pixel buffer of the wrong size".to_string(),
        }
    })?;
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| ReportError::Render {
            what: what.to_string(),
            message: e.to_string(),
        })?;
    Ok(out.into_inner())
}

/// Drawing scale of SVG output. The SVG backend writes integer coordinates; drawing at this
/// multiple of the size and declaring the nominal size with the larger viewBox gives
/// sub-pixel positions (smooth curves) at the same apparent size.
pub const SVG_SCALE: u32 = 4;

/// Finishes an SVG drawn at `factor` × `(w, h)`: the root element displays it at `(w, h)`,
/// and text asks for DejaVu Sans (the font its layout was measured with) or the fonts of
/// closest metrics before the viewer's generic sans-serif.
pub(crate) fn svg_at_nominal_size(svg: String, (w, h): (u32, u32), factor: u32) -> String {
    let drawn = format!("<svg width=\"{}\" height=\"{}\"", w * factor, h * factor);
    let nominal = format!("<svg width=\"{w}\" height=\"{h}\"");
    svg.replacen(&drawn, &nominal, 1).replace(
        "font-family=\"sans-serif\"",
        "font-family=\"DejaVu Sans, Bitstream Vera Sans, Verdana, sans-serif\"",
    )
}

/// A picture drawn with plotters at any scale: what figures and sheets share, so that their
/// SVG and PNG output is written once ([`render_svg`], [`render_rgb`], [`render_png`]).
pub(crate) trait Render {
    /// What it is, for error messages, e.g. "figure 'Actuator torques'".
    fn label(&self) -> String;
    /// Width and height at scale 1 (px).
    fn size(&self) -> (u32, u32);
    /// Validates the picture (and registers the fonts) before drawing.
    fn validate(&self) -> Result<(), ReportError>;
    /// Draws onto `root` with every layout size multiplied by `scale`.
    fn paint<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
        scale: plot::Scale,
    ) -> Result<(), String>;
}

fn render_error<R: Render>(r: &R, message: String) -> ReportError {
    ReportError::Render {
        what: r.label(),
        message,
    }
}

/// The picture as SVG text at its nominal size (drawn at [`SVG_SCALE`] inside a `viewBox`).
pub(crate) fn render_svg<R: Render>(r: &R) -> Result<String, ReportError> {
    use plotters::prelude::IntoDrawingArea;
    r.validate()?;
    let (w, h) = r.size();
    let f = SVG_SCALE;
    let mut buf = String::new();
    {
        let root = plotters::prelude::SVGBackend::with_string(&mut buf, (w * f, h * f))
            .into_drawing_area();
        r.paint(&root, plot::Scale(f64::from(f), false))
            .map_err(|m| render_error(r, m))?;
    }
    Ok(svg_at_nominal_size(buf, (w, h), f))
}

/// The picture as an RGB buffer (3 bytes per pixel, row-major) at `factor` times its size.
pub(crate) fn render_rgb<R: Render>(r: &R, factor: u32) -> Result<Vec<u8>, ReportError> {
    use plotters::prelude::IntoDrawingArea;
    r.validate()?;
    let (w, h) = r.size();
    let (w, h) = (w * factor, h * factor);
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    {
        let root =
            plotters::prelude::BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        r.paint(&root, plot::Scale(f64::from(factor), true))
            .map_err(|m| render_error(r, m))?;
    }
    Ok(buf)
}

/// The picture as PNG bytes, anti-aliased by drawing at [`SUPERSAMPLE`] times its size.
pub(crate) fn render_png<R: Render>(r: &R) -> Result<Vec<u8>, ReportError> {
    let big = render_rgb(r, SUPERSAMPLE)?;
    downsample_to_png(&big, r.size(), SUPERSAMPLE, &r.label())
}
