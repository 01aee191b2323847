//! What a pose is measured by (reachability, limit margins, singularity measures,
//! conditioning, speed ratios, static torques) and whether it is *usable*.
//!
//! - **Limit margins** (signed, rad; positive inside, negative outside, the minimum over the
//!   legs): θ_i against `limits.theta` = min(θ_i − lo, hi − θ_i); the elbow angle
//!   wrap(φ_i − θ_i) against `limits.elbow` likewise (angles wrapped to (−π, π]); the
//!   spherical joint angle against `limits.sphere_cone`: cone − ∠(S_i→E_i, socket axis).
//! - **Serial / parallel**: the measures of [`crate::kinematics::singularity`].
//! - **Conditioning**: 1/κ(Ĵ) of Ĵ = J_θ·diag(1, 1/p, 1/p) (θ̇ = J_θ ẋ, rotations as rim
//!   speeds p·ψ̇); **speed ratios**: σ_max(Ĵ) and σ_min(Ĵ), actuator rate per unit rim speed
//!   (rad/m).
//! - **Static torques**: virtual-work inverse dynamics at ẋ = ẍ = 0 (gravity of every body,
//!   payload included, and the external load) (N·m).
//! - **Usable**: reachable, inside every limit (margins ≥ 0), serial ≥ `min_serial` and
//!   parallel ≥ `min_parallel`.

use nalgebra::{Matrix3, RowVector3, Vector3};

use super::kernel::{
    tilt_usable_certified, tilt_usable_decision, usable_decision, Decision, RayCertificate, MARGIN,
};
use super::WorkspaceError;
use crate::dynamics::virtual_work;
use crate::kinematics::inverse::{
    configuration_of_mode, solve_leg, solve_leg_cos_sin, JointCosSin, LegCosSin, LegSolutions,
};
use crate::kinematics::singularity::SingularityMeasures;
use crate::kinematics::velocity::{
    point_jacobian, KinematicState, LegConstraints, PlatformFrame, CLOSURE_MARGIN,
};
use crate::limits::SphereAxis;
use crate::model::{Model, LEG_DIRECTIONS};
use crate::orientation::tilt_azimuth;
use crate::pose::{leg_plane_coordinates, Pose};
use crate::state::{JointConfiguration, WorkingMode};
use crate::KinematicsError;

/// The thresholds of the usable flag (the same as the trajectory check's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Smallest serial measure min |sin(φ_i − θ_i)| of a usable pose (default 0.2).
    pub min_serial: f64,
    /// Smallest parallel measure 1/κ(Â) of a usable pose (default 0.05).
    pub min_parallel: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_serial: 0.2,
            min_parallel: 0.05,
        }
    }
}

/// The index of each limit in [`PoseMeasures::margins`].
pub const LIMIT_NAMES: [&str; 3] = ["theta", "elbow", "sphere_cone"];

/// Every measure of one pose. Undefined values (unreachable poses, absent limits) are NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseMeasures {
    /// O7z (m), ψx, ψy (rad).
    pub z: f64,
    /// ψx (rad).
    pub psi_x: f64,
    /// ψy (rad).
    pub psi_y: f64,
    /// Tilt of the platform normal (rad).
    pub tilt: f64,
    /// Azimuth of the platform normal (rad).
    pub azimuth: f64,
    /// Whether every leg reaches its sphere centre.
    pub reachable: bool,
    /// The first leg (1-based) that cannot reach; 0 when reachable.
    pub unreachable_leg: usize,
    /// Reachable, inside every limit and above both singularity thresholds.
    pub usable: bool,
    /// Serial measure min |sin(φ_i − θ_i)|.
    pub serial: f64,
    /// Parallel measure 1/κ(A·diag(1, 1/p, 1/p)).
    pub parallel: f64,
    /// 1/κ(Ĵ), Ĵ = J_θ·diag(1, 1/p, 1/p).
    pub conditioning: f64,
    /// σ_max(Ĵ) (rad/m).
    pub speed_ratio_max: f64,
    /// σ_min(Ĵ) (rad/m).
    pub speed_ratio_min: f64,
    /// Signed margins of the θ, elbow and sphere-cone limits (rad), worst leg; NaN if absent.
    pub margins: [f64; 3],
    /// The leg (1-based) of each margin; 0 when absent.
    pub margin_legs: [usize; 3],
    /// Static actuator torques τ_i (N·m).
    pub tau_static: [f64; 3],
    /// det Â / (‖Â₁‖‖Â₂‖‖Â₃‖) ∈ [−1, 1], Â = A·diag(1, 1/p, 1/p): its zero set is the parallel
    /// singularity locus.
    pub det_a: f64,
    /// Per leg, the normalised IK discriminant sin²β = (R² − C²)/(4 l1 l2)² ·(…) written as
    /// (l1 + l2 − d)(l2 − l1 + d)(l1 − l2 + d)(l1 + l2 + d)/(2 l1 l2)²: positive inside the
    /// leg's reach, zero where it is stretched or folded, negative outside.
    pub leg_reach: [f64; 3],
}

impl PoseMeasures {
    /// A pose with nothing defined yet.
    pub const UNDEFINED: PoseMeasures = PoseMeasures {
        z: f64::NAN,
        psi_x: f64::NAN,
        psi_y: f64::NAN,
        tilt: f64::NAN,
        azimuth: f64::NAN,
        reachable: false,
        unreachable_leg: 0,
        usable: false,
        serial: f64::NAN,
        parallel: f64::NAN,
        conditioning: f64::NAN,
        speed_ratio_max: f64::NAN,
        speed_ratio_min: f64::NAN,
        margins: [f64::NAN; 3],
        margin_legs: [0; 3],
        tau_static: [f64::NAN; 3],
        det_a: f64::NAN,
        leg_reach: [f64::NAN; 3],
    };
}

