//! Running the `rrs3` binary from the integration tests.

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
