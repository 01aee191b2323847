//! Joints: algebraic constraint equations between a parent and a child body.
//!
//! Points and directions are given in each body's own frame (origin at its COM; the ground's
//! frame is the base frame). With A_p = R_p s_p and A_c = R_c s_c the joint point's offsets
//! from the two centres of mass (base frame):
//!
//! - **Spherical** (3 equations): the two points coincide, Φ = (r_p + A_p) − (r_c + A_c) = 0,
//!   one [`Row::point_difference`] per base axis.
//! - **Revolute** (5 equations): the spherical equations, plus the child's axis h_c
//!   perpendicular to two parent-fixed unit vectors e1, e2 that span the plane normal to the
//!   parent's axis h_p: (R_p e1)·(R_c h_c) = 0, (R_p e2)·(R_c h_c) = 0 ([`Row::dot`]). Its
//!   coordinate is the angle of the child's reference vector x_c from the parent's x_p, positive
//!   about the axis: θ = atan2((R_c x_c)·(R_p y_p), (R_c x_c)·(R_p x_p)) with y_p = h_p × x_p.
//! - **Fixed** (6 equations): the spherical equations, plus alignment of the joint frames
//!   (X_p, Y_p, Z_p) = R_p F_p and (X_c, Y_c, Z_c) = R_c F_c: X_p·Y_c = Y_p·Z_c = Z_p·X_c = 0.
//!   For a small rotation δ of the child frame from the aligned one these read −δ_z, −δ_x, −δ_y:
//!   independent, so the three equations lock the relative rotation (near the assembled state).

use nalgebra::{Matrix3, Vector3};

use super::body::BodyId;
use super::constraint_row::{BodyMotion, Row};

/// The kind of a joint and its geometry, in the parent's and the child's body frames.
#[derive(Debug, Clone, PartialEq)]
pub enum JointKind {
    /// One rotational freedom about a common axis through a common point.
    Revolute {
        /// Joint point in the parent frame (m).
        parent_point: Vector3<f64>,
        /// Joint point in the child frame (m).
        child_point: Vector3<f64>,
        /// Axis in the parent frame (normalised when the system is built).
        parent_axis: Vector3<f64>,
        /// Axis in the child frame (normalised when the system is built).
        child_axis: Vector3<f64>,
        /// Zero-angle reference x_p in the parent frame, perpendicular to the axis.
        parent_ref: Vector3<f64>,
        /// Reference x_c in the child frame, perpendicular to the axis; the joint angle is the
        /// rotation of x_c from x_p about the axis.
        child_ref: Vector3<f64>,
    },
    /// Three rotational freedoms about a common point.
    Spherical {
        /// Joint point in the parent frame (m).
        parent_point: Vector3<f64>,
        /// Joint point in the child frame (m).
        child_point: Vector3<f64>,
    },
    /// A weld: no relative freedom.
    Fixed {
        /// Joint point in the parent frame (m).
        parent_point: Vector3<f64>,
        /// Joint point in the child frame (m).
        child_point: Vector3<f64>,
        /// Joint frame in the parent frame: columns are its axes (orthonormal, det +1).
        parent_frame: Matrix3<f64>,
        /// Joint frame in the child frame; the weld makes the two joint frames coincide.
        child_frame: Matrix3<f64>,
    },
}

/// A joint between a parent and a child body.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// A name for messages and reports.
    pub name: String,
    /// The parent body (may be the ground).
    pub parent: BodyId,
    /// The child body (may be the ground, but not the same as the parent).
    pub child: BodyId,
    /// Kind and geometry.
    pub kind: JointKind,
}

/// One end of a revolute joint, in the frame of its body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeEnd {
    /// The body (may be the ground).
    pub body: BodyId,
    /// Joint point (m).
    pub point: Vector3<f64>,
    /// Joint axis (normalised when the system is built).
    pub axis: Vector3<f64>,
    /// Zero-angle reference, perpendicular to the axis: the joint angle is the rotation of
    /// the child's reference from the parent's about the axis.
    pub reference: Vector3<f64>,
}