/// A joint limit broken at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitBreach {
    /// "theta", "elbow" or "sphere_cone".
    pub limit: &'static str,
    /// The leg (1-based).
    pub leg: usize,
    /// The joint angle there (rad): θ_i, wrap(φ_i − θ_i) or the spherical joint angle.
    pub value: f64,
    /// The allowed range [lo, hi] (rad); [0, cone] for the cone.
    pub range: [f64; 2],
}

/// The position-level part shared by the fast usable check and the full measures.
#[derive(Debug, Clone, Copy)]
struct Core {
    joints: Option<JointConfiguration>,
    unreachable_leg: usize,
    leg_reach: [f64; 3],
    /// min over legs of |sin(φ_i − θ_i)| from the IK triangle.
    elbow_sine: f64,
}

/// Evaluates poses of one model and working mode against its limits and thresholds. Built once
/// (it resolves the home pose and the socket axes); every evaluation is allocation-free.
#[derive(Debug, Clone)]
pub struct Evaluator<'m> {
    model: &'m Model,
    mode: WorkingMode,
    thresholds: Thresholds,
    theta: Option<[f64; 2]>,
    elbow: Option<[f64; 2]>,
    cone: Option<f64>,
    /// Socket axis of each leg in its platform corner frame (radial, tangential, normal).
    axis: [[f64; 3]; 3],
    home: [f64; 3],
}

