//! Inverse dynamics by the principle of virtual work (SPEC §4.1).
//!
//! For every virtual displacement δx of the task coordinates the virtual work of the applied
//! and inertia (D'Alembert) loads vanishes. With every velocity written through the Jacobians
//! of [`KinematicState`] — δθ = J_θ δx, δr_G = J_v δx, δϑ = J_ω δx, δO7 = J_O7 δx:
//!
//! ```text
//!   τᵀ J_θ δx + Σ_bodies [ (m g⃗ − m a_G)ᵀ J_v + (−I_w α − ω × I_w ω)ᵀ J_ω ] δx + Fᵀ J_O7 δx = 0
//!   ⇒  J_θᵀ τ = −Σ_bodies [ J_vᵀ m (g⃗ − a_G) − J_ωᵀ (I_w α + ω × I_w ω) ] − J_O7ᵀ F
//! ```
//!
//! g⃗ = (0, 0, −g). Leg links turn about a fixed axis a_i, so I_w α reduces to I α along a_i
//! (I = I1 or I2 about the centre-of-mass axis parallel to the joints) and the gyroscopic term
//! vanishes. Platform and payload: I_w = R·I·Rᵀ about their centres of mass (I in uvw).
//!
//! With an `[actuator]` section the torque of actuator i is the drive torque at the joint:
//! the rigid-body τ_i above plus N² J_m θ̈_i + b θ̇_i + f_c sign(θ̇_i) ([`crate::actuator`]),
//! θ̇ = J_θ ẋ and θ̈ = J_θ ẍ + J̇_θ ẋ from the same velocity maps.

use nalgebra::{Matrix3, Vector3};

use super::error::{DynamicsError, DynamicsSingularCause};
use super::TaskState;
use crate::kinematics::inverse::{mode_cos_sin, JointCosSin};
use crate::kinematics::velocity::{
    check_rates, KinematicState, PlatformFrame, TaskMap, TaskSolution, TorqueCore, CLOSURE_MARGIN,
};
use crate::{Model, Pose};

/// The actuator torques τ (N·m, conjugate to θ) of a task-space state. Fails with
/// [`crate::KinematicsError::NotFinite`] (as [`DynamicsError::Kinematics`]) if any component
/// of x, ẋ or ẍ is NaN or infinite.
///
/// The kinematics are those of [`KinematicState::from_task`] without what the torques do not
/// need (the joint angles and the maps of each body), and the loads are summed leg by leg in
/// joint space ([`torques`]).
///
/// Run as compiled for AVX2 on an x86-64 processor that has it (chosen at run time, the
/// detection cached by the standard library), elsewhere as compiled for the build's target:
/// the same sequence of IEEE operations (no fused multiply–add, which Rust never forms by
/// itself), so the same bits.
pub fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (detected just above), the one requirement of
        // calling a function compiled with it enabled.
        return unsafe { inverse_dynamics_avx2(model, state) };
    }
    inverse_dynamics_portable(model, state)
}

/// [`inverse_dynamics`] as compiled for the build's target, or (`avx2`) as compiled for
/// AVX2; `None` if AVX2 is asked for and the processor lacks it. Not part of the API: what
/// the tests compare the two copies with.
#[doc(hidden)]
pub fn inverse_dynamics_copy(
    model: &Model,
    state: &TaskState,
    avx2: bool,
) -> Option<Result<Vector3<f64>, DynamicsError>> {
    if !avx2 {
        return Some(inverse_dynamics_portable(model, state));
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (detected just above), the one requirement of
        // calling a function compiled with it enabled.
        return Some(unsafe { inverse_dynamics_avx2(model, state) });
    }
    None
}

/// [`inverse_dynamics`] as compiled for the build's target.
#[inline(never)]
fn inverse_dynamics_portable(
    model: &Model,
    state: &TaskState,
) -> Result<Vector3<f64>, DynamicsError> {
    inverse_dynamics_body(model, state)
}

/// [`inverse_dynamics`] as compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn inverse_dynamics_avx2(model: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError> {
    inverse_dynamics_body(model, state)
}

