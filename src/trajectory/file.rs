//! The trajectory file (TOML; format in the [module docs](super)): parsing with line
//! numbers in errors, and writing.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{FourierSeries, Trajectory, TrajectoryError, Waypoint};
use crate::kinematics::inverse::WorkingMode;

/// The file form of a trajectory.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    kind: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<String>,
    #[serde(default, rename = "waypoint", skip_serializing_if = "Vec::is_empty")]
    waypoints: Vec<toml::Spanned<WaypointFile>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    start: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    duration: Option<toml::Spanned<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    centre: Option<toml::Spanned<Centre>>,
    #[serde(default, rename = "harmonic", skip_serializing_if = "Vec::is_empty")]
    harmonics: Vec<toml::Spanned<HarmonicFile>>,
}

/// One `[[harmonic]]` table of a `kind = "fourier"` file: the coefficients of harmonic k
/// (the k-th table) for (O7z, ψx, ψy).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct HarmonicFile {
    #[serde(deserialize_with = "sin_coefficients")]
    sin: [f64; 3],
    #[serde(deserialize_with = "cos_coefficients")]
    cos: [f64; 3],
}

/// The `centre` of a Fourier file: exactly three numbers
/// ([`crate::limits::exact_numbers`]).
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(transparent)]
struct Centre([f64; 3]);

impl<'de> Deserialize<'de> for Centre {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        crate::limits::exact_numbers(d, "centre").map(Centre)
    }
}

/// The `sin` of a `[[harmonic]]` table: exactly three numbers.
fn sin_coefficients<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    crate::limits::exact_numbers(d, "harmonic.sin")
}

/// The `cos` of a `[[harmonic]]` table: exactly three numbers.
fn cos_coefficients<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    crate::limits::exact_numbers(d, "harmonic.cos")
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WaypointFile {
    t: f64,
    z: f64,
    psi_x: f64,
    psi_y: f64,
}

/// Waypoint tables per piece of a long file.
const PIECE_TABLES: usize = 4096;

/// `text` cut into pieces (byte offset, text) before every `per`-th line that is exactly a
/// `[[waypoint]]` header (after trailing blanks and comments are ignored); the first piece
/// holds the top-level keys.
fn pieces(text: &str, per: usize) -> Vec<(usize, &str)> {
    let mut cuts = vec![0];
    let mut count = 0usize;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.starts_with("[[waypoint]]") {
            if count > 0 && count % per == 0 {
                cuts.push(offset);
            }
            count += 1;
        }
        offset += line.len();
    }
    cuts.push(text.len());
    cuts.windows(2).map(|w| (w[0], &text[w[0]..w[1]])).collect()
}