impl<'m> Evaluator<'m> {
    /// The evaluator of `model` in `mode`: its home pose is the model's `home` key or, without
    /// one, the computed home of [`super::home_pose`] (found with the cone limit left out
    /// when the socket axis is `"home"`, since that axis is defined by the home pose). Fails
    /// when the home pose is not usable.
    pub fn new(
        model: &'m Model,
        mode: WorkingMode,
        thresholds: Thresholds,
    ) -> Result<Evaluator<'m>, WorkspaceError> {
        for (what, v) in [
            ("min_serial", thresholds.min_serial),
            ("min_parallel", thresholds.min_parallel),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(WorkspaceError::BadInput {
                    what,
                    value: v,
                    why: "must be a number in [0, 1]",
                });
            }
        }
        let limits = model.limits();
        let mut ev = Evaluator {
            model,
            mode,
            thresholds,
            theta: limits.theta,
            elbow: limits.elbow,
            cone: None,
            axis: [[0.0, 0.0, 1.0]; 3],
            home: [0.0; 3],
        };
        let home = match model.home() {
            Some(h) => h,
            None => {
                if limits.axis() == SphereAxis::Home {
                    super::capacity::home_pose(&ev)?
                } else {
                    let mut with_cone = ev.clone();
                    with_cone.set_axis(limits.sphere_cone, limits.axis(), [0.0; 3])?;
                    super::capacity::home_pose(&with_cone)?
                }
            }
        };
        ev.set_axis(limits.sphere_cone, limits.axis(), home)?;
        ev.home = home;
        let m = ev.measure(home[0], home[1], home[2]);
        if !m.usable {
            return Err(WorkspaceError::HomeNotUsable {
                z: home[0],
                psi_x: home[1],
                psi_y: home[2],
                mode: mode.to_string(),
                why: ev.why_not_usable(&m),
            });
        }
        Ok(ev)
    }

    /// An evaluator for limit checks only (no thresholds, no usability check of the home):
    /// the home pose is resolved only when the cone limit uses the `"home"` socket axis.
    pub fn limits_only(
        model: &'m Model,
        mode: WorkingMode,
    ) -> Result<Evaluator<'m>, WorkspaceError> {
        let limits = model.limits();
        let mut ev = Evaluator {
            model,
            mode,
            thresholds: Thresholds {
                min_serial: 0.0,
                min_parallel: 0.0,
            },
            theta: limits.theta,
            elbow: limits.elbow,
            cone: None,
            axis: [[0.0, 0.0, 1.0]; 3],
            home: model.home().unwrap_or([0.0; 3]),
        };
        let home = match (limits.sphere_cone, limits.axis(), model.home()) {
            (Some(_), SphereAxis::Home, None) => {
                let h = super::capacity::home_pose(&Evaluator::new_unchecked(model, mode))?;
                ev.home = h;
                h
            }
            _ => ev.home,
        };
        ev.set_axis(limits.sphere_cone, limits.axis(), home)?;
        Ok(ev)
    }

    /// An evaluator with the default thresholds, the θ and elbow limits and no cone limit.
    fn new_unchecked(model: &'m Model, mode: WorkingMode) -> Evaluator<'m> {
        let limits = model.limits();
        Evaluator {
            model,
            mode,
            thresholds: Thresholds::default(),
            theta: limits.theta,
            elbow: limits.elbow,
            cone: None,
            axis: [[0.0, 0.0, 1.0]; 3],
            home: [0.0; 3],
        }
    }

    /// The first joint limit broken by a pose and its joint angles (legs 1, 2, 3 in order,
    /// θ before elbow before cone), or `None` when every limit holds.
    #[must_use]
    pub fn limit_breach(&self, pose: &Pose, joints: &JointConfiguration) -> Option<LimitBreach> {
        for i in 0..3 {
            let theta = crate::kinematics::inverse::wrap_angle(joints.theta[i]);
            if let Some([lo, hi]) = self.theta {
                if theta < lo || theta > hi {
                    return Some(LimitBreach {
                        limit: "theta",
                        leg: i + 1,
                        value: theta,
                        range: [lo, hi],
                    });
                }
            }
            if let Some([lo, hi]) = self.elbow {
                let e = crate::kinematics::inverse::wrap_angle(joints.phi[i] - joints.theta[i]);
                if e < lo || e > hi {
                    return Some(LimitBreach {
                        limit: "elbow",
                        leg: i + 1,
                        value: e,
                        range: [lo, hi],
                    });
                }
            }
            if let Some(cone) = self.cone {
                let a = self.sphere_angle(pose, joints, i);
                if a > cone {
                    return Some(LimitBreach {
                        limit: "sphere_cone",
                        leg: i + 1,
                        value: a,
                        range: [0.0, cone],
                    });
                }
            }
        }
        None
    }

    fn set_axis(
        &mut self,
        cone: Option<f64>,
        axis: SphereAxis,
        home: [f64; 3],
    ) -> Result<(), WorkspaceError> {
        self.cone = cone;
        self.axis = match axis {
            SphereAxis::Corner(a) => [a; 3],
            SphereAxis::Home => {
                let pose = Pose::new(self.model, home[0], home[1], home[2])?;
                let core = self.core(&pose);
                let Some(joints) = core.joints else {
                    return Err(WorkspaceError::HomeNotUsable {
                        z: home[0],
                        psi_x: home[1],
                        psi_y: home[2],
                        mode: self.mode.to_string(),
                        why: format!("leg {} cannot reach", core.unreachable_leg),
                    });
                };
                std::array::from_fn(|i| {
                    let u = Self::link_direction(&joints, i);
                    let (rad, tan, w) = corner_frame(&pose, i);
                    [u.dot(&rad), u.dot(&tan), u.dot(&w)]
                })
            }
        };
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }
    /// The working mode.
    pub fn mode(&self) -> WorkingMode {
        self.mode
    }
    /// The thresholds of the usable flag.
    pub fn thresholds(&self) -> Thresholds {
        self.thresholds
    }
    /// The home pose [O7z, ψx, ψy] (m, rad, rad) in use.
    pub fn home(&self) -> [f64; 3] {
        self.home
    }
    /// The socket axis of each leg in its platform corner frame (unit; radial, tangential,
    /// normal), as resolved from the model (meaningful when the cone limit is set).
    pub fn socket_axes(&self) -> [[f64; 3]; 3] {
        self.axis
    }
    /// Whether each limit (θ, elbow, cone) is set.
    pub fn has_limits(&self) -> [bool; 3] {
        [
            self.theta.is_some(),
            self.elbow.is_some(),
            self.cone.is_some(),
        ]
    }

    /// Unit direction of the upper link of leg i, from S_i towards E_i (base frame).
    fn link_direction(joints: &JointConfiguration, i: usize) -> Vector3<f64> {
        let (c, s) = LEG_DIRECTIONS[i];
        let (sp, cp) = joints.phi[i].sin_cos();
        // S − E = l2 e(φ), e(φ) = cos φ·u_i − sin φ·ẑ.
        -Vector3::new(cp * c, cp * s, -sp)
    }

    fn core(&self, pose: &Pose) -> Core {
        let model = self.model;
        let s = pose.sphere_centres();
        let leg_reach = leg_reach_of(model, &s);
        let mut legs = [LegSolutions::default(); 3];
        let mut elbow_sine = f64::INFINITY;
        for (i, s_i) in s.iter().enumerate() {
            match solve_leg(model, i, s_i) {
                Ok(leg) => {
                    elbow_sine = elbow_sine.min(leg.elbow_sine);
                    legs[i] = leg;
                }
                Err(KinematicsError::OutOfReach { leg, .. }) => {
                    return Core {
                        joints: None,
                        unreachable_leg: leg,
                        leg_reach,
                        elbow_sine: 0.0,
                    }
                }
                Err(_) => {
                    return Core {
                        joints: None,
                        unreachable_leg: i + 1,
                        leg_reach,
                        elbow_sine: 0.0,
                    }
                }
            }
        }
        Core {
            joints: Some(configuration_of_mode(&legs, self.mode)),
            unreachable_leg: 0,
            leg_reach,
            elbow_sine,
        }
    }

    /// Signed margins (rad) of the three limits and their worst legs; NaN / 0 where absent.
    fn margins(&self, pose: &Pose, joints: &JointConfiguration) -> ([f64; 3], [usize; 3]) {
        let mut m = [f64::NAN; 3];
        let mut legs = [0usize; 3];
        let mut take = |k: usize, v: f64, leg: usize| {
            if m[k].is_nan() || v < m[k] {
                m[k] = v;
                legs[k] = leg + 1;
            }
        };
        for i in 0..3 {
            let theta = crate::kinematics::inverse::wrap_angle(joints.theta[i]);
            if let Some([lo, hi]) = self.theta {
                take(0, (theta - lo).min(hi - theta), i);
            }
            if let Some([lo, hi]) = self.elbow {
                let e = crate::kinematics::inverse::wrap_angle(joints.phi[i] - joints.theta[i]);
                take(1, (e - lo).min(hi - e), i);
            }
            if let Some(cone) = self.cone {
                take(2, cone - self.sphere_angle(pose, joints, i), i);
            }
        }
        (m, legs)
    }

    /// The spherical joint angle of leg i (rad): between the upper link (S_i → E_i) and the
    /// socket axis fixed in the platform.
    fn sphere_angle(&self, pose: &Pose, joints: &JointConfiguration, i: usize) -> f64 {
        let u = Self::link_direction(joints, i);
        let (rad, tan, w) = corner_frame(pose, i);
        let [ar, at, an] = self.axis[i];
        let axis = rad * ar + tan * at + w * an;
        u.cross(&axis).norm().atan2(u.dot(&axis))
    }

    fn usable_of(&self, serial: f64, parallel: f64, margins: &[f64; 3]) -> bool {
        serial >= self.thresholds.min_serial
            && parallel >= self.thresholds.min_parallel
            && !margins.iter().any(|m| *m < 0.0)
    }

    /// Whether the pose (O7z, ψx, ψy) (m, rad, rad) is usable: the fast check (no Jacobian of
    /// the task map, no torques) with exactly the decision of [`Evaluator::measure`].
    ///
    /// Without joint limits the fast kernel of [`super::kernel`] decides wherever it is clear
    /// of the thresholds; the reference test ([`Evaluator::usable_reference`]) decides the
    /// rest, so the answer is always the reference one.
    #[must_use]
    pub fn usable(&self, z: f64, psi_x: f64, psi_y: f64) -> bool {
        if self.theta.is_none() && self.elbow.is_none() && self.cone.is_none() {
            match usable_decision(self.model, z, psi_x, psi_y, self.mode, &self.thresholds) {
                Decision::Usable => return true,
                Decision::Unusable => return false,
                Decision::Undecided => {}
            }
        }
        self.usable_reference(z, psi_x, psi_y)
    }

    /// Whether the orientation of tilt t and azimuth a (rad) at height z (m) is usable: the
    /// answer of [`Evaluator::usable`] at [`psi_of_tilt`](crate::orientation::psi_of_tilt)(t, a),
    /// without its trigonometry when the model has no joint limits (see
    /// [`super::kernel::tilt_kernel`]).
    #[must_use]
    pub fn usable_tilt(&self, z: f64, tilt: f64, azimuth: f64) -> bool {
        self.usable_tilt_with(z, tilt, azimuth, azimuth.sin_cos())
    }

    /// [`Evaluator::usable_tilt`] given (sin a, cos a) of the azimuth a as well (along a ray).
    #[must_use]
    pub fn usable_tilt_with(
        &self,
        z: f64,
        tilt: f64,
        azimuth: f64,
        sc_azimuth: (f64, f64),
    ) -> bool {
        if self.theta.is_none() && self.elbow.is_none() && self.cone.is_none() {
            match tilt_usable_decision(
                self.model,
                z,
                tilt.sin_cos(),
                sc_azimuth,
                self.mode,
                &self.thresholds,
            ) {
                Decision::Usable => return true,
                Decision::Unusable => return false,
                Decision::Undecided => {}
            }
        }
        let (px, py) = crate::orientation::psi_of_tilt(tilt, azimuth);
        self.usable_reference(z, px, py)
    }

    /// [`Evaluator::usable_tilt_with`] and a length h ≥ 0 (rad) such that every tilt in
    /// [tilt, tilt + h] of the ray is usable too, certified by `cert`
    /// ([`super::kernel::RayCertificate`]); h = 0 for a model with joint limits, without a
    /// certificate, or where the fast kernel did not decide.
    #[must_use]
    pub fn usable_tilt_ahead(
        &self,
        z: f64,
        tilt: f64,
        azimuth: f64,
        sc_azimuth: (f64, f64),
        cert: Option<&RayCertificate>,
    ) -> (bool, f64) {
        if let (true, Some(cert)) = (
            self.theta.is_none() && self.elbow.is_none() && self.cone.is_none(),
            cert,
        ) {
            match tilt_usable_certified(
                self.model,
                z,
                tilt,
                sc_azimuth,
                self.mode,
                &self.thresholds,
                cert,
            ) {
                (Decision::Usable, h) => return (true, h),
                (Decision::Unusable, _) => return (false, 0.0),
                (Decision::Undecided, _) => {}
            }
            let (px, py) = crate::orientation::psi_of_tilt(tilt, azimuth);
            return (self.usable_reference(z, px, py), 0.0);
        }
        (self.usable_tilt_with(z, tilt, azimuth, sc_azimuth), 0.0)
    }

    /// The certificate of this evaluator's tilt rays: `None` for a model with joint limits.
    #[must_use]
    pub fn ray_certificate(&self) -> Option<RayCertificate> {
        if self.theta.is_none() && self.elbow.is_none() && self.cone.is_none() {
            RayCertificate::new(self.model, &self.thresholds)
        } else {
            None
        }
    }

    /// The reference usable test: `solve_leg`, the limit margins and
    /// `SingularityMeasures`, with exactly the decision of [`Evaluator::measure`].
    #[must_use]
    pub fn usable_reference(&self, z: f64, psi_x: f64, psi_y: f64) -> bool {
        let Ok(pose) = Pose::new(self.model, z, psi_x, psi_y) else {
            return false;
        };
        let core = self.core(&pose);
        let Some(joints) = core.joints else {
            return false;
        };
        // Cheap rejections first, each decided with a margin far above rounding so that the
        // answer is the one of the full test below: a leg's elbow sine (the serial measure
        // up to rounding), then the limits.
        if core.elbow_sine < self.thresholds.min_serial - 1e-9 {
            return false;
        }
        let (m, _) = self.margins(&pose, &joints);
        if m.iter().any(|v| *v < 0.0) {
            return false;
        }
        let c = LegConstraints::new(self.model, &pose, &joints);
        let sm = SingularityMeasures::from_constraints(self.model, &c);
        self.usable_of(sm.serial, sm.parallel, &m)
    }

    /// Normalised det Â (see [`PoseMeasures::det_a`]) at a pose; NaN when unreachable.
    #[must_use]
    pub fn det_a(&self, z: f64, psi_x: f64, psi_y: f64) -> f64 {
        let Ok(pose) = Pose::new(self.model, z, psi_x, psi_y) else {
            return f64::NAN;
        };
        let core = self.core(&pose);
        match core.joints {
            Some(joints) => normalised_det(
                self.model,
                &LegConstraints::new(self.model, &pose, &joints).a,
            ),
            None => f64::NAN,
        }
    }

    /// The normalised IK discriminants of the three legs (see [`PoseMeasures::leg_reach`]);
    /// NaN when the pose does not exist.
    #[must_use]
    pub fn leg_reach(&self, z: f64, psi_x: f64, psi_y: f64) -> [f64; 3] {
        match Pose::new(self.model, z, psi_x, psi_y) {
            Ok(pose) => self.core(&pose).leg_reach,
            Err(_) => [f64::NAN; 3],
        }
    }

    /// Every measure of the pose (O7z, ψx, ψy) (m, rad, rad), by the trigonometry-free path of
    /// the maps (see [`Evaluator::measure_into`]).
    #[must_use]
    pub fn measure(&self, z: f64, psi_x: f64, psi_y: f64) -> PoseMeasures {
        let mut out = PoseMeasures::UNDEFINED;
        self.measure_into(z, psi_x, psi_y, &mut out);
        out
    }

    /// [`Evaluator::measure`] written in place: the map cell of the pose, by the map's
    /// four-lane kernel on this one cell (`WorkspaceMap` cells equal it bit for bit). Equal to the reference
    /// [`Evaluator::measure_reference_into`] in reachability, the failing leg, the leg reaches,
    /// tilt, azimuth, the limit margins and their legs (bit for bit) and the usable flag; the
    /// singularity measures, det Â, conditioning, speed ratios and static torques agree with it
    /// to round-off (≤ 1e-13 relative, tested), since they are built from the cosines and sines
    /// of the circle intersection instead of those of the joint angles.
    pub fn measure_into(&self, z: f64, psi_x: f64, psi_y: f64, out: &mut PoseMeasures) {
        let (x, y) = (GridAngle::new(psi_x), GridAngle::new(psi_y));
        let sum = x.cos + y.cos;
        if !(z.is_finite() && psi_x.is_finite() && psi_y.is_finite()) || sum <= 1e-9 {
            self.measure_reference_into(z, psi_x, psi_y, out);
            return;
        }
        let pose = Pose::from_sin_cos(self.model, z, (psi_x, x.sin_cos), (psi_y, y.sin_cos), sum);
        // The map's kernel on a group of one cell, so that the map cells equal it bit for bit.
        super::lanes::measure_row(super::lanes::RowJob {
            ev: self,
            z,
            x: &x,
            ys: std::slice::from_ref(&y),
            orient: &[tilt_azimuth_of(&pose)],
            out: std::slice::from_mut(out),
        });
    }

    /// The limit margins and their legs (see [`PoseMeasures::margins`]) at a node of a map
    /// grid, bit for bit those of the reference; `None` where a leg cannot reach.
    pub(crate) fn node_margins(
        &self,
        z: f64,
        x: &GridAngle,
        y: &GridAngle,
    ) -> Option<([f64; 3], [usize; 3])> {
        let pose = Pose::from_sin_cos(
            self.model,
            z,
            (x.psi, x.sin_cos),
            (y.psi, y.sin_cos),
            x.cos + y.cos,
        );
        let s = pose.sphere_centres();
        let mut legs = [LegSolutions::default(); 3];
        for (i, (leg, s_i)) in legs.iter_mut().zip(&s).enumerate() {
            *leg = solve_leg_cos_sin(self.model, i, s_i).ok()?.angles();
        }
        Some(self.margins(&pose, &configuration_of_mode(&legs, self.mode)))
    }

    /// The reference measures of the pose (O7z, ψx, ψy) (m, rad, rad): the joint angles of
    /// `solve_leg`, the kinematic state and the generalized loads of the dynamics layer.
    #[must_use]
    pub fn measure_reference(&self, z: f64, psi_x: f64, psi_y: f64) -> PoseMeasures {
        let mut out = PoseMeasures::UNDEFINED;
        self.measure_reference_into(z, psi_x, psi_y, &mut out);
        out
    }

    /// [`Evaluator::measure_reference`] written in place.
    pub fn measure_reference_into(&self, z: f64, psi_x: f64, psi_y: f64, out: &mut PoseMeasures) {
        *out = PoseMeasures::UNDEFINED;
        (out.z, out.psi_x, out.psi_y) = (z, psi_x, psi_y);
        let Ok(pose) = Pose::new(self.model, z, psi_x, psi_y) else {
            (out.tilt, out.azimuth) = tilt_azimuth(psi_x, psi_y);
            out.unreachable_leg = 1;
            return;
        };
        (out.tilt, out.azimuth) = tilt_azimuth_of(&pose);
        let core = self.core(&pose);
        out.leg_reach = core.leg_reach;
        let Some(joints) = core.joints else {
            out.unreachable_leg = core.unreachable_leg;
            return;
        };
        out.reachable = true;
        let ks = KinematicState::new(self.model, &pose, &joints, &Vector3::zeros()).ok();
        // The state's leg closure is computed by the same operations as LegConstraints::new.
        let c = match &ks {
            Some(ks) => ks.constraints,
            None => LegConstraints::new(self.model, &pose, &joints),
        };
        let sm = SingularityMeasures::from_constraints(self.model, &c);
        out.serial = sm.serial;
        out.parallel = sm.parallel;
        out.det_a = normalised_det(self.model, &c.a);
        (out.margins, out.margin_legs) = self.margins(&pose, &joints);
        out.usable = self.usable_of(sm.serial, sm.parallel, &out.margins);
        if let Some(ks) = ks {
            let p = self.model.p();
            let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
            let (smax, smin) = extreme_singular_values(&(ks.theta.j * scale));
            out.speed_ratio_max = smax;
            out.speed_ratio_min = smin;
            out.conditioning = if smax > 0.0 && smax.is_finite() {
                smin / smax
            } else {
                0.0
            };
            let rhs = virtual_work::generalized_loads(self.model, &ks, &Vector3::zeros());
            out.tau_static = static_torques(&ks.theta.j, &rhs);
        }
    }

    /// The scalar cell path: the cells the four-lane kernel of the maps (`super::lanes`)
    /// leaves to it. [`Evaluator::measure_into`] at a node of a map grid, with the trigonometry of its
    /// angles and its tilt and azimuth given (they depend on the orientation only, so a map
    /// computes them once for every height). No trigonometric function of the joint angles:
    ///
    /// - each leg by the intersection of its two circles ([`solve_leg_cos_sin`]: cos θ, sin θ,
    ///   cos φ, sin φ, its reach decided as `solve_leg` decides it, with the same errors), the
    ///   leg reaches by the formula of the reference;
    /// - the joint angles (the atan2 of `solve_leg`, bit for bit) only where a joint limit is
    ///   set, for the margins, which are then those of the reference bit for bit;
    /// - the first-order maps of the kinematic state (A, B, J_θ, J_φ) from those cosines and
    ///   sines, and the static torques by virtual work at ẋ = ẍ = 0: the gravity load of each
    ///   link, (m g)·(∂p_G/∂x) = (m g · e′)(d J_θ) (lower) and the same with l1 J_θ and d2 J_φ
    ///   (upper), with no velocity terms (they vanish at rest), then the platform bodies and the
    ///   external load;
    /// - the 3×3 singular values in the closed form of the characteristic cubic.
    ///
    /// The reference ([`Evaluator::measure_reference_into`]) measures the cell instead where a
    /// decision could depend on round-off: a leg's elbow sine below 1e-6 (the state's serial
    /// check), or the serial or parallel measure within 1e-9 of its usable threshold. So
    /// reachability and the usable flag are always the reference ones.
    pub(crate) fn measure_node(
        &self,
        z: f64,
        x: &GridAngle,
        y: &GridAngle,
        (tilt, azimuth): (f64, f64),
        out: &mut PoseMeasures,
    ) {
        let model = self.model;
        let sum = x.cos + y.cos;
        if !z.is_finite() || sum <= 1e-9 {
            self.measure_reference_into(z, x.psi, y.psi, out);
            return;
        }
        *out = PoseMeasures::UNDEFINED;
        (out.z, out.psi_x, out.psi_y) = (z, x.psi, y.psi);
        (out.tilt, out.azimuth) = (tilt, azimuth);
        let pose = Pose::from_sin_cos(model, z, (x.psi, x.sin_cos), (y.psi, y.sin_cos), sum);
        let s = pose.sphere_centres();
        out.leg_reach = leg_reach_of(model, &s);
        let mut legs = [LegCosSin::default(); 3];
        for (i, (leg, s_i)) in legs.iter_mut().zip(&s).enumerate() {
            match solve_leg_cos_sin(model, i, s_i) {
                Ok(l) if l.elbow_sine >= CLOSURE_MARGIN => *leg = l,
                Ok(_) => {
                    // Near a serial singularity: the state's check decides (reference).
                    self.measure_reference_into(z, x.psi, y.psi, out);
                    return;
                }
                Err(KinematicsError::OutOfReach { leg, .. }) => {
                    out.unreachable_leg = leg;
                    return;
                }
                Err(_) => {
                    out.unreachable_leg = i + 1;
                    return;
                }
            }
        }
        out.reachable = true;
        let trig = JointCosSin::of_mode(&legs, self.mode).leg_trig();
        let frame = PlatformFrame::from_sin_cos(model, &pose, x.sin_cos, y.sin_cos);
        let (l1, l2) = (model.l1(), model.l2());
        let (d1, d2) = (
            model.lower_link().com_distance,
            model.upper_link().com_distance,
        );
        let (j_omega, _, j_o7) = frame.jacobians(model.p());
        let mut c = LegConstraints {
            a: Matrix3::zeros(),
            b: Vector3::zeros(),
        };
        let mut j_theta = Matrix3::zeros();
        let g = Vector3::new(0.0, 0.0, -model.gravity());
        let (lower_weight, upper_weight) =
            (model.lower_link().mass * g, model.upper_link().mass * g);
        let mut rhs = j_o7.transpose() * model.external_force();
        for (i, leg) in trig.iter().enumerate() {
            let j_s = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
            let a_i: RowVector3<f64> = leg.e_phi.transpose() * j_s;
            let b_i = l1 * leg.sin_pt;
            c.a.set_row(i, &a_i);
            c.b[i] = b_i;
            let jt = a_i / b_i;
            let jp = (leg.de_phi.transpose() * j_s - jt * (l1 * leg.cos_pt)) / l2;
            j_theta.set_row(i, &jt);
            // Lower link: p_G = B + d1 e(θ); upper: p_G = B + l1 e(θ) + d2 e(φ).
            let w_theta =
                d1 * leg.de_theta.dot(&lower_weight) + l1 * leg.de_theta.dot(&upper_weight);
            let w_phi = d2 * leg.de_phi.dot(&upper_weight);
            rhs += (jt * w_theta + jp * w_phi).transpose();
        }
        let p = model.p();
        let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
        let serial = c.b.iter().fold(f64::INFINITY, |m, b| m.min((b / l1).abs()));
        let (Some((a1, a3)), Some((smax, smin))) = (
            well_separated_singular_values(&(c.a * scale)),
            well_separated_singular_values(&(j_theta * scale)),
        ) else {
            self.measure_reference_into(z, x.psi, y.psi, out);
            return;
        };
        let parallel = (a3 / a1).clamp(0.0, 1.0);
        let th = &self.thresholds;
        if (serial - th.min_serial).abs() < MARGIN || (parallel - th.min_parallel).abs() < MARGIN {
            self.measure_reference_into(z, x.psi, y.psi, out);
            return;
        }
        out.serial = serial;
        out.parallel = parallel;
        out.det_a = normalised_det(model, &c.a);
        if self.theta.is_some() || self.elbow.is_some() || self.cone.is_some() {
            let angles = legs.map(|l| l.angles());
            let joints = configuration_of_mode(&angles, self.mode);
            (out.margins, out.margin_legs) = self.margins(&pose, &joints);
        }
        out.usable = self.usable_of(serial, parallel, &out.margins);
        out.speed_ratio_max = smax;
        out.speed_ratio_min = smin;
        out.conditioning = if smax > 0.0 && smax.is_finite() {
            smin / smax
        } else {
            0.0
        };
        for body in model.platform_bodies() {
            let c = body.com_uvw();
            let q = frame.u * c.x + frame.v * c.y + frame.w * c.z;
            let j_v = point_jacobian(&j_o7, &j_omega, &q);
            rhs += j_v.transpose() * (body.mass * g);
        }
        out.tau_static = static_torques(&j_theta, &rhs);
    }

    /// Why a measured pose is not usable, in words (empty when it is).
    pub fn why_not_usable(&self, m: &PoseMeasures) -> String {
        if !m.reachable {
            return format!("leg {} cannot reach", m.unreachable_leg);
        }
        let mut why = Vec::new();
        if m.serial.is_nan() || m.serial < self.thresholds.min_serial {
            why.push(format!(
                "serial measure {:.4} < {}",
                m.serial, self.thresholds.min_serial
            ));
        }
        if m.parallel.is_nan() || m.parallel < self.thresholds.min_parallel {
            why.push(format!(
                "parallel measure {:.4} < {}",
                m.parallel, self.thresholds.min_parallel
            ));
        }
        for (k, name) in LIMIT_NAMES.iter().enumerate() {
            if m.margins[k] < 0.0 {
                why.push(format!(
                    "leg {} outside the {name} limit by {:.6} rad",
                    m.margin_legs[k], -m.margins[k]
                ));
            }
        }
        why.join(", ")
    }
}

