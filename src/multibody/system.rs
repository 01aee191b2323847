//! The mechanism as a whole: bodies, joints, drivers, actuators and loads ([`System`],
//! immutable once built), its state ([`State`]), the per-call scratch space ([`Workspace`]),
//! and the assembly of the equations of motion (SPEC §5).
//!
//! # Assembly
//!
//! `System::evaluate` stacks, for the joints in order and then for the prescribed drivers in
//! the order given, the residuals Φ, the Jacobian J (one [`Row`] per equation scattered into
//! the columns (v, ω) of its parent and child) and the quadratic terms, so that
//!
//! ```text
//!   J v = −Φ_t,     J a = γ = −quad + s̈   (s̈ only on driver rows)
//! ```
//!
//! `System::dynamics_terms` forms, per body k, the block M_k = diag(m_k·1, I_w,k) of the
//! mass matrix and the generalized applied force
//!
//! ```text
//!   f_k = ( m_k g + Σ F,   Σ A × F + Σ ±τ h − ω_k × I_w,k ω_k )
//! ```
//!
//! (point forces F at offsets A = R s from the COM, actuator torques τ about the revolute axis
//! h, + on the child and − on the parent), the right-hand side of M a = f + Jᵀλ.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::body::{Body, BodyId, Placement};
use super::constraint_row::{BodyMotion, Row};
use super::driver::{
    body_driver_row, driver_body, is_angle, Actuator, Driver, Motion, PointForce, Prescribed,
};
use super::joint::{Joint, JointKind};
use super::MultibodyError;

/// Wraps an angle to (−π, π].
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// A rigid multibody mechanism, immutable once built (use [`SystemBuilder`]).
#[derive(Debug, Clone)]
pub struct System {
    pub(crate) bodies: Vec<Body>,
    /// I_b⁻¹ of every body, body frame.
    pub(crate) inv_inertia: Vec<Matrix3<f64>>,
    pub(crate) joints: Vec<Joint>,
    /// First row of each joint in the stacked constraint vector.
    pub(crate) joint_row_start: Vec<usize>,
    pub(crate) joint_rows: usize,
    pub(crate) drivers: Vec<Driver>,
    pub(crate) actuators: Vec<Actuator>,
    pub(crate) forces: Vec<PointForce>,
    pub(crate) gravity: Vector3<f64>,
}

/// Builds a [`System`] part by part; [`SystemBuilder::build`] validates it.
#[derive(Debug, Clone)]
pub struct SystemBuilder {
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    drivers: Vec<Driver>,
    actuators: Vec<Actuator>,
    forces: Vec<PointForce>,
    gravity: Vector3<f64>,
}

impl SystemBuilder {
    /// An empty mechanism under the uniform gravity field `gravity` (m/s², base frame), e.g.
    /// (0, 0, −9.81).
    pub fn new(gravity: Vector3<f64>) -> SystemBuilder {
        SystemBuilder {
            bodies: Vec::new(),
            joints: Vec::new(),
            drivers: Vec::new(),
            actuators: Vec::new(),
            forces: Vec::new(),
            gravity,
        }
    }
    /// Adds a body; returns its id.
    pub fn add_body(&mut self, body: Body) -> BodyId {
        self.bodies.push(body);
        BodyId::Body(self.bodies.len() - 1)
    }
    /// Adds a joint; returns its index.
    pub fn add_joint(&mut self, joint: Joint) -> usize {
        self.joints.push(joint);
        self.joints.len() - 1
    }
    /// Adds a driver (a coordinate that calls may prescribe); returns its index.
    pub fn add_driver(&mut self, driver: Driver) -> usize {
        self.drivers.push(driver);
        self.drivers.len() - 1
    }
    /// Adds a torque actuator on a revolute joint; returns its index (the position of its
    /// torque in the torque slices the solvers take).
    pub fn add_actuator(&mut self, actuator: Actuator) -> usize {
        self.actuators.push(actuator);
        self.actuators.len() - 1
    }
    /// Adds a constant point force; returns its index.
    pub fn add_force(&mut self, force: PointForce) -> usize {
        self.forces.push(force);
        self.forces.len() - 1
    }