/// The computation of [`inverse_dynamics`], inlined into each of its copies.
#[inline(always)]
fn inverse_dynamics_body(model: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError> {
    state.check_accelerations_finite()?;
    check_rates(&state.x_dot)?;
    let pose = Pose::new(model, state.x.x, state.x.y, state.x.z)?;
    let Some(cos_sin) = mode_cos_sin(model, &pose, state.mode) else {
        return inverse_dynamics_general(model, state);
    };
    let legs = cos_sin.leg_trig();
    // A NaN elbow sine compares false: the general route.
    if !legs.iter().all(|l| l.sin_pt.abs() >= CLOSURE_MARGIN) {
        return inverse_dynamics_general(model, state);
    }
    let frame = PlatformFrame::new(model, &pose);
    let core = TorqueCore::new(model, &frame, &legs, &state.x_dot);
    let maps = LoadMaps::of_core(&core, &pose.rotation, &cos_sin);
    drive_torques(model, &maps, &state.x_ddot)
}

/// [`inverse_dynamics`] with every inverse-kinematics solution of the pose
/// ([`TaskSolution`]): the route at the edge of a leg's reach and near leg singularities.
#[cold]
#[inline(never)]
fn inverse_dynamics_general(
    model: &Model,
    state: &TaskState,
) -> Result<Vector3<f64>, DynamicsError> {
    let t = TaskSolution::new(model, &state.x, state.mode)?;
    if !t.regular {
        // Near a leg singularity: the reference route decides (and names the error).
        let joints = t.ik.configuration(state.mode);
        let ks = KinematicState::new(model, &t.pose, &joints, &state.x_dot)?;
        return torques(model, &ks, &state.x_ddot);
    }
    let core = TorqueCore::new(model, &t.frame, &t.legs, &state.x_dot);
    let maps = LoadMaps::of_core(&core, &t.pose.rotation, &t.cos_sin);
    drive_torques(model, &maps, &state.x_ddot)
}

/// τ (N·m) for a prepared kinematic state (whose ẋ is used) and the task accelerations ẍ:
/// the drive torques when the model has an `[actuator]` section (module documentation).
///
/// The loads of each leg's two links are taken in joint space: with θ̈, φ̈ from the state's
/// maps, c = cos(φ − θ), s = sin(φ − θ) and g the gravity, the upper link's centre of mass
/// accelerates along e′(θ) by a_θ = l1 θ̈ + d2 (φ̈ c − φ̇² s) and along e′(φ) by
/// a_φ = l1 (θ̈ c + θ̇² s) + d2 φ̈, so that the applied and inertia loads on θ_i and φ_i are
///
/// ```text
///   Q_θ = m1 d1 (g cos θ − d1 θ̈) − I1 θ̈ + m2 l1 (g cos θ − a_θ),
///   Q_φ = m2 d2 (g cos φ − a_φ) − I2 φ̈,
/// ```
///
/// and the legs add J_θᵀ Q_θ + J_φᵀ Q_φ to the generalized load. The platform and the payload
/// add J_O7ᵀ f + J_ωᵀ (q × f − I_w α − ω × I_w ω) with f = m (g⃗ − a_G) and q = R c, the force
/// at O7 J_O7ᵀ F. From J_θᵀ τ = −(J_θᵀ Q_θ + rest): τ = −Q_θ − J_θ⁻ᵀ rest, by the adjugate.
/// Equal to [`rigid_torques_reference`] (plus the drives) to round-off.
pub fn torques(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, DynamicsError> {
    drive_torques(model, &LoadMaps::of_state(ks), x_ddot)
}

/// The rigid-body part of [`torques`] (N·m): the torques without the drives.
pub fn rigid_torques(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, DynamicsError> {
    LoadMaps::of_state(ks).rigid_torques(model, x_ddot)
}

/// What the torques take from a state: the maps of O7, ω, θ and φ, the rotation, the
/// rates θ̇, φ̇ (rad/s) and ω (rad/s) at that ẋ, and the cosines and sines of the joints.
struct LoadMaps<'a> {
    rotation: &'a Matrix3<f64>,
    o7: MapRef<'a>,
    omega: MapRef<'a>,
    theta: &'a TaskMap,
    phi: &'a TaskMap,
    theta_dot: Vector3<f64>,
    phi_dot: Vector3<f64>,
    omega_rate: Vector3<f64>,
    cos_sin: &'a JointCosSin,
}

/// A task map by reference: J and J̇ẋ.
#[derive(Clone, Copy)]
struct MapRef<'a> {
    j: &'a Matrix3<f64>,
    jdot_xdot: &'a Vector3<f64>,
}

impl MapRef<'_> {
    /// J_O7 ẍ + J̇ẋ of the map of O7, whose J_O7 = [0 ∗ ∗; 0 ∗ ∗; 1 0 0] (V3: O7x, O7y
    /// depend on ψx, ψy alone, O7z is x₁), without the terms that are exact zeros: the bits
    /// of [`TaskMap::acceleration`].
    #[inline(always)]
    fn o7_acceleration(&self, x_ddot: &Vector3<f64>) -> Vector3<f64> {
        let (j, second) = (self.j, self.jdot_xdot);
        debug_assert!(
            j.column(0).into_owned() == Vector3::z() && j[(2, 1)] == 0.0 && j[(2, 2)] == 0.0
        );
        let (a, b) = (x_ddot.y, x_ddot.z);
        Vector3::new(
            j[(0, 1)] * a + j[(0, 2)] * b + second.x,
            j[(1, 1)] * a + j[(1, 2)] * b + second.y,
            x_ddot.x + second.z,
        )
    }

    /// J_ω ẍ + J̇ẋ of the map of ω, whose first column is zero (V2: ω depends on ψ̇x, ψ̇y
    /// alone), without its terms: the bits of [`TaskMap::acceleration`].
    #[inline(always)]
    fn omega_acceleration(&self, x_ddot: &Vector3<f64>) -> Vector3<f64> {
        let j = self.j;
        debug_assert!(j.column(0).iter().all(|&x| x == 0.0));
        j.column(1) * x_ddot.y + j.column(2) * x_ddot.z + self.jdot_xdot
    }
}

