//! The MJCF export (SPEC §5) read back independently: the XML is parsed by a small parser
//! written here, the bodies, joints, constraints and actuators are counted, the masses summed,
//! and a forward-kinematics pass over the parsed body tree at the keyframe qpos must reproduce
//! the inverse-kinematics sphere centres and close every `connect` constraint.

use std::collections::HashMap;

use assert_cmd::Command;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::mjcf::{export_mjcf, keyframe_qpos, MjcfOptions};
use rrs3::model::{Geometry, Link, PlatformBody};
use rrs3::{Model, Pose};

// ---------------------------------------------------------------------------------------
// A minimal XML reader: elements, attributes, nesting. It rejects unbalanced or mismatched
// tags, unquoted or duplicate attributes, text outside the root, and more than one root.

#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: HashMap<String, String>,
    children: Vec<Element>,
}

impl Element {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.get(key).map(String::as_str)
    }
    fn nums(&self, key: &str) -> Vec<f64> {
        self.attr(key)
            .unwrap_or_else(|| panic!("<{}> has no {key}", self.name))
            .split_whitespace()
            .map(|s| s.parse::<f64>().unwrap())
            .collect()
    }
    fn vec3(&self, key: &str, default: [f64; 3]) -> Vector3<f64> {
        match self.attr(key) {
            Some(_) => {
                let v = self.nums(key);
                assert_eq!(v.len(), 3, "{key}");
                Vector3::new(v[0], v[1], v[2])
            }
            None => Vector3::from(default),
        }
    }
    fn child(&self, name: &str) -> &Element {
        let found: Vec<_> = self.children.iter().filter(|c| c.name == name).collect();
        assert_eq!(found.len(), 1, "<{}> should have one <{name}>", self.name);
        found[0]
    }
    /// Every descendant (and self) with this tag name, depth first.
    fn all<'a>(&'a self, name: &str, out: &mut Vec<&'a Element>) {
        if self.name == name {
            out.push(self);
        }
        for c in &self.children {
            c.all(name, out);
        }
    }
    fn count(&self, name: &str) -> usize {
        let mut v = Vec::new();
        self.all(name, &mut v);
        v.len()
    }
}

fn parse_xml(text: &str) -> Result<Element, String> {
    let mut rest = text.trim_start();
    if let Some(r) = rest.strip_prefix("<?xml") {
        let end = r.find("?>").ok_or("unterminated XML declaration")?;
        rest = &r[end + 2..];
    }
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    loop {
        let lt = match rest.find('<') {
            Some(i) => i,
            None => {
                if !rest.trim().is_empty() {
                    return Err(format!("trailing text {:?}", rest.trim()));
                }
                break;
            }
        };
        let text_before = &rest[..lt];
        if stack.is_empty() && !text_before.trim().is_empty() {
            return Err(format!("text outside the root: {:?}", text_before.trim()));
        }
        if text_before.contains('>') {
            return Err("stray '>'".into());
        }
        rest = &rest[lt..];
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unterminated comment")?;
            if r[..end].contains("--") {
                return Err("'--' inside a comment".into());
            }
            rest = &r[end + 3..];
            continue;
        }
        let gt = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("</{name}> closes nothing"))?;
            if open.name != name.trim() {
                return Err(format!("<{}> closed by </{name}>", open.name));
            }
            match stack.last_mut() {
                Some(parent) => parent.children.push(open),
                None => {
                    if root.replace(open).is_some() {
                        return Err("two root elements".into());
                    }
                }
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let (name, mut attrs_text) = match body.find(char::is_whitespace) {
            Some(i) => (&body[..i], &body[i..]),
            None => (body, ""),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("bad tag name {name:?}"));
        }
        let mut attrs = HashMap::new();
        loop {
            attrs_text = attrs_text.trim_start();
            if attrs_text.is_empty() {
                break;
            }
            let eq = attrs_text
                .find('=')
                .ok_or(format!("attribute without value in <{name}>"))?;
            let key = attrs_text[..eq].trim().to_string();
            let after = &attrs_text[eq + 1..];
            let after = after
                .strip_prefix('"')
                .ok_or(format!("unquoted attribute {key} in <{name}>"))?;
            let close = after.find('"').ok_or("unterminated attribute value")?;
            let value = after[..close].to_string();
            if value.contains('<') || value.contains('&') {
                return Err(format!("unescaped character in {key}"));
            }
            if attrs.insert(key.clone(), value).is_some() {
                return Err(format!("duplicate attribute {key} in <{name}>"));
            }
            attrs_text = &after[close + 1..];
        }
        let el = Element {
            name: name.to_string(),
            attrs,
            children: Vec::new(),
        };
        if self_closing {
            match stack.last_mut() {
                Some(parent) => parent.children.push(el),
                None => return Err("self-closing root".into()),
            }
        } else {
            if stack.is_empty() && root.is_some() {
                return Err("two root elements".into());
            }
            stack.push(el);
        }
    }
    if let Some(open) = stack.last() {
        return Err(format!("<{}> is never closed", open.name));
    }
    root.ok_or_else(|| "no root element".to_string())
}

