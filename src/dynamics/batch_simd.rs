//! The virtual-work inverse dynamics (SPEC §4.1) of four independent task states at a time,
//! in structure-of-arrays form: every quantity of the derivation in
//! [`crate::kinematics::velocity`] and [`crate::kinematics::acceleration`] is held as one
//! four-lane array (lane k = state k of the group) whose element-wise operations compile to
//! vector instructions, so that each arithmetic instruction serves four states (two in the
//! SSE2 code of the build's target). No angle is formed: the legs are solved for the cosines and sines of θ and φ, and
//! the only trigonometric calls are one vector `sin_cos` each for ψx and ψy.
//!
//! # The loads, reduced to joint and platform coordinates
//!
//! The generalized load of [`virtual_work::generalized_loads`] is
//! Σ_bodies J_vᵀ m (g⃗ − a_G) − J_ωᵀ (I_w α + ω × I_w ω), plus J_O7ᵀ F. For a leg link both
//! Jacobians are outer products (J_v = e′(θ) ⊗ d1 J_θi for the lower link, …), so the link's
//! share is J_θiᵀ Q_θi + J_φiᵀ Q_φi with scalar joint loads (the link directions e, e′ are
//! unit vectors, e(θ)·e′(θ) = 0, e′(θ)·e′(φ) = cos(φ − θ), e′(θ)·e(φ) = sin(φ − θ),
//! e′(φ)·e(θ) = −sin(φ − θ), e′(θ)·g⃗ = g cos θ, e′(φ)·g⃗ = g cos φ):
//!
//! ```text
//!   Q_θi = m1 d1 (g cos θ − d1 θ̈) − I1 θ̈ + m2 l1 (g cos θ − l1 θ̈ − d2 (φ̈ cos(φ−θ) − φ̇² sin(φ−θ)))
//!   Q_φi = m2 d2 (g cos φ − d2 φ̈ − l1 (θ̈ cos(φ−θ) + θ̇² sin(φ−θ))) − I2 φ̈
//! ```
//!
//! For a body fixed to the platform J_v = J_O7 − [q]× J_ω (q = R c), so
//! J_vᵀ f = J_O7ᵀ f + J_ωᵀ (q × f), and all platform bodies with the external force add up to
//! one wrench about O7: J_O7ᵀ F + J_ωᵀ M with F = Σ m (g⃗ − a_G) + F_ext and
//! M = Σ [q × m (g⃗ − a_G) − R (I α_b + ω_b × I ω_b)] (α_b = Rᵀα, ω_b = Rᵀω, I in uvw).
//! Then J_θᵀ τ = −rhs is solved by Cramer's rule, and the drives
//! N² J_m θ̈ + b θ̇ + f_c sign(θ̇) are added when the model has an `[actuator]` section.
//!
//! # Which lanes take the scalar path
//!
//! A lane is left to [`virtual_work::inverse_dynamics`] (whose result and error it then gets,
//! unchanged) when any input is not finite or an angle exceeds [`MAX_ANGLE`], when the tilt
//! is within 1e-6 of its limit (cos ψx + cos ψy ≤ 1e-6), when a leg is within [`LEG_MARGIN`]
//! of the edge of its reach or [`SERIAL_MARGIN`] of a serial singularity, when J_θ is within [`PARALLEL_MARGIN`] of singular, when a joint rate is so
//! small that the sign of the Coulomb term is a matter of rounding, or when a torque is not
//! finite. Every other lane agrees with the scalar method to rounding.

use nalgebra::{Matrix3, Vector3};

use super::{virtual_work, DynamicsError, TaskState};
use crate::model::LEG_DIRECTIONS;
use crate::state::LegMode;
use crate::Model;

/// Four lanes of f64 (lane k: state k of a group), as a plain array whose element-wise
/// operations the compiler turns into vector instructions: two SSE2 halves for the build's
/// target, one 256-bit register in the variant compiled for AVX2. Each operation is the IEEE
/// operation of every lane, rounded once, so that both variants give the same bits.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub(crate) struct F([f64; 4]);

/// Four lane masks: all bits set (true) or none.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
pub(crate) struct M([u64; 4]);

/// `[f(0), f(1), f(2), f(3)]`, written out so that it is four isomorphic operations.
macro_rules! lanes {
    (|$k:ident| $e:expr) => {
        [
            {
                let $k = 0;
                $e
            },
            {
                let $k = 1;
                $e
            },
            {
                let $k = 2;
                $e
            },
            {
                let $k = 3;
                $e
            },
        ]
    };
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $as:ident, $fa:ident, $op:tt) => {
        impl std::ops::$tr for F {
            type Output = F;
            #[inline(always)]
            fn $f(self, o: F) -> F {
                F(lanes!(|k| self.0[k] $op o.0[k]))
            }
        }
        impl std::ops::$as for F {
            #[inline(always)]
            fn $fa(&mut self, o: F) {
                *self = *self $op o;
            }
        }
    };
}
lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

