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

impl Trajectory {
    /// Parses and validates a trajectory from TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Trajectory, TrajectoryError> {
        // Line starts once, then a binary search per offset (linear in the file's size).
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(k, _)| k + 1))
            .collect();
        let line_of = |offset: usize| line_starts.partition_point(|&s| s <= offset);
        let file: TrajectoryFile = toml::from_str(text).map_err(|e| TrajectoryError::Parse {
            source_name: source.to_string(),
            line: e.span().map(|s| line_of(s.start)),
            message: e.message().trim().replace('\n', " "),
        })?;
        let mode = match &file.mode {
            None => None,
            Some(m) => Some(
                m.parse::<WorkingMode>()
                    .map_err(|e| TrajectoryError::BadMode {
                        source_name: source.to_string(),
                        message: e.to_string(),
                    })?,
            ),
        };
        let lines: Vec<Option<usize>> = file
            .waypoints
            .iter()
            .map(|w| Some(line_of(w.span().start)))
            .collect();
        let waypoints = file
            .waypoints
            .iter()
            .map(|w| {
                let w = w.get_ref();
                Waypoint::new(w.t, w.z, w.psi_x, w.psi_y)
            })
            .collect();
        Trajectory::build(waypoints, &lines, mode, file.description, source)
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