#[test]
fn the_little_xml_reader_rejects_malformed_text() {
    assert!(parse_xml("<a><b x=\"1\"/></a>").is_ok());
    for bad in [
        "<a><b></a>",
        "<a>",
        "<a x=1/></a>",
        "<a/>",
        "<a></a><b></b>",
        "<a x=\"1\" x=\"2\"></a>",
        "<a></b>",
    ] {
        assert!(parse_xml(bad).is_err(), "{bad}");
    }
}

// ---------------------------------------------------------------------------------------
// Forward kinematics of the parsed body tree.

/// A rigid placement: position and orientation in the world.
#[derive(Clone, Copy)]
struct Placement {
    pos: Vector3<f64>,
    rot: UnitQuaternion<f64>,
}

impl Placement {
    fn compose(&self, pos: Vector3<f64>, rot: UnitQuaternion<f64>) -> Placement {
        Placement {
            pos: self.pos + self.rot * pos,
            rot: self.rot * rot,
        }
    }
}

fn quat_attr(el: &Element) -> UnitQuaternion<f64> {
    match el.attr("quat") {
        Some(_) => {
            let q = el.nums("quat");
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
        }
        None => UnitQuaternion::identity(),
    }
}

/// What the FK pass records: world placement of every site, and world hinge axes.
#[derive(Default)]
struct Fk {
    sites: HashMap<String, Vector3<f64>>,
    hinge_axes: HashMap<String, Vector3<f64>>,
    hinge_points: HashMap<String, Vector3<f64>>,
    qpos_used: usize,
}

/// Walks the body tree in document order, consuming qpos joint by joint as MuJoCo does
/// (hinge: 1 angle about its local axis through its local point; free joint: 3 position +
/// 4 quaternion (w, x, y, z), the body's world placement).
fn fk_body(body: &Element, parent: Placement, qpos: &[f64], fk: &mut Fk) {
    let mut frame = parent.compose(body.vec3("pos", [0.0; 3]), quat_attr(body));
    for j in body.children.iter() {
        match j.name.as_str() {
            "joint" => {
                assert_eq!(j.attr("type"), Some("hinge"));
                let q = qpos[fk.qpos_used];
                fk.qpos_used += 1;
                let axis = j.vec3("axis", [0.0, 0.0, 1.0]).normalize();
                let at = j.vec3("pos", [0.0; 3]);
                let turn = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), q);
                let name = j.attr("name").unwrap().to_string();
                fk.hinge_axes.insert(name.clone(), frame.rot * axis);
                fk.hinge_points.insert(name, frame.pos + frame.rot * at);
                // Rotation about the axis through `at`: x ↦ at + turn·(x − at).
                frame = Placement {
                    pos: frame.pos + frame.rot * (at - turn * at),
                    rot: frame.rot * turn,
                };
            }
            "freejoint" => {
                let q = &qpos[fk.qpos_used..fk.qpos_used + 7];
                fk.qpos_used += 7;
                frame = Placement {
                    pos: Vector3::new(q[0], q[1], q[2]),
                    rot: UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6])),
                };
            }
            _ => {}
        }
    }
    for c in &body.children {
        match c.name.as_str() {
            "site" => {
                let p = frame.pos + frame.rot * c.vec3("pos", [0.0; 3]);
                fk.sites.insert(c.attr("name").unwrap().to_string(), p);
            }
            "body" => fk_body(c, frame, qpos, fk),
            _ => {}
        }
    }
}

fn forward_kinematics(root: &Element, qpos: &[f64]) -> Fk {
    let mut fk = Fk::default();
    let world = Placement {
        pos: Vector3::zeros(),
        rot: UnitQuaternion::identity(),
    };
    for b in root.child("worldbody").children.iter() {
        if b.name == "body" {
            fk_body(b, world, qpos, &mut fk);
        }
    }
    fk
}

// ---------------------------------------------------------------------------------------

fn total_mass(model: &Model) -> f64 {
    3.0 * (model.lower_link().mass + model.upper_link().mass)
        + model.platform_bodies().map(|b| b.mass).sum::<f64>()
}