/// One end of a weld, in the frame of its body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeldEnd {
    /// The body (may be the ground).
    pub body: BodyId,
    /// Joint point (m).
    pub point: Vector3<f64>,
    /// Joint frame: columns are its axes (orthonormal, det +1).
    pub frame: Matrix3<f64>,
}

/// At most this many equations per joint (a weld).
pub const MAX_JOINT_ROWS: usize = 6;

impl Joint {
    /// A revolute joint between the bodies of `parent` and `child`, its point, axis and
    /// zero-angle reference given in each body's frame (see [`JointKind::Revolute`]).
    pub fn revolute(name: &str, parent: HingeEnd, child: HingeEnd) -> Joint {
        Joint {
            name: name.to_string(),
            parent: parent.body,
            child: child.body,
            kind: JointKind::Revolute {
                parent_point: parent.point,
                child_point: child.point,
                parent_axis: parent.axis,
                child_axis: child.axis,
                parent_ref: parent.reference,
                child_ref: child.reference,
            },
        }
    }

    /// A spherical joint at `parent_point` (parent frame) = `child_point` (child frame) (m).
    pub fn spherical(
        name: &str,
        parent: BodyId,
        child: BodyId,
        parent_point: Vector3<f64>,
        child_point: Vector3<f64>,
    ) -> Joint {
        Joint {
            name: name.to_string(),
            parent,
            child,
            kind: JointKind::Spherical {
                parent_point,
                child_point,
            },
        }
    }

    /// A weld between the bodies of `parent` and `child`: their joint points and joint
    /// frames (rotation matrices in each body's frame) coincide.
    pub fn fixed(name: &str, parent: WeldEnd, child: WeldEnd) -> Joint {
        Joint {
            name: name.to_string(),
            parent: parent.body,
            child: child.body,
            kind: JointKind::Fixed {
                parent_point: parent.point,
                child_point: child.point,
                parent_frame: parent.frame,
                child_frame: child.frame,
            },
        }
    }

    /// Number of constraint equations: 5 (revolute), 3 (spherical), 6 (fixed).
    pub fn rows(&self) -> usize {
        match self.kind {
            JointKind::Revolute { .. } => 5,
            JointKind::Spherical { .. } => 3,
            JointKind::Fixed { .. } => 6,
        }
    }

    /// The joint points (parent frame, child frame).
    pub fn points(&self) -> (&Vector3<f64>, &Vector3<f64>) {
        match &self.kind {
            JointKind::Revolute {
                parent_point,
                child_point,
                ..
            }
            | JointKind::Spherical {
                parent_point,
                child_point,
            }
            | JointKind::Fixed {
                parent_point,
                child_point,
                ..
            } => (parent_point, child_point),
        }
    }

