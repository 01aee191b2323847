//! Running the `rrs3` binary from the integration tests.

use std::path::Path;

use assert_cmd::Command;

/// The `rrs3` binary of this build.
pub fn rrs3() -> Command {
    Command::cargo_bin("rrs3").unwrap()
}

/// Runs `args`, expects failure, and returns stderr, checked to be one line without a panic.
pub fn fails(args: &[&str]) -> String {
    let out = rrs3().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    err
}

/// The names in `dir`, sorted.
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A sparse file of 3 GB at `path` (its size without its disk blocks): an input larger than
/// every limit of `rrs3::input_file`, which must be refused by its size, not read.
pub fn sparse_3gb(path: &Path) {
    std::fs::File::create(path)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
}

/// The moving state of the worked example in the command line's units (m, deg):
/// x = (0.9 m, −10°, 15°), ẋ = (0.1 m/s, 20°/s, −10°/s), ẍ = (0.5 m/s², −50°/s², 80°/s²), for
/// `rrs3 dynamics` and `rrs3 velocity`.
pub const WORKED_EXAMPLE_MOTION: [&str; 10] = [
    "--z",
    "0.9",
    "--psi-x",
    "-10",
    "--psi-y",
    "15",
    "--rates",
    "0.1,20,-10",
    "--accels",
    "0.5,-50,80",
];