/// J_O7ᵀ f + J_ωᵀ n (N, N·m) for the maps of O7 and ω of [`MapRef::o7_acceleration`] and
/// [`MapRef::omega_acceleration`], without the terms that are exact zeros: the bits of
/// `j_o7.tr_mul(f) + j_omega.tr_mul(n)`.
#[inline(always)]
fn platform_load(
    j_o7: &Matrix3<f64>,
    j_omega: &Matrix3<f64>,
    f: &Vector3<f64>,
    n: &Vector3<f64>,
) -> Vector3<f64> {
    let jo = j_o7;
    Vector3::new(
        f.z,
        jo[(0, 1)] * f.x + jo[(1, 1)] * f.y + j_omega.column(1).dot(n),
        jo[(0, 2)] * f.x + jo[(1, 2)] * f.y + j_omega.column(2).dot(n),
    )
}

/// R c (m): the offset from O7 of a body's centre of mass c (uvw), by the third column of R
/// alone when c lies on w (SPEC §2.1): the bits of `r * c`, whose other terms are zeros.
#[inline(always)]
fn body_offset(r: &Matrix3<f64>, c: &Vector3<f64>) -> Vector3<f64> {
    if c.x == 0.0 && c.y == 0.0 {
        r.column(2) * c.z
    } else {
        r * c
    }
}

/// (I a, I b) for a body inertia I (uvw), by its diagonal alone when it is diagonal (SPEC
/// §2.1): the bits of the full products, whose other terms are zeros.
#[inline(always)]
fn inertia_products(
    i: &Matrix3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // The inertia is symmetric: its upper triangle decides.
    if i[(0, 1)] == 0.0 && i[(0, 2)] == 0.0 && i[(1, 2)] == 0.0 {
        let d = i.diagonal();
        (d.component_mul(a), d.component_mul(b))
    } else {
        (i * a, i * b)
    }
}

impl<'a> From<&'a TaskMap> for MapRef<'a> {
    #[inline(always)]
    fn from(map: &'a TaskMap) -> Self {
        MapRef {
            j: &map.j,
            jdot_xdot: &map.jdot_xdot,
        }
    }
}

