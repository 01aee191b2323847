//! The MuJoCo cross-check in the report: which summary file, whether it is this model's, and
//! its results as a table.
//!
//! `scripts/mujoco_check.py` writes a JSON summary that records the model it checked: the
//! file name and the fingerprint of the model's canonical TOML (what `rrs3 model` prints,
//! see [`model_fingerprint`]). The report shows a summary only when its fingerprint is that
//! of the model being reported, and says plainly when there is none or it is another
//! model's. The summary is looked for at `$RRS3_MUJOCO_CHECK` when that is set, else at
//! `out/mujoco_check.json` of the source tree rrs3 was built from (where the check writes
//! it), never relative to the current directory ([`default_summary_path`]).

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::html::{HtmlDocument, Table};
use crate::Model;

/// The environment variable that names the MuJoCo summary file.
pub const SUMMARY_ENV: &str = "RRS3_MUJOCO_CHECK";

/// Where the report looks for the MuJoCo summary: `$RRS3_MUJOCO_CHECK`, else
/// `<source tree>/out/mujoco_check.json`.
pub fn default_summary_path() -> PathBuf {
    match std::env::var_os(SUMMARY_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("out/mujoco_check.json"),
    }
}

/// The fingerprint of a model: "fnv1a64:" and the 16 hex digits of the 64-bit FNV-1a hash
/// of its canonical TOML ([`Model::to_toml`], the text `rrs3 model` prints). Two models
/// with the same fingerprint have the same parameters.
pub fn model_fingerprint(model: &Model) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in model.to_toml().bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// What was found at the summary path.
#[derive(Debug, Clone, PartialEq)]
pub enum MujocoSummary {
    /// No file there.
    Absent(PathBuf),
    /// A file that is not a summary (the reason).
    Unreadable(PathBuf, String),
    /// A summary that records no model (written by an older check script).
    NoModel(PathBuf),
    /// A summary of another model: its file name and fingerprint.
    OtherModel(PathBuf, String, String),
    /// This model's summary.
    Matching(PathBuf, Value),
}

impl MujocoSummary {
    /// Reads the summary at `path` and compares its model with `model`.
    pub fn load(path: &Path, model: &Model) -> MujocoSummary {
        let p = path.to_path_buf();
        // Read through the guarded reader: a device, a FIFO or a huge file is refused at
        // once instead of being read without end.
        let text = match crate::input_file::read_text(
            path,
            crate::input_file::MUJOCO_LIMIT,
            "MuJoCo summary",
        ) {
            Ok(t) => t,
            Err(crate::input_file::InputError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                return Self::Absent(p)
            }
            Err(e) => return Self::Unreadable(p, e.reason()),
        };
        let v: Value = match serde_json::from_str(&text) {
            Ok(v) => v,
            Err(e) => return Self::Unreadable(p, e.to_string()),
        };
        let Some(fp) = v["model"]["fingerprint"].as_str() else {
            return Self::NoModel(p);
        };
        if fp != model_fingerprint(model) {
            let file = v["model"]["file"].as_str().unwrap_or("?").to_string();
            return Self::OtherModel(p, file, fp.to_string());
        }
        Self::Matching(p, v)
    }

    /// One line for the terminal.
    pub fn headline(&self) -> String {
        let run = "run bash scripts/mujoco_check.sh [--model FILE], then rrs3 paper again";
        match self {
            Self::Absent(_) => {
                format!("MuJoCo cross-check: not in the report (no summary yet; {run})")
            }
            Self::Unreadable(p, why) => format!(
                "MuJoCo cross-check: not in the report ({}: {why})",
                p.display()
            ),
            Self::NoModel(p) => format!(
                "MuJoCo cross-check: not in the report ({} records no model; {run})",
                p.display()
            ),
            Self::OtherModel(p, file, _) => format!(
                "MuJoCo cross-check: not in the report ({} is of another model, {file}; {run})",
                p.display()
            ),
            Self::Matching(p, v) => format!(
                "MuJoCo cross-check: {} ({})",
                if v["passed"].as_bool() == Some(true) {
                    "passed"
                } else {
                    "FAILED"
                },
                p.display()
            ),
        }
    }
}

/// A value with its unit at sensible precision: three significant digits, in exponent form
/// below 1e-3 or from 1e5 on; "0" for zero.
pub fn value_text(v: f64, unit: &str) -> String {
    let num = if v == 0.0 {
        "0".to_string()
    } else if v.abs() < 1e-3 || v.abs() >= 1e5 {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let sup: String = e
            .trim_start_matches('+')
            .chars()
            .map(|c| match c {
                '-' => '⁻',
                d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
            })
            .collect();
        format!("{m} × 10{sup}")
    } else {
        let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.digits$}")
    };
    if unit.is_empty() {
        num
    } else {
        format!("{num} {unit}")
    }
}