/// Exports `model` at (z, ψx, ψy) in `mode`, parses it back and checks structure, masses and
/// the assembled keyframe.
fn check_export(model: &Model, z: f64, psi_x: f64, psi_y: f64, mode: WorkingMode) {
    let pose = Pose::new(model, z, psi_x, psi_y).unwrap();
    let ik = inverse_kinematics_mode(model, &pose, mode).unwrap();
    let xml = export_mjcf(model, &pose, &ik, &MjcfOptions::default()).unwrap();
    let root = parse_xml(&xml).unwrap_or_else(|e| panic!("malformed XML: {e}\n{xml}"));
    assert_eq!(root.name, "mujoco");

    // Structure: 6 leg bodies + platform (+ payload); 6 hinges + 1 free joint; 3 connects;
    // 3 motors on the active hinges; one keyframe.
    let has_payload = model.payload().is_some();
    let world = root.child("worldbody");
    assert_eq!(world.count("body"), 7 + usize::from(has_payload));
    assert_eq!(world.count("joint"), 6);
    assert_eq!(world.count("freejoint"), 1);
    assert_eq!(root.count("connect"), 3);
    assert_eq!(root.count("motor"), 3);
    assert_eq!(root.count("key"), 1);
    let mut motors = Vec::new();
    root.all("motor", &mut motors);
    for (k, m) in motors.iter().enumerate() {
        assert_eq!(m.attr("joint"), Some(format!("theta_{}", k + 1).as_str()));
        assert_eq!(m.nums("gear"), vec![1.0]);
        assert_eq!(m.attr("ctrllimited"), Some("false"));
    }
    let mut connects = Vec::new();
    root.all("connect", &mut connects);
    for (k, c) in connects.iter().enumerate() {
        assert_eq!(
            c.attr("site1"),
            Some(format!("sphere_leg_{}", k + 1).as_str())
        );
        assert_eq!(
            c.attr("site2"),
            Some(format!("sphere_platform_{}", k + 1).as_str())
        );
    }

    // Options: gravity, RK4, dense Jacobian, no contacts, explicit inertia only.
    let option = root.child("option");
    assert_eq!(option.nums("gravity"), vec![0.0, 0.0, -model.gravity()]);
    assert_eq!(option.attr("integrator"), Some("RK4"));
    assert_eq!(option.attr("jacobian"), Some("dense"));
    assert_eq!(option.child("flag").attr("contact"), Some("disable"));
    assert_eq!(
        root.child("compiler").attr("inertiafromgeom"),
        Some("false")
    );
    let mut geoms = Vec::new();
    world.all("geom", &mut geoms);
    assert!(!geoms.is_empty());
    let default_geom = root.child("default").child("geom");
    assert_eq!(default_geom.attr("contype"), Some("0"));
    assert_eq!(default_geom.attr("conaffinity"), Some("0"));
    for g in &geoms {
        assert!(g.attr("contype").is_none_or(|v| v == "0"));
        assert!(g.attr("mass").is_none());
    }

    // Masses: every body's <inertial> sums to the model's total mass; moments are physical.
    let mut inertials = Vec::new();
    root.all("inertial", &mut inertials);
    assert_eq!(inertials.len(), 7 + usize::from(has_payload));
    let mass: f64 = inertials.iter().map(|i| i.nums("mass")[0]).sum();
    assert!((mass - total_mass(model)).abs() < 1e-12 * total_mass(model));
    for i in &inertials {
        let d = i.nums("diaginertia");
        assert!(d.iter().all(|&v| v > 0.0));
        assert!(d[0] + d[1] >= d[2] && d[1] + d[2] >= d[0] && d[2] + d[0] >= d[1]);
    }
    let body = |name: &str| {
        let mut v = Vec::new();
        root.all("body", &mut v);
        v.into_iter()
            .find(|b| b.attr("name") == Some(name))
            .unwrap_or_else(|| panic!("no body {name}"))
            .clone()
    };
    for n in 1..=3 {
        let lower = body(&format!("lower_link_{n}"));
        let inertial = lower.child("inertial");
        assert_eq!(
            inertial.nums("pos"),
            vec![model.lower_link().com_distance, 0.0, 0.0]
        );
        // The hinge axis is local y, so the moment about it is the second diagonal entry.
        assert_eq!(inertial.nums("diaginertia")[1], model.lower_link().inertia);
        let upper = body(&format!("upper_link_{n}"));
        let inertial = upper.child("inertial");
        assert_eq!(
            inertial.nums("pos"),
            vec![model.upper_link().com_distance, 0.0, 0.0]
        );
        assert_eq!(inertial.nums("diaginertia")[1], model.upper_link().inertia);
    }
    let platform = body("platform");
    let pi = platform.child("inertial");
    assert_eq!(pi.nums("mass"), vec![model.platform().mass]);
    assert_eq!(
        pi.nums("pos"),
        vec![0.0, 0.0, model.platform().com_offset.unwrap()]
    );
    assert_eq!(
        pi.nums("diaginertia"),
        model.platform().inertia.unwrap().to_vec()
    );
    if let Some(payload) = model.payload() {
        let pl = platform.child("body");
        assert!(pl.children.iter().all(|c| c.name != "joint"));
        let i = pl.child("inertial");
        assert_eq!(i.nums("mass"), vec![payload.mass]);
        assert_eq!(i.nums("pos"), vec![0.0, 0.0, payload.com_offset.unwrap()]);
        assert_eq!(i.nums("diaginertia"), payload.inertia.unwrap().to_vec());
    }

    // The external force is stored for the check script.
    let mut numerics = Vec::new();
    root.all("numeric", &mut numerics);
    let f = numerics
        .iter()
        .find(|n| n.attr("name") == Some("external_force"))
        .unwrap();
    assert_eq!(f.nums("data"), model.external_force().as_slice().to_vec());

    // The keyframe: the library's qpos, the documented mapping, and FK over the parsed tree.
    let key = root.child("keyframe").child("key");
    let qpos = key.nums("qpos");
    assert_eq!(qpos.as_slice(), keyframe_qpos(&pose, &ik).as_slice());
    for i in 0..3 {
        assert_eq!(qpos[2 * i], ik.theta[i]);
        let elbow = ik.phi[i] - ik.theta[i];
        let d = (qpos[2 * i + 1] - elbow).rem_euclid(2.0 * std::f64::consts::PI);
        assert!(d.min(2.0 * std::f64::consts::PI - d) < 1e-15);
    }
    let fk = forward_kinematics(&root, &qpos);
    assert_eq!(fk.qpos_used, qpos.len());
    for (i, sphere) in pose.sphere_centres().iter().enumerate() {
        let n = i + 1;
        let leg = fk.sites[&format!("sphere_leg_{n}")];
        let plat = fk.sites[&format!("sphere_platform_{n}")];
        assert!((leg - sphere).norm() < 1e-14, "leg {n}: {leg} vs {sphere}");
        assert!((plat - sphere).norm() < 1e-14, "platform corner {n}");
        // Hinge axes are the model's joint axes; hinges sit at B_i and at the elbow E_i of
        // SPEC §2.1.
        let axis = model.joint_axis(i);
        for j in ["theta", "elbow"] {
            assert!((fk.hinge_axes[&format!("{j}_{n}")] - axis).norm() < 1e-15);
        }
        assert!((fk.hinge_points[&format!("theta_{n}")] - model.base_joint(i)).norm() < 1e-15);
        let (s, c) = rrs3::model::ALPHA[i].sin_cos();
        let (st, ct) = ik.theta[i].sin_cos();
        let elbow = model.base_joint(i) + model.l1() * Vector3::new(c * ct, s * ct, -st);
        assert!((fk.hinge_points[&format!("elbow_{n}")] - elbow).norm() < 1e-14);
    }
    assert!((fk.sites["o7"] - pose.o7).norm() < 1e-15);
}