/// Tilt and azimuth (rad) of a pose from w = R e_z (the formulas of
/// [`crate::orientation::tilt_azimuth`]); they depend on the orientation only.
#[must_use]
pub fn tilt_azimuth_of(pose: &Pose) -> (f64, f64) {
    let w = pose.rotation.column(2);
    let horizontal = (w.x * w.x + w.y * w.y).sqrt();
    let tilt = horizontal.atan2(w.z);
    let azimuth = if horizontal == 0.0 {
        0.0
    } else {
        w.y.atan2(w.x)
    };
    (tilt, azimuth)
}

/// The normalised IK discriminant of each leg (see [`PoseMeasures::leg_reach`]) for the
/// sphere centres `s` (m, base frame).
fn leg_reach_of(model: &Model, s: &[Vector3<f64>; 3]) -> [f64; 3] {
    let (l1, l2) = (model.l1(), model.l2());
    let norm = 1.0 / (2.0 * l1 * l2).powi(2);
    std::array::from_fn(|i| {
        let (rho, z) = leg_plane_coordinates(model, i, &s[i]);
        let d = (rho * rho + z * z).sqrt();
        (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d) * norm
    })
}

/// One value ψ of a map grid (rad) with its trigonometry as [`Pose::new`] computes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridAngle {
    /// ψ (rad).
    pub psi: f64,
    /// `psi.sin_cos()`.
    pub sin_cos: (f64, f64),
    /// `psi.cos()`.
    pub cos: f64,
}

