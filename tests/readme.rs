//! The README's examples are what the commands print: every ```text block of README.md that
//! starts with `$ rrs3 ...` is run (in a scratch directory) and its output compared with the
//! block, line by line, with the machine-dependent figures masked (a run time "in 3.22 s"
//! becomes "in # s").

mod common;
use common::cli::rrs3;

/// One shown command: its command line, the lines it prints, and the text of the last
/// ```toml block above it (the model file a `--model FILE` names).
struct Example {
    cmd: String,
    expected: Vec<String>,
    toml_above: Option<String>,
}

/// Every shown command; a ```text block may show several, each from its `$ rrs3` line.
fn examples(readme: &str) -> Vec<Example> {
    let mut out = Vec::new();
    let mut toml = None;
    let mut lines = readme.lines();
    while let Some(line) = lines.next() {
        let fence = line.trim();
        if fence == "```toml" {
            let block: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
            toml = Some(block.join("\n") + "\n");
            continue;
        }
        if fence != "```text" {
            continue;
        }
        let block: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
        for l in block {
            if let Some(cmd) = l.strip_prefix("$ rrs3 ") {
                out.push(Example {
                    cmd: cmd.to_string(),
                    expected: Vec::new(),
                    toml_above: toml.clone(),
                });
            } else if let Some(e) = out.last_mut().filter(|_| !l.starts_with('$')) {
                e.expected.push(l.to_string());
            }
        }
    }
    out
}

/// Masks the figures that depend on the machine: the run time of `rrs3 paper`, and
/// round-off figures (numbers in exponent form below 1e-11, which vary with the CPU, the
/// threads' order and the compiler's instruction choice) become "ε".
fn mask(line: &str) -> String {
    mask_round_off(&mask_run_time(line))
}

fn mask_round_off(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::new();
    let mut k = 0;
    while k < chars.len() {
        let starts_number = chars[k].is_ascii_digit()
            && (k == 0 || !(chars[k - 1].is_alphanumeric() || chars[k - 1] == '.'));
        if starts_number {
            let mut j = k;
            while j < chars.len()
                && (chars[j].is_ascii_digit()
                    || chars[j] == '.'
                    || chars[j] == 'e'
                    || (chars[j] == '-' && j > k && chars[j - 1] == 'e'))
            {
                j += 1;
            }
            let token: String = chars[k..j].iter().collect();
            let tiny = token
                .split_once("e-")
                .and_then(|(_, e)| e.parse::<i32>().ok())
                .is_some_and(|e| e >= 12);
            if tiny {
                out.push('ε');
            } else {
                out.push_str(&token);
            }
            k = j;
        } else {
            out.push(chars[k]);
            k += 1;
        }
    }
    out
}

fn mask_run_time(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(k) = rest.find(" in ") {
        out.push_str(&rest[..k + 4]);
        rest = &rest[k + 4..];
        let digits = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        if digits > 0 && rest[digits..].starts_with(" s") {
            out.push('#');
            rest = &rest[digits..];
        }
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

#[test]
fn masking_keeps_everything_but_run_times() {
    assert_eq!(
        mask("wrote 30 files to out/paper in 3.22 s; open x"),
        "wrote 30 files to out/paper in # s; open x"
    );
    assert_eq!(mask("mode in ooo"), "mode in ooo");
    assert_eq!(mask("in 12 steps"), "in 12 steps");
    assert_eq!(
        mask("difference 6.65e-16; residual 3.4e-13 W, 1.6e-10 m, x1e-20"),
        "difference ε; residual ε W, 1.6e-10 m, x1e-20"
    );
}

#[test]
fn every_readme_example_prints_what_the_readme_shows() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let examples = examples(&readme);
    assert!(
        examples.len() >= 6,
        "only {} examples found",
        examples.len()
    );
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for Example {
        cmd,
        expected,
        toml_above,
    } in &examples
    {
        let args: Vec<&str> = cmd.split_whitespace().collect();
        // A model file the README shows above the command.
        if let Some(k) = args.iter().position(|a| *a == "--model") {
            let file = dir.path().join(args[k + 1]);
            if !file.exists() {
                let text = toml_above.as_deref().expect("a --model file shown above");
                std::fs::write(&file, text).unwrap();
            }
        }
        let out = rrs3()
            .current_dir(dir.path())
            // As on a fresh clone: no MuJoCo summary yet.
            .env("RRS3_MUJOCO_CHECK", dir.path().join("none.json"))
            .args(&args)
            .output()
            .unwrap();
        if !out.status.success() {
            failures.push(format!(
                "$ rrs3 {cmd}: failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
            continue;
        }
        let got: Vec<String> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(mask)
            .collect();
        let want: Vec<String> = expected.iter().map(|l| mask(l)).collect();
        if got != want {
            failures.push(format!(
                "$ rrs3 {cmd}\n--- README\n{}\n--- printed\n{}",
                want.join("\n"),
                got.join("\n")
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
