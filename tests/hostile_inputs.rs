//! A seeded fuzz suite of the command line against hostile input: mutated model files,
//! hostile arguments, states files, trajectories, torque tables, output paths and sizes.
//! Every case runs the binary under `ulimit -v` (4 GiB of address space) with a time limit
//! and must end with exit 0 or 2; on exit 2 standard error is one line; no output (standard
//! output or file) holds a non-finite number; an output folder is either absent (when it was
//! absent before) or a complete rrs3 result with its manifest; a refused run leaves the
//! earlier output as it was, and no temporary file is left behind. The reproducers of the
//! original reports are kept as fixed cases. The whole suite is bounded in time (cases stop
//! being generated after [`BUDGET`]) and prints the number of cases run.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SEED: u64 = 0x6f73_7469_6c65;
/// Wall time of the generated part of the suite (the fixed cases run in any case).
const BUDGET: Duration = Duration::from_secs(100);
/// Time limit of one case.
const CASE_LIMIT: Duration = Duration::from_secs(40);
/// Address-space limit of one case (KiB).
const MEMORY_KIB: u64 = 4 << 20;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_rrs3")
}

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    elapsed: Duration,
}

/// Runs rrs3 with `args` in `cwd` under the memory limit, killed after [`CASE_LIMIT`].
fn run(cwd: &Path, args: &[String]) -> Outcome {
    let started = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_KIB}; exec \"$0\" \"$@\""))
        .arg(bin())
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn rrs3");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if started.elapsed() > CASE_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code,
        stdout: String::from_utf8_lossy(&t_out.join().unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap()).into_owned(),
        elapsed: started.elapsed(),
    }
}

/// The first non-finite number written as text ("NaN", "inf", JSON null) in `text`.
fn non_finite_token(text: &str, json: bool) -> Option<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '_'))
        .find(|tok| {
            let t = tok.to_ascii_lowercase();
            t == "nan" || t == "inf" || t == "infinity" || (json && t == "null")
        })
        .map(str::to_string)
}

/// A case: arguments, the output path it writes (file or folder), and whether that output
/// existed before.
struct Case {
    name: String,
    args: Vec<String>,
    out: Option<PathBuf>,
}