impl GridAngle {
    /// The grid value ψ (rad).
    #[must_use]
    pub fn new(psi: f64) -> GridAngle {
        GridAngle {
            psi,
            sin_cos: psi.sin_cos(),
            cos: psi.cos(),
        }
    }
}

/// The static torques τ (N·m) from J_θᵀ τ = −rhs (as `virtual_work::torques`), solved by the
/// adjugate of the 3×3 J_θᵀ rather than a pivoted LU: equal to round-off, no error path to
/// build. NaN where J_θ is singular or the result is not finite.
fn static_torques(j_theta: &Matrix3<f64>, rhs: &Vector3<f64>) -> [f64; 3] {
    let jt = j_theta.transpose();
    let det = jt.determinant();
    if det != 0.0 && det.is_finite() {
        let c0 = jt.column(1).cross(&jt.column(2));
        let c1 = jt.column(2).cross(&jt.column(0));
        let c2 = jt.column(0).cross(&jt.column(1));
        // Rows of the inverse are the cross products over det.
        let tau = -Vector3::new(c0.dot(rhs), c1.dot(rhs), c2.dot(rhs)) / det;
        if tau.iter().all(|t| t.is_finite()) {
            return [tau.x, tau.y, tau.z];
        }
    }
    [f64::NAN; 3]
}

