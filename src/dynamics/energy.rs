//! Kinetic and potential energy of the whole mechanism, body by body (SPEC §4.2).
//!
//! These functions are the *direct* definitions: every body's centre-of-mass velocity and
//! angular velocity are formed in the base frame from the generalized coordinates
//! q = (θ1..3, φ1..3, O7x, O7y, O7z, ψx, ψy, ψz) and their rates, and ½ m v² + ½ ωᵀ I_w ω is
//! summed. They are generic over [`Scalar`] so that tests can differentiate them with
//! num-dual; the Lagrange solver ([`super::lagrange`]) does not call them in its hot path but
//! uses hand-derived closed forms that the tests check against these definitions.
//!
//! Leg i lies in the vertical plane of the radial unit vector u_i = Z(α_i)·(1, 0, 0); with
//! e_z = (0, 0, 1) and the absolute link angles of SPEC §2.1:
//!
//! ```text
//!   lower link COM   G1 = B_i + d1 (cos θ u_i − sin θ e_z)          ω1 = θ̇ n_i
//!   upper link COM   G2 = E_i + d2 (cos φ u_i − sin φ e_z)          ω2 = φ̇ n_i
//!   platform body k  Gk = O7 + h_k w,  w = R e_z = (sin ψy, −sin ψx cos ψy, cos ψx cos ψy)
//!   ω (base frame) = (ψ̇x + sin ψy ψ̇z, cos ψx ψ̇y − sin ψx cos ψy ψ̇z, sin ψx ψ̇y + cos ψx cos ψy ψ̇z)
//! ```
//!
//! with n_i the joint axis. Potential energy is m·g·z_G for every body (z up). With an
//! `[actuator]` section each rotor adds ½ N² J_m θ̇_i² (it turns N times as fast as θ_i).

use num_dual::Dual64;

use crate::model::Model;
use crate::pose::{rotation_xyz, Scalar};

/// Index of θ_1 in q (θ_i is at `THETA + i`).
pub const THETA: usize = 0;
/// Index of φ_1 in q (φ_i is at `PHI + i`).
pub const PHI: usize = 3;
/// Index of O7x in q (O7y, O7z follow).
pub const O7: usize = 6;
/// Index of ψx in q (ψy, ψz follow).
pub const PSI: usize = 9;

#[inline]
fn dot3<T: Scalar>(a: &[T; 3], b: &[T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The platform's angular velocity ω (rad/s, base frame) from ψ and ψ̇ (SPEC §3.3).
#[inline]
pub fn angular_velocity<T: Scalar>(psi: [T; 3], psi_dot: [T; 3]) -> [T; 3] {
    let (sx, cx) = psi[0].sin_cos();
    let (sy, cy) = psi[1].sin_cos();
    let [dx, dy, dz] = psi_dot;
    [dx + sy * dz, cx * dy - sx * cy * dz, sx * dy + cx * cy * dz]
}

/// The trigonometry of q that both energies need: sin and cos of every θ_i and φ_i, and R.
struct EnergyTrig<T: Scalar> {
    theta: [(T, T); 3],
    phi: [(T, T); 3],
    r: [[T; 3]; 3],
}

impl<T: Scalar> EnergyTrig<T> {
    #[inline]
    fn new(q: &[T; 12]) -> Self {
        EnergyTrig {
            theta: std::array::from_fn(|i| q[THETA + i].sin_cos()),
            phi: std::array::from_fn(|i| q[PHI + i].sin_cos()),
            r: rotation_xyz(q[PSI], q[PSI + 1], q[PSI + 2]),
        }
    }
}

/// Total kinetic energy T (J) of the three legs, the platform and the payload for the
/// generalized coordinates `q` (rad, m) and rates `q_dot` (rad/s, m/s), computed body by
/// body as ½ m v_G² + ½ ωᵀ I_w ω with I_w = R I Rᵀ.
pub fn kinetic_energy<T: Scalar>(model: &Model, q: &[T; 12], q_dot: &[T; 12]) -> T {
    kinetic(model, &EnergyTrig::new(q), q, q_dot)
}

/// Total potential energy V = Σ m g z_G (J) of the mechanism for the generalized
/// coordinates `q` (rad, m); zero at the height of the active joints.
pub fn potential_energy<T: Scalar>(model: &Model, q: &[T; 12]) -> T {
    potential(model, &EnergyTrig::new(q), q)
}

/// Both energies (T, V) (J), as [`kinetic_energy`] and [`potential_energy`] give them, with
/// the trigonometric functions of q evaluated once.
pub fn energies<T: Scalar>(model: &Model, q: &[T; 12], q_dot: &[T; 12]) -> (T, T) {
    let trig = EnergyTrig::new(q);
    (kinetic(model, &trig, q, q_dot), potential(model, &trig, q))
}

/// d/dt (T + V) (W) at coordinates `q` (rad, m), rates `q_dot` and accelerations `q_ddot`:
/// [`energies`] differentiated exactly along (q, q̇) → (q̇, q̈) by a dual number. The direct
/// reference for the closed forms (e.g. `lagrange::solve_state_power`).
pub fn energy_rate_dual(
    model: &Model,
    q: &[f64; 12],
    q_dot: &[f64; 12],
    q_ddot: &[f64; 12],
) -> f64 {
    let qd: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q[j], q_dot[j]));
    let qdd: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q_dot[j], q_ddot[j]));
    let (kinetic, potential) = energies(model, &qd, &qdd);
    kinetic.eps + potential.eps
}