/// The rigid torques plus the drives of the model's actuators, if any.
#[inline(always)]
fn drive_torques(
    model: &Model,
    maps: &LoadMaps,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, DynamicsError> {
    let tau = maps.rigid_torques(model, x_ddot)?;
    Ok(match model.actuator() {
        None => tau,
        Some(a) => tau + a.drive_torques(&maps.theta_dot, &maps.theta.acceleration(x_ddot)),
    })
}

impl LoadMaps<'_> {
    /// The maps of a kinematic state.
    #[inline(always)]
    fn of_state(ks: &KinematicState) -> LoadMaps<'_> {
        LoadMaps {
            rotation: &ks.pose.rotation,
            o7: MapRef::from(&ks.o7),
            omega: MapRef::from(&ks.omega),
            theta: &ks.theta,
            phi: &ks.phi,
            theta_dot: ks.theta.rate(&ks.x_dot),
            phi_dot: ks.phi.rate(&ks.x_dot),
            omega_rate: ks.omega.rate(&ks.x_dot),
            cos_sin: &ks.cos_sin,
        }
    }

    /// The maps of the first-order core of a state at rotation R, with the rates it has
    /// already formed at its ẋ.
    #[inline(always)]
    fn of_core<'a>(
        core: &'a TorqueCore,
        rotation: &'a Matrix3<f64>,
        cos_sin: &'a JointCosSin,
    ) -> LoadMaps<'a> {
        LoadMaps {
            rotation,
            o7: MapRef {
                j: &core.j_o7,
                jdot_xdot: &core.pl.o72,
            },
            omega: MapRef {
                j: &core.j_omega,
                jdot_xdot: &core.pl.alpha2,
            },
            theta: &core.theta,
            phi: &core.phi,
            theta_dot: core.theta_dot,
            phi_dot: core.phi_dot,
            omega_rate: core.pl.omega,
            cos_sin,
        }
    }

    /// The rigid-body torques (see [`torques`]).
    #[inline(always)]
    fn rigid_torques(
        &self,
        model: &Model,
        x_ddot: &Vector3<f64>,
    ) -> Result<Vector3<f64>, DynamicsError> {
        let g = model.gravity();
        let (l1, lower, upper) = (model.l1(), model.lower_link(), model.upper_link());
        let (d1, d2) = (lower.com_distance, upper.com_distance);
        let (theta_dot, theta_ddot) = (self.theta_dot, self.theta.acceleration(x_ddot));
        let (phi_dot, phi_ddot) = (self.phi_dot, self.phi.acceleration(x_ddot));
        let cs = self.cos_sin;
        let mut q_theta = Vector3::zeros();
        let mut rest = Vector3::zeros();
        for i in 0..3 {
            let (ct, st, cp, sp) = (
                cs.cos_theta[i],
                cs.sin_theta[i],
                cs.cos_phi[i],
                cs.sin_phi[i],
            );
            let (s, c) = (sp * ct - cp * st, cp * ct + sp * st);
            let (td, tdd, pd, pdd) = (theta_dot[i], theta_ddot[i], phi_dot[i], phi_ddot[i]);
            let a_t = l1 * tdd + d2 * (pdd * c - pd * pd * s);
            let a_p = l1 * (tdd * c + td * td * s) + d2 * pdd;
            q_theta[i] = lower.mass * d1 * (g * ct - d1 * tdd) - lower.inertia * tdd
                + upper.mass * l1 * (g * ct - a_t);
            let q_phi = upper.mass * d2 * (g * cp - a_p) - upper.inertia * pdd;
            rest += self.phi.j.row(i).transpose() * q_phi;
        }
        // Platform and payload: forces at O7 and moments about it.
        let r = self.rotation;
        let omega = self.omega_rate;
        let alpha = self.omega.omega_acceleration(x_ddot);
        let o7_acc = self.o7.o7_acceleration(x_ddot);
        let gravity = Vector3::new(0.0, 0.0, -g);
        let mut force = model.external_force();
        let mut moment = Vector3::zeros();
        let (omega_uvw, alpha_uvw) = (r.tr_mul(&omega), r.tr_mul(&alpha));
        for body in model.platform_bodies() {
            let q = body_offset(r, &body.com_uvw());
            let a_g = o7_acc + alpha.cross(&q) + omega.cross(&omega.cross(&q));
            let f = (gravity - a_g) * body.mass;
            let (i_alpha, i_omega) = inertia_products(&body.inertia_uvw(), &alpha_uvw, &omega_uvw);
            let inertia = r * (i_alpha + omega_uvw.cross(&i_omega));
            force += f;
            moment += q.cross(&f) - inertia;
        }
        rest += platform_load(self.o7.j, self.omega.j, &force, &moment);
        // J_θᵀ τ = −(J_θᵀ Q_θ + rest): the rows of J_θ⁻ᵀ are the cross products of the rows
        // of J_θ over its determinant.
        let j = &self.theta.j;
        let (r0, r1, r2) = (
            j.row(0).transpose(),
            j.row(1).transpose(),
            j.row(2).transpose(),
        );
        let (c0, c1, c2) = (r1.cross(&r2), r2.cross(&r0), r0.cross(&r1));
        let det = r0.dot(&c0);
        if det == 0.0 {
            return Err(singular_j_theta());
        }
        let inv_det = 1.0 / det;
        Ok(-q_theta - Vector3::new(c0.dot(&rest), c1.dot(&rest), c2.dot(&rest)) * inv_det)
    }
}