/// The platform corner frame of leg i: R·(cos α_i, sin α_i, 0), R·(−sin α_i, cos α_i, 0), w.
fn corner_frame(pose: &Pose, i: usize) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (c, s) = LEG_DIRECTIONS[i];
    let r = &pose.rotation;
    (
        r * Vector3::new(c, s, 0.0),
        r * Vector3::new(-s, c, 0.0),
        r.column(2).into_owned(),
    )
}

/// det Â / (‖Â₁‖‖Â₂‖‖Â₃‖) with Â = A·diag(1, 1/p, 1/p) (Hadamard's bound makes it ≤ 1 in size).
fn normalised_det(model: &Model, a: &Matrix3<f64>) -> f64 {
    let p = model.p();
    let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
    let ah = a * scale;
    let rows: f64 = (0..3).map(|i| ah.row(i).norm()).product();
    if rows > 0.0 {
        ah.determinant() / rows
    } else {
        0.0
    }
}

/// The eigenvalues of MᵀM for a 3×3 M by the trigonometric solution of its characteristic
/// cubic (λ2 from the trace).
enum Cubic {
    /// MᵀM is zero or not finite.
    Undefined,
    /// MᵀM is a multiple q of the identity (to 1e-15).
    Isotropic(f64),
    /// λ1 ≥ λ2 ≥ λ3 (λ2 clamped at 0).
    Roots(f64, f64, f64),
}