impl std::ops::Neg for F {
    type Output = F;
    #[inline(always)]
    fn neg(self) -> F {
        F(lanes!(|k| -self.0[k]))
    }
}

impl std::ops::BitAnd for M {
    type Output = M;
    #[inline(always)]
    fn bitand(self, o: M) -> M {
        M(lanes!(|k| self.0[k] & o.0[k]))
    }
}

impl std::ops::BitAndAssign for M {
    #[inline(always)]
    fn bitand_assign(&mut self, o: M) {
        *self = *self & o;
    }
}

impl std::ops::BitOr for M {
    type Output = M;
    #[inline(always)]
    fn bitor(self, o: M) -> M {
        M(lanes!(|k| self.0[k] | o.0[k]))
    }
}

impl M {
    /// Lane k true ↦ bit k.
    #[inline(always)]
    pub(crate) fn to_bitmask(self) -> u32 {
        let m = self.0;
        ((m[0] & 1) | (m[1] & 1) << 1 | (m[2] & 1) << 2 | (m[3] & 1) << 3) as u32
    }
    /// Per lane: `a` where true, `b` where false.
    #[inline(always)]
    pub(crate) fn select(self, a: F, b: F) -> F {
        F(lanes!(|k| f64::from_bits(
            (a.0[k].to_bits() & self.0[k]) | (b.0[k].to_bits() & !self.0[k])
        )))
    }
}

/// All bits of a lane where `c` holds.
#[inline(always)]
fn mask(c: bool) -> u64 {
    if c {
        u64::MAX
    } else {
        0
    }
}

