//! Export of the mechanism as a MuJoCo MJCF model (SPEC §5), for the cross-check with the
//! `mujoco` Python package (`scripts/mujoco_check.py`).
//!
//! # Structure of the exported model
//!
//! ```text
//! worldbody
//! ├── lower_link_i   (i = 1, 2, 3) at B_i, frame Z(α_i); hinge theta_i about local y
//! │   └── upper_link_i at (l1, 0, 0);                     hinge elbow_i about local y
//! │       └── site sphere_leg_i at (l2, 0, 0)              (leg side of sphere joint i)
//! └── platform       free joint, body frame = O7-uvw
//!     ├── sites sphere_platform_i at (p cos α_i, p sin α_i, 0), site o7 at the origin
//!     └── payload    (if the model has one) welded: no joint
//! equality: connect sphere_i: site1 = sphere_leg_i, site2 = sphere_platform_i
//! actuator: motor_i on hinge theta_i, gear 1, unlimited control
//! ```
//!
//! # Frames and the joint-angle mapping
//!
//! The world frame is the base frame O0-xyz (z up). The frame of lower link i is Z(α_i)
//! rotated, placed at B_i: local x is the horizontal radial direction of leg i, local y the
//! joint axis Z(α_i)·(0, 1, 0) = [`Model::joint_axis`], local z up. A hinge about local y
//! turning by q maps local x to (cos q, 0, −sin q): a positive angle points the link down,
//! exactly as θ in SPEC §2.1, so
//!
//! ```text
//!   qpos(theta_i) = θ_i,     E_i = B_i + Z(α_i)·(l1 cos θ_i, 0, −l1 sin θ_i).
//! ```
//!
//! The upper link's frame is the lower link's frame moved to the elbow (l1, 0, 0) and turned by
//! the elbow hinge, again about local y (the same world direction). Its orientation in the
//! world is Z(α_i)·Y(θ_i)·Y(q) = Z(α_i)·Y(θ_i + q), so the absolute upper-link angle is
//! φ_i = θ_i + q, i.e.
//!
//! ```text
//!   qpos(elbow_i) = φ_i − θ_i   (wrapped to (−π, π]),   S_i = E_i + Z(α_i)·(l2 cos φ_i, 0, −l2 sin φ_i).
//! ```
//!
//! The platform's free-joint qpos is (O7, quaternion of R = X(ψx)·Y(ψy)·Z(ψz)) with the
//! quaternion in MuJoCo's order (w, x, y, z). Its qvel is (Ȯ7 in the world frame, ω in the
//! platform frame uvw): MuJoCo's convention for free joints.
//!
//! # Inertia
//!
//! Masses and inertias are given explicitly by `<inertial>` elements, which MuJoCo uses as
//! they are (`inertiafromgeom="false"`; the visual geoms carry no mass). Leg links: mass m at
//! (d, 0, 0) of the link frame, principal axes along the link frame, with
//! `diaginertia = (I/10, I, I)`: the moment about the joint-axis direction y is the model's I
//! (about the centre of mass, SPEC §2.1). The other two are not given by the model and cannot
//! matter: a leg link's angular velocity and acceleration are always along the fixed direction
//! y, a principal axis, so Euler's equations I_c ω̇ + ω × (I_c ω) = I ω̇ ŷ involve no other
//! moment (the check script verifies that MuJoCo's torques do not move when they change).
//! They are chosen as those of a slender body, I about the other transverse axis and I/10
//! about the long axis, which satisfies the triangle inequality of principal moments. Platform and
//! payload: mass at (0, 0, offset) along w with their principal moments along u, v, w.
//!
//! # Loads and solver settings
//!
//! Gravity is `0 0 −g`. The constant external force at O7 (base frame) cannot be written as a
//! static MJCF element: it is stored as `<custom><numeric name="external_force" data="Fx Fy
//! Fz"/>` and applied by the check script through `xfrc_applied` of the platform body, with
//! the moment (O7 − COM) × F that moves it from the body's centre of mass to O7. No contacts
//! (`<flag contact="disable"/>` and `contype = conaffinity = 0` on every geom), no joint
//! damping, armature, friction loss or limits, except that with an `[actuator]` section the
//! three actuated hinges `theta_i` carry the drives: `armature` = N² J_m (the reflected rotor
//! inertia), `damping` = b and `frictionloss` = f_c (MuJoCo's friction loss is a soft
//! constraint, not an exact f_c sign(θ̇)). The `connect` constraints are MuJoCo's soft
//! constraints; they are made as stiff as MuJoCo allows: `solref = (timeconst, dampratio)`
//! from [`MjcfOptions`] and `solimp = (d, d, 0.001, 0.5, 2)` with impedance d close to 1.