#[test]
fn default_model_at_the_worked_example() {
    let m = Model::default();
    check_export(
        &m,
        0.9,
        (-10f64).to_radians(),
        15f64.to_radians(),
        WorkingMode::OOO,
    );
}

#[test]
fn seeded_random_poses_and_modes_assemble() {
    let m = Model::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x6d6a6366);
    let mut done = 0;
    while done < 40 {
        let z = rng.random_range(0.6..1.3);
        let psi_x = rng.random_range(-0.5..0.5);
        let psi_y = rng.random_range(-0.5..0.5);
        let mode = WorkingMode::from_index(rng.random_range(0..8));
        let Ok(pose) = Pose::new(&m, z, psi_x, psi_y) else {
            continue;
        };
        if inverse_kinematics_mode(&m, &pose, mode).is_err() {
            continue;
        }
        check_export(&m, z, psi_x, psi_y, mode);
        done += 1;
    }
}

#[test]
fn other_geometry_without_payload_or_load() {
    let m = Model::new(
        9.0,
        Geometry {
            base_radius: 0.6,
            platform_radius: 0.35,
            lower_link_length: 0.5,
            upper_link_length: 0.9,
        },
        Link {
            mass: 10.0,
            com_distance: 0.25,
            inertia: 0.3,
        },
        Link {
            mass: 6.0,
            com_distance: 0.4,
            inertia: 0.5,
        },
        PlatformBody::on_axis(12.0, -0.05, [0.2, 0.3, 0.45]),
        None,
        None,
    )
    .unwrap();
    check_export(&m, 0.8, 0.2, -0.1, WorkingMode::from_index(5));
}