    /// Validates and freezes the mechanism.
    pub fn build(self) -> Result<System, MultibodyError> {
        let invalid = |what: String, why: &str| MultibodyError::Invalid {
            what,
            why: why.to_string(),
        };
        let nb = self.bodies.len();
        if nb == 0 {
            return Err(invalid("system".into(), "has no bodies"));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(invalid("gravity".into(), "is not finite"));
        }
        let mut inv_inertia = Vec::with_capacity(nb);
        for (k, b) in self.bodies.iter().enumerate() {
            let what = format!("body {k} ({})", b.name);
            if !(b.mass.is_finite() && b.mass > 0.0) {
                return Err(invalid(what, "mass must be finite and > 0"));
            }
            let sym = (b.inertia - b.inertia.transpose()).abs().max();
            let chol = b.inertia.cholesky();
            if sym.is_nan() || sym > 1e-12 * b.inertia.abs().max() || chol.is_none() {
                return Err(invalid(what, "inertia must be symmetric positive definite"));
            }
            inv_inertia.push(chol.map(|c| c.inverse()).unwrap_or_else(Matrix3::identity));
        }
        let body_ok = |id: BodyId| match id {
            BodyId::Ground => true,
            BodyId::Body(k) => k < nb,
        };
        let mut joints = Vec::with_capacity(self.joints.len());
        let mut joint_row_start = Vec::with_capacity(self.joints.len());
        let mut rows = 0;
        for (j, joint) in self.joints.iter().enumerate() {
            let what = format!("joint {j} ({})", joint.name);
            if !body_ok(joint.parent) || !body_ok(joint.child) {
                return Err(invalid(what, "refers to a body that does not exist"));
            }
            if joint.parent == joint.child {
                return Err(invalid(what, "joins a body to itself"));
            }
            let normalised = joint
                .normalised()
                .map_err(|why| invalid(what.clone(), &why))?;
            joint_row_start.push(rows);
            rows += normalised.rows();
            joints.push(normalised);
        }
        let revolute = |j: usize| {
            joints
                .get(j)
                .is_some_and(|jt| matches!(jt.kind, JointKind::Revolute { .. }))
        };
        let mut drivers = Vec::with_capacity(self.drivers.len());
        for (d, driver) in self.drivers.iter().enumerate() {
            let what = format!("driver {d}");
            let mut driver = driver.clone();
            match &mut driver {
                Driver::JointAngle { joint } => {
                    if !revolute(*joint) {
                        return Err(invalid(what, "JointAngle needs a revolute joint"));
                    }
                }
                Driver::PointCoordinate {
                    body,
                    point,
                    direction,
                } => {
                    let n = direction.norm();
                    if *body >= nb
                        || !(n.is_finite() && n > 1e-12)
                        || !point.iter().all(|x| x.is_finite())
                    {
                        return Err(invalid(
                            what,
                            "needs an existing body, a finite point and a non-zero direction",
                        ));
                    }
                    *direction /= n;
                }
                Driver::EulerX { body } | Driver::EulerY { body } => {
                    if *body >= nb {
                        return Err(invalid(what, "refers to a body that does not exist"));
                    }
                }
            }
            drivers.push(driver);
        }
        for (a, act) in self.actuators.iter().enumerate() {
            if !revolute(act.joint) {
                return Err(invalid(format!("actuator {a}"), "needs a revolute joint"));
            }
        }
        for (f, force) in self.forces.iter().enumerate() {
            if force.body >= nb
                || !force
                    .force
                    .iter()
                    .chain(force.point.iter())
                    .all(|x| x.is_finite())
            {
                return Err(invalid(
                    format!("point force {f}"),
                    "needs an existing body and finite numbers",
                ));
            }
        }
        Ok(System {
            bodies: self.bodies,
            inv_inertia,
            joints,
            joint_row_start,
            joint_rows: rows,
            drivers,
            actuators: self.actuators,
            forces: self.forces,
            gravity: self.gravity,
        })
    }
}

/// Positions and velocities of every body.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Placement of each body (COM position, orientation), base frame.
    pub pos: Vec<Placement>,
    /// Velocity coordinates, body by body (v_k, ω_k) (m/s, rad/s, base frame); length 6·nb.
    pub vel: DVector<f64>,
}

impl State {
    /// All bodies at the identity placement, at rest.
    pub fn new(system: &System) -> State {
        State {
            pos: vec![Placement::identity(); system.bodies.len()],
            vel: DVector::zeros(system.n()),
        }
    }
}