/// The MuJoCo subsection of the report.
pub fn mujoco_section(doc: &mut HtmlDocument, model: &Model, summary: &MujocoSummary) {
    let how = "bash scripts/mujoco_check.sh writes it (add --model FILE for a model file; the summary then records that model), at out/mujoco_check.json of the source tree or at $RRS3_MUJOCO_CHECK, where rrs3 paper looks for it.";
    doc.subsection("MuJoCo");
    match summary {
        MujocoSummary::Absent(p) => {
            doc.paragraph(&format!(
                "Not shown: there is no MuJoCo cross-check summary at {}. {how}",
                p.display()
            ));
        }
        MujocoSummary::Unreadable(p, why) => {
            doc.paragraph(&format!(
                "Not shown: the MuJoCo summary {} cannot be read ({why}). {how}",
                p.display()
            ));
        }
        MujocoSummary::NoModel(p) => {
            doc.paragraph(&format!(
                "Not shown: the MuJoCo summary {} does not record which model it checked, so it may be another model's. {how}",
                p.display()
            ));
        }
        MujocoSummary::OtherModel(p, file, fp) => {
            doc.paragraph(&format!(
                "Not shown: the MuJoCo summary {} is of another model ({file}, fingerprint {fp}; this model's is {}). {how}",
                p.display(),
                model_fingerprint(model)
            ));
        }
        MujocoSummary::Matching(p, v) => {
            doc.paragraph(&format!(
                "The exported MJCF model (rrs3 export-mjcf) was loaded in MuJoCo {}; torques from MuJoCo's own recursive Newton–Euler and constraint Jacobian, and a MuJoCo simulation driven by our torques, were compared with ours by scripts/mujoco_check.sh. Summary {} (model {}, fingerprint {}, seed {}), {}.",
                v["mujoco_version"].as_str().unwrap_or("?"),
                p.display(),
                v["model"]["file"].as_str().unwrap_or("?"),
                v["model"]["fingerprint"].as_str().unwrap_or("?"),
                v["seed"],
                if v["passed"].as_bool() == Some(true) { "every check passed" } else { "A CHECK FAILED" }
            ));
            doc.table(&summary_table(v));
        }
    }
}

/// The summary's rows (quantity, value, limit, pass/fail).
fn summary_table(v: &Value) -> Table {
    let mut t = Table::new(&["check", "quantity", "value", "limit", "result"])
        .caption("MuJoCo cross-check");
    for row in v["table"].as_array().map(Vec::as_slice).unwrap_or(&[]) {
        let unit = row["unit"].as_str().unwrap_or("");
        let value = row["value"]
            .as_f64()
            .map_or("—".to_string(), |x| value_text(x, unit));
        let result = match row["passed"].as_bool() {
            Some(true) => "pass",
            Some(false) => "FAIL",
            None => "—",
        };
        t.push_row(&[
            row["check"].as_str().unwrap_or(""),
            row["quantity"].as_str().unwrap_or(""),
            &value,
            row["limit"].as_str().unwrap_or("—"),
            result,
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprint_is_fnv1a_of_the_canonical_toml() {
        // FNV-1a 64 of the empty string and of "a" (published test vectors).
        let fnv = |s: &str| {
            let mut h: u64 = 0xcbf2_9ce4_8422_2325;
            for b in s.bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
            h
        };
        assert_eq!(fnv(""), 0xcbf29ce484222325);
        assert_eq!(fnv("a"), 0xaf63dc4c8601ec8c);
        let m = Model::default();
        assert_eq!(
            model_fingerprint(&m),
            format!("fnv1a64:{:016x}", fnv(&m.to_toml()))
        );
        let heavier = m.with_scaled_inertia(2.0).unwrap();
        assert_ne!(model_fingerprint(&m), model_fingerprint(&heavier));
    }

    #[test]
    fn summaries_are_shown_only_for_their_model() {
        let dir = tempfile::tempdir().unwrap();
        let m = Model::default();
        let path = dir.path().join("s.json");
        assert!(matches!(
            MujocoSummary::load(&path, &m),
            MujocoSummary::Absent(_)
        ));
        std::fs::write(&path, "{\"passed\": true}").unwrap();
        assert!(matches!(
            MujocoSummary::load(&path, &m),
            MujocoSummary::NoModel(_)
        ));
        std::fs::write(&path, "not json").unwrap();
        assert!(matches!(
            MujocoSummary::load(&path, &m),
            MujocoSummary::Unreadable(..)
        ));
        let other = m.with_scaled_inertia(2.0).unwrap();
        let json = |fp: String| {
            format!("{{\"passed\": true, \"model\": {{\"file\": \"m.toml\", \"fingerprint\": \"{fp}\"}}, \"table\": [{{\"check\": \"(a)\", \"quantity\": \"gap\", \"value\": 4.4e-16, \"unit\": \"m\", \"limit\": \"≤ 1e-9 m\", \"passed\": true}}]}}")
        };
        std::fs::write(&path, json(model_fingerprint(&other))).unwrap();
        let s = MujocoSummary::load(&path, &m);
        assert!(matches!(&s, MujocoSummary::OtherModel(_, f, _) if f == "m.toml"));
        assert!(s.headline().contains("another model"));
        std::fs::write(&path, json(model_fingerprint(&m))).unwrap();
        let s = MujocoSummary::load(&path, &m);
        assert!(s.headline().starts_with("MuJoCo cross-check: passed"));
        let mut doc = HtmlDocument::new("t");
        mujoco_section(&mut doc, &m, &s);
        let html = doc.to_html();
        assert!(
            html.contains("4.40 × 10⁻¹⁶ m") && html.contains(">pass<"),
            "{html}"
        );
    }

    #[test]
    fn values_read_well() {
        assert_eq!(value_text(0.0, "m"), "0 m");
        assert_eq!(value_text(4.44e-16, "m"), "4.44 × 10⁻¹⁶ m");
        assert_eq!(value_text(2.5e7, ""), "2.50 × 10⁷");
        assert_eq!(value_text(175.37, "kg"), "175 kg");
        assert_eq!(value_text(3.96, ""), "3.96");
        assert_eq!(value_text(0.0123, "s"), "0.0123 s");
        assert_eq!(value_text(9.1, "1/s"), "9.10 1/s");
    }
}
