//! The crate's modules form layers, and a module imports only from layers below its own
//! (README, "Architecture"). This test reads every `crate::` path of `src/` (in `use` lines
//! and inline) and fails on an import from the same or a higher layer; its own unit tests
//! show that it does fail when such an import is added. A second rule keeps `report` a renderer:
//! outside its tests it uses the analysis layer, the model and state types, the output files
//! and listed data types, never a function of an algorithm layer.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, lowest first. Modules in one entry are siblings: neither imports the other.
const LAYERS: &[&[&str]] = &[
    &["error", "input_file", "limits", "csv_table"],
    &["atomic_file"],
    &["actuator", "platform_body"],
    &["model"],
    &["pose"],
    &["state", "orientation"],
    &["kinematics"],
    &["dynamics", "multibody"],
    &["workspace", "mjcf"],
    &["trajectory"],
    &["simulate"],
    &["design", "identification"],
    &["analysis"],
    &["report"],
    &["bin"],
];

/// Names the crate root re-exports, with the module they come from.
const ROOT_REEXPORTS: &[(&str, &str)] = &[
    ("KinematicsError", "error"),
    ("DynamicsError", "dynamics"),
    ("ModelError", "error"),
    ("Model", "model"),
    ("Pose", "pose"),
];

/// The layer of a top-level module, if it is in the table.
fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level module of a file path relative to `src/` (`kinematics/inverse.rs` →
/// `kinematics`, `bin/rrs3/main.rs` → `bin`, `lib.rs` → none).
fn module_of(rel: &str) -> Option<String> {
    let first = rel.split('/').next()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (name != "lib").then(|| name.to_string())
}

/// The top-level modules a piece of source refers to through `crate::` paths, comments
/// excluded. `crate::{a::x, B}` yields `a` and the module re-exporting `B`.
fn referenced_modules(source: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in source.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(k) = rest.find("crate::") {
            rest = &rest[k + "crate::".len()..];
            let names: Vec<&str> = if let Some(inner) = rest.strip_prefix('{') {
                let end = inner.find('}').unwrap_or(inner.len());
                inner[..end].split(',').collect()
            } else {
                vec![rest]
            };
            for name in names {
                let ident: String = name
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if ident.is_empty() || ident == "self" {
                    continue;
                }
                let module = ROOT_REEXPORTS
                    .iter()
                    .find(|(n, _)| *n == ident)
                    .map_or(ident.as_str(), |(_, m)| m);
                out.insert(module.to_string());
            }
        }
    }
    out
}

/// Every import that breaks the layering, as "file: module → target (why)".
fn violations(files: &[(String, String)]) -> Vec<String> {
    let mut out = Vec::new();
    for (rel, source) in files {
        // `crate::` in the binary names the binary's own modules; it uses the library
        // (every layer) as `rrs3::`.
        let Some(module) = module_of(rel).filter(|m| m != "bin") else {
            continue;
        };
        let Some(own) = layer_of(&module) else {
            out.push(format!(
                "{rel}: module '{module}' is in no layer of the table"
            ));
            continue;
        };
        for target in referenced_modules(source) {
            if target == module {
                continue;
            }
            match layer_of(&target) {
                None => out.push(format!("{rel}: '{target}' is in no layer of the table")),
                Some(l) if l > own => {
                    out.push(format!("{rel}: {module} imports {target}, a higher layer"))
                }
                Some(l) if l == own => out.push(format!(
                    "{rel}: {module} imports its sibling {target} (same layer)"
                )),
                Some(_) => {}
            }
        }
    }
    out
}

/// Modules `report` may use as a whole: the analysis layer, whose results it renders, the
/// model and state types, the output files and the guarded reading of the input files it
/// shows (the MuJoCo summary).
const REPORT_MODULES: &[&str] = &[
    "analysis",
    "atomic_file",
    "input_file",
    "actuator",
    "error",
    "model",
    "platform_body",
    "pose",
    "report",
    "state",
];