/// Scratch space of the solvers, sized for one [`System`]. Its contents are meaningless between
/// calls: every result is returned through the caller's arguments.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) motion: Vec<BodyMotion>,
    pub(crate) inertia_w: Vec<Matrix3<f64>>,
    pub(crate) inv_inertia_w: Vec<Matrix3<f64>>,
    pub(crate) phi: DVector<f64>,
    pub(crate) quad: DVector<f64>,
    pub(crate) jac: DMatrix<f64>,
    pub(crate) lu: DMatrix<f64>,
    pub(crate) piv: Vec<usize>,
    pub(crate) rhs: DVector<f64>,
    pub(crate) force: DVector<f64>,
    /// M⁻¹ Jᵀ (n × rows).
    pub(crate) minv_jt: DMatrix<f64>,
    /// J M⁻¹ Jᵀ (rows × rows).
    pub(crate) schur: DMatrix<f64>,
    pub(crate) tmp_n: DVector<f64>,
    pub(crate) tmp_m: DVector<f64>,
}

impl Workspace {
    /// Scratch space for `system`.
    pub fn new(system: &System) -> Workspace {
        let n = system.n();
        let m = system.max_rows();
        let nb = system.bodies.len();
        Workspace {
            motion: vec![BodyMotion::ground(); nb],
            inertia_w: vec![Matrix3::zeros(); nb],
            inv_inertia_w: vec![Matrix3::zeros(); nb],
            phi: DVector::zeros(m),
            quad: DVector::zeros(m),
            jac: DMatrix::zeros(m, n),
            lu: DMatrix::zeros(n.max(m), n.max(m)),
            piv: vec![0; n.max(m)],
            rhs: DVector::zeros(n.max(m)),
            force: DVector::zeros(n),
            minv_jt: DMatrix::zeros(n, m),
            schur: DMatrix::zeros(m, m),
            tmp_n: DVector::zeros(n),
            tmp_m: DVector::zeros(m),
        }
    }
}

/// The motion of a body from a state (the ground is at rest).
pub(crate) fn motion_of(pos: &[Placement], vel: Option<&DVector<f64>>, id: BodyId) -> BodyMotion {
    match id {
        BodyId::Ground => BodyMotion::ground(),
        BodyId::Body(k) => {
            let (v, w) = vel
                .map(|v| {
                    (
                        Vector3::new(v[6 * k], v[6 * k + 1], v[6 * k + 2]),
                        Vector3::new(v[6 * k + 3], v[6 * k + 4], v[6 * k + 5]),
                    )
                })
                .unwrap_or_default();
            BodyMotion {
                r: pos[k].r,
                rot: pos[k].q.to_rotation_matrix().into_inner(),
                v,
                w,
            }
        }
    }
}

impl System {
    /// Number of velocity coordinates, 6 per body.
    pub fn n(&self) -> usize {
        6 * self.bodies.len()
    }
    /// Number of joint constraint equations.
    pub fn joint_rows(&self) -> usize {
        self.joint_rows
    }
    /// Most equations a call may stack: every joint and every driver.
    pub fn max_rows(&self) -> usize {
        self.joint_rows + self.drivers.len()
    }
    /// Degrees of freedom of the joints alone (n − joint equations; assumes they are independent).
    pub fn dof(&self) -> isize {
        self.n() as isize - self.joint_rows as isize
    }
    /// The bodies.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// The joints (axes and references normalised).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// The drivers.
    pub fn drivers(&self) -> &[Driver] {
        &self.drivers
    }
    /// The torque actuators.
    pub fn actuators(&self) -> &[Actuator] {
        &self.actuators
    }
    /// The point forces.
    pub fn forces(&self) -> &[PointForce] {
        &self.forces
    }
    /// Gravity (m/s², base frame).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// First row of joint `j` in the stacked constraint vector (and in multiplier vectors).
    pub fn joint_row_start(&self, j: usize) -> usize {
        self.joint_row_start[j]
    }

    fn motion(ws: &Workspace, id: BodyId) -> BodyMotion {
        match id {
            BodyId::Ground => BodyMotion::ground(),
            BodyId::Body(k) => ws.motion[k],
        }
    }

    /// The row of driver `d` at the body motions in `ws`.
    fn driver_row_ws(&self, ws: &Workspace, d: usize) -> (Row, BodyId, BodyId) {
        let driver = &self.drivers[d];
        match driver {
            Driver::JointAngle { joint } => {
                let jt = &self.joints[*joint];
                let p = Self::motion(ws, jt.parent);
                let c = Self::motion(ws, jt.child);
                let row = jt.angle_row(&p, &c).expect("validated: revolute");
                (row, jt.parent, jt.child)
            }
            _ => {
                let body = driver_body(driver).expect("body driver");
                let c = Self::motion(ws, body);
                let row = body_driver_row(driver, &c).expect("body driver");
                (row, BodyId::Ground, body)
            }
        }
    }