/// Every file of `dir` (not recursive), as (name, bytes).
fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .filter(|e| e.path().is_file())
                .map(|e| {
                    (
                        e.file_name().to_string_lossy().into_owned(),
                        std::fs::read(e.path()).unwrap_or_default(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Runs one case in `cwd` and checks every property (module docs); panics with the case.
/// Returns the exit code.
fn check(cwd: &Path, case: &Case) -> i32 {
    let before = case.out.as_ref().map(|p| {
        let p = cwd.join(p);
        (
            p.symlink_metadata().map(|m| m.file_type()).ok(),
            if p.is_dir() {
                files_of(&p)
            } else {
                if p.is_file() {
                    vec![(String::new(), std::fs::read(&p).unwrap_or_default())]
                } else {
                    Vec::new()
                }
            },
        )
    });
    let o = run(cwd, &case.args);
    let what = format!(
        "case {}: rrs3 {}\nexit {:?} after {:?}\nstderr: {}",
        case.name,
        case.args.join(" "),
        o.code,
        o.elapsed,
        o.stderr
    );
    assert!(o.code.is_some(), "killed (time or memory): {what}");
    let code = o.code.unwrap();
    assert!(code == 0 || code == 2, "{what}");
    if code == 2 && !case.args.is_empty() {
        let lines: Vec<&str> = o.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "not one line: {what}");
        assert!(
            lines[0].starts_with("rrs3: ") || lines[0].starts_with("usage: rrs3"),
            "{what}"
        );
        assert!(lines[0].chars().count() <= 600, "{what}");
        assert!(!lines[0].chars().any(|c| c.is_control()), "{what}");
    } else {
        assert!(!o.stderr.contains("internal error"), "{what}");
    }
    let json = case.args.iter().any(|a| a == "--json");
    if let Some(tok) = non_finite_token(&o.stdout, json) {
        panic!("stdout holds {tok}: {what}\nstdout: {}", o.stdout);
    }
    if let (Some(out), Some((kind_before, content_before))) = (&case.out, before) {
        let p = cwd.join(out);
        let meta = p.symlink_metadata().ok();
        if code == 2 {
            // Refused: the output is exactly as before.
            assert_eq!(
                meta.as_ref().map(|m| m.file_type()),
                kind_before,
                "output kind changed: {what}"
            );
            let now = if p.is_dir() {
                files_of(&p)
            } else if p.is_file() && !p.symlink_metadata().unwrap().file_type().is_symlink() {
                vec![(String::new(), std::fs::read(&p).unwrap_or_default())]
            } else {
                Vec::new()
            };
            if kind_before.is_some_and(|k| k.is_file() || k.is_dir()) {
                assert!(
                    now == content_before,
                    "output changed by a refused run: {what}"
                );
            }
        } else if p.is_dir() {
            let files = files_of(&p);
            let manifest = files
                .iter()
                .find(|(n, _)| n == "rrs3-manifest.txt")
                .unwrap_or_else(|| panic!("no manifest: {what}"));
            let listed: Vec<String> = String::from_utf8_lossy(&manifest.1)
                .lines()
                .skip(1)
                .map(str::to_string)
                .collect();
            for (n, bytes) in &files {
                assert!(
                    n == "rrs3-manifest.txt" || listed.contains(n),
                    "{n} unlisted: {what}"
                );
                if let Ok(text) = std::str::from_utf8(bytes) {
                    if n.ends_with(".csv") {
                        if let Some(tok) = non_finite_token(text, false) {
                            panic!("{n} holds {tok}: {what}");
                        }
                    }
                }
            }
            for n in &listed {
                assert!(files.iter().any(|(f, _)| f == n), "{n} missing: {what}");
            }
        } else if p.is_file() {
            let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
            if let Some(tok) = non_finite_token(&text, false) {
                panic!("{} holds {tok}: {what}", p.display());
            }
        }
    }
    // No temporary file or folder of this output left beside it.
    if let Some(out) = &case.out {
        let p = cwd.join(out);
        let parent = p.parent().unwrap().to_path_buf();
        let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
        if let Ok(entries) = std::fs::read_dir(&parent) {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                assert!(
                    !(n.starts_with(&format!(".{stem}.")) && n.contains(".tmp")),
                    "left {n}: {what}"
                );
            }
        }
    }
    code
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn wp(t: &str, z: &str, a: &str, b: &str) -> String {
    format!("[[waypoint]]\nt = {t}\nz = {z}\npsi_x = {a}\npsi_y = {b}\n")
}

const STATE_HEADER: &str = "z,psi_x,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot";

/// Writes the fixed input files of the reproducers into `dir`.
fn write_fixtures(dir: &Path) {
    let w = |name: &str, text: String| std::fs::write(dir.join(name), text).unwrap();
    w(
        "long1e6.toml",
        wp("0", "0.9", "0", "0") + &wp("1e6", "1.0", "0", "0"),
    );
    w(
        "long1e308.toml",
        wp("0", "0.9", "0", "0") + &wp("1e308", "1.0", "0", "0"),
    );
    w(
        "cross3ms.toml",
        wp("0", "0.9", "0", "0") + &wp("0.003", "0.9", "0", "0.8727"),
    );
    w(
        "cross1s.toml",
        wp("0", "0.9", "0", "0") + &wp("1", "0.9", "0", "0.8727"),
    );
    w(
        "tiny.toml",
        wp("0", "0.9", "0", "0") + &wp("1e-12", "1.0", "0", "0"),
    );
    w(
        "micro.toml",
        wp("0", "0.9", "0", "0") + &wp("1e-6", "0.9", "0", "0") + &wp("1", "0.95", "0", "0"),
    );
    let model = rrs3::Model::default().to_toml();
    w("model.toml", model.clone());
    // The model with one value replaced: (file, the text replaced, its replacement).
    for (name, from, to) in [
        ("inertia308.toml", "inertia = 2.02", "inertia = 1e308"),
        ("mass308.toml", "mass = 28.55", "mass = 1e308"),
        (
            "arr4.toml",
            "inertia = [0.27, 0.27, 0.54]",
            "inertia = [0.27, 0.27, 0.54, 99.0]",
        ),
        (
            "force4.toml",
            "force = [100.0, 200.0, 150.0]",
            "force = [100.0, 200.0, 150.0, 1.0]",
        ),
        (
            "len308.toml",
            "lower_link_length = 0.7",
            "lower_link_length = 1e308",
        ),
        (
            "home4.toml",
            "home = [0.9, 0.0, 0.0]",
            "home = [0.9, 0.0, 0.0, \"x\"]",
        ),
        (
            "theta3.toml",
            "# theta = [-1.4, 0.6]",
            "theta = [-1.4, 0.6, 0.7]  #",
        ),
        (
            "elbow3.toml",
            "# elbow = [-2.9, -0.3]",
            "elbow = [-2.9, -0.3, \"zz\"]  #",
        ),
    ] {
        assert!(model.contains(from), "{from}");
        w(name, model.replace(from, to));
    }
    for &(name, key, value) in ACTUATOR_FIXTURES {
        w(name, model.clone() + &actuator_section(key, value));
    }
    w(
        "par.csv",
        format!("{STATE_HEADER}\n0.9,0,1.5707963267948966,0,0,0,0,0,0\n"),
    );
    w(
        "bigrate.csv",
        format!("{STATE_HEADER}\n0.9,0,0,1e200,0,0,0,0,0\n0.9,0,0,0,0,0,1e308,1e308,1e308\n"),
    );
    w("ok.csv", format!("{STATE_HEADER}\n0.9,0,0,0,0,0,0,0,0\n"));
    let fourier = "kind = \"fourier\"\nduration = 8.0\ncentre = [0.9, 0.0, 0.0]\n\n\
                   [[harmonic]]\nsin = [0.02, 0.05, -0.04]\ncos = [0.01, 0.0, 0.03]\n";
    w("centre4.toml", fourier.replace("0.0, 0.0]", "0.0, 0.0, 1]"));
    w(
        "sin5.toml",
        fourier.replace("-0.04]", "-0.04, \"garbage\", [1, 2]]"),
    );
    let meas = "t,theta1,theta2,theta3,tau1,tau2,tau3";
    w(
        "meas_twice.csv",
        "t,theta1,theta1,theta2,theta3,tau1,tau2,tau3\n0,0,0,0,0,1,2,3\n".to_string(),
    );
    w("meas_extra.csv", format!("{meas},x\n0,0,0,0,1,2,3,4\n"));
    w("meas_huge.csv", format!("{meas}\n0,0,0,0,1,2,3e8\n"));
    w(
        "tau_t2.csv",
        "t,tau1,tau2,tau3,t\n0,1,2,3,0\n1,1,2,3,1\n".to_string(),
    );
    w(
        "bigkey.toml",
        format!("{} = 1\n\u{1}\u{7}", "k".repeat(1 << 20)),
    );
    let mut many = String::new();
    for k in 0..600 {
        let z = 0.9 + 0.05 * ((k as f64) * 0.1).sin();
        many.push_str(&wp(
            &format!("{}", k as f64 * 0.01),
            &format!("{z}"),
            "0",
            "0",
        ));
    }
    w("many.toml", many);
    std::fs::write(dir.join("big_model.toml"), vec![b'#'; (1 << 20) + 1]).unwrap();
    std::fs::write(dir.join("afile"), "keep").unwrap();
    std::fs::create_dir_all(dir.join("foreign")).unwrap();
    std::fs::write(dir.join("foreign/mine.txt"), "mine").unwrap();
    let _ = Command::new("mkfifo").arg(dir.join("fifo")).status();
    // A sparse 3 GB file (no disk blocks) and a summary that is not JSON.
    std::fs::File::create(dir.join("sparse3g.bin"))
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    std::fs::write(dir.join("bad.json"), "{not json").unwrap();
    #[cfg(unix)]
    let _ = std::os::unix::fs::symlink(dir.join("afile"), dir.join("link"));
}

/// The reproducers of the original reports, one a line: name | arguments separated by spaces |
/// the output the case writes ("-" for none) | the exit code it must now give.
const FIXED_CASES: &[&str] = &[
    "bare |  | - | 2",
    "torque-limit 1e308 | simulate --torque-limit 1e308 --out o1 | o1 | 2",
    "inertia 1e308 | --model inertia308.toml trajectory --out o2 | o2 | 2",
    "model /dev/zero | --model /dev/zero model | - | 2",
    "states /dev/zero | dynamics --states /dev/zero --out x.csv | x.csv | 2",
    "model fifo | --model fifo model | - | 2",
    "model too large | --model big_model.toml model | - | 2",
    "1e6 s trajectory | trajectory --file long1e6.toml --out o3 | o3 | 2",
    "1e6 s simulate | simulate --file long1e6.toml --out o3s | o3s | 2",
    "cross in 3 ms | trajectory --file cross3ms.toml --out o4 | o4 | 2",
    "cross in 1 s | trajectory --file cross1s.toml --out o4b | o4b | 2",
    "parallel vw | dynamics --states par.csv --out p1.csv --method virtual-work | p1.csv | 2",
    "parallel lagrange | dynamics --states par.csv --out p2.csv --method lagrange | p2.csv | 2",
    "parallel multibody | dynamics --states par.csv --out p3.csv --method multibody | p3.csv | 2",
    "big rates | dynamics --states bigrate.csv --out b.csv | b.csv | 2",
    "accels 1e308 | dynamics --z 0.9 --psi-x 0 --psi-y 0 --accels 1e308,0,0 --json | - | 2",
    "noise 1e308 | simulate --noise-psi-dot 1e308 --out o5 | o5 | 2",
    "mass 1e308 | --model mass308.toml trajectory --out o6 | o6 | 2",
    "length 1e308 mjcf | --model len308.toml export-mjcf --out m.xml | m.xml | 2",
    "length 1e308 ik | --model len308.toml ik --z 0.9 --psi-x 0 --psi-y 0 | - | 2",
    "1e308 s | trajectory --file long1e308.toml --out o7 | o7 | 2",
    "600 waypoints | trajectory --file many.toml --rate 200 --out o8 | o8 | 0",
    "foreign folder | trajectory --rate 100 --out foreign | foreign | 2",
    "out is a file | trajectory --rate 100 --out afile | afile | 2",
    "out /dev/null | dynamics --states ok.csv --out /dev/null | - | 2",
    "out fifo | dynamics --states ok.csv --out fifo | fifo | 2",
    "out symlink | dynamics --states ok.csv --out link | link | 2",
    "array of 4 | --model arr4.toml model | - | 2",
    "force of 4 | --model force4.toml model | - | 2",
    "rates 1e200 | dynamics --z 0.9 --psi-x 0 --psi-y 0 --rates 1e200,0,0 | - | 2",
    "tiny segment | trajectory --file tiny.toml --out o9 | o9 | 2",
    "1 us segment | trajectory --file micro.toml --rate 100 --out o10 | o10 | 0",
    "noise -1 | simulate --noise-psi -1 --out o11 | o11 | 2",
    "payload 1e308 | simulate --payload-error 1e308 --out o12 | o12 | 2",
    "seed -1 | simulate --seed -1 --out o13 | o13 | 2",
    "1 MB key | --model bigkey.toml model | - | 2",
    // [actuator] values out of range: each refused with one line naming the key.
    "gear ratio 0 | --model act_gear0.toml model | - | 2",
    "gear ratio -100 | --model act_gearneg.toml model | - | 2",
    "gear ratio 1e308 | --model act_gear308.toml dynamics --z 0.9 --psi-x 0 --psi-y 0 | - | 2",
    "gear ratio 1e-320 | --model act_geartiny.toml trajectory --out oa1 | oa1 | 2",
    "rotor inertia nan | --model act_rotornan.toml model | - | 2",
    "rotor inertia 1e308 | --model act_rotor308.toml simulate --out oa2 | oa2 | 2",
    "viscous -1 | --model act_viscneg.toml model | - | 2",
    "viscous inf | --model act_viscinf.toml export-mjcf --out a.xml | a.xml | 2",
    "coulomb 1e308 | --model act_coul308.toml trajectory --out oa3 | oa3 | 2",
    "peak torque 0 | --model act_peak0.toml model | - | 2",
    "rated torque nan | --model act_ratednan.toml model | - | 2",
    "max speed 1e308 | --model act_speed308.toml trajectory --out oa4 | oa4 | 2",
    "rated above peak | --model act_ratedpeak.toml model | - | 2",
    // Design files and MuJoCo summaries through the guarded reader; a --mujoco FILE given
    // must exist and be JSON.
    "design /dev/zero | design --file /dev/zero --out od1 | od1 | 2",
    "design fifo | design --file fifo --out od2 | od2 | 2",
    "design 3 GB | design --file sparse3g.bin --out od3 | od3 | 2",
    "mujoco /dev/zero | paper --rate 50 --mujoco /dev/zero --out op1 | op1 | 2",
    "mujoco /dev/urandom | paper --rate 50 --mujoco /dev/urandom --out op2 | op2 | 2",
    "mujoco fifo | paper --rate 50 --mujoco fifo --out op3 | op3 | 2",
    "mujoco 3 GB | paper --rate 50 --mujoco sparse3g.bin --out op4 | op4 | 2",
    "mujoco missing | paper --rate 50 --mujoco none.json --out op5 | op5 | 2",
    "mujoco not JSON | paper --rate 50 --mujoco bad.json --out op6 | op6 | 2",
    // Folders written as a whole: one rrs3 did not write is refused, untouched.
    "workspace foreign | workspace --z 0.9 --resolution 3 --out foreign | foreign | 2",
    "workspace 3-D foreign | workspace --resolution 3 --out foreign | foreign | 2",
    "drives in range | --model act_ok.toml dynamics --z 0.9 --psi-x 3 --psi-y -4 --json | - | 0",
    // Fixed-length arrays with extra elements, even non-numbers, are refused, not truncated.
    "home of 4 | --model home4.toml model | - | 2",
    "theta of 3 | --model theta3.toml model | - | 2",
    "elbow of 3 | --model elbow3.toml model | - | 2",
    "centre of 4 | trajectory --file centre4.toml --rate 50 --out of1 | of1 | 2",
    "sin of 5 | trajectory --file sin5.toml --rate 50 --out of2 | of2 | 2",
    // Measurement files: duplicate or unknown columns, torques beyond 1e7 N m, unread files.
    "meas theta1 twice | identify --data meas_twice.csv --out oi1 | oi1 | 2",
    "meas extra column | identify --data meas_extra.csv --out oi2 | oi2 | 2",
    "meas torque 3e8 | identify --data meas_huge.csv --out oi3 | oi3 | 2",
    "meas /dev/zero | identify --data /dev/zero --out oi4 | oi4 | 2",
    "meas fifo | identify --data fifo --out oi5 | oi5 | 2",
    "meas sparse 3 GB | identify --data sparse3g.bin --out oi6 | oi6 | 2",
    "torques t twice | simulate --torques tau_t2.csv --out os1 | os1 | 2",
];

/// The [`FIXED_CASES`] with their exit codes.
fn fixed_cases() -> Vec<(Case, i32)> {
    FIXED_CASES
        .iter()
        .map(|line| {
            let f: Vec<&str> = line.split(" | ").collect();
            assert_eq!(f.len(), 4, "{line}");
            let case = Case {
                name: f[0].to_string(),
                args: f[1].split_whitespace().map(str::to_string).collect(),
                out: (f[2] != "-").then(|| PathBuf::from(f[2])),
            };
            (case, f[3].parse().expect("an exit code"))
        })
        .collect()
}

/// The `[actuator]` fixtures of [`FIXED_CASES`]: (file, the key refused, its value); the key is
/// absent for the file in range.
const ACTUATOR_FIXTURES: &[(&str, Option<&str>, &str)] = &[
    ("act_gear0.toml", Some("gear_ratio"), "0.0"),
    ("act_gearneg.toml", Some("gear_ratio"), "-100.0"),
    ("act_gear308.toml", Some("gear_ratio"), "1e308"),
    ("act_geartiny.toml", Some("gear_ratio"), "1e-320"),
    ("act_rotornan.toml", Some("rotor_inertia"), "nan"),
    ("act_rotor308.toml", Some("rotor_inertia"), "1e308"),
    ("act_viscneg.toml", Some("viscous"), "-1.0"),
    ("act_viscinf.toml", Some("viscous"), "inf"),
    ("act_coul308.toml", Some("coulomb"), "1e308"),
    ("act_peak0.toml", Some("peak_torque"), "0.0"),
    ("act_ratednan.toml", Some("rated_torque"), "nan"),
    ("act_speed308.toml", Some("max_speed"), "1e308"),
    ("act_ratedpeak.toml", Some("rated_torque"), "2000.0"),
    ("act_ok.toml", None, ""),
];

/// An `[actuator]` section with every key, `key` (if given) set to `value`.
fn actuator_section(key: Option<&str>, value: &str) -> String {
    let mut text = String::from("\n[actuator]\n");
    for (k, v) in [
        ("gear_ratio", "100.0"),
        ("rotor_inertia", "1.2e-4"),
        ("viscous", "2.0"),
        ("coulomb", "5.0"),
        ("rated_torque", "600.0"),
        ("peak_torque", "1500.0"),
        ("max_speed", "3.0"),
    ] {
        let v = if Some(k) == key { value } else { v };
        text.push_str(&format!("{k} = {v}\n"));
    }
    text
}

/// A hostile number.
fn number(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..14) {
        0 => "1e308".into(),
        1 => "-1e308".into(),
        2 => "nan".into(),
        3 => "inf".into(),
        4 => "0".into(),
        5 => "-1".into(),
        6 => "1e-320".into(),
        7 => format!(
            "{:e}",
            rng.random::<f64>() * 10f64.powi(rng.random_range(-300..300))
        ),
        8 => "x".into(),
        9 => "".into(),
        10 => "1e6".into(),
        _ => format!("{}", rng.random_range(-2.0..2.0)),
    }
}

fn small_traj(rng: &mut ChaCha8Rng) -> String {
    let n = rng.random_range(0..6);
    let mut t = 0.0;
    let mut text = String::new();
    for k in 0..n {
        let tt = if rng.random_bool(0.15) {
            number(rng)
        } else {
            format!("{t}")
        };
        let z = if rng.random_bool(0.1) {
            number(rng)
        } else {
            format!("{}", 0.9 + rng.random_range(-0.1..0.1))
        };
        let a = if rng.random_bool(0.1) {
            number(rng)
        } else {
            format!("{}", rng.random_range(-0.3..0.3))
        };
        let b = if rng.random_bool(0.1) {
            number(rng)
        } else {
            format!("{}", rng.random_range(-0.3..0.3))
        };
        text.push_str(&wp(&tt, &z, &a, &b));
        t += [1e-7, 1e-3, 0.2, 0.5, 1.0][rng.random_range(0..5)] * (k as f64 + 1.0).min(1.0);
    }
    text
}

/// A generated case of one of the classes; it may write input files into `dir`.
fn generated_case(rng: &mut ChaCha8Rng, dir: &Path, k: usize) -> Case {
    let name = |class: &str| format!("{class} #{k}");
    let file = |ext: &str| format!("in{k}.{ext}");
    match rng.random_range(0..8) {
        // Mutated model files, each used by a quick command.
        0 => {
            let mut text = rrs3::Model::default().to_toml();
            if rng.random_bool(0.5) {
                text += &actuator_section(None, "");
            }
            let lines: Vec<String> = text.lines().map(str::to_string).collect();
            let keyed: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains(" = "))
                .collect();
            let i = keyed[rng.random_range(0..keyed.len())];
            let key = lines[i].split(" = ").next().unwrap().to_string();
            let value = match rng.random_range(0..4) {
                0 => format!(
                    "[{}, {}, {}, {}]",
                    number(rng),
                    number(rng),
                    number(rng),
                    number(rng)
                ),
                1 => format!("[{}]", number(rng)),
                2 => format!("\"{}\"", number(rng)),
                _ => number(rng),
            };
            let mut lines = lines;
            lines[i] = format!("{key} = {value}");
            text = lines.join("\n");
            let f = file("toml");
            std::fs::write(dir.join(&f), text).unwrap();
            let cmds: [&[&str]; 4] = [
                &["model"],
                &["ik", "--z", "0.9", "--psi-x", "3", "--psi-y", "-4"],
                &[
                    "dynamics", "--z", "0.9", "--psi-x", "3", "--psi-y", "-4", "--json",
                ],
                &["export-mjcf", "--out"],
            ];
            let mut args = s(&["--model", &f]);
            let cmd = cmds[rng.random_range(0..cmds.len())];
            args.extend(s(cmd));
            let out = if cmd[0] == "export-mjcf" {
                let o = format!("m{k}.xml");
                args.push(o.clone());
                Some(PathBuf::from(o))
            } else {
                None
            };
            Case {
                name: name("model"),
                args,
                out,
            }
        }
        // Hostile arguments of the one-state commands.
        1 => {
            let mut args = match rng.random_range(0..4) {
                0 => s(&["dynamics", "--z"]),
                1 => s(&["ik", "--z"]),
                2 => s(&["velocity", "--z"]),
                _ => s(&["fk", "--theta"]),
            };
            if args[0] == "fk" {
                args.push(format!("{},{},{}", number(rng), number(rng), number(rng)));
            } else {
                args.push(number(rng));
                args.extend(s(&["--psi-x", &number(rng), "--psi-y", &number(rng)]));
                if args[0] != "ik" {
                    let flag = if args[0] == "velocity" {
                        "--task-rates"
                    } else {
                        "--rates"
                    };
                    args.extend(s(&[
                        flag,
                        &format!("{},{},{}", number(rng), number(rng), number(rng)),
                    ]));
                }
                if args[0] == "dynamics" || args[0] == "velocity" {
                    args.extend(s(&[
                        "--accels",
                        &format!("{},{},{}", number(rng), number(rng), number(rng)),
                    ]));
                }
            }
            if rng.random_bool(0.5) {
                args.push("--json".into());
            }
            Case {
                name: name("arguments"),
                args,
                out: None,
            }
        }
        // States files.
        2 => {
            let mut text = format!("{STATE_HEADER}\n");
            for _ in 0..rng.random_range(0..5) {
                let row: Vec<String> = (0..9)
                    .map(|j| {
                        if rng.random_bool(0.2) {
                            number(rng)
                        } else {
                            [0.9, 0.0, 0.1, 0.0, 0.5, -0.5, 0.0, 2.0, 1.0][j].to_string()
                        }
                    })
                    .collect();
                text.push_str(&row.join(","));
                text.push('\n');
            }
            let f = file("csv");
            std::fs::write(dir.join(&f), text).unwrap();
            let o = format!("t{k}.csv");
            let method = ["virtual-work", "lagrange", "multibody"][rng.random_range(0..3)];
            Case {
                name: name("states"),
                args: s(&["dynamics", "--states", &f, "--out", &o, "--method", method]),
                out: Some(PathBuf::from(o)),
            }
        }
        // Trajectories.
        3 => {
            let f = file("toml");
            std::fs::write(dir.join(&f), small_traj(rng)).unwrap();
            let o = format!("traj{k}");
            let rate = ["10", "100", "1e-3", "1e9", "nan"][rng.random_range(0..5)];
            Case {
                name: name("trajectory"),
                args: s(&["trajectory", "--file", &f, "--rate", rate, "--out", &o]),
                out: Some(PathBuf::from(o)),
            }
        }
        // Simulate option sets on a short trajectory.
        4 => {
            let f = file("toml");
            std::fs::write(
                dir.join(&f),
                wp("0", "0.9", "0", "0") + &wp("0.2", "0.95", "0.05", "0"),
            )
            .unwrap();
            let o = format!("sim{k}");
            let mut args = s(&["simulate", "--file", &f, "--rate", "200", "--out", &o]);
            let flags = [
                "--torque-limit",
                "--noise-z",
                "--noise-psi",
                "--noise-z-dot",
                "--noise-psi-dot",
                "--payload-error",
                "--bandwidth",
                "--seed",
            ];
            let flag = flags[rng.random_range(0..flags.len())];
            args.extend(s(&[flag, &number(rng)]));
            Case {
                name: name("simulate"),
                args,
                out: Some(PathBuf::from(o)),
            }
        }
        // Torque tables.
        5 => {
            let traj = file("toml");
            std::fs::write(
                dir.join(&traj),
                wp("0", "0.9", "0", "0") + &wp("0.2", "0.92", "0", "0"),
            )
            .unwrap();
            let mut text =
                String::from(["t,tau1,tau2,tau3", "t,tau1", "x"][rng.random_range(0..3)]);
            text.push('\n');
            let rows = rng.random_range(0..6);
            for r in 0..rows {
                let t = if rng.random_bool(0.2) {
                    number(rng)
                } else {
                    format!("{}", r as f64 * 0.05)
                };
                let v = |rng: &mut ChaCha8Rng| {
                    if rng.random_bool(0.3) {
                        number(rng)
                    } else {
                        "400".to_string()
                    }
                };
                text.push_str(&format!("{t},{},{},{}\n", v(rng), v(rng), v(rng)));
            }
            let f = file("csv");
            std::fs::write(dir.join(&f), text).unwrap();
            let o = format!("open{k}");
            Case {
                name: name("torque table"),
                args: s(&[
                    "simulate",
                    "--file",
                    &traj,
                    "--torques",
                    &f,
                    "--rate",
                    "200",
                    "--out",
                    &o,
                ]),
                out: Some(PathBuf::from(o)),
            }
        }
        // Output paths: earlier results, foreign folders, files, special files.
        6 => {
            let o = match rng.random_range(0..6) {
                0 => "foreign".to_string(),
                1 => "afile".to_string(),
                2 => "fifo".to_string(),
                3 => "link".to_string(),
                4 => format!("nested{k}/deeper/out"),
                _ => "reused".to_string(),
            };
            if rng.random_bool(0.5) {
                Case {
                    name: name("output path"),
                    args: s(&["trajectory", "--rate", "50", "--out", &o]),
                    out: Some(PathBuf::from(o)),
                }
            } else {
                let o = if o == "reused" {
                    "reused.csv".to_string()
                } else {
                    o
                };
                Case {
                    name: name("output path"),
                    args: s(&["dynamics", "--states", "ok.csv", "--out", &o]),
                    out: Some(PathBuf::from(o)),
                }
            }
        }
        // Sizes: long and fast trajectories, many waypoints, rates.
        _ => {
            let f = file("toml");
            let n = [2usize, 50, 2000][rng.random_range(0..3)];
            let span = 10f64.powi(rng.random_range(-4..7));
            let mut text = String::new();
            for j in 0..n {
                let t = span * j as f64 / (n - 1) as f64;
                text.push_str(&wp(
                    &format!("{t}"),
                    &format!("{}", 0.9 + 0.02 * (j % 3) as f64),
                    "0",
                    "0.01",
                ));
            }
            std::fs::write(dir.join(&f), text).unwrap();
            let o = format!("size{k}");
            let cmd = if rng.random_bool(0.5) {
                "trajectory"
            } else {
                "simulate"
            };
            let rate = ["1", "100", "1000"][rng.random_range(0..3)];
            Case {
                name: name("sizes"),
                args: s(&[cmd, "--file", &f, "--rate", rate, "--out", &o]),
                out: Some(PathBuf::from(o)),
            }
        }
    }
}

#[test]
fn hostile_inputs_end_with_exit_0_or_2_and_clean_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path().to_path_buf();
    write_fixtures(&cwd);
    let count = AtomicUsize::new(0);
    // The reproducers first, with the exit code each must now give.
    for (case, code) in fixed_cases() {
        assert_eq!(
            check(&cwd, &case),
            code,
            "case {}: {:?}",
            case.name,
            case.args
        );
        count.fetch_add(1, Ordering::Relaxed);
    }
    // Every refused [actuator] value is named with its key.
    for &(name, key, value) in ACTUATOR_FIXTURES {
        let Some(key) = key else { continue };
        let o = run(&cwd, &s(&["--model", name, "model"]));
        assert_eq!(o.code, Some(2), "{name}: {}", o.stderr);
        assert!(
            o.stderr.contains(&format!("actuator.{key} = ")),
            "{name} ({key} = {value}): {}",
            o.stderr
        );
    }
    // The refused arrays and measurement files are named with the line and key, or the column.
    for (args, expect) in [
        (
            "--model home4.toml model",
            "home4.toml, line 2: home[3] = \"x\" is not a number",
        ),
        (
            "--model theta3.toml model",
            "theta3.toml, line 47: limits.theta: expected an array of exactly 2 numbers, found 3",
        ),
        (
            "--model elbow3.toml model",
            "elbow3.toml, line 48: limits.elbow[2] = \"zz\" is not a number",
        ),
        (
            "trajectory --file centre4.toml --out of1",
            "centre4.toml, line 3: centre: expected an array of exactly 3 numbers, found 4",
        ),
        (
            "trajectory --file sin5.toml --out of2",
            "sin5.toml, line 6: harmonic.sin[3] = \"garbage\" is not a number",
        ),
        (
            "identify --data meas_twice.csv --out oi1",
            "meas_twice.csv: column 'theta1' appears more than once",
        ),
        (
            "identify --data meas_extra.csv --out oi2",
            "meas_extra.csv: unknown column 'x'",
        ),
        (
            "identify --data meas_huge.csv --out oi3",
            "meas_huge.csv row 2: tau3 = 300000000 N m is outside [-1e7, 1e7] N m",
        ),
        (
            "identify --data sparse3g.bin --out oi6",
            "larger than the limit of 2147483648 bytes",
        ),
        (
            "simulate --torques tau_t2.csv --out os1",
            "tau_t2.csv: column 't' appears more than once",
        ),
    ] {
        let o = run(&cwd, &args.split(' ').map(String::from).collect::<Vec<_>>());
        assert_eq!(o.code, Some(2), "{args}: {}", o.stderr);
        assert!(o.stderr.contains(expect), "{args}: {}", o.stderr);
    }
    // The 1 MB key is cut in the message, the 3 ms and 1 s crossings refused alike.
    let o = run(&cwd, &s(&["--model", "bigkey.toml", "model"]));
    assert!(o.stderr.len() < 1000, "{}", o.stderr.len());
    let fast = run(
        &cwd,
        &s(&["trajectory", "--file", "cross3ms.toml", "--out", "o4"]),
    );
    let slow = run(
        &cwd,
        &s(&["trajectory", "--file", "cross1s.toml", "--out", "o4b"]),
    );
    assert!(
        fast.stderr.contains("parallel (platform) singularity"),
        "{}",
        fast.stderr
    );
    assert!(
        slow.stderr.contains("parallel (platform) singularity"),
        "{}",
        slow.stderr
    );
    let bare = run(&cwd, &[]);
    assert!(
        bare.stderr.lines().count() <= 15 && bare.stderr.contains("trajectory"),
        "{}",
        bare.stderr
    );
    // An earlier result is replaced whole by the next run.
    let first = Case {
        name: "earlier result".into(),
        args: s(&["trajectory", "--rate", "50", "--out", "reused"]),
        out: Some("reused".into()),
    };
    assert_eq!(check(&cwd, &first), 0);
    assert_eq!(check(&cwd, &first), 0);
    // Generated cases on two threads until the budget is spent.
    let started = Instant::now();
    let next = Mutex::new((ChaCha8Rng::seed_from_u64(SEED), 0usize));
    let shared = Mutex::new(());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                if started.elapsed() > BUDGET {
                    break;
                }
                let case = {
                    let mut g = next.lock().unwrap();
                    g.1 += 1;
                    let k = g.1;
                    generated_case(&mut g.0, &cwd, k)
                };
                // The output-path class shares its targets between cases: run those one at
                // a time so that each sees its own before and after.
                let _guard = case
                    .name
                    .starts_with("output path")
                    .then(|| shared.lock().unwrap());
                check(&cwd, &case);
                count.fetch_add(1, Ordering::Relaxed);
            });
        }
    });
    let n = count.load(Ordering::Relaxed);
    eprintln!("hostile inputs: {n} cases run");
    assert!(n >= 100, "only {n} cases in the budget");
}