    /// Normalises axes and references (Gram–Schmidt against the axis) and checks frames;
    /// `Err` says why the joint is unusable.
    pub(crate) fn normalised(&self) -> Result<Joint, String> {
        let unit = |v: &Vector3<f64>, what: &str| {
            let n = v.norm();
            if n.is_finite() && n > 1e-12 {
                Ok(v / n)
            } else {
                Err(format!("{what} has zero or non-finite length"))
            }
        };
        let finite = |v: &Vector3<f64>, what: &str| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(format!("{what} is not finite"))
            }
        };
        let (pp, cp) = self.points();
        finite(pp, "parent point")?;
        finite(cp, "child point")?;
        let kind = match &self.kind {
            JointKind::Revolute {
                parent_point,
                child_point,
                parent_axis,
                child_axis,
                parent_ref,
                child_ref,
            } => {
                let ha = unit(parent_axis, "parent axis")?;
                let hc = unit(child_axis, "child axis")?;
                let xp = unit(
                    &(parent_ref - ha * ha.dot(parent_ref)),
                    "parent reference ⊥ axis",
                )?;
                let xc = unit(
                    &(child_ref - hc * hc.dot(child_ref)),
                    "child reference ⊥ axis",
                )?;
                JointKind::Revolute {
                    parent_point: *parent_point,
                    child_point: *child_point,
                    parent_axis: ha,
                    child_axis: hc,
                    parent_ref: xp,
                    child_ref: xc,
                }
            }
            JointKind::Spherical { .. } => self.kind.clone(),
            JointKind::Fixed {
                parent_frame,
                child_frame,
                ..
            } => {
                for (f, what) in [(parent_frame, "parent frame"), (child_frame, "child frame")] {
                    let err = (f.transpose() * f - Matrix3::identity()).abs().max();
                    let det_err = (f.determinant() - 1.0).abs();
                    if err.is_nan() || err >= 1e-9 || det_err.is_nan() || det_err > 1e-9 {
                        return Err(format!("{what} is not a rotation matrix"));
                    }
                }
                self.kind.clone()
            }
        };
        Ok(Joint {
            name: self.name.clone(),
            parent: self.parent,
            child: self.child,
            kind,
        })
    }

    /// The joint's constraint rows at the given motions of parent and child (see the module
    /// docs); returns the rows and how many are used.
    pub fn constraint_rows(
        &self,
        p: &BodyMotion,
        c: &BodyMotion,
    ) -> ([Row; MAX_JOINT_ROWS], usize) {
        let mut rows = [Row {
            value: 0.0,
            jp: Default::default(),
            jc: Default::default(),
            rate: 0.0,
            quad: 0.0,
        }; MAX_JOINT_ROWS];
        let (sp, sc) = self.points();
        let a_p = p.rot * sp;
        let a_c = c.rot * sc;
        // Φ = P_p − P_c, component by component (spherical part of every joint).
        for (k, row) in rows.iter_mut().take(3).enumerate() {
            let e = Vector3::ith(k, 1.0);
            *row = Row::point_difference(&e, &a_p, p, &a_c, c);
        }
        match &self.kind {
            JointKind::Spherical { .. } => (rows, 3),
            JointKind::Revolute {
                parent_axis,
                child_axis,
                parent_ref,
                ..
            } => {
                // e1 = x_p, e2 = h_p × x_p span the plane normal to the parent axis.
                let e1 = p.rot * parent_ref;
                let e2 = p.rot * parent_axis.cross(parent_ref);
                let h = c.rot * child_axis;
                rows[3] = Row::dot(&e1, &h, p, c);
                rows[4] = Row::dot(&e2, &h, p, c);
                (rows, 5)
            }
            JointKind::Fixed {
                parent_frame,
                child_frame,
                ..
            } => {
                let fp = p.rot * parent_frame;
                let fc = c.rot * child_frame;
                let col = |m: &Matrix3<f64>, k: usize| m.column(k).into_owned();
                rows[3] = Row::dot(&col(&fp, 0), &col(&fc, 1), p, c);
                rows[4] = Row::dot(&col(&fp, 1), &col(&fc, 2), p, c);
                rows[5] = Row::dot(&col(&fp, 2), &col(&fc, 0), p, c);
                (rows, 6)
            }
        }
    }

    /// The angle of a revolute joint as a row: θ = atan2((R_c x_c)·(R_p y_p), (R_c x_c)·(R_p x_p)),
    /// y_p = h_p × x_p. On the constraint manifold its Jacobian row is h·(ω_c − ω_p): the
    /// relative angular velocity about the axis. `None` for other joint kinds.
    pub fn angle_row(&self, p: &BodyMotion, c: &BodyMotion) -> Option<Row> {
        match &self.kind {
            JointKind::Revolute {
                parent_axis,
                parent_ref,
                child_ref,
                ..
            } => {
                let xp = p.rot * parent_ref;
                let yp = p.rot * parent_axis.cross(parent_ref);
                let xc = c.rot * child_ref;
                let x = Row::dot(&xp, &xc, p, c);
                let y = Row::dot(&yp, &xc, p, c);
                Some(Row::atan2(&y, &x))
            }
            _ => None,
        }
    }

    /// The revolute axis in the base frame, h = R_p h_p (None for other kinds).
    pub fn axis_world(&self, p: &BodyMotion) -> Option<Vector3<f64>> {
        match &self.kind {
            JointKind::Revolute { parent_axis, .. } => Some(p.rot * parent_axis),
            _ => None,
        }
    }
}
