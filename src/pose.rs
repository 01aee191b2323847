//! Platform pose and the three constraint equations of the 3-RRS (SPEC §2.2).
//!
//! The independent task coordinates are x = (O7z, ψx, ψy). Requiring each platform sphere
//! centre S_i = O7 + R·(p cos α_i, p sin α_i, 0) to lie in its leg plane
//! (−sin α_i·S_ix + cos α_i·S_iy = 0) fixes the other three:
//!
//! ```text
//!   O7x = p (R11 − R22) / 2,   O7y = −p R21,   R21 = R12  ⇒  ψz = atan(−sin ψx sin ψy / (cos ψx + cos ψy))
//! ```
//!
//! with R = X(ψx)·Y(ψy)·Z(ψz). The position-level functions (defined on the model parameters in
//! [`crate::model`] and re-exported here) are generic over [`Scalar`] so that automatic
//! differentiation (num-dual) can check the analytic Jacobians. This module is part of the
//! state layer ([`crate::state`]).

use nalgebra::{Matrix3, Vector3};

use crate::error::KinematicsError;
pub use crate::model::{
    dependent_coordinates, leg_plane_coordinates, psi_z_of, rotation_xyz, sphere_centres_of, Scalar,
};
use crate::model::{Model, LEG_DIRECTIONS};

/// (sin x, cos x), the bits of `x.sin_cos()`, with one argument reduction where the C library
/// has `sincos` (glibc: the same kernels as its `sin` and `cos`, which `f64::sin_cos` calls).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn sincos(x: f64, sin: *mut f64, cos: *mut f64);
        }
        let (mut s, mut c) = (0.0, 0.0);
        // SAFETY: glibc's `sincos` (in libm, which std links on this target) reads x and writes
        // one f64 through each pointer; both point to live, aligned locals.
        unsafe { sincos(x, &mut s, &mut c) };
        (s, c)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        x.sin_cos()
    }
}

/// What ψz of a [`Pose`] is formed from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Yaw {
    /// tan ψz = −sin ψx sin ψy / (cos ψx + cos ψy), |ψz| < 90° (a pose of task coordinates).
    Tan(f64),
    /// ψz itself (rad).
    Angle(f64),
}

/// A full platform pose satisfying the constraints of SPEC §2.2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// O7, the platform centre in the base frame (m).
    pub o7: Vector3<f64>,
    /// ψx (rad).
    pub psi_x: f64,
    /// ψy (rad).
    pub psi_y: f64,
    /// ψz, dependent: formed on request by [`Pose::psi_z`].
    yaw: Yaw,
    /// R = X(ψx)·Y(ψy)·Z(ψz): platform frame uvw in the base frame (columns u, v, w).
    pub rotation: Matrix3<f64>,
    /// Platform radius p (m), kept to place the sphere centres.
    p: f64,
    /// (sin ψx, cos ψx) and (sin ψy, cos ψy), for the velocity maps: as `sin_cos` gives them,
    /// or, for a pose of forward kinematics ([`Pose::from_placement_parts`]), formed from R
    /// (equal to them to a few ulps).
    sin_cos: [(f64, f64); 2],
}

impl Pose {
    /// The pose of task coordinates x = (O7z, ψx, ψy) (m, rad, rad) on `model`.
    #[inline]
    pub fn new(model: &Model, z: f64, psi_x: f64, psi_y: f64) -> Result<Pose, KinematicsError> {
        for (name, value) in [("z", z), ("psi_x", psi_x), ("psi_y", psi_y)] {
            if !value.is_finite() {
                return Err(KinematicsError::NotFinite { name, value });
            }
        }
        // One sine–cosine pair per angle (`cos` gives the bits of `sin_cos`'s cosine).
        let (x, y) = (sin_cos(psi_x), sin_cos(psi_y));
        let sum = x.1 + y.1;
        if sum <= 1e-9 {
            return Err(KinematicsError::TiltOutOfRange { sum });
        }
        Ok(Pose::from_sin_cos(model, z, (psi_x, x), (psi_y, y), sum))
    }