/// Items of the algorithm layers that `report` may use: data types the analysis hands it
/// (results, options, inputs) and their file formats. No function that computes.
const REPORT_DATA: &[&str] = &[
    "design::Design",
    "design::Metric",
    "design::Motion",
    "design::Sense",
    "design::evaluate::Evaluation",
    "design::optimise::HistoryPoint",
    "identification::base::BaseParameters",
    "identification::estimate::Identification",
    "kinematics::forward::FkSolutions",
    "simulate::run::NoiseStd",
    "simulate::run::SimRun",
    "simulate::tracking::ControlStudy",
    "simulate::tracking::OpenLoopStudy",
    "trajectory::Trajectory",
    "trajectory::samples::Sample",
    "trajectory::samples::actuator_summary",
    "trajectory::samples::write_csv",
    "trajectory::sizing::DriveSizing",
    "trajectory::sizing::sizing_csv",
    "workspace::Loci",
    "workspace::Outlines",
    "workspace::TiltCapacity",
    "workspace::VolumeStudy",
    "workspace::WorkspaceMap",
];

/// Every full `crate::` path of a piece of source outside its `#[cfg(test)]` part (tests may
/// compute what they check), comments excluded, grouped imports expanded:
/// `crate::a::{b::C, d}` yields `a::b::C` and `a::d`.
fn crate_paths(source: &str) -> Vec<String> {
    let code: String = source
        .split("#[cfg(test)]")
        .next()
        .unwrap_or("")
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let bytes = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("crate::") {
        let mut i = from + k + "crate::".len();
        use_tree(bytes, &mut i, String::new(), &mut out);
        from = i.max(from + k + 1);
    }
    out
}

/// Reads one use tree at `bytes[*i..]` below `prefix`, appending its full paths to `out`.
fn use_tree(bytes: &[u8], i: &mut usize, mut path: String, out: &mut Vec<String>) {
    let skip_ws = |i: &mut usize| {
        while *i < bytes.len() && bytes[*i].is_ascii_whitespace() {
            *i += 1;
        }
    };
    loop {
        skip_ws(i);
        if bytes.get(*i) == Some(&b'{') {
            *i += 1;
            loop {
                skip_ws(i);
                match bytes.get(*i) {
                    None => return,
                    Some(b'}') => {
                        *i += 1;
                        return;
                    }
                    Some(b',') => *i += 1,
                    Some(_) => {
                        let before = *i;
                        use_tree(bytes, i, path.clone(), out);
                        if *i == before {
                            *i += 1;
                        }
                    }
                }
            }
        }
        let start = *i;
        while *i < bytes.len() && (bytes[*i].is_ascii_alphanumeric() || bytes[*i] == b'_') {
            *i += 1;
        }
        let ident = std::str::from_utf8(&bytes[start..*i]).unwrap();
        if ident.is_empty() {
            if !path.is_empty() {
                out.push(path);
            }
            return;
        }
        if ident != "self" {
            if !path.is_empty() {
                path.push_str("::");
            }
            path.push_str(ident);
        }
        if bytes[*i..].starts_with(b"::") {
            *i += 2;
        } else {
            out.push(path);
            return;
        }
    }
}

/// Whether `path` is `item` or lies below it (`a::B::C` lies below `a::B`).
fn is_below(path: &str, item: &str) -> bool {
    path == item || path.starts_with(&format!("{item}::"))
}

/// Every use in `report` of something that computes, as "file: report uses path".
fn report_violations(files: &[(String, String)]) -> Vec<String> {
    let mut out = Vec::new();
    for (rel, source) in files.iter().filter(|(rel, _)| rel.starts_with("report/")) {
        for path in crate_paths(source) {
            let top = path.split("::").next().unwrap_or("");
            let top = ROOT_REEXPORTS
                .iter()
                .find(|(n, _)| *n == top)
                .map_or(top, |(_, m)| m);
            let allowed = REPORT_MODULES.contains(&top)
                || REPORT_DATA.iter().any(|item| is_below(&path, item));
            if !allowed {
                out.push(format!(
                    "{rel}: report uses {path}: compute it in analysis and render the result"
                ));
            }
        }
    }
    out
}