fn cubic(m: &Matrix3<f64>) -> Cubic {
    let g = m.transpose() * m;
    let q = g.trace() / 3.0;
    let off = g[(0, 1)].powi(2) + g[(0, 2)].powi(2) + g[(1, 2)].powi(2);
    let dev =
        (g[(0, 0)] - q).powi(2) + (g[(1, 1)] - q).powi(2) + (g[(2, 2)] - q).powi(2) + 2.0 * off;
    let pp = (dev / 6.0).sqrt();
    if !(q.is_finite() && pp.is_finite()) || q <= 0.0 {
        return Cubic::Undefined;
    }
    if pp <= 1e-15 * q {
        return Cubic::Isotropic(q);
    }
    let b = (g - Matrix3::identity() * q) / pp;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let angle = r.acos() / 3.0;
    let l1 = q + 2.0 * pp * angle.cos();
    let l3 = q + 2.0 * pp * (angle + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = (3.0 * q - l1 - l3).max(0.0);
    Cubic::Roots(l1, l2, l3)
}

/// (σ_max, σ_min) from the larger two eigenvalues of MᵀM, σ_min from σ1σ2σ3 = |det M|.
fn extremes_of(m: &Matrix3<f64>, l1: f64, l2: f64) -> (f64, f64) {
    let s1 = l1.sqrt();
    let s12 = (l1 * l2).sqrt();
    let s3 = if s12 > 0.0 {
        m.determinant().abs() / s12
    } else {
        0.0
    };
    (s1, s3.min(s1))
}

/// (σ_max, σ_min) of a 3×3 matrix in closed form: the largest two eigenvalues of MᵀM from the
/// trigonometric solution of its characteristic cubic, σ_min from σ1σ2σ3 = |det M| (accurate
/// near singularity, where the smallest eigenvalue would lose its digits).
#[must_use]
pub fn extreme_singular_values(m: &Matrix3<f64>) -> (f64, f64) {
    match cubic(m) {
        Cubic::Undefined => (f64::NAN, f64::NAN),
        Cubic::Isotropic(q) => {
            let s = q.sqrt();
            (s, s)
        }
        Cubic::Roots(l1, l2, _) => extremes_of(m, l1, l2),
    }
}

/// Smallest relative separation λ1 − λ2, λ2 − λ3 (and smallest λ2), as fractions of λ1, at
/// which [`well_separated_singular_values`] answers.
pub(crate) const SEPARATION: f64 = 1e-3;

/// [`extreme_singular_values`] where its closed form is well conditioned: `None` where two
/// eigenvalues of MᵀM lie within [`SEPARATION`]·λ1 of each other (the cubic's double roots, at
/// which its solution moves by the square root of a change of its coefficients) or λ2 is
/// below it (where λ2 = 3q − λ1 − λ3 cancels). Elsewhere a relative change δ of M moves the
/// result by a small multiple of δ/[`SEPARATION`].
fn well_separated_singular_values(m: &Matrix3<f64>) -> Option<(f64, f64)> {
    match cubic(m) {
        Cubic::Roots(l1, l2, l3)
            if l1 - l2 >= SEPARATION * l1
                && l2 - l3 >= SEPARATION * l1
                && l2 >= SEPARATION * l1 =>
        {
            Some(extremes_of(m, l1, l2))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_values_match_the_svd() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..2000 {
            let mut m = Matrix3::from_fn(|_, _| 3.0 * next());
            if k % 3 == 0 {
                let svd = m.svd(true, true);
                let mut s = svd.singular_values;
                s[2] *= 10f64.powi(-(k % 10));
                m = svd.u.unwrap() * Matrix3::from_diagonal(&s) * svd.v_t.unwrap();
            }
            let sv = m.singular_values();
            let (smax, smin) = extreme_singular_values(&m);
            assert!((smax - sv.max()).abs() <= 1e-12 * sv.max(), "{smax} {sv}");
            assert!(
                (smin - sv.min()).abs() <= 1e-10 * sv.max().max(1e-300),
                "{smin} {sv}"
            );
        }
    }
}