    fn scatter(jac: &mut DMatrix<f64>, i: usize, row: &Row, parent: BodyId, child: BodyId) {
        for (id, coef) in [(parent, &row.jp), (child, &row.jc)] {
            if let BodyId::Body(k) = id {
                for c in 0..6 {
                    jac[(i, 6 * k + c)] += coef[c];
                }
            }
        }
    }

    /// Fills `ws.motion` from the state.
    pub(crate) fn load_motion(
        &self,
        ws: &mut Workspace,
        pos: &[Placement],
        vel: Option<&DVector<f64>>,
    ) {
        for k in 0..self.bodies.len() {
            ws.motion[k] = motion_of(pos, vel, BodyId::Body(k));
        }
    }

    /// Stacks the residuals, Jacobian and quadratic terms of every joint and of the
    /// `prescribed` drivers into `ws.phi`, `ws.jac`, `ws.quad` (see the module docs); returns
    /// the number of equations. Without `vel` the quadratic terms are those of a state at rest.
    /// Driver residuals are q_d − s, wrapped to (−π, π] for angles.
    pub(crate) fn evaluate(
        &self,
        ws: &mut Workspace,
        pos: &[Placement],
        vel: Option<&DVector<f64>>,
        prescribed: &[Prescribed],
    ) -> usize {
        self.load_motion(ws, pos, vel);
        let m = self.joint_rows + prescribed.len();
        ws.jac.rows_mut(0, m).fill(0.0);
        for (j, joint) in self.joints.iter().enumerate() {
            let p = Self::motion(ws, joint.parent);
            let c = Self::motion(ws, joint.child);
            let (rows, count) = joint.constraint_rows(&p, &c);
            let start = self.joint_row_start[j];
            for (r, row) in rows.iter().take(count).enumerate() {
                ws.phi[start + r] = row.value;
                ws.quad[start + r] = row.quad;
                Self::scatter(&mut ws.jac, start + r, row, joint.parent, joint.child);
            }
        }
        for (k, pr) in prescribed.iter().enumerate() {
            let i = self.joint_rows + k;
            let (row, parent, child) = self.driver_row_ws(ws, pr.driver);
            let mut res = row.value - pr.motion.value;
            if is_angle(&self.drivers[pr.driver]) {
                res = wrap_angle(res);
            }
            ws.phi[i] = res;
            ws.quad[i] = row.quad;
            Self::scatter(&mut ws.jac, i, &row, parent, child);
        }
        m
    }

    /// Checks a prescribed-driver list against the system: indices exist, values finite.
    pub(crate) fn check_prescribed(&self, prescribed: &[Prescribed]) -> Result<(), MultibodyError> {
        if prescribed.len() > self.drivers.len() {
            return Err(MultibodyError::Invalid {
                what: "prescribed drivers".into(),
                why: "more than the system has".into(),
            });
        }
        for p in prescribed {
            if p.driver >= self.drivers.len() {
                return Err(MultibodyError::Invalid {
                    what: format!("prescribed driver {}", p.driver),
                    why: "does not exist".into(),
                });
            }
            let m = p.motion;
            if !(m.value.is_finite() && m.rate.is_finite() && m.accel.is_finite()) {
                return Err(MultibodyError::NotFinite {
                    what: "prescribed motion",
                });
            }
        }
        Ok(())
    }

    /// Fills the mass blocks (`ws.inertia_w`, `ws.inv_inertia_w`) and the generalized applied
    /// forces `ws.force` (see the module docs), from the body motions already in `ws`
    /// (call [`System::load_motion`] or [`System::evaluate`] with the velocities first).
    /// `torques[i]` is the torque of actuator i (N·m).
    pub(crate) fn dynamics_terms(&self, ws: &mut Workspace, torques: &[f64]) {
        self.mass_terms(ws);
        for (k, body) in self.bodies.iter().enumerate() {
            let bm = ws.motion[k];
            let iw = ws.inertia_w[k];
            // Newton: m g; Euler: −ω × I_w ω (the gyroscopic term moved to the right).
            let f = self.gravity * body.mass;
            let n = -bm.w.cross(&(iw * bm.w));
            ws.force.fixed_rows_mut::<3>(6 * k).copy_from(&f);
            ws.force.fixed_rows_mut::<3>(6 * k + 3).copy_from(&n);
        }
        for pf in &self.forces {
            let bm = ws.motion[pf.body];
            let a = bm.rot * pf.point;
            let k = pf.body;
            for c in 0..3 {
                ws.force[6 * k + c] += pf.force[c];
            }
            let n = a.cross(&pf.force);
            for c in 0..3 {
                ws.force[6 * k + 3 + c] += n[c];
            }
        }
        for (act, &tau) in self.actuators.iter().zip(torques) {
            let jt = &self.joints[act.joint];
            let p = Self::motion(ws, jt.parent);
            let h = jt.axis_world(&p).expect("validated: revolute");
            for (id, sign) in [(jt.child, 1.0), (jt.parent, -1.0)] {
                if let BodyId::Body(k) = id {
                    for c in 0..3 {
                        ws.force[6 * k + 3 + c] += sign * tau * h[c];
                    }
                }
            }
        }
    }