use std::fmt::Write as _;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use thiserror::Error;

use crate::error::KinematicsError;
use crate::kinematics::inverse::{inverse_kinematics_mode, wrap_angle, WorkingMode};
use crate::model::{Link, Model, PlatformBody, ALPHA};
use crate::pose::Pose;
use crate::state::JointConfiguration;

/// Number of generalized position coordinates of the exported model: 6 hinges + a free joint
/// (3 position + 4 quaternion).
pub const NQ: usize = 13;

/// The ratio of a leg link's moment about its long axis to its given moment I (see the module
/// documentation: it does not enter the dynamics).
pub const AXIAL_INERTIA_RATIO: f64 = 0.1;

/// Settings of the exported model's simulation options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MjcfOptions {
    /// Integration time step (s).
    pub timestep: f64,
    /// solref[0] of the connect constraints: the time constant of their stabilisation (s).
    /// MuJoCo raises it to 2·timestep unless that is disabled.
    pub constraint_timeconst: f64,
    /// solref[1]: damping ratio of the constraint stabilisation (1 = critical).
    pub constraint_dampratio: f64,
    /// solimp[0] = solimp[1]: constraint impedance d ∈ (0, 1); MuJoCo clamps it to 0.9999.
    /// The constraint force reaches the fraction d of a hard constraint's.
    pub constraint_impedance: f64,
}

impl Default for MjcfOptions {
    /// 1 ms steps, constraints stabilised with time constant 2 ms (the smallest MuJoCo accepts
    /// at this step), critical damping and impedance 0.9999 (MuJoCo's maximum).
    fn default() -> Self {
        MjcfOptions {
            timestep: 1e-3,
            constraint_timeconst: 2e-3,
            constraint_dampratio: 1.0,
            constraint_impedance: 0.9999,
        }
    }
}

/// Why an MJCF model could not be written.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MjcfError {
    /// The keyframe pose cannot be assembled.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// An option is out of range.
    #[error("MJCF option {name} = {value} {why}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
}

impl MjcfOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), MjcfError> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(MjcfError::BadOption {
                    name,
                    value,
                    why: "must be a finite number > 0",
                })
            }
        };
        positive("timestep", self.timestep)?;
        positive("constraint_timeconst", self.constraint_timeconst)?;
        positive("constraint_dampratio", self.constraint_dampratio)?;
        let d = self.constraint_impedance;
        if !(d > 0.0 && d < 1.0) {
            return Err(MjcfError::BadOption {
                name: "constraint_impedance",
                value: d,
                why: "must lie strictly between 0 and 1",
            });
        }
        Ok(())
    }
}

/// The keyframe qpos of a pose and its joint angles, in the exported model's order:
/// (θ_1, φ_1 − θ_1, θ_2, φ_2 − θ_2, θ_3, φ_3 − θ_3, O7x, O7y, O7z, qw, qx, qy, qz)
/// (rad, m, unit quaternion of R).
pub fn keyframe_qpos(pose: &Pose, joints: &JointConfiguration) -> [f64; NQ] {
    let mut q = [0.0; NQ];
    for i in 0..3 {
        q[2 * i] = joints.theta[i];
        q[2 * i + 1] = wrap_angle(joints.phi[i] - joints.theta[i]);
    }
    q[6..9].copy_from_slice(pose.o7.as_slice());
    let quat = rotation_quaternion(pose);
    q[9..13].copy_from_slice(&quat);
    q
}

