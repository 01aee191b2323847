//! The crate's modules form layers, and a module imports only from layers below its own
//! (README, "Architecture"). This test reads every `crate::` path of `src/` (in `use` lines
//! and inline) and fails on an import from the same or a higher layer; its own unit tests
//! show that it does fail when such an import is added.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, lowest first. Modules in one entry are siblings: neither imports the other.
const LAYERS: &[&[&str]] = &[
    &["error", "input_file", "limits"],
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