impl F {
    #[inline(always)]
    pub(crate) fn new(v: [f64; 4]) -> F {
        F(v)
    }
    #[inline(always)]
    pub(crate) fn splat(v: f64) -> F {
        F([v; 4])
    }
    #[inline(always)]
    pub(crate) fn to_array(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    pub(crate) fn bits(self) -> [u64; 4] {
        lanes!(|k| self.0[k].to_bits())
    }
    #[inline(always)]
    pub(crate) fn from_bits(b: [u64; 4]) -> F {
        F(lanes!(|k| f64::from_bits(b[k])))
    }
    #[inline(always)]
    pub(crate) fn abs(self) -> F {
        F::from_bits(lanes!(|k| self.bits()[k] & !(1 << 63)))
    }
    #[inline(always)]
    pub(crate) fn sqrt(self) -> F {
        F(lanes!(|k| self.0[k].sqrt()))
    }
    /// The smaller of each pair, `o` where they compare unordered (as `minpd`).
    #[inline(always)]
    pub(crate) fn min(self, o: F) -> F {
        F(lanes!(|k| if self.0[k] < o.0[k] {
            self.0[k]
        } else {
            o.0[k]
        }))
    }
    /// arccos of each lane (rad, in [0, π]; NaN outside [−1, 1]) by `wide`'s `f64x4::acos`
    /// (Agner Fog's vector class library: rational approximations of asin on two ranges, a
    /// few ulp), the same operations in every variant of a kernel.
    #[inline(always)]
    pub(crate) fn acos(self) -> F {
        F(wide::f64x4::from(self.0).acos().to_array())
    }
    /// The larger of each pair, `o` where they compare unordered (as `maxpd`).
    #[inline(always)]
    pub(crate) fn max(self, o: F) -> F {
        F(lanes!(|k| if self.0[k] > o.0[k] {
            self.0[k]
        } else {
            o.0[k]
        }))
    }
    #[inline(always)]
    pub(crate) fn simd_le(self, o: F) -> M {
        M(lanes!(|k| mask(self.0[k] <= o.0[k])))
    }
    #[inline(always)]
    pub(crate) fn simd_lt(self, o: F) -> M {
        M(lanes!(|k| mask(self.0[k] < o.0[k])))
    }
    #[inline(always)]
    pub(crate) fn simd_gt(self, o: F) -> M {
        M(lanes!(|k| mask(self.0[k] > o.0[k])))
    }

    /// (sin x, cos x) of each lane, for |x| ≤ [`MAX_ANGLE`] (other lanes: unspecified values).
    /// The algorithm and the very operations of `wide`'s `f64x4::sin_cos` (after Agner Fog's
    /// vector class library; no fused multiply–add): x reduced by the nearest multiple q of π/2
    /// in three parts, the minimax polynomials of sin and cos on [−π/4, π/4], and q's low bits
    /// choosing and signing them.
    // The coefficients as published, digit for digit.
    #[allow(clippy::excessive_precision)]
    #[inline(always)]
    pub(crate) fn sin_cos(self) -> (F, F) {
        let c = F::splat;
        #[inline(always)]
        fn poly5(x: F, p: [f64; 6]) -> F {
            let c = F::splat;
            let x2 = x * x;
            let x4 = x2 * x2;
            (c(p[3]) * x + c(p[2])) * x2 + ((c(p[5]) * x + c(p[4])) * x4 + (c(p[1]) * x + c(p[0])))
        }
        const P_SIN: [f64; 6] = [
            -1.66666666666666307295E-1,
            8.33333333332211858878E-3,
            -1.98412698295895385996E-4,
            2.75573136213857245213E-6,
            -2.50507477628578072866E-8,
            1.58962301576546568060E-10,
        ];
        const P_COS: [f64; 6] = [
            4.16666666666665929218E-2,
            -1.38888888888730564116E-3,
            2.48015872888517045348E-5,
            -2.75573141792967388112E-7,
            2.08757008419747316778E-9,
            -1.13585365213876817300E-11,
        ];
        const DP1: f64 = 7.853981554508209228515625E-1 * 2.;
        const DP2: f64 = 7.94662735614792836714E-9 * 2.;
        const DP3: f64 = 3.06161699786838294307E-17 * 2.;
        // 2^52: adding it rounds a number in [0, 2^52) to the nearest integer (ties to even)
        // and leaves that integer in the low bits of the sum.
        const ROUND: f64 = 4503599627370496.0;
        let xa = self.abs();
        let t = xa * c(2.0 / std::f64::consts::PI) + c(ROUND);
        let y = t - c(ROUND);
        let q = t.bits();
        let x = ((xa - y * c(DP1)) - y * c(DP2)) - y * c(DP3);
        let x2 = x * x;
        let s = (x * x2) * poly5(x2, P_SIN) + x;
        let co = (x2 * x2) * poly5(x2, P_COS) + (c(1.0) - x2 * c(0.5));
        let swap = M(lanes!(|k| mask(q[k] & 1 != 0)));
        let sin = swap.select(co, s).bits();
        let cos = swap.select(s, co).bits();
        let x_bits = self.bits();
        let sign = 1u64 << 63;
        let sin = lanes!(|k| sin[k] ^ (((q[k] << 62) ^ x_bits[k]) & sign));
        let cos = lanes!(|k| cos[k] ^ ((q[k].wrapping_add(1) & 2) << 62));
        (F::from_bits(sin), F::from_bits(cos))
    }
}

/// Below this sin²δ (δ the half-opening of a leg's two solutions) a lane takes the scalar
/// path (the scalar kinematics itself switches to its reference solver at 1e-12).
pub const LEG_MARGIN: f64 = 1e-8;
/// Below this |sin(φ − θ)| of some leg a lane takes the scalar path (the scalar kinematics
/// reports a serial singularity below 1e-9). Towards a serial singularity the difference
/// between two roundings of τ (this kernel's and the scalar method's) grows about like
/// 1/|sin(φ − θ)|² (seen in the tests), past 1e-13/|sin(φ − θ)| well below this value.
pub const SERIAL_MARGIN: f64 = 0.05;
/// Below this |det J_θ| / (|J_θ1| |J_θ2| |J_θ3|) a lane takes the scalar path.
pub const PARALLEL_MARGIN: f64 = 1e-6;
/// Beyond this |ψx| or |ψy| (rad) a lane takes the scalar path (its sine and cosine by the
/// standard library's argument reduction).
pub const MAX_ANGLE: f64 = 100.0;
/// Below this |θ̇_i| relative to Σ_k |J_θik ẋ_k| (with a Coulomb term) a lane takes the scalar
/// path, which decides the sign of the friction.
const SIGN_MARGIN: f64 = 1e-9;

/// A 3-vector of lanes.
#[derive(Clone, Copy)]
pub(crate) struct V {
    pub(crate) x: F,
    pub(crate) y: F,
    pub(crate) z: F,
}

impl V {
    #[inline(always)]
    pub(crate) fn new(x: F, y: F, z: F) -> V {
        V { x, y, z }
    }
    #[inline(always)]
    pub(crate) fn splat(v: &Vector3<f64>) -> V {
        V::new(F::splat(v.x), F::splat(v.y), F::splat(v.z))
    }
    #[inline(always)]
    pub(crate) fn dot(self, o: V) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub(crate) fn cross(self, o: V) -> V {
        V::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    #[inline(always)]
    pub(crate) fn scale(self, s: F) -> V {
        V::new(self.x * s, self.y * s, self.z * s)
    }
    #[inline(always)]
    pub(crate) fn add(self, o: V) -> V {
        V::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
    #[inline(always)]
    pub(crate) fn sub(self, o: V) -> V {
        V::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
    /// The acceleration of the point at `self` from a point of the same rigid body whose
    /// acceleration is `a0`, the body turning at `omega` and accelerating at `alpha`.
    #[inline(always)]
    pub(crate) fn rigid_acceleration(self, a0: V, alpha: V, omega: V) -> V {
        a0.add(alpha.cross(self))
            .add(omega.cross(omega.cross(self)))
    }
}

/// Four platform poses and their first-order maps (V1–V3): the columns u, v, w of the
/// rotation and O7 (m) by the operations of `Pose::from_sin_cos` (so with its bits), and with
/// J_ω = [0 | om_x | om_y] and J_O7 = [ẑ | (ox_x, oy_x, 0) | (ox_y, oy_y, 0)] the columns of
/// the task Jacobians of the platform.
#[derive(Clone, Copy)]
pub(crate) struct PlatformLanes {
    pub(crate) u: V,
    pub(crate) v: V,
    pub(crate) w: V,
    pub(crate) o7: V,
    /// 1/(1 + cos ψx cos ψy).
    pub(crate) inv_k: F,
    /// ∂ψz/∂ψx, ∂ψz/∂ψy.
    pub(crate) dpsi: [F; 2],
    pub(crate) om_x: V,
    pub(crate) om_y: V,
    pub(crate) ox_x: F,
    pub(crate) ox_y: F,
    pub(crate) oy_x: F,
    pub(crate) oy_y: F,
}

impl PlatformLanes {
    /// The poses of platform radius p (m), heights z (m), (sin, cos) of ψx and of ψy and
    /// sum = cos ψx + cos ψy (> 0 in the lanes that are used).
    #[inline(always)]
    pub(crate) fn new(p: f64, z: F, (sa, ca): (F, F), (sb, cb): (F, F), sum: F) -> PlatformLanes {
        let one = F::splat(1.0);
        let tan_c = -(sa * sb) / sum;
        let cc = one / (one + tan_c * tan_c).sqrt();
        let sc = tan_c * cc;
        let sab = sa * sb;
        let u = V::new(cb * cc, sab * cc + ca * sc, sa * sc - ca * sb * cc);
        let v = V::new(-(cb * sc), ca * cc - sab * sc, ca * sb * sc + sa * cc);
        let w = V::new(sb, -(sa * cb), ca * cb);
        let half_p = F::splat(0.5 * p);
        let p = F::splat(p);
        let o7 = V::new(half_p * (u.x - v.y), -(p * u.y), z);
        let inv_k = one / (one + ca * cb);
        let dpsi = [-sb * inv_k, -sa * inv_k];
        let om_x = V::new(one + w.x * dpsi[0], w.y * dpsi[0], w.z * dpsi[0]);
        let om_y = V::new(w.x * dpsi[1], ca + w.y * dpsi[1], sa + w.z * dpsi[1]);
        let dox = |om: V| half_p * ((om.y * u.z - om.z * u.y) - (om.z * v.x - om.x * v.z));
        let doy = |om: V| -(p * (om.z * u.x - om.x * u.z));
        PlatformLanes {
            u,
            v,
            w,
            o7,
            inv_k,
            dpsi,
            om_x,
            om_y,
            ox_x: dox(om_x),
            ox_y: dox(om_y),
            oy_x: doy(om_x),
            oy_y: doy(om_y),
        }
    }
}

/// A body fixed to the platform, in the form the kernel uses.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Body {
    /// Mass (kg).
    mass: f64,
    /// Centre of mass in uvw (m).
    com: Vector3<f64>,
    /// Inertia about the centre of mass in uvw (kg·m²).
    inertia: Matrix3<f64>,
}

/// The model's constants as the four-lane kernel reads them, prepared once per batch
/// ([`VirtualWorkLanes::new`]; no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualWorkLanes {
    b: f64,
    p: f64,
    l1: f64,
    l2: f64,
    /// Lower and upper link: mass (kg), centre-of-mass distance (m), inertia (kg·m²).
    m1: f64,
    d1: f64,
    i1: f64,
    m2: f64,
    d2: f64,
    i2: f64,
    /// g (m/s²), acting along −z.
    gravity: f64,
    /// The platform and the payload (if any).
    bodies: [Body; 2],
    n_bodies: usize,
    /// The external force at O7 (N, base frame).
    force: Vector3<f64>,
    /// Drives: N² J_m (kg·m²), b (N·m·s/rad), f_c (N·m), if the model has them.
    drives: Option<(f64, f64, f64)>,
}

impl VirtualWorkLanes {
    /// The constants of `model`.
    pub fn new(model: &Model) -> VirtualWorkLanes {
        let body = |b: &crate::platform_body::PlatformBody| Body {
            mass: b.mass,
            com: b.com_uvw(),
            inertia: b.inertia_uvw(),
        };
        let platform = body(model.platform());
        let (payload, n_bodies) = match model.payload() {
            Some(p) => (body(p), 2),
            None => (platform, 1),
        };
        let (lo, up) = (model.lower_link(), model.upper_link());
        VirtualWorkLanes {
            b: model.b(),
            p: model.p(),
            l1: model.l1(),
            l2: model.l2(),
            m1: lo.mass,
            d1: lo.com_distance,
            i1: lo.inertia,
            m2: up.mass,
            d2: up.com_distance,
            i2: up.inertia,
            gravity: model.gravity(),
            bodies: [platform, payload],
            n_bodies,
            force: model.external_force(),
            drives: model
                .actuator()
                .map(|a| (a.reflected_inertia(), a.viscous, a.coulomb)),
        }
    }