/// The unit quaternion (w, x, y, z) of the platform rotation R, with w ≥ 0.
fn rotation_quaternion(pose: &Pose) -> [f64; 4] {
    let rot = Rotation3::from_matrix_unchecked(pose.rotation);
    let uq = UnitQuaternion::from_rotation_matrix(&rot);
    let (w, v) = (uq.w, uq.imag());
    let s = if w < 0.0 { -1.0 } else { 1.0 };
    [s * w, s * v.x, s * v.y, s * v.z]
}

/// Formats a number so that it reads back to the same f64 (shortest round-trip form).
fn num(x: f64) -> String {
    // Debug formatting is the shortest representation that parses back exactly and switches
    // to exponent notation for very large or small magnitudes.
    let s = format!("{x:?}");
    if s == "-0.0" {
        "0".to_string()
    } else {
        s
    }
}

fn nums(xs: &[f64]) -> String {
    xs.iter().map(|&x| num(x)).collect::<Vec<_>>().join(" ")
}

/// The MJCF model of the 3-RRS `model` with its keyframe `ik_pose` at `pose` assembled in the
/// joint angles `joints` (which must be an inverse-kinematics solution of `pose`).
pub fn export_mjcf(
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
    options: &MjcfOptions,
) -> Result<String, MjcfError> {
    options.validate()?;
    let mut x = String::new();
    write_mjcf(&mut x, model, pose, joints, options).expect("writing to a String cannot fail");
    Ok(x)
}

/// The MJCF model with its keyframe at the task pose x = (O7z, ψx, ψy) (m, rad, rad) in
/// working mode `mode` (inverse kinematics of SPEC §3.1).
pub fn export_mjcf_at(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
    options: &MjcfOptions,
) -> Result<String, MjcfError> {
    let pose = Pose::new(model, z, psi_x, psi_y)?;
    let joints = inverse_kinematics_mode(model, &pose, mode)?;
    export_mjcf(model, &pose, &joints, options)
}

/// Visual radius of the leg links' capsules (m); geoms carry no mass.
const LINK_RADIUS: f64 = 0.025;

fn link_inertial(x: &mut String, indent: &str, link: &Link) -> std::fmt::Result {
    writeln!(
        x,
        "{indent}<inertial pos=\"{} 0 0\" mass=\"{}\" diaginertia=\"{}\"/>",
        num(link.com_distance),
        num(link.mass),
        nums(&[
            AXIAL_INERTIA_RATIO * link.inertia,
            link.inertia,
            link.inertia
        ])
    )
}

/// A platform body's inertial: `diaginertia` when its inertia is diagonal in uvw, else
/// `fullinertia` (MuJoCo's order Ixx Iyy Izz Ixy Ixz Iyz, the order of `inertia_full`).
fn platform_inertial(x: &mut String, indent: &str, body: &PlatformBody) -> std::fmt::Result {
    let i = crate::platform_body::inertia_elements(&body.inertia_uvw());
    let (key, values) = if i[3] == 0.0 && i[4] == 0.0 && i[5] == 0.0 {
        ("diaginertia", &i[..3])
    } else {
        ("fullinertia", &i[..])
    };
    writeln!(
        x,
        "{indent}<inertial pos=\"{}\" mass=\"{}\" {key}=\"{}\"/>",
        nums(body.com_uvw().as_slice()),
        num(body.mass),
        nums(values)
    )
}