// ---------------------------------------------------------------------------------------
// Command line.

fn rrs3() -> Command {
    Command::cargo_bin("rrs3").unwrap()
}

#[test]
fn cli_writes_the_worked_example_keyframe() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rrs3.xml");
    let out = rrs3()
        .args(["export-mjcf", "--out", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let root = parse_xml(&text).unwrap();
    let qpos = root.child("keyframe").child("key").nums("qpos");
    // SPEC §3.1 worked example, mode ooo: θ ≈ (−27.83°, −32.40°, −43.99°).
    for (i, want) in [-27.83f64, -32.40, -43.99].iter().enumerate() {
        assert!((qpos[2 * i].to_degrees() - want).abs() < 0.006, "{qpos:?}");
    }
    assert_eq!(root.child("option").nums("timestep"), vec![1e-3]);
    // No temporary file is left beside the output.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1);
}

#[test]
fn cli_pose_mode_and_timestep_options() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.xml");
    let out = rrs3()
        .args([
            "export-mjcf",
            "--out",
            path.to_str().unwrap(),
            "--z",
            "1.0",
            "--psi-x",
            "-5",
            "--psi-y=8",
            "--mode",
            "ioi",
            "--timestep",
            "0.0005",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let root = parse_xml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(root.child("option").nums("timestep"), vec![5e-4]);
    let mut connects = Vec::new();
    root.all("connect", &mut connects);
    assert_eq!(connects[0].nums("solref")[0], 1e-3);
    let m = Model::default();
    let pose = Pose::new(&m, 1.0, (-5f64).to_radians(), 8f64.to_radians()).unwrap();
    let ik = inverse_kinematics_mode(&m, &pose, "ioi".parse().unwrap()).unwrap();
    let qpos = root.child("keyframe").child("key").nums("qpos");
    assert_eq!(qpos.as_slice(), keyframe_qpos(&pose, &ik).as_slice());
}

#[test]
fn cli_errors_are_one_line_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.xml");
    for args in [
        vec!["--z", "3"],
        vec!["--timestep", "-1"],
        vec!["--mode", "oxo"],
    ] {
        let out = rrs3()
            .args(["export-mjcf", "--out", path.to_str().unwrap()])
            .args(&args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!path.exists());
    }
}

#[test]
fn cli_help_documents_the_angle_mapping() {
    let out = rrs3().args(["export-mjcf", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("phi_i - theta_i") && text.contains("external_force"),
        "{text}"
    );
}

/// With an `[actuator]` section the three actuated hinges carry armature = N² J_m, damping = b
/// and frictionloss = f_c, the elbows nothing; without it no hinge has these attributes (the
/// default class sets them to 0).
#[test]
fn the_drives_are_armature_damping_and_friction_loss_of_the_actuated_hinges() {
    let drive = rrs3::actuator::Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.2e-4,
        viscous: 2.0,
        coulomb: 5.0,
        ..Default::default()
    };
    let model = Model::default().with_actuator(Some(drive)).unwrap();
    for (m, with) in [(&model, true), (&Model::default(), false)] {
        let pose = Pose::new(m, 0.9, 0.1, -0.05).unwrap();
        let ik = inverse_kinematics_mode(m, &pose, WorkingMode::OOO).unwrap();
        let xml = export_mjcf(m, &pose, &ik, &MjcfOptions::default()).unwrap();
        let root = parse_xml(&xml).unwrap();
        let mut joints = Vec::new();
        root.child("worldbody").all("joint", &mut joints);
        let mut actuated = 0;
        for j in joints {
            let name = j.attr("name").unwrap();
            if with && name.starts_with("theta_") {
                actuated += 1;
                assert!((j.nums("armature")[0] - 1.2).abs() < 1e-12, "{name}");
                assert_eq!(j.nums("damping"), vec![2.0]);
                assert_eq!(j.nums("frictionloss"), vec![5.0]);
            } else {
                for key in ["armature", "damping", "frictionloss"] {
                    assert!(j.attr(key).is_none(), "{name} {key}");
                }
            }
        }
        assert_eq!(actuated, if with { 3 } else { 0 });
    }
}