    /// τ of four states (N·m per lane) and the mask of the lanes whose result is valid (all
    /// bits set) — the others must take the scalar path (module documentation).
    #[inline(always)]
    fn torques(&self, st: &[&TaskState; 4]) -> ([F; 3], M) {
        macro_rules! lane {
            (|$s:ident| $e:expr) => {
                F::new([
                    {
                        let $s = st[0];
                        $e
                    },
                    {
                        let $s = st[1];
                        $e
                    },
                    {
                        let $s = st[2];
                        $e
                    },
                    {
                        let $s = st[3];
                        $e
                    },
                ])
            };
        }
        let z = lane!(|s| s.x.x);
        let psi_x = lane!(|s| s.x.y);
        let psi_y = lane!(|s| s.x.z);
        let xd = [
            lane!(|s| s.x_dot.x),
            lane!(|s| s.x_dot.y),
            lane!(|s| s.x_dot.z),
        ];
        let xdd = [
            lane!(|s| s.x_ddot.x),
            lane!(|s| s.x_ddot.y),
            lane!(|s| s.x_ddot.z),
        ];
        let leg_sign = |m: LegMode| if m == LegMode::In { 1.0 } else { -1.0 };
        let sigma: [F; 3] = std::array::from_fn(|i| lane!(|s| leg_sign(s.mode.0[i])));
        let one = F::splat(1.0);
        let zero = F::splat(0.0);
        let big = F::splat(f64::MAX);
        // Every input finite (|v| ≤ MAX is false for NaN and ±∞), and the angles within the
        // range where the vector sin_cos reduces its argument exactly (|ψ| ≤ MAX_ANGLE).
        let max_angle = F::splat(MAX_ANGLE);
        let mut ok =
            z.abs().simd_le(big) & psi_x.abs().simd_le(max_angle) & psi_y.abs().simd_le(max_angle);
        for k in 0..3 {
            ok &= xd[k].abs().simd_le(big) & xdd[k].abs().simd_le(big);
        }

        // The pose (as `Pose::from_sin_cos`) and its first order (V1–V3).
        let (sa, ca) = psi_x.sin_cos();
        let (sb, cb) = psi_y.sin_cos();
        let sum = ca + cb;
        ok &= sum.simd_gt(F::splat(1e-6));
        let sab = sa * sb;
        let PlatformLanes {
            u,
            v,
            w,
            o7,
            inv_k,
            dpsi,
            om_x,
            om_y,
            ox_x,
            ox_y,
            oy_x,
            oy_y,
        } = PlatformLanes::new(self.p, z, (sa, ca), (sb, cb), sum);
        let p = F::splat(self.p);
        let half_p = F::splat(0.5 * self.p);

        // Second order (A1–A3) and the platform's full accelerations.
        let (ad, bd) = (xd[1], xd[2]);
        let psi_z_dot = dpsi[0] * ad + dpsi[1] * bd;
        let c2 = -(sab * (cb * ad * ad + ca * bd * bd) + F::splat(2.0) * sum * ad * bd)
            * (inv_k * inv_k);
        let omega = om_x.scale(ad).add(om_y.scale(bd));
        let alpha2 = w
            .scale(c2)
            .add(V::new(zero, -sa, ca).scale(ad * bd))
            .add(omega.cross(w).scale(psi_z_dot));
        let ru = alpha2.cross(u).add(omega.cross(omega.cross(u)));
        let rv = alpha2.cross(v).add(omega.cross(omega.cross(v)));
        let o72 = V::new(half_p * (ru.x - rv.y), -(p * ru.y), zero);
        let alpha = om_x.scale(xdd[1]).add(om_y.scale(xdd[2])).add(alpha2);
        let a_o7 = V::new(
            ox_x * xdd[1] + ox_y * xdd[2] + o72.x,
            oy_x * xdd[1] + oy_y * xdd[2] + o72.y,
            xdd[0],
        );

        // The legs (V5, A5) and their joint loads.
        let (l1, l2) = (F::splat(self.l1), F::splat(self.l2));
        let inv_l2 = F::splat(1.0 / self.l2);
        let g = F::splat(self.gravity);
        let (m1d1, d1) = (F::splat(self.m1 * self.d1), F::splat(self.d1));
        let (m2l1, m2d2, d2) = (
            F::splat(self.m2 * self.l1),
            F::splat(self.m2 * self.d2),
            F::splat(self.d2),
        );
        let (i1, i2) = (F::splat(self.i1), F::splat(self.i2));
        let lsum = self.l1 + self.l2;
        let ldiff = self.l2 - self.l1;
        let inv_2l1 = F::splat(0.5 / self.l1);
        let l_sq = F::splat(self.l1 * self.l1 - self.l2 * self.l2);
        let mut jt = [V::new(zero, zero, zero); 3];
        let mut td = [zero; 3];
        let mut tdd = [zero; 3];
        let mut rhs = V::new(zero, zero, zero);
        for i in 0..3 {
            let (ci, si) = LEG_DIRECTIONS[i];
            let (fc, fs) = (F::splat(ci), F::splat(si));
            let pc = F::splat(self.p * ci);
            let ps = F::splat(self.p * si);
            let q = u.scale(pc).add(v.scale(ps));
            let s = o7.add(q);
            let rho = fc * s.x + fs * s.y - F::splat(self.b);
            let zeta = s.z;
            // The elbow as the scalar kinematics solves it (`solve_leg`: d, and the discriminant
            // factored like Heron's formula), so that the two round alike near the edge of the
            // reach and near serial singularities.
            let d2s = rho * rho + zeta * zeta;
            let d = d2s.sqrt();
            let inv_d = one / d;
            let inv_r = inv_2l1 * inv_d;
            let cos_d = -(d2s + l_sq) * inv_r;
            let heron = (F::splat(lsum) - d)
                * (F::splat(ldiff) + d)
                * (d - F::splat(ldiff))
                * (F::splat(lsum) + d);
            let sin_d2 = heron * (inv_r * inv_r);
            ok &= sin_d2.simd_gt(F::splat(LEG_MARGIN));
            let sin_d = sin_d2.max(zero).sqrt();
            let (cos_g, sin_g) = (-rho * inv_d, zeta * inv_d);
            let sg = sigma[i];
            let ct = cos_g * cos_d - sg * sin_g * sin_d;
            let st = sin_g * cos_d + sg * cos_g * sin_d;
            let cp = (rho - l1 * ct) * inv_l2;
            let sp = (-zeta - l1 * st) * inv_l2;
            let sin_pt = sp * ct - cp * st;
            let cos_pt = cp * ct + sp * st;
            ok &= sin_pt.abs().simd_gt(F::splat(SERIAL_MARGIN));
            let e_phi = V::new(cp * fc, cp * fs, -sp);
            let de_phi = V::new(-sp * fc, -sp * fs, -cp);
            // J_S = J_O7 − [q]× J_ω: columns ẑ, (ox_x, oy_x, 0) + om_x × q, (ox_y, oy_y, 0) + om_y × q.
            let js1 = V::new(ox_x, oy_x, zero).add(om_x.cross(q));
            let js2 = V::new(ox_y, oy_y, zero).add(om_y.cross(q));
            let inv_b = one / (l1 * sin_pt);
            let a = V::new(e_phi.z, e_phi.dot(js1), e_phi.dot(js2));
            let jti = a.scale(inv_b);
            let lc = l1 * cos_pt;
            let jpi = V::new(de_phi.z, de_phi.dot(js1), de_phi.dot(js2))
                .sub(jti.scale(lc))
                .scale(inv_l2);
            let s2 = q.rigid_acceleration(o72, alpha2, omega);
            let xdv = V::new(xd[0], xd[1], xd[2]);
            let xddv = V::new(xdd[0], xdd[1], xdd[2]);
            let tdi = jti.dot(xdv);
            let pdi = jpi.dot(xdv);
            let td2 = tdi * tdi;
            let t2 = (e_phi.dot(s2) + lc * td2 + l2 * pdi * pdi) * inv_b;
            let p2 = (de_phi.dot(s2) - lc * t2 - l1 * sin_pt * td2) * inv_l2;
            let thdd = jti.dot(xddv) + t2;
            let phdd = jpi.dot(xddv) + p2;
            let q_theta = m1d1 * (g * ct - d1 * thdd) - i1 * thdd
                + m2l1 * (g * ct - l1 * thdd - d2 * (phdd * cos_pt - pdi * pdi * sin_pt));
            let q_phi =
                m2d2 * (g * cp - d2 * phdd - l1 * (thdd * cos_pt + td2 * sin_pt)) - i2 * phdd;
            rhs = rhs.add(jti.scale(q_theta)).add(jpi.scale(q_phi));
            jt[i] = jti;
            td[i] = tdi;
            tdd[i] = thdd;
        }

        // The platform bodies and the external force as one wrench about O7.
        let gv = V::new(zero, zero, F::splat(-self.gravity));
        let mut force = V::splat(&self.force);
        let mut moment = V::new(zero, zero, zero);
        let omega_b = V::new(omega.dot(u), omega.dot(v), omega.dot(w));
        let alpha_b = V::new(alpha.dot(u), alpha.dot(v), alpha.dot(w));
        for body in &self.bodies[..self.n_bodies] {
            let c = body.com;
            let q = u
                .scale(F::splat(c.x))
                .add(v.scale(F::splat(c.y)))
                .add(w.scale(F::splat(c.z)));
            let a_g = q.rigid_acceleration(a_o7, alpha, omega);
            let f = gv.sub(a_g).scale(F::splat(body.mass));
            let ii = |r: usize, x: V| {
                V::new(
                    F::splat(body.inertia[(0, r)]),
                    F::splat(body.inertia[(1, r)]),
                    F::splat(body.inertia[(2, r)]),
                )
                .dot(x)
            };
            let i_alpha = V::new(ii(0, alpha_b), ii(1, alpha_b), ii(2, alpha_b));
            let i_omega = V::new(ii(0, omega_b), ii(1, omega_b), ii(2, omega_b));
            let mb = i_alpha.add(omega_b.cross(i_omega));
            let m_w = u.scale(mb.x).add(v.scale(mb.y)).add(w.scale(mb.z));
            force = force.add(f);
            moment = moment.add(q.cross(f)).sub(m_w);
        }
        rhs = rhs.add(V::new(
            force.z,
            ox_x * force.x + oy_x * force.y + om_x.dot(moment),
            ox_y * force.x + oy_y * force.y + om_y.dot(moment),
        ));

        // J_θᵀ τ = −rhs by Cramer's rule: τ_i = −rhs·(jt_j × jt_k) / det, (i, j, k) cyclic.
        let c0 = jt[1].cross(jt[2]);
        let c1 = jt[2].cross(jt[0]);
        let c2v = jt[0].cross(jt[1]);
        let det = jt[0].dot(c0);
        let norms2 = jt[0].dot(jt[0]) * jt[1].dot(jt[1]) * jt[2].dot(jt[2]);
        ok &= (det * det).simd_gt(F::splat(PARALLEL_MARGIN * PARALLEL_MARGIN) * norms2);
        let inv_det = -(one / det);
        let mut tau = [
            rhs.dot(c0) * inv_det,
            rhs.dot(c1) * inv_det,
            rhs.dot(c2v) * inv_det,
        ];
        if let Some((refl, visc, coul)) = self.drives {
            let xdv = V::new(xd[0], xd[1], xd[2]);
            for i in 0..3 {
                let mut t = tau[i] + F::splat(refl) * tdd[i] + F::splat(visc) * td[i];
                if coul != 0.0 {
                    let scale =
                        (jt[i].x * xdv.x).abs() + (jt[i].y * xdv.y).abs() + (jt[i].z * xdv.z).abs();
                    // A rate that rounding could flip, or zero by cancellation: scalar path.
                    let exact_zero = scale.simd_le(zero);
                    ok &= td[i].abs().simd_gt(F::splat(SIGN_MARGIN) * scale) | exact_zero;
                    let sign = td[i]
                        .simd_gt(zero)
                        .select(one, td[i].simd_lt(zero).select(-one, zero));
                    t += F::splat(coul) * sign;
                }
                tau[i] = t;
            }
        }
        for t in &tau {
            ok &= t.abs().simd_le(big);
        }
        (tau, ok)
    }
}

impl VirtualWorkLanes {
    /// The kernel's own τ (N·m) of four states, `None` for a lane it leaves to the scalar
    /// method (module documentation).
    pub fn group(&self, group: &[&TaskState; 4]) -> [Option<Vector3<f64>>; 4] {
        let (tau, ok) = self.torques(group);
        let mask = ok.to_bitmask();
        let t = tau.map(F::to_array);
        std::array::from_fn(|k| {
            (mask & (1 << k) != 0).then(|| Vector3::new(t[0][k], t[1][k], t[2][k]))
        })
    }
}

/// A computation over four-lane values, run by [`run_lanes`] as compiled for the best
/// instruction set of the processor. Its `run` must be `#[inline(always)]`, so that it is
/// compiled into each variant.
pub(crate) trait LaneKernel {
    /// What the computation returns.
    type Output;
    /// The computation.
    fn run(self) -> Self::Output;
}

/// Runs `kernel`: on an x86-64 processor with AVX2 as compiled for AVX2 (chosen at run time),
/// elsewhere as compiled for the build's target. The two give the same bits: the arithmetic
/// is the same sequence of IEEE operations (no fused multiply–add, which Rust never forms by
/// itself), only its encoding (256-bit AVX or 128-bit SSE2 vectors) differs.
#[inline]
pub(crate) fn run_lanes<K: LaneKernel>(kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (detected just above), the one requirement of
        // calling a function compiled with it enabled.
        return unsafe { run_avx2(kernel) };
    }
    kernel.run()
}

/// [`run_lanes`]'s kernel compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run()
}