/// J_θ = B⁻¹A is singular exactly where A is (a parallel singularity).
fn singular_j_theta() -> DynamicsError {
    DynamicsError::singular(DynamicsSingularCause::JThetaLoads)
}

/// The reference for [`rigid_torques`]: J_θᵀ τ = −[`generalized_loads`] solved by a pivoted
/// LU decomposition, body by body in the task space (as the torques were computed before the
/// joint-space form of [`torques`]).
pub fn rigid_torques_reference(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, DynamicsError> {
    let rhs = generalized_loads(model, ks, x_ddot);
    ks.theta
        .j
        .transpose()
        .lu()
        .solve(&(-rhs))
        .ok_or_else(|| DynamicsError::singular(DynamicsSingularCause::JThetaLoads))
}

/// Σ over bodies of Jᵀ·(applied + inertia loads), plus J_O7ᵀ F: the task-space generalized
/// load of everything but the actuators (N for the O7z row, N·m for the ψ rows).
pub fn generalized_loads(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Vector3<f64> {
    let g = Vector3::new(0.0, 0.0, -model.gravity());
    let mut rhs = Vector3::zeros();
    let legs = [
        (model.lower_link(), &ks.lower),
        (model.upper_link(), &ks.upper),
    ];
    for (link, maps) in legs {
        for body in maps.iter() {
            let a_g = body.v.acceleration(x_ddot);
            let alpha = body.omega.acceleration(x_ddot);
            rhs += body.v.j.transpose() * (link.mass * (g - a_g));
            rhs -= body.omega.j.transpose() * (link.inertia * alpha);
        }
    }
    let r = ks.pose.rotation;
    for (body, maps) in model.platform_bodies().zip(ks.platform_bodies()) {
        let a_g = maps.v.acceleration(x_ddot);
        let omega = maps.omega.rate(&ks.x_dot);
        let alpha = maps.omega.acceleration(x_ddot);
        let i_w = r * body.inertia_uvw() * r.transpose();
        let iw = i_w * omega;
        rhs += maps.v.j.transpose() * (body.mass * (g - a_g));
        rhs -= maps.omega.j.transpose() * (i_w * alpha + omega.cross(&iw));
    }
    rhs + ks.o7.j.transpose() * model.external_force()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Geometry;
    use crate::state::WorkingMode;

    /// The default model and two with other leg lengths (b ≠ p, l1 < l2 and l1 > l2).
    fn models() -> Vec<Model> {
        let d = Model::default();
        let mut out = vec![d.clone()];
        for (b, p, l1, l2) in [(0.5, 0.3, 0.4, 0.9), (0.7, 0.2, 0.9, 0.5)] {
            let geometry = Geometry {
                base_radius: b,
                platform_radius: p,
                lower_link_length: l1,
                upper_link_length: l2,
            };
            out.push(
                Model::new(
                    d.gravity(),
                    geometry,
                    *d.lower_link(),
                    *d.upper_link(),
                    *d.platform(),
                    d.payload().copied(),
                    d.external_load().copied(),
                )
                .unwrap(),
            );
        }
        out
    }

    /// The route that solves one mode gives the bits of the route with every solution, its
    /// results and its errors, on a grid of heights from inside the workspace to beyond the
    /// reach (through the edge, where the general route decides) in every mode.
    #[test]
    fn the_one_mode_route_is_the_general_route_bit_for_bit() {
        let (mut ok, mut err, mut edge) = (0, 0, 0);
        for model in models() {
            let reach = model.l1() + model.l2();
            for iz in 0..=160 {
                let z = reach * (0.2 + 1.0 * iz as f64 / 160.0);
                for (a, b) in [(0.0, 0.0), (0.2, -0.1), (-0.35, 0.25), (0.05, 0.4)] {
                    let pose = Pose::new(&model, z, a, b).unwrap();
                    for mode in WorkingMode::all() {
                        let state = TaskState {
                            x: Vector3::new(z, a, b),
                            x_dot: Vector3::new(0.1, -0.4, 0.3),
                            x_ddot: Vector3::new(-0.5, 1.2, 0.7),
                            mode,
                        };
                        let fast = inverse_dynamics(&model, &state);
                        let general = inverse_dynamics_general(&model, &state);
                        match (&fast, &general) {
                            (Ok(f), Ok(g)) => {
                                assert_eq!(f.map(f64::to_bits), g.map(f64::to_bits), "{state:?}");
                                ok += 1;
                            }
                            _ => {
                                assert_eq!(fast, general, "{state:?}");
                                err += 1;
                            }
                        }
                        edge += usize::from(mode_cos_sin(&model, &pose, mode).is_none());
                    }
                }
            }
        }
        assert!(
            ok > 2000 && err > 1000 && edge > 1000,
            "{ok} solved, {err} failed, {edge} left to the general route"
        );
    }

    /// The products written out without their zero terms ([`MapRef::o7_acceleration`],
    /// [`MapRef::omega_acceleration`], [`platform_load`], [`body_offset`],
    /// [`inertia_products`]) are the full products bit for bit, on the maps of seeded random
    /// states of every mode and geometry and on bodies on and off the w axis.
    #[test]
    fn the_written_out_products_are_the_full_products_bit_for_bit() {
        let bits = |v: Vector3<f64>| v.map(f64::to_bits);
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move |lo: f64, hi: f64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        let mut n = 0;
        for model in models() {
            let reach = model.l1() + model.l2();
            for mode in WorkingMode::all() {
                for _ in 0..200 {
                    let x = Vector3::new(
                        uniform(0.3, 0.95) * reach,
                        uniform(-0.6, 0.6),
                        uniform(-0.6, 0.6),
                    );
                    let x_dot =
                        Vector3::new(uniform(-1.0, 1.0), uniform(-2.0, 2.0), uniform(-2.0, 2.0));
                    let Ok(ks) = KinematicState::from_task(&model, &x, &x_dot, mode) else {
                        continue;
                    };
                    let x_ddot = Vector3::new(
                        uniform(-5.0, 5.0),
                        uniform(-20.0, 20.0),
                        uniform(-20.0, 20.0),
                    );
                    let (o7, omega) = (MapRef::from(&ks.o7), MapRef::from(&ks.omega));
                    assert_eq!(
                        bits(o7.o7_acceleration(&x_ddot)),
                        bits(ks.o7.acceleration(&x_ddot))
                    );
                    assert_eq!(
                        bits(omega.omega_acceleration(&x_ddot)),
                        bits(ks.omega.acceleration(&x_ddot))
                    );
                    let f =
                        Vector3::new(uniform(-1e3, 1e3), uniform(-1e3, 1e3), uniform(-1e3, 1e3));
                    let m =
                        Vector3::new(uniform(-1e2, 1e2), uniform(-1e2, 1e2), uniform(-1e2, 1e2));
                    assert_eq!(
                        bits(platform_load(&ks.o7.j, &ks.omega.j, &f, &m)),
                        bits(ks.o7.j.tr_mul(&f) + ks.omega.j.tr_mul(&m))
                    );
                    let r = &ks.pose.rotation;
                    let on_axis = Vector3::new(0.0, 0.0, uniform(-0.3, 0.3));
                    let general =
                        Vector3::new(uniform(-0.3, 0.3), uniform(-0.3, 0.3), uniform(-0.3, 0.3));
                    for c in [on_axis, general] {
                        assert_eq!(bits(body_offset(r, &c)), bits(r * c));
                    }
                    let diagonal = Matrix3::from_diagonal(&Vector3::new(
                        uniform(0.1, 2.0),
                        uniform(0.1, 2.0),
                        uniform(0.1, 2.0),
                    ));
                    let mut full = diagonal;
                    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
                        full[(a, b)] = uniform(-0.05, 0.05);
                        full[(b, a)] = full[(a, b)];
                    }
                    for i in [diagonal, full] {
                        let (ia, ib) = inertia_products(&i, &f, &m);
                        assert_eq!((bits(ia), bits(ib)), (bits(i * f), bits(i * m)));
                    }
                    n += 1;
                }
            }
        }
        assert!(n > 3000, "only {n} states");
    }
}