fn collect(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&p).unwrap()));
        }
    }
}

fn sources() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = Vec::new();
    collect(&root, &root, &mut out);
    out
}

#[test]
fn no_module_imports_from_its_own_or_a_higher_layer() {
    let files = sources();
    assert!(files.len() > 40, "read only {} files", files.len());
    let bad = violations(&files);
    assert!(bad.is_empty(), "layering broken:\n{}", bad.join("\n"));
}

#[test]
fn every_top_level_module_is_in_the_table() {
    for (rel, _) in sources() {
        if let Some(m) = module_of(&rel) {
            assert!(layer_of(&m).is_some(), "{rel}: add '{m}' to LAYERS");
        }
    }
}

#[test]
fn checker_fails_on_an_upward_import() {
    let mut files = sources();
    assert!(violations(&files).is_empty());
    files.push((
        "kinematics/extra.rs".to_string(),
        "use crate::report::plot::Figure;\n".to_string(),
    ));
    let bad = violations(&files);
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert!(bad[0].contains("kinematics imports report"), "{bad:?}");
}

#[test]
fn checker_reads_grouped_inline_and_reexported_paths() {
    let src = "use crate::{dynamics::TaskState, Model};\n\
               fn f() { crate::multibody::manipulator::Manipulator::new(); }\n\
               // crate::report is only mentioned in a comment\n\
               use crate::KinematicsError;\n";
    let got: Vec<String> = referenced_modules(src).into_iter().collect();
    assert_eq!(got, ["dynamics", "error", "model", "multibody"]);
    // Siblings: the multibody module may not import dynamics, nor the reverse.
    let files = vec![(
        "multibody/x.rs".to_string(),
        "use crate::dynamics::TaskState;\n".to_string(),
    )];
    assert_eq!(violations(&files).len(), 1);
    // Downward is fine.
    let files = vec![(
        "report/x.rs".to_string(),
        "use crate::analysis::Method;\nuse crate::state::TaskState;\n".to_string(),
    )];
    assert!(violations(&files).is_empty());
}

#[test]
fn report_renders_only_what_analysis_computed() {
    let bad = report_violations(&sources());
    assert!(bad.is_empty(), "report computes:\n{}", bad.join("\n"));
}

#[test]
fn report_checker_fails_on_a_computation_in_report() {
    let files = vec![(
        "report/x.rs".to_string(),
        "use crate::trajectory::samples::{sample_trajectory, Sample};\n\
         use crate::{Model, Pose};\n\
         use crate::analysis::paper::WorkedExample;\n\
         fn f() { crate::kinematics::inverse::inverse_kinematics(m, p); }\n\
         // crate::simulate::tracking::control is only mentioned\n\
         #[cfg(test)]\n\
         mod tests { use crate::kinematics::forward::forward_kinematics; }\n"
            .to_string(),
    )];
    let bad = report_violations(&files);
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(
        bad[0].contains("trajectory::samples::sample_trajectory"),
        "{bad:?}"
    );
    assert!(
        bad[1].contains("kinematics::inverse::inverse_kinematics"),
        "{bad:?}"
    );
    // The same source outside report is not this rule's business.
    let elsewhere = vec![("analysis/x.rs".to_string(), files[0].1.clone())];
    assert!(report_violations(&elsewhere).is_empty());
}

#[test]
fn crate_paths_expand_nested_groups() {
    let src = "use crate::workspace::{\n    extract_loci, map::{Cell, self}, Loci,\n};\n\
               let x = crate::simulate::run::NoiseStd::NONE;\n";
    assert_eq!(
        crate_paths(src),
        [
            "workspace::extract_loci",
            "workspace::map::Cell",
            "workspace::map",
            "workspace::Loci",
            "simulate::run::NoiseStd::NONE"
        ]
    );
}
