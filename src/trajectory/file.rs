//! The trajectory file (TOML; format in the [module docs](super)): parsing with line
//! numbers in errors, and writing.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Trajectory, TrajectoryError, Waypoint};
use crate::kinematics::inverse::WorkingMode;

/// The file form of a trajectory.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<String>,
    #[serde(default, rename = "waypoint")]
    waypoints: Vec<toml::Spanned<WaypointFile>>,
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
                description = file.description;
                mode_text = file.mode;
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
        let file = TrajectoryFile {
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
        };
        toml::to_string(&file).expect("a trajectory always serializes")
    }
}