    /// [`Pose::new`] given (sin ψ, cos ψ) of both angles (from `sin_cos`) and
    /// sum = cos ψx + cos ψy (from `cos`), already checked: the same operations, so the same
    /// bits, for loops over a grid that compute the trigonometry once per row and column.
    #[inline]
    pub(crate) fn from_sin_cos(
        model: &Model,
        z: f64,
        (psi_x, (sa, ca)): (f64, (f64, f64)),
        (psi_y, (sb, cb)): (f64, (f64, f64)),
        sum: f64,
    ) -> Pose {
        // The f64 path of `dependent_coordinates` with one sine-cosine pair per angle: from
        // tan ψz = −sin ψx sin ψy / (cos ψx + cos ψy) and |ψz| < 90° (the denominator is
        // positive), cos ψz = 1/√(1 + tan²ψz) and sin ψz = tan ψz · cos ψz.
        let tan_c = -(sa * sb) / sum;
        let cc = 1.0 / (1.0 + tan_c * tan_c).sqrt();
        let sc = tan_c * cc;
        let r = Matrix3::new(
            cb * cc,
            -(cb * sc),
            sb,
            sa * sb * cc + ca * sc,
            ca * cc - sa * sb * sc,
            -(sa * cb),
            sa * sc - ca * sb * cc,
            ca * sb * sc + sa * cc,
            ca * cb,
        );
        let p = model.p();
        Pose {
            o7: Vector3::new(0.5 * p * (r[(0, 0)] - r[(1, 1)]), -(p * r[(1, 0)]), z),
            psi_x,
            psi_y,
            yaw: Yaw::Tan(tan_c),
            rotation: r,
            p,
            sin_cos: [(sa, ca), (sb, cb)],
        }
    }

    /// ψz (rad), the dependent angle: atan(tan ψz) for a pose of task coordinates (SPEC §2.2,
    /// in (−90°, 90°)), the extracted angle for a pose of [`Pose::from_placement`]. Formed on
    /// request, so that the kinematics, which use R alone, do not pay for the arctangent.
    #[inline]
    pub fn psi_z(&self) -> f64 {
        match self.yaw {
            Yaw::Tan(t) => t.atan(),
            Yaw::Angle(a) => a,
        }
    }

    /// (sin ψx, cos ψx) and (sin ψy, cos ψy): the bits of `psi_x.sin_cos()` and
    /// `psi_y.sin_cos()`, computed once with the pose (for a pose of
    /// [`Pose::from_placement_parts`], those formed from R, equal to them to a few ulps).
    #[inline]
    pub(crate) fn psi_sin_cos(&self) -> [(f64, f64); 2] {
        self.sin_cos
    }

    /// A pose from a platform placement found otherwise (forward kinematics): O7 (m) and the
    /// rotation R (orthonormal, det +1). The Euler angles are extracted with ψy ∈ [−90°, 90°].
    pub fn from_placement(model: &Model, o7: Vector3<f64>, rotation: Matrix3<f64>) -> Pose {
        let r = &rotation;
        let psi_y = r[(0, 2)].clamp(-1.0, 1.0).asin();
        let psi_x = (-r[(1, 2)]).atan2(r[(2, 2)]);
        let psi_z = (-r[(0, 1)]).atan2(r[(0, 0)]);
        Pose {
            o7,
            psi_x,
            psi_y,
            yaw: Yaw::Angle(psi_z),
            rotation,
            p: model.p(),
            sin_cos: [psi_x.sin_cos(), psi_y.sin_cos()],
        }
    }

    /// [`Pose::from_placement`] with the Euler angles and their sines and cosines formed by the
    /// caller (forward kinematics, without the C library): O7 (m), the rotation R
    /// (orthonormal, det +1), `psi` = (ψx, ψy, ψz) (rad, ψy ∈ [−90°, 90°]) and `sin_cos` =
    /// ((sin ψx, cos ψx), (sin ψy, cos ψy)), all of R to within a few ulps of what
    /// [`Pose::from_placement`] extracts.
    #[inline]
    pub(crate) fn from_placement_parts(
        model: &Model,
        o7: Vector3<f64>,
        rotation: Matrix3<f64>,
        psi: [f64; 3],
        sin_cos: [(f64, f64); 2],
    ) -> Pose {
        Pose {
            o7,
            psi_x: psi[0],
            psi_y: psi[1],
            yaw: Yaw::Angle(psi[2]),
            rotation,
            p: model.p(),
            sin_cos,
        }
    }

    /// The task coordinates x = (O7z, ψx, ψy) (m, rad, rad).
    pub fn task(&self) -> Vector3<f64> {
        Vector3::new(self.o7.z, self.psi_x, self.psi_y)
    }

    /// The sphere centres S_i = O7 + R·(p cos α_i, p sin α_i, 0) in the base frame (m): O7
    /// plus [`Pose::sphere_offsets`].
    #[inline]
    pub fn sphere_centres(&self) -> [Vector3<f64>; 3] {
        let q = self.sphere_offsets();
        [self.o7 + q[0], self.o7 + q[1], self.o7 + q[2]]
    }