/// The arguments of [`virtual_work_lanes`].
struct VirtualWorkJob<'a> {
    lanes: &'a VirtualWorkLanes,
    model: &'a Model,
    states: &'a [TaskState],
    out: &'a mut [Result<Vector3<f64>, DynamicsError>],
}

impl LaneKernel for VirtualWorkJob<'_> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        virtual_work_lanes_portable(self.lanes, self.model, self.states, self.out);
    }
}

/// τ (N·m) of `states[k]` into `out[k]` on this thread, four states at a time; equal to
/// [`virtual_work::inverse_dynamics`] of each state to rounding, with its very error where it
/// fails (module documentation). No heap allocation on success. Run by [`run_lanes`] (AVX2
/// where the processor has it, the same bits either way).
///
/// # Panics
/// If the slices differ in length.
pub fn virtual_work_lanes(
    lanes: &VirtualWorkLanes,
    model: &Model,
    states: &[TaskState],
    out: &mut [Result<Vector3<f64>, DynamicsError>],
) {
    run_lanes(VirtualWorkJob {
        lanes,
        model,
        states,
        out,
    });
}

/// [`virtual_work_lanes`] for the build's target (inlined into the AVX2 variant).
#[inline(always)]
pub(crate) fn virtual_work_lanes_portable(
    lanes: &VirtualWorkLanes,
    model: &Model,
    states: &[TaskState],
    out: &mut [Result<Vector3<f64>, DynamicsError>],
) {
    assert_eq!(states.len(), out.len(), "one result per state");
    let mut s4 = states.chunks_exact(4);
    let mut o4 = out.chunks_exact_mut(4);
    for (s, o) in (&mut s4).zip(&mut o4) {
        let group = [&s[0], &s[1], &s[2], &s[3]];
        write_group(lanes, model, &group, o);
    }
    let (s, o) = (s4.remainder(), o4.into_remainder());
    if !s.is_empty() {
        // The tail, padded with its first state; only its own lanes are written.
        let group = std::array::from_fn(|k| &s[k.min(s.len() - 1)]);
        write_group(lanes, model, &group, o);
    }
}