/// `ALPHA[i].sin_cos()` of the legs' angles α_i, bit for bit (a test checks them): constants,
/// so that no call to the sine is left to the optimiser to fold.
const ALPHA_SIN_COS: [(f64, f64); 3] = [
    (0.0, 1.0),
    (
        f64::from_bits(0x3feb_b67a_e858_4cab),
        f64::from_bits(0xbfdf_ffff_ffff_fffc),
    ),
    (
        f64::from_bits(0xbfeb_b67a_e858_4ca8),
        f64::from_bits(0xbfe0_0000_0000_0004),
    ),
];

fn kinetic<T: Scalar>(model: &Model, trig: &EnergyTrig<T>, q: &[T; 12], q_dot: &[T; 12]) -> T {
    let (l1, ll, ul) = (model.l1(), model.lower_link(), model.upper_link());
    let mut t = T::zero();
    for (i, &(sa, ca)) in ALPHA_SIN_COS.iter().enumerate() {
        let (st, ct) = trig.theta[i];
        let (sp, cp) = trig.phi[i];
        let (td, pd) = (q_dot[THETA + i], q_dot[PHI + i]);
        // d/dt (cos θ u − sin θ e_z) = θ̇ (−sin θ u − cos θ e_z), u = (cos α, sin α, 0).
        let dir_t = [-(st * ca), -(st * sa), -ct];
        let dir_p = [-(sp * ca), -(sp * sa), -cp];
        let v1: [T; 3] = std::array::from_fn(|k| dir_t[k] * td * ll.com_distance);
        let v2: [T; 3] =
            std::array::from_fn(|k| dir_t[k] * td * l1 + dir_p[k] * pd * ul.com_distance);
        t += dot3(&v1, &v1) * (0.5 * ll.mass) + td * td * (0.5 * ll.inertia);
        if let Some(drive) = model.actuator() {
            // The rotor: ½ N² J_m θ̇².
            t += td * td * (0.5 * drive.reflected_inertia());
        }
        t += dot3(&v2, &v2) * (0.5 * ul.mass) + pd * pd * (0.5 * ul.inertia);
    }
    let psi = [q[PSI], q[PSI + 1], q[PSI + 2]];
    let psi_dot = [q_dot[PSI], q_dot[PSI + 1], q_dot[PSI + 2]];
    let r = &trig.r;
    let omega = angular_velocity(psi, psi_dot);
    // Rᵀ ω: ω in uvw, so that ωᵀ R I Rᵀ ω = (Rᵀω)ᵀ I (Rᵀω) with I in uvw.
    let omega_uvw: [T; 3] =
        std::array::from_fn(|k| r[0][k] * omega[0] + r[1][k] * omega[1] + r[2][k] * omega[2]);
    for body in model.platform_bodies() {
        // G = O7 + R c: v_G = Ȯ7 + ω × (R c).
        let c = body.com_uvw();
        let rc: [T; 3] = std::array::from_fn(|k| r[k][0] * c.x + r[k][1] * c.y + r[k][2] * c.z);
        let w_x_rc = [
            omega[1] * rc[2] - omega[2] * rc[1],
            omega[2] * rc[0] - omega[0] * rc[2],
            omega[0] * rc[1] - omega[1] * rc[0],
        ];
        let v: [T; 3] = std::array::from_fn(|k| q_dot[O7 + k] + w_x_rc[k]);
        t += dot3(&v, &v) * (0.5 * body.mass);
        let inertia = body.inertia_uvw();
        for a in 0..3 {
            for b in 0..3 {
                if inertia[(a, b)] != 0.0 {
                    t += omega_uvw[a] * omega_uvw[b] * (0.5 * inertia[(a, b)]);
                }
            }
        }
    }
    t
}

fn potential<T: Scalar>(model: &Model, trig: &EnergyTrig<T>, q: &[T; 12]) -> T {
    let (l1, ll, ul, g) = (
        model.l1(),
        model.lower_link(),
        model.upper_link(),
        model.gravity(),
    );
    let mut v = T::zero();
    for i in 0..3 {
        let st = trig.theta[i].0;
        let sp = trig.phi[i].0;
        // z_G1 = −d1 sin θ,  z_G2 = −l1 sin θ − d2 sin φ.
        v -= st * (ll.mass * ll.com_distance * g);
        v -= (st * l1 + sp * ul.com_distance) * (ul.mass * g);
    }
    // z_G = O7z + (R c)_z, the third row of R = X Y Z times c.
    let r = &trig.r;
    for body in model.platform_bodies() {
        let c = body.com_uvw();
        let z = q[O7 + 2] + r[2][0] * c.x + r[2][1] * c.y + r[2][2] * c.z;
        v += z * (body.mass * g);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ALPHA;

    /// The constant sines and cosines of the legs' angles are those `sin_cos` gives.
    #[test]
    fn the_legs_sines_and_cosines_are_those_of_sin_cos() {
        for (i, &(s, c)) in ALPHA_SIN_COS.iter().enumerate() {
            let (ws, wc) = std::hint::black_box(ALPHA[i]).sin_cos();
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (ws.to_bits(), wc.to_bits()),
                "leg {i}"
            );
        }
    }
}