    /// Fills the mass blocks I_w = R I_b Rᵀ and I_w⁻¹ = R I_b⁻¹ Rᵀ from the orientations in `ws`.
    pub(crate) fn mass_terms(&self, ws: &mut Workspace) {
        for (k, body) in self.bodies.iter().enumerate() {
            let rot = ws.motion[k].rot;
            ws.inertia_w[k] = body.inertia_world(&rot);
            ws.inv_inertia_w[k] = rot * self.inv_inertia[k] * rot.transpose();
        }
    }

    /// Kinetic energy T = Σ ½ m v² + ½ ωᵀ I_w ω (J).
    pub fn kinetic_energy(&self, state: &State) -> f64 {
        self.bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let bm = motion_of(&state.pos, Some(&state.vel), BodyId::Body(k));
                let iw = b.inertia_world(&bm.rot);
                0.5 * b.mass * bm.v.norm_squared() + 0.5 * bm.w.dot(&(iw * bm.w))
            })
            .sum()
    }

    /// Gravitational potential energy V = −Σ m g·r (J; = Σ m g z for gravity (0, 0, −g)).
    pub fn potential_energy(&self, pos: &[Placement]) -> f64 {
        self.bodies
            .iter()
            .zip(pos)
            .map(|(b, p)| -b.mass * self.gravity.dot(&p.r))
            .sum()
    }

    /// The value, rate and (with `acc`) acceleration of driver `d`'s coordinate in a state,
    /// whether or not it is prescribed.
    pub fn driver_motion(&self, d: usize, state: &State, acc: Option<&DVector<f64>>) -> Motion {
        let driver = &self.drivers[d];
        let (row, parent, child) = match driver {
            Driver::JointAngle { joint } => {
                let jt = &self.joints[*joint];
                let p = motion_of(&state.pos, Some(&state.vel), jt.parent);
                let c = motion_of(&state.pos, Some(&state.vel), jt.child);
                (
                    jt.angle_row(&p, &c).expect("validated: revolute"),
                    jt.parent,
                    jt.child,
                )
            }
            _ => {
                let body = driver_body(driver).expect("body driver");
                let c = motion_of(&state.pos, Some(&state.vel), body);
                (
                    body_driver_row(driver, &c).expect("body driver"),
                    BodyId::Ground,
                    body,
                )
            }
        };
        let accel = acc.map_or(0.0, |a| {
            let mut s = row.quad;
            for (id, coef) in [(parent, &row.jp), (child, &row.jc)] {
                if let BodyId::Body(k) = id {
                    s += coef.dot(&a.fixed_rows::<6>(6 * k));
                }
            }
            s
        });
        Motion::new(row.value, row.rate, accel)
    }

    /// The largest joint constraint residual |Φ| of a configuration (m for the point equations,
    /// dimensionless for the axis equations).
    pub fn constraint_residual(&self, pos: &[Placement]) -> f64 {
        let mut worst = 0.0f64;
        for joint in &self.joints {
            let p = motion_of(pos, None, joint.parent);
            let c = motion_of(pos, None, joint.child);
            let (rows, count) = joint.constraint_rows(&p, &c);
            for row in rows.iter().take(count) {
                worst = worst.max(row.value.abs());
            }
        }
        worst
    }

    /// The largest joint velocity-constraint residual |J v| of a state (m/s, rad/s).
    pub fn velocity_residual(&self, state: &State) -> f64 {
        let mut worst = 0.0f64;
        for joint in &self.joints {
            let p = motion_of(&state.pos, Some(&state.vel), joint.parent);
            let c = motion_of(&state.pos, Some(&state.vel), joint.child);
            let (rows, count) = joint.constraint_rows(&p, &c);
            for row in rows.iter().take(count) {
                worst = worst.max(row.rate.abs());
            }
        }
        worst
    }
}