    /// The offsets R·(p cos α_i, p sin α_i, 0) = p cos α_i·u + p sin α_i·v of the sphere
    /// centres from O7, base frame (m): the bits of the product with R (whose third term adds
    /// zeros), shared by the sphere centres and the velocity maps.
    #[inline(always)]
    pub(crate) fn sphere_offsets(&self) -> [Vector3<f64>; 3] {
        std::array::from_fn(|i| {
            let (c, s) = LEG_DIRECTIONS[i];
            self.rotation * Vector3::new(self.p * c, self.p * s, 0.0)
        })
    }

    /// The platform normal w (third column of R), base frame.
    pub fn w(&self) -> Vector3<f64> {
        self.rotation.column(2).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_lie_in_their_leg_planes() {
        let m = Model::default();
        for &(z, a, b) in &[(0.9, -0.17, 0.26), (1.1, 0.4, -0.3), (0.7, 0.0, 0.5)] {
            let pose = Pose::new(&m, z, a, b).unwrap();
            let generic = sphere_centres_of(m.p(), z, a, b);
            for (i, s) in pose.sphere_centres().iter().enumerate() {
                for k in 0..3 {
                    assert!((s[k] - generic[i][k]).abs() < 1e-15);
                }
                let (c, sn) = LEG_DIRECTIONS[i];
                assert!((-sn * s.x + c * s.y).abs() < 1e-15, "leg {i}: {s}");
            }
            let r = pose.rotation;
            assert!((r[(1, 0)] - r[(0, 1)]).abs() < 1e-15);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
        }
    }

    /// The sphere offsets are R·(p cos α_i, p sin α_i, 0) and, bit for bit, the sums
    /// p cos α_i·u + p sin α_i·v that the velocity maps formed before they shared them.
    #[test]
    fn sphere_offsets_are_the_sums_of_two_columns() {
        let m = Model::default();
        for k in 0..2000 {
            let (a, b) = (
                0.7 * ((k as f64) * 0.37).sin(),
                0.7 * ((k as f64) * 0.91).cos(),
            );
            let pose = Pose::new(&m, 0.9, a, b).unwrap();
            let (u, v) = (pose.rotation.column(0), pose.rotation.column(1));
            let q = pose.sphere_offsets();
            let s = pose.sphere_centres();
            for (i, &(c, sn)) in LEG_DIRECTIONS.iter().enumerate() {
                let sum = u * (m.p() * c) + v * (m.p() * sn);
                assert_eq!(q[i].map(f64::to_bits), sum.map(f64::to_bits), "{a} {b}");
                assert_eq!(s[i], pose.o7 + sum);
            }
        }
    }

    #[test]
    fn placement_round_trip() {
        let m = Model::default();
        let pose = Pose::new(&m, 0.9, -0.3, 0.2).unwrap();
        let back = Pose::from_placement(&m, pose.o7, pose.rotation);
        assert!((back.psi_x - pose.psi_x).abs() < 1e-14);
        assert!((back.psi_y - pose.psi_y).abs() < 1e-14);
        assert!((back.psi_z() - pose.psi_z()).abs() < 1e-14);
    }

    /// `Pose::new` takes cos ψ from `sin_cos`; the grid loops of the workspace maps take it from
    /// `cos` (`Pose::from_sin_cos`): the same bits, over seeded random angles of every size
    /// the tilt allows.
    #[test]
    fn cos_is_the_cosine_of_sin_cos() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for k in 0..200_000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            let scale = [1e-9, 1e-3, 0.1, 1.0, 3.2][k % 5];
            let psi = (2.0 * u - 1.0) * scale;
            assert_eq!(psi.cos().to_bits(), psi.sin_cos().1.to_bits(), "{psi}");
            let (s, c) = sin_cos(psi);
            assert_eq!(s.to_bits(), psi.sin().to_bits(), "{psi}");
            assert_eq!(c.to_bits(), psi.cos().to_bits(), "{psi}");
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            f64::MIN_POSITIVE,
            1e300,
            -7.5e5,
            std::f64::consts::PI,
        ] {
            let (s, c) = sin_cos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (x.sin().to_bits(), x.cos().to_bits())
            );
        }
        let m = Model::default();
        let (a, b) = (0.3f64, -1.1f64);
        let pose = Pose::new(&m, 1.0, a, b).unwrap();
        assert_eq!(pose.psi_sin_cos(), [a.sin_cos(), b.sin_cos()]);
        let grid = Pose::from_sin_cos(
            &m,
            1.0,
            (a, a.sin_cos()),
            (b, b.sin_cos()),
            a.cos() + b.cos(),
        );
        assert_eq!(grid, pose);
    }

    #[test]
    fn level_pose_is_centred() {
        let m = Model::default();
        let pose = Pose::new(&m, 1.0, 0.0, 0.0).unwrap();
        assert!(pose.o7.x.abs() < 1e-16 && pose.o7.y.abs() < 1e-16 && pose.psi_z() == 0.0);
    }
}