/// The results of one group of four lanes into `out` (its first `out.len()` lanes).
#[inline(always)]
fn write_group(
    lanes: &VirtualWorkLanes,
    model: &Model,
    group: &[&TaskState; 4],
    out: &mut [Result<Vector3<f64>, DynamicsError>],
) {
    let (tau, ok) = lanes.torques(group);
    let mask = ok.to_bitmask();
    let t = tau.map(F::to_array);
    for (k, o) in out.iter_mut().enumerate() {
        *o = if mask & (1 << k) != 0 {
            Ok(Vector3::new(t[0][k], t[1][k], t[2][k]))
        } else {
            virtual_work::inverse_dynamics(model, group[k])
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::WorkingMode;

    /// The kernel chosen at run time (AVX2 where the processor has it) and the kernel of the
    /// build's target give the same bits, errors included, over moving states in every mode,
    /// some beyond the reach and some at rest (Coulomb sign left to the scalar path).
    #[test]
    fn the_dispatched_kernel_is_the_portable_kernel_bit_for_bit() {
        let model = Model::default();
        let states: Vec<TaskState> = (0..4003)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let rest = if k % 97 == 0 { 0.0 } else { 1.0 };
                TaskState {
                    x: Vector3::new(0.8 + 0.8 * t.sin(), 0.3 * (3.0 * t).sin(), -0.2 * t.cos()),
                    x_dot: Vector3::new(0.1 * t.cos(), 0.6 * (3.0 * t).cos(), 0.15 * t.sin())
                        * rest,
                    x_ddot: Vector3::new(-0.1 * t.sin(), -1.8 * (3.0 * t).sin(), 0.15 * t.cos()),
                    mode: WorkingMode::from_index(k % 8),
                }
            })
            .collect();
        let lanes = VirtualWorkLanes::new(&model);
        let mut dispatched = vec![Ok(Vector3::zeros()); states.len()];
        let mut portable = dispatched.clone();
        virtual_work_lanes(&lanes, &model, &states, &mut dispatched);
        virtual_work_lanes_portable(&lanes, &model, &states, &mut portable);
        let (mut ok, mut err) = (0, 0);
        for (d, p) in dispatched.iter().zip(&portable) {
            match (d, p) {
                (Ok(d), Ok(p)) => {
                    assert_eq!(d.map(f64::to_bits), p.map(f64::to_bits));
                    ok += 1;
                }
                _ => {
                    assert_eq!(d, p);
                    err += 1;
                }
            }
        }
        assert!(ok > 2000 && err > 100, "{ok} solved, {err} failed");
    }
}