impl Trajectory {
    /// Parses and validates a trajectory from TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Trajectory, TrajectoryError> {
        // Line starts once, then a binary search per offset (linear in the file's size).
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(k, _)| k + 1))
            .collect();
        let line_of = |offset: usize| line_starts.partition_point(|&s| s <= offset);
        // A long file is parsed in pieces cut before `[[waypoint]]` lines (the TOML parser
        // holds a whole document's tokens and tree at once: pieces bound its memory and keep
        // 10⁶ waypoints within seconds). Each piece after the first holds only waypoint
        // tables, so the pieces parse exactly as the whole.
        let mut description = None;
        let mut mode_text = None;
        let mut kind = None;
        let mut fourier_file = None;
        let mut lines: Vec<Option<usize>> = Vec::new();
        let mut raw: Vec<WaypointFile> = Vec::new();
        for (k, (start, piece)) in pieces(text, PIECE_TABLES).into_iter().enumerate() {
            let file: TrajectoryFile =
                toml::from_str(piece).map_err(|e| TrajectoryError::Parse {
                    source_name: source.to_string(),
                    line: e.span().map(|s| line_of(start + s.start)),
                    message: e.message().trim().replace('\n', " "),
                })?;
            if k == 0 {
                description = file.description.clone();
                mode_text = file.mode.clone();
                kind = file.kind.clone();
                fourier_file = Some(file.clone());
            }
            for w in &file.waypoints {
                lines.push(Some(line_of(start + w.span().start)));
                raw.push(*w.get_ref());
            }
        }
        let mode = match &mode_text {
            None => None,
            Some(m) => Some(
                m.parse::<WorkingMode>()
                    .map_err(|e| TrajectoryError::BadMode {
                        source_name: source.to_string(),
                        message: e.to_string(),
                    })?,
            ),
        };
        let file = fourier_file.expect("a text has at least one piece");
        let fourier_keys = [
            ("start", file.start.is_some()),
            ("duration", file.duration.is_some()),
            ("centre", file.centre.is_some()),
            ("[[harmonic]]", !file.harmonics.is_empty()),
        ];
        let parse_error = |message: String| TrajectoryError::Parse {
            source_name: source.to_string(),
            line: None,
            message,
        };
        match kind.as_deref() {
            None | Some("waypoints") => {
                if let Some((key, _)) = fourier_keys.iter().find(|(_, present)| *present) {
                    return Err(parse_error(format!(
                        "{key} belongs to kind = \"fourier\"; a waypoint trajectory has none"
                    )));
                }
            }
            Some("fourier") => {
                if !raw.is_empty() {
                    return Err(TrajectoryError::InvalidFourier {
                        source_name: source.to_string(),
                        line: lines[0],
                        why: "a Fourier trajectory has no [[waypoint]] tables".into(),
                    });
                }
                let missing = |key: &str| TrajectoryError::InvalidFourier {
                    source_name: source.to_string(),
                    line: None,
                    why: format!("missing key {key}"),
                };
                let duration = file.duration.as_ref().ok_or_else(|| missing("duration"))?;
                let centre = file.centre.as_ref().ok_or_else(|| missing("centre"))?;
                let mut flines = vec![
                    Some(line_of(duration.span().start)),
                    Some(line_of(centre.span().start)),
                ];
                flines.extend(file.harmonics.iter().map(|h| Some(line_of(h.span().start))));
                let c = centre.get_ref().0;
                let series = FourierSeries {
                    start: file.start.unwrap_or(0.0),
                    duration: *duration.get_ref(),
                    centre: nalgebra::Vector3::new(c[0], c[1], c[2]),
                    sin: file
                        .harmonics
                        .iter()
                        .map(|h| h.get_ref().sin.into())
                        .collect(),
                    cos: file
                        .harmonics
                        .iter()
                        .map(|h| h.get_ref().cos.into())
                        .collect(),
                };
                return Trajectory::build_fourier(series, &flines, mode, description, source);
            }
            Some(other) => {
                return Err(parse_error(format!(
                    "kind = \"{other}\" is not a trajectory kind (\"waypoints\" or \"fourier\")"
                )))
            }
        }
        let waypoints = raw
            .iter()
            .map(|w| Waypoint::new(w.t, w.z, w.psi_x, w.psi_y))
            .collect();
        Trajectory::build(waypoints, &lines, mode, description, source)
    }

    /// Reads, parses and validates a trajectory file.
    pub fn from_file(path: &Path) -> Result<Trajectory, TrajectoryError> {
        let name = path.display().to_string();
        let text = crate::input_file::read_text(
            path,
            crate::input_file::TRAJECTORY_LIMIT,
            "trajectory file",
        )
        .map_err(|e| TrajectoryError::Io {
            source_name: name.clone(),
            message: e.reason(),
        })?;
        Trajectory::from_toml_str(&text, &name)
    }

    /// The trajectory as TOML text in the file format (SI), readable by
    /// [`Trajectory::from_toml_str`].
    pub fn to_toml(&self) -> String {
        if let Some(f) = &self.fourier {
            let file = TrajectoryFile {
                kind: Some("fourier".into()),
                description: self.description.clone(),
                mode: self.mode.map(|m| m.to_string()),
                waypoints: Vec::new(),
                start: Some(f.start),
                duration: Some(toml::Spanned::new(0..0, f.duration)),
                centre: Some(toml::Spanned::new(0..0, Centre(f.centre.into()))),
                harmonics: f
                    .sin
                    .iter()
                    .zip(&f.cos)
                    .map(|(a, b)| {
                        toml::Spanned::new(
                            0..0,
                            HarmonicFile {
                                sin: (*a).into(),
                                cos: (*b).into(),
                            },
                        )
                    })
                    .collect(),
            };
            return toml::to_string(&file).expect("a trajectory always serializes");
        }
        let file = TrajectoryFile {
            kind: None,
            description: self.description.clone(),
            mode: self.mode.map(|m| m.to_string()),
            waypoints: self
                .waypoints
                .iter()
                .map(|w| {
                    toml::Spanned::new(
                        0..0,
                        WaypointFile {
                            t: w.t,
                            z: w.x[0],
                            psi_x: w.x[1],
                            psi_y: w.x[2],
                        },
                    )
                })
                .collect(),
            start: None,
            duration: None,
            centre: None,
            harmonics: Vec::new(),
        };
        toml::to_string(&file).expect("a trajectory always serializes")
    }
}