fn write_mjcf(
    x: &mut String,
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
    o: &MjcfOptions,
) -> std::fmt::Result {
    let (l1, l2, p, b) = (model.l1(), model.l2(), model.p(), model.b());
    let qpos = keyframe_qpos(pose, joints);
    let f = model.external_force();
    let d = o.constraint_impedance;
    let solref = nums(&[o.constraint_timeconst, o.constraint_dampratio]);
    let solimp = nums(&[d, d, 0.001, 0.5, 2.0]);
    let mode = joints.mode.to_string();

    writeln!(x, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>")?;
    writeln!(
        x,
        "<!-- 3-RRS parallel manipulator written by rrs3 {} (SPEC §5).",
        env!("CARGO_PKG_VERSION")
    )?;
    writeln!(
        x,
        "     World frame = base frame O0-xyz, z up. Units: m, kg, s, rad."
    )?;
    writeln!(
        x,
        "     qpos(theta_i) = theta_i; qpos(elbow_i) = phi_i - theta_i (phi absolute);"
    )?;
    writeln!(
        x,
        "     platform free joint: qpos = (O7, quat of R = X(psi_x) Y(psi_y) Z(psi_z)), qvel = (dO7/dt world, omega in uvw)."
    )?;
    writeln!(
        x,
        "     Leg links: diaginertia = (I/10 along the link, I about the joint axis, I); only I enters the dynamics."
    )?;
    writeln!(
        x,
        "     The external force (custom numeric external_force, N, world frame) acts at site o7: apply it with xfrc_applied. -->"
    )?;
    writeln!(x, "<mujoco model=\"rrs3\">")?;
    writeln!(
        x,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>"
    )?;
    writeln!(
        x,
        "  <option timestep=\"{}\" gravity=\"0 0 {}\" integrator=\"RK4\" jacobian=\"dense\" cone=\"elliptic\" solver=\"Newton\" iterations=\"100\" tolerance=\"1e-12\">",
        num(o.timestep),
        num(-model.gravity())
    )?;
    writeln!(x, "    <flag contact=\"disable\"/>")?;
    writeln!(x, "  </option>")?;
    writeln!(x, "  <default>")?;
    writeln!(
        x,
        "    <joint damping=\"0\" armature=\"0\" frictionloss=\"0\" stiffness=\"0\" limited=\"false\"/>"
    )?;
    writeln!(
        x,
        "    <geom contype=\"0\" conaffinity=\"0\" group=\"1\" rgba=\"0.6 0.65 0.7 1\"/>"
    )?;
    writeln!(x, "    <site size=\"0.012\" rgba=\"0.9 0.3 0.2 1\"/>")?;
    writeln!(x, "  </default>")?;
    writeln!(x, "  <custom>")?;
    writeln!(
        x,
        "    <numeric name=\"external_force\" size=\"3\" data=\"{}\"/>",
        nums(f.as_slice())
    )?;
    writeln!(x, "    <text name=\"external_force_site\" data=\"o7\"/>")?;
    writeln!(x, "    <text name=\"working_mode\" data=\"{mode}\"/>")?;
    writeln!(x, "  </custom>")?;
    writeln!(x, "  <worldbody>")?;
    writeln!(
        x,
        "    <geom name=\"base\" type=\"cylinder\" size=\"{} 0.005\" pos=\"0 0 -0.005\" rgba=\"0.3 0.3 0.35 1\"/>",
        num(b)
    )?;
    for (i, &alpha) in ALPHA.iter().enumerate() {
        let n = i + 1;
        let bi = model.base_joint(i);
        let half = 0.5 * alpha;
        writeln!(
            x,
            "    <body name=\"lower_link_{n}\" pos=\"{}\" quat=\"{}\">",
            nums(bi.as_slice()),
            nums(&[half.cos(), 0.0, 0.0, half.sin()])
        )?;
        match model.actuator() {
            None => writeln!(
                x,
                "      <joint name=\"theta_{n}\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 1 0\"/>"
            )?,
            Some(a) => writeln!(
                x,
                "      <joint name=\"theta_{n}\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 1 0\" armature=\"{}\" damping=\"{}\" frictionloss=\"{}\"/>",
                num(a.reflected_inertia()),
                num(a.viscous),
                num(a.coulomb)
            )?,
        }
        link_inertial(x, "      ", model.lower_link())?;
        writeln!(
            x,
            "      <geom name=\"lower_link_{n}\" type=\"capsule\" fromto=\"0 0 0 {} 0 0\" size=\"{}\"/>",
            num(l1),
            num(LINK_RADIUS)
        )?;
        writeln!(
            x,
            "      <body name=\"upper_link_{n}\" pos=\"{} 0 0\">",
            num(l1)
        )?;
        writeln!(
            x,
            "        <joint name=\"elbow_{n}\" type=\"hinge\" pos=\"0 0 0\" axis=\"0 1 0\"/>"
        )?;
        link_inertial(x, "        ", model.upper_link())?;
        writeln!(
            x,
            "        <geom name=\"upper_link_{n}\" type=\"capsule\" fromto=\"0 0 0 {} 0 0\" size=\"{}\" rgba=\"0.45 0.55 0.75 1\"/>",
            num(l2),
            num(0.8 * LINK_RADIUS)
        )?;
        writeln!(
            x,
            "        <site name=\"sphere_leg_{n}\" pos=\"{} 0 0\"/>",
            num(l2)
        )?;
        writeln!(x, "      </body>")?;
        writeln!(x, "    </body>")?;
    }
    writeln!(
        x,
        "    <body name=\"platform\" pos=\"{}\" quat=\"{}\">",
        nums(&qpos[6..9]),
        nums(&qpos[9..13])
    )?;
    writeln!(x, "      <freejoint name=\"platform\"/>")?;
    platform_inertial(x, "      ", model.platform())?;
    writeln!(
        x,
        "      <geom name=\"platform\" type=\"cylinder\" size=\"{} 0.01\" rgba=\"0.8 0.7 0.4 0.8\"/>",
        num(p)
    )?;
    writeln!(x, "      <site name=\"o7\" pos=\"0 0 0\"/>")?;
    for i in 0..3 {
        let c: Vector3<f64> = model.platform_joint(i);
        writeln!(
            x,
            "      <site name=\"sphere_platform_{}\" pos=\"{}\"/>",
            i + 1,
            nums(c.as_slice())
        )?;
    }
    if let Some(payload) = model.payload() {
        writeln!(x, "      <body name=\"payload\">")?;
        platform_inertial(x, "        ", payload)?;
        let c = payload.com_uvw();
        let h = c.z.abs().max(0.02);
        writeln!(
            x,
            "        <geom name=\"payload\" type=\"box\" pos=\"{}\" size=\"{} {} {}\" rgba=\"0.5 0.7 0.5 0.8\"/>",
            nums(c.as_slice()),
            num(0.4 * p),
            num(0.4 * p),
            num(0.5 * h)
        )?;
        writeln!(x, "      </body>")?;
    }
    writeln!(x, "    </body>")?;
    writeln!(x, "  </worldbody>")?;
    writeln!(x, "  <equality>")?;
    for n in 1..=3 {
        writeln!(
            x,
            "    <connect name=\"sphere_{n}\" site1=\"sphere_leg_{n}\" site2=\"sphere_platform_{n}\" solref=\"{solref}\" solimp=\"{solimp}\"/>"
        )?;
    }
    writeln!(x, "  </equality>")?;
    writeln!(x, "  <actuator>")?;
    for n in 1..=3 {
        writeln!(
            x,
            "    <motor name=\"motor_{n}\" joint=\"theta_{n}\" gear=\"1\" ctrllimited=\"false\"/>"
        )?;
    }
    writeln!(x, "  </actuator>")?;
    writeln!(x, "  <keyframe>")?;
    writeln!(
        x,
        "    <key name=\"ik_pose\" qpos=\"{}\" qvel=\"{}\"/>",
        nums(&qpos),
        nums(&[0.0; 12])
    )?;
    writeln!(x, "  </keyframe>")?;
    writeln!(x, "</mujoco>")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for v in [0.9, -0.1, 1e-20, 123456789.125, -0.0, 2.0 / 3.0] {
            let back: f64 = num(v).parse().unwrap();
            assert_eq!(back, v);
        }
    }

    #[test]
    fn quaternion_is_unit_and_reproduces_r() {
        let m = Model::default();
        let pose = Pose::new(&m, 0.9, -0.3, 0.4).unwrap();
        let [w, a, b, c] = rotation_quaternion(&pose);
        assert!((w * w + a * a + b * b + c * c - 1.0).abs() < 1e-15);
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, a, b, c))
            .to_rotation_matrix();
        assert!((r.matrix() - pose.rotation).amax() < 1e-15);
    }

    #[test]
    fn bad_options_are_rejected() {
        let m = Model::default();
        let opts = MjcfOptions {
            constraint_impedance: 1.0,
            ..MjcfOptions::default()
        };
        let e = export_mjcf_at(&m, 0.9, 0.0, 0.0, WorkingMode::OOO, &opts).unwrap_err();
        assert!(e.to_string().contains("constraint_impedance"), "{e}");
    }
}
