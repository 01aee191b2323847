//! Inverse position kinematics: every leg solution of a platform pose (SPEC §3.1).
//!
//! In the plane of leg i, with ρ_i = r_i − b the radial offset of the sphere centre from the
//! active axis and z_i its height, the lower link reaches the elbow E = l1·(cos θ, −sin θ)
//! and the upper link must span |S − E| = l2:
//!
//! ```text
//!   A cos θ + B sin θ + C = 0,   A = −2 l1 ρ,  B = 2 l1 z,  C = ρ² + z² + l1² − l2²
//! ```
//!
//! Writing (A, B) = R·(cos γ, sin γ): R cos(θ − γ) = −C, so θ = γ ∓ δ with δ = acos(−C/R).
//! This form has no division by C − A. The sign of the elbow,
//! sin(θ − φ) ∝ z cos θ + ρ sin θ = ±R sin δ / (2 l1), shows that θ = γ − δ is always the
//! elbow-out solution ('o', sin(φ − θ) < 0) and θ = γ + δ the elbow-in one ('i').
//! Then φ = atan2(−z − l1 sin θ, ρ − l1 cos θ).

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

use crate::error::KinematicsError;
use crate::model::Model;
use crate::pose::{leg_plane_coordinates, sphere_centres_of, Pose, Scalar};
pub use crate::state::{JointConfiguration, LegMode, WorkingMode, LEG_SINGULAR_TOL};

/// The result of inverse kinematics: a [`JointConfiguration`] (the name kept for readers of
/// the inverse-kinematics API).
pub type IkSolution = JointConfiguration;

/// Both solutions of one leg for a given sphere centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegSolutions {
    /// θ of the elbow-out and elbow-in solutions, wrapped to (−π, π] (rad).
    pub theta: [f64; 2],
    /// φ of the same two solutions, in (−π, π] (rad).
    pub phi: [f64; 2],
    /// |sin(φ − θ)| of the leg (equal for both solutions): 0 at a leg singularity, 1 when the
    /// links are perpendicular.
    pub elbow_sine: f64,
}

impl LegSolutions {
    /// Whether the leg is at (or within [`LEG_SINGULAR_TOL`] of) a serial singularity.
    pub fn singular(&self) -> bool {
        self.elbow_sine < LEG_SINGULAR_TOL
    }
    /// (θ, φ) of the requested mode (rad).
    pub fn get(&self, mode: LegMode) -> (f64, f64) {
        let k = usize::from(mode == LegMode::In);
        (self.theta[k], self.phi[k])
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Wraps an angle within (−3π, 3π) to (−π, π] with one comparison chain (no division).
#[inline]
fn wrap_near(a: f64) -> f64 {
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

/// θ and φ (rad, in (−π, π]) of the solution σ = −1 (elbow-out) or +1 (elbow-in) of a leg
/// with links l1, l2 (m) whose sphere centre has leg-plane coordinates (ρ, z) (m), inside the
/// reach: the arithmetic of [`solve_leg`], three atan2.
///
/// Vector form of θ = γ ∓ δ (one atan2 per angle, no other trigonometry): cos γ = A/R = −ρ/d,
/// sin γ = B/R = z/d, cos δ = −C/R, sin δ = √(1 − cos²δ) ≥ 0, and
/// cos θ = cos γ cos δ − σ sin γ sin δ, sin θ = sin γ cos δ + σ cos γ sin δ; φ = θ + σβ with the
/// elbow angle β ∈ [0, π] of the triangle l1, l2, d.
#[inline]
fn reference_pair(l1: f64, l2: f64, rho: f64, z: f64, sigma: f64) -> (f64, f64) {
    let a = -2.0 * l1 * rho;
    let b = 2.0 * l1 * z;
    let c = rho * rho + z * z + l1 * l1 - l2 * l2;
    let d = (rho * rho + z * z).sqrt();
    let r = 2.0 * l1 * d;
    let (cos_g, sin_g) = (a / r, b / r);
    let cos_d = (-c / r).clamp(-1.0, 1.0);
    // R² − C² factored like Heron's formula, (l1 + l2 − d)(l2 − l1 + d)(l1 − l2 + d)(l1 + l2 + d),
    // keeps sin δ accurate near a stretched or folded leg, where 1 − cos²δ cancels.
    let disc = (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d);
    let sin_d = disc.max(0.0).sqrt() / r;
    // The elbow angle β = |φ − θ| ∈ [0, π] is the same for both solutions (the triangle of
    // sides l1, l2, d): cos β = (d² − l1² − l2²)/(2 l1 l2) and, from Heron's formula for its
    // area, sin β = √disc / (2 l1 l2). Elbow-out has φ = θ − β (sin(φ − θ) < 0), elbow-in
    // φ = θ + β.
    let sin_b = disc.max(0.0).sqrt() / (2.0 * l1 * l2);
    let cos_b = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    let beta = sin_b.atan2(cos_b);
    let ct = cos_g * cos_d - sigma * sin_g * sin_d;
    let st = sin_g * cos_d + sigma * cos_g * sin_d;
    let t = st.atan2(ct);
    (wrap_near(t), wrap_near(t + sigma * beta))
}

/// Solves leg `leg` (0-based) for the sphere centre `s` (m, base frame).
pub fn solve_leg(
    model: &Model,
    leg: usize,
    s: &Vector3<f64>,
) -> Result<LegSolutions, KinematicsError> {
    let (rho, z) = leg_plane_coordinates(model, leg, s);
    let (l1, l2) = (model.l1(), model.l2());
    // Lengths of a few metres: no overflow, so plain square roots (hypot is several times
    // slower).
    let d = (rho * rho + z * z).sqrt();
    let r = 2.0 * l1 * d;
    let (min_reach, max_reach) = ((l1 - l2).abs(), l1 + l2);
    // |C| ≤ R ⟺ |l1 − l2| ≤ d ≤ l1 + l2; compare lengths for a shortfall in metres, and
    // accept round-off at the boundary (a leg exactly stretched or folded).
    let tol = 1e-12 * max_reach;
    if d > max_reach + tol || d < min_reach - tol || r == 0.0 {
        let too_far = d > max_reach;
        let shortfall = if d > max_reach {
            d - max_reach
        } else {
            min_reach - d
        };
        return Err(KinematicsError::OutOfReach {
            leg: leg + 1,
            shortfall,
            distance: d,
            min_reach,
            max_reach,
            too_far,
        });
    }
    let mut theta = [0.0; 2];
    let mut phi = [0.0; 2];
    for (k, sigma) in [(0, -1.0), (1, 1.0)] {
        (theta[k], phi[k]) = reference_pair(l1, l2, rho, z, sigma);
    }
    // The elbow sine as `reference_pair` forms it (sin β below).
    let disc = (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d);
    let sin_b = disc.max(0.0).sqrt() / (2.0 * l1 * l2);
    let elbow_sine = sin_b.min(1.0);
    Ok(LegSolutions {
        theta,
        phi,
        elbow_sine,
    })
}

/// Both solutions of one leg as cosines and sines of θ and φ, with no trigonometric function,
/// two square roots (d and √Δ) and two divisions (see [`solve_leg_cos_sin`]). Index 0 is elbow-out, 1 elbow-in, as
/// in [`LegSolutions`]. The angles themselves are formed on demand by [`LegCosSin::angles`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegCosSin {
    /// cos θ of the two solutions.
    pub cos_theta: [f64; 2],
    /// sin θ of the two solutions.
    pub sin_theta: [f64; 2],
    /// cos φ of the two solutions.
    pub cos_phi: [f64; 2],
    /// sin φ of the two solutions.
    pub sin_phi: [f64; 2],
    /// |sin(φ − θ)| (equal for both solutions), as [`LegSolutions::elbow_sine`].
    pub elbow_sine: f64,
    /// What [`LegCosSin::angles`] forms the angles from.
    angles: AngleSource,
}

/// The inputs of the angles of a [`LegCosSin`], so that they are the angles of [`solve_leg`]
/// bit for bit: the same arithmetic on the same numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
enum AngleSource {
    /// Solved by the algebra: the angles are those of [`reference_pair`] of the link lengths
    /// l1, l2 (m) and the leg-plane coordinates ρ, z (m) of the sphere centre.
    Plane { l1: f64, l2: f64, rho: f64, z: f64 },
    /// Solved by [`solve_leg`] (at the edge of the reach): its angles.
    Solved { theta: [f64; 2], phi: [f64; 2] },
}

impl Default for AngleSource {
    fn default() -> Self {
        AngleSource::Solved {
            theta: [0.0; 2],
            phi: [0.0; 2],
        }
    }
}

impl LegCosSin {
    /// Whether the leg is at (or within [`LEG_SINGULAR_TOL`] of) a serial singularity.
    pub fn singular(&self) -> bool {
        self.elbow_sine < LEG_SINGULAR_TOL
    }

    /// (cos θ, sin θ, cos φ, sin φ) of the requested mode.
    #[inline]
    pub fn get(&self, mode: LegMode) -> (f64, f64, f64, f64) {
        let k = usize::from(mode == LegMode::In);
        (
            self.cos_theta[k],
            self.sin_theta[k],
            self.cos_phi[k],
            self.sin_phi[k],
        )
    }

    /// The angles: θ and φ of both solutions in (−π, π], equal to those of [`solve_leg`] bit
    /// for bit (formed by its arithmetic, with six atan2).
    pub fn angles(&self) -> LegSolutions {
        let (mut theta, mut phi) = ([0.0; 2], [0.0; 2]);
        for k in 0..2 {
            (theta[k], phi[k]) = self.angle_pair(k);
        }
        LegSolutions {
            theta,
            phi,
            elbow_sine: self.elbow_sine,
        }
    }

    /// (θ, φ) of solution `k` (as [`LegCosSin::angles`]).
    #[inline]
    fn angle_pair(&self, k: usize) -> (f64, f64) {
        self.solution_angles(k)
            .resolve(self.sin_theta[k], self.cos_theta[k])
    }

    /// What the angles of solution `k` are formed from, without forming them.
    #[inline]
    pub(crate) fn solution_angles(&self, k: usize) -> SolutionAngles {
        match self.angles {
            AngleSource::Plane { l1, l2, rho, z } => SolutionAngles::Plane {
                sigma: if k == 0 { -1.0 } else { 1.0 },
                l1,
                l2,
                rho,
                z,
            },
            AngleSource::Solved { theta, phi } => SolutionAngles::Known {
                theta: theta[k],
                phi: phi[k],
            },
        }
    }

    /// The cosines and sines of given angle solutions.
    fn of_angles(legs: &LegSolutions) -> LegCosSin {
        let t = legs.theta.map(f64::sin_cos);
        let p = legs.phi.map(f64::sin_cos);
        LegCosSin {
            cos_theta: t.map(|x| x.1),
            sin_theta: t.map(|x| x.0),
            cos_phi: p.map(|x| x.1),
            sin_phi: p.map(|x| x.0),
            elbow_sine: legs.elbow_sine,
            angles: AngleSource::Solved {
                theta: legs.theta,
                phi: legs.phi,
            },
        }
    }
}

/// The angles (θ, φ) of one leg solution, kept unformed: the inputs from which the arithmetic
/// of [`solve_leg`] gives its angles bit for bit, or the angles themselves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum SolutionAngles {
    /// The solution σ = −1 (elbow-out) or +1 (elbow-in) of the leg of links l1, l2 (m) whose
    /// sphere centre has leg-plane coordinates ρ, z (m), inside the reach ([`reference_pair`]).
    Plane {
        sigma: f64,
        l1: f64,
        l2: f64,
        rho: f64,
        z: f64,
    },
    /// The angles θ, φ (rad).
    Known { theta: f64, phi: f64 },
}

impl SolutionAngles {
    /// (θ, φ) in (−π, π] (rad) of a solution whose (sin θ, cos θ) are given (three atan2 for
    /// [`SolutionAngles::Plane`], which forms the angles from the leg-plane coordinates with
    /// the arithmetic of [`solve_leg`] and does not need them; none for
    /// [`SolutionAngles::Known`]).
    #[inline]
    pub(crate) fn resolve(&self, _sin_theta: f64, _cos_theta: f64) -> (f64, f64) {
        match *self {
            SolutionAngles::Plane {
                sigma,
                l1,
                l2,
                rho,
                z,
            } => reference_pair(l1, l2, rho, z, sigma),
            SolutionAngles::Known { theta, phi } => (theta, phi),
        }
    }
}

/// Where a leg's sphere centre is relative to the leg's reach |l1 − l2| ≤ d ≤ l1 + l2, decided
/// with a tolerance (see [`LegPlane::reach`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reach {
    /// d beyond the reach by more than the tolerance (m).
    Outside,
    /// d within the tolerance of an end of the reach, or d itself within it of 0.
    Edge,
    /// d inside the reach by more than the tolerance.
    Inside,
}

/// One leg solved in its plane by the intersection of the circle of radius l1 about the
/// active axis with the circle of radius l2 about the sphere centre: the one algebra of the
/// leg behind [`solve_leg_cos_sin`], the workspace kernel and the design kernel.
///
/// With (ρ, z) the leg-plane coordinates of the sphere centre, d = √(ρ² + z²), R = 2 l1 d,
/// C = d² + l1² − l2² and Δ = R² − C² factored as (l1 + l2 − d)(l2 − l1 + d)(l1 − l2 + d)(l1 + l2 + d)
/// (accurate near a stretched or folded leg): cos γ = −ρ/d, sin γ = z/d,
/// cos δ = −C/R (clamped to [−1, 1]), sin δ = √Δ/R, and for σ = −1 (elbow-out, index 0) and
/// σ = +1 (elbow-in, index 1)
///
/// ```text
///   cos θ = cos γ cos δ − σ sin γ sin δ,   sin θ = sin γ cos δ + σ cos γ sin δ,
///   cos φ = (ρ − l1 cos θ)/l2,              sin φ = −(z + l1 sin θ)/l2,
/// ```
///
/// the upper-link direction (S − E)/l2 being (cos φ, −sin φ) in (radial, vertical) of the leg
/// plane. One division, 1/d, gives cos γ, sin γ, cos δ and sin δ (with 1/(2 l1) and 1/l2,
/// the same for the three legs of a pose). The elbow sine |sin(φ − θ)| = √Δ/(2 l1 l2), the
/// serial term of the leg, is divided as [`solve_leg`] divides it, so that it and the
/// decisions made with it (Δ, d, the singular flag) are those of [`solve_leg`]. Nothing is
/// decided here: the caller reads the edge of the reach from [`LegPlane::reach`] (the values
/// are finite only for 0 < d, and Δ is clamped at 0 outside the reach).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegPlane {
    /// ρ, the radial coordinate of the sphere centre from the active axis (m).
    rho: f64,
    /// z, its height (m).
    z: f64,
    /// l1 and l2 (m).
    l1: f64,
    l2: f64,
    /// d = √(ρ² + z²) (m).
    pub d: f64,
    /// Δ = R² − C² in its factored form (m⁴; negative outside the reach).
    pub disc: f64,
    /// cos γ, sin γ, cos δ, sin δ.
    cg: f64,
    sg: f64,
    cd: f64,
    sd: f64,
    /// 1/l2 (1/m).
    inv_l2: f64,
    /// The elbow sine |sin(φ − θ)| = √max(Δ, 0)/(2 l1 l2), at most 1.
    pub elbow_sine: f64,
}

impl LegPlane {
    /// Solves the leg of leg-plane coordinates (ρ, z) (m) and link lengths l1, l2 (m).
    #[inline(always)]
    pub(crate) fn new(l1: f64, l2: f64, rho: f64, z: f64) -> LegPlane {
        let d2 = rho * rho + z * z;
        let d = d2.sqrt();
        let inv_d = 1.0 / d;
        // 1/R = 1/(2 l1 d); 0.5/l1 and 1/l2 are loop invariants of the three legs.
        let inv_r = (0.5 / l1) * inv_d;
        let (cg, sg) = (-rho * inv_d, z * inv_d);
        let cd = (-(d2 + (l1 * l1 - l2 * l2)) * inv_r).clamp(-1.0, 1.0);
        let disc = (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d);
        let root = disc.max(0.0).sqrt();
        let sd = root * inv_r;
        LegPlane {
            rho,
            z,
            l1,
            l2,
            d,
            disc,
            cg,
            sg,
            cd,
            sd,
            inv_l2: 1.0 / l2,
            elbow_sine: (root / (2.0 * l1 * l2)).min(1.0),
        }
    }

    /// The leg of leg `leg` (0-based) of `model` for the sphere centre `s` (m, base frame).
    #[inline(always)]
    pub(crate) fn of_sphere(model: &Model, leg: usize, s: &Vector3<f64>) -> LegPlane {
        let (rho, z) = leg_plane_coordinates(model, leg, s);
        LegPlane::new(model.l1(), model.l2(), rho, z)
    }

    /// The edge information: [`Reach::Outside`] when d > l1 + l2 + tol or d < |l1 − l2| − tol,
    /// [`Reach::Edge`] when d is within `tol` (m) of either end or d ≤ tol, else
    /// [`Reach::Inside`].
    #[inline(always)]
    pub(crate) fn reach(&self, tol: f64) -> Reach {
        let (min_reach, max_reach) = ((self.l1 - self.l2).abs(), self.l1 + self.l2);
        let d = self.d;
        if d > max_reach + tol || d < min_reach - tol {
            Reach::Outside
        } else if d > max_reach - tol || d < min_reach + tol || d <= tol {
            Reach::Edge
        } else {
            Reach::Inside
        }
    }

    /// Whether the algebra decides this leg of [`solve_leg_cos_sin`]: Δ > 1e-10 (l1 + l2)⁴ and
    /// d > 0 (else the reference [`solve_leg`] decides, at the edge of the reach or beyond).
    #[inline(always)]
    pub(crate) fn decides(&self) -> bool {
        let max_reach = self.l1 + self.l2;
        // A NaN discriminant compares false.
        self.disc > 1e-10 * max_reach.powi(4) && self.d != 0.0
    }

    /// What the angles of the solution of `mode` are formed from, without forming them.
    #[inline(always)]
    pub(crate) fn solution_angles(&self, mode: LegMode) -> SolutionAngles {
        SolutionAngles::Plane {
            sigma: if mode == LegMode::In { 1.0 } else { -1.0 },
            l1: self.l1,
            l2: self.l2,
            rho: self.rho,
            z: self.z,
        }
    }

    /// (cos θ, sin θ, cos φ, sin φ) of the solution of `mode`.
    #[inline(always)]
    pub(crate) fn cos_sin(&self, mode: LegMode) -> (f64, f64, f64, f64) {
        let sigma = if mode == LegMode::In { 1.0 } else { -1.0 };
        let ct = self.cg * self.cd - sigma * self.sg * self.sd;
        let st = self.sg * self.cd + sigma * self.cg * self.sd;
        let cp = (self.rho - self.l1 * ct) * self.inv_l2;
        let ez = (self.z + self.l1 * st) * self.inv_l2;
        (ct, st, cp, -ez)
    }

    /// The row of A of this leg in the solution of `mode`: e(φ)ᵀ J_S with e(φ) = (S − E)/l2 the
    /// unit upper-link direction in the base frame, (c, s) = (cos α, sin α) of the leg and
    /// `j_s` the Jacobian of the sphere centre (as `LegConstraints::new` builds the rows).
    #[inline(always)]
    pub(crate) fn a_row(
        &self,
        mode: LegMode,
        (c, s): (f64, f64),
        j_s: &Matrix3<f64>,
    ) -> nalgebra::RowVector3<f64> {
        let (_, _, er, minus_ez) = self.cos_sin(mode);
        let e_phi = Vector3::new(er * c, er * s, -minus_ez);
        e_phi.transpose() * j_s
    }
}

/// Solves leg `leg` (0-based) for the sphere centre `s` (m, base frame) without angles: the
/// elbow is an intersection of the circle of radius l1 about the active axis with the circle of
/// radius l2 about the sphere centre, in the leg plane ([`LegPlane`]: one square root for d and
/// one for the discriminant, a division for 1/d and one for the elbow sine, no trigonometric
/// function).
///
/// Strictly inside the reach (Δ > 1e-10 (l1 + l2)⁴) the algebra decides; out of reach, or
/// within round-off of the edge, the reference [`solve_leg`] decides, so errors are the same.
/// The elbow sine and the singular flag are those of [`solve_leg`] bit for bit; the cosines
/// and sines agree with those of its angles to within round-off (multiplications by 1/d, 1/l2
/// where it divides). [`LegCosSin::angles`] forms its angles with its arithmetic, so they are
/// its angles bit for bit.
#[inline]
pub fn solve_leg_cos_sin(
    model: &Model,
    leg: usize,
    s: &Vector3<f64>,
) -> Result<LegCosSin, KinematicsError> {
    leg_cos_sin(model, leg, s)
}

/// [`solve_leg_cos_sin`] inlined into its callers (the three legs of a pose share 1/(2 l1)
/// and 1/l2, and the legs overlap in the pipeline), the reference kept out of line.
#[inline(always)]
fn leg_cos_sin(model: &Model, leg: usize, s: &Vector3<f64>) -> Result<LegCosSin, KinematicsError> {
    let sol = LegPlane::of_sphere(model, leg, s);
    if !sol.decides() {
        return leg_cos_sin_reference(model, leg, s);
    }
    let (c0, s0, cp0, sp0) = sol.cos_sin(LegMode::Out);
    let (c1, s1, cp1, sp1) = sol.cos_sin(LegMode::In);
    let elbow = AngleSource::Plane {
        l1: sol.l1,
        l2: sol.l2,
        rho: sol.rho,
        z: sol.z,
    };
    Ok(LegCosSin {
        cos_theta: [c0, c1],
        sin_theta: [s0, s1],
        cos_phi: [cp0, cp1],
        sin_phi: [sp0, sp1],
        elbow_sine: sol.elbow_sine,
        angles: elbow,
    })
}

/// The leg by the reference [`solve_leg`], where the algebra does not decide (out of reach or
/// at its edge).
#[cold]
#[inline(never)]
fn leg_cos_sin_reference(
    model: &Model,
    leg: usize,
    s: &Vector3<f64>,
) -> Result<LegCosSin, KinematicsError> {
    solve_leg(model, leg, s).map(|legs| LegCosSin::of_angles(&legs))
}

/// The cosines and sines of one joint configuration (see [`LegCosSin`]); the angles are
/// formed only by [`JointCosSin::configuration`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCosSin {
    /// Its working mode.
    pub mode: WorkingMode,
    /// cos θ_i.
    pub cos_theta: [f64; 3],
    /// sin θ_i.
    pub sin_theta: [f64; 3],
    /// cos φ_i.
    pub cos_phi: [f64; 3],
    /// sin φ_i.
    pub sin_phi: [f64; 3],
    /// Per leg, whether it is at a serial singularity.
    pub leg_singular: [bool; 3],
}

impl JointCosSin {
    /// Zero cosines and sines with the mode and leg flags given: the start of a fill.
    #[inline(always)]
    pub(crate) const fn unset(mode: WorkingMode, leg_singular: [bool; 3]) -> JointCosSin {
        JointCosSin {
            mode,
            cos_theta: [0.0; 3],
            sin_theta: [0.0; 3],
            cos_phi: [0.0; 3],
            sin_phi: [0.0; 3],
            leg_singular,
        }
    }

    /// The mode `mode` of three solved legs.
    #[inline]
    pub fn of_mode(legs: &[LegCosSin; 3], mode: WorkingMode) -> JointCosSin {
        let mut out = JointCosSin::unset(mode, [false; 3]);
        for (i, leg) in legs.iter().enumerate() {
            (
                out.cos_theta[i],
                out.sin_theta[i],
                out.cos_phi[i],
                out.sin_phi[i],
            ) = leg.get(mode.0[i]);
            out.leg_singular[i] = leg.singular();
        }
        out
    }

    /// The joint configuration with its angles θ, φ in (−π, π] (six atan2).
    pub fn configuration(&self) -> JointConfiguration {
        let ang = |s: f64, c: f64| wrap_near(s.atan2(c));
        JointConfiguration::solved(
            self.mode,
            std::array::from_fn(|i| ang(self.sin_theta[i], self.cos_theta[i])),
            std::array::from_fn(|i| ang(self.sin_phi[i], self.cos_phi[i])),
            self.leg_singular,
        )
    }
}

/// The cosines and sines of the one solution of `mode`, solving each leg for that solution
/// only; `None` when some leg is not decided by the algebra ([`LegPlane::decides`]: out of
/// reach or within round-off of its edge), where [`inverse_kinematics`] decides. Otherwise equal
/// bit for bit to `inverse_kinematics(model, pose)?.cos_sin(mode)` (the same [`LegPlane`]
/// arithmetic).
#[inline(always)]
pub(crate) fn mode_cos_sin(model: &Model, pose: &Pose, mode: WorkingMode) -> Option<JointCosSin> {
    let s = pose.sphere_centres();
    let mut out = JointCosSin::unset(mode, [false; 3]);
    for (i, s_i) in s.iter().enumerate() {
        let leg = LegPlane::of_sphere(model, i, s_i);
        if !leg.decides() {
            return None;
        }
        (
            out.cos_theta[i],
            out.sin_theta[i],
            out.cos_phi[i],
            out.sin_phi[i],
        ) = leg.cos_sin(mode.0[i]);
        out.leg_singular[i] = leg.elbow_sine < LEG_SINGULAR_TOL;
    }
    Some(out)
}

/// The three legs of a pose in cosine–sine form ([`solve_leg_cos_sin`]); every working mode
/// is a selection from them ([`JointCosSin::of_mode`]).
#[inline(always)]
pub fn solve_legs_cos_sin(model: &Model, pose: &Pose) -> Result<[LegCosSin; 3], KinematicsError> {
    let s = pose.sphere_centres();
    Ok([
        leg_cos_sin(model, 0, &s[0])?,
        leg_cos_sin(model, 1, &s[1])?,
        leg_cos_sin(model, 2, &s[2])?,
    ])
}

/// All eight inverse-kinematics solutions of a pose: both solutions of each leg as cosines and
/// sines ([`LegCosSin`]), every working mode a selection of one per leg. The angles are formed
/// only when asked for ([`IkSolutions::configuration`], [`IkSolutions::configurations`], or
/// by iterating), equal bit for bit to those of the reference solver [`solve_leg`] with
/// [`configuration_of_mode`]. Coincident solutions of a singular leg are kept (and flagged), so
/// there are always eight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolutions {
    legs: [LegCosSin; 3],
}

impl IkSolutions {
    /// The number of solutions, 8 (one per [`WorkingMode`]).
    pub const LEN: usize = 8;

    /// Both solutions of each leg.
    #[inline]
    pub fn legs(&self) -> &[LegCosSin; 3] {
        &self.legs
    }

    /// The cosines and sines of the solution of `mode`.
    #[inline]
    pub fn cos_sin(&self, mode: WorkingMode) -> JointCosSin {
        JointCosSin::of_mode(&self.legs, mode)
    }

    /// The cosines and sines of every solution, in the mode order of [`WorkingMode::all`].
    #[inline(always)]
    pub fn all_cos_sin(&self) -> [JointCosSin; 8] {
        let legs = &self.legs;
        let singular = [legs[0].singular(), legs[1].singular(), legs[2].singular()];
        let mut out = [JointCosSin::unset(WorkingMode::OOO, singular); 8];
        // Every index and mode a constant once the loops are unrolled.
        for (k, o) in out.iter_mut().enumerate() {
            o.mode = MODES[k];
            for (i, leg) in legs.iter().enumerate() {
                let j = (k >> (2 - i)) & 1;
                o.cos_theta[i] = leg.cos_theta[j];
                o.sin_theta[i] = leg.sin_theta[j];
                o.cos_phi[i] = leg.cos_phi[j];
                o.sin_phi[i] = leg.sin_phi[j];
            }
        }
        out
    }

    /// The solution of `mode` with its angles (by the arithmetic of [`solve_leg`], nine atan2).
    pub fn configuration(&self, mode: WorkingMode) -> JointConfiguration {
        let mut theta = [0.0; 3];
        let mut phi = [0.0; 3];
        for (i, leg) in self.legs.iter().enumerate() {
            (theta[i], phi[i]) = leg.angle_pair(usize::from(mode.0[i] == LegMode::In));
        }
        JointConfiguration::solved(
            mode,
            theta,
            phi,
            std::array::from_fn(|i| self.legs[i].singular()),
        )
    }

    /// The solution of index `k` ∈ 0..8 in the order of [`WorkingMode::all`], with its angles.
    pub fn get(&self, k: usize) -> JointConfiguration {
        self.configuration(WorkingMode::from_index(k))
    }

    /// Every solution with its angles, in the mode order of [`WorkingMode::all`] (by the
    /// arithmetic of [`solve_leg`]).
    pub fn configurations(&self) -> [JointConfiguration; 8] {
        let legs = self.legs.map(|leg| leg.angles());
        WorkingMode::all().map(|mode| configuration_of_mode(&legs, mode))
    }

    /// The solutions with their angles, in the mode order of [`WorkingMode::all`].
    pub fn iter(&self) -> std::array::IntoIter<JointConfiguration, 8> {
        self.configurations().into_iter()
    }

    /// 8.
    pub fn len(&self) -> usize {
        Self::LEN
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

impl IntoIterator for IkSolutions {
    type Item = JointConfiguration;
    type IntoIter = std::array::IntoIter<JointConfiguration, 8>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl IntoIterator for &IkSolutions {
    type Item = JointConfiguration;
    type IntoIter = std::array::IntoIter<JointConfiguration, 8>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// The modes of [`WorkingMode::all`] as a constant.
const MODES: [WorkingMode; 8] = {
    let mut modes = [WorkingMode::OOO; 8];
    let mut k = 0;
    while k < 8 {
        let mut i = 0;
        while i < 3 {
            if (k >> (2 - i)) & 1 == 1 {
                modes[k].0[i] = LegMode::In;
            }
            i += 1;
        }
        k += 1;
    }
    modes
};

/// All eight solutions of a pose in cosine–sine form, in the mode order of
/// [`WorkingMode::all`]: the selections of [`inverse_kinematics`] written out, its
/// [`IkSolutions::all_cos_sin`].
#[inline]
pub fn inverse_kinematics_cos_sin(
    model: &Model,
    pose: &Pose,
) -> Result<[JointCosSin; 8], KinematicsError> {
    Ok(inverse_kinematics(model, pose)?.all_cos_sin())
}

/// All eight inverse-kinematics solutions of a pose ([`IkSolutions`]: the legs solved without
/// trigonometric functions, the angles formed on demand). Fails as [`solve_leg`] does for the
/// first leg that cannot reach.
#[inline]
pub fn inverse_kinematics(model: &Model, pose: &Pose) -> Result<IkSolutions, KinematicsError> {
    Ok(IkSolutions {
        legs: solve_legs_cos_sin(model, pose)?,
    })
}

/// The inverse-kinematics solution of one working mode, with its angles (equal bit for bit to
/// those of the reference [`solve_leg`] with [`configuration_of_mode`]).
pub fn inverse_kinematics_mode(
    model: &Model,
    pose: &Pose,
    mode: WorkingMode,
) -> Result<JointConfiguration, KinematicsError> {
    Ok(inverse_kinematics(model, pose)?.configuration(mode))
}

/// The reference inverse kinematics: the eight solutions with their angles by [`solve_leg`]
/// (three atan2 per leg) and [`configuration_of_mode`], as the library computed them before
/// [`IkSolutions`]; kept to test the fast route against.
pub fn inverse_kinematics_reference(
    model: &Model,
    pose: &Pose,
) -> Result<[JointConfiguration; 8], KinematicsError> {
    let s = pose.sphere_centres();
    let legs = [
        solve_leg(model, 0, &s[0])?,
        solve_leg(model, 1, &s[1])?,
        solve_leg(model, 2, &s[2])?,
    ];
    Ok(WorkingMode::all().map(|mode| configuration_of_mode(&legs, mode)))
}

/// The joint configuration of one working mode from the solutions of the three legs.
pub fn configuration_of_mode(legs: &[LegSolutions; 3], mode: WorkingMode) -> JointConfiguration {
    let mut theta = [0.0; 3];
    let mut phi = [0.0; 3];
    for i in 0..3 {
        (theta[i], phi[i]) = legs[i].get(mode.0[i]);
    }
    JointConfiguration::solved(
        mode,
        theta,
        phi,
        std::array::from_fn(|i| legs[i].singular()),
    )
}

/// θ and φ (rad) of every leg in one mode as functions of the task coordinates, generic over
/// [`Scalar`] for automatic differentiation. Angles are not wrapped (the wrap is a constant
/// shift); the caller guarantees that the pose is reachable.
pub fn joint_angles_generic<T: Scalar>(
    model: &Model,
    mode: WorkingMode,
    z: T,
    psi_x: T,
    psi_y: T,
) -> ([T; 3], [T; 3]) {
    let s = sphere_centres_of(model.p(), z, psi_x, psi_y);
    let (l1, l2) = (model.l1(), model.l2());
    let mut theta = [T::zero(); 3];
    let mut phi = [T::zero(); 3];
    for i in 0..3 {
        let (c, sn) = crate::model::LEG_DIRECTIONS[i];
        let rho = s[i][0] * c + s[i][1] * sn - model.b();
        let zi = s[i][2];
        let a = rho * (-2.0 * l1);
        let b = zi * (2.0 * l1);
        let cc = rho * rho + zi * zi + l1 * l1 - l2 * l2;
        let r = (a * a + b * b).sqrt();
        let gamma = b.atan2(a);
        let delta = (-cc / r).acos();
        let sign = if mode.0[i] == LegMode::Out { -1.0 } else { 1.0 };
        let t = gamma + delta * sign;
        let (st, ct) = t.sin_cos();
        theta[i] = t;
        phi[i] = (-zi - st * l1).atan2(rho - ct * l1);
    }
    (theta, phi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worked_example_of_spec() {
        let m = Model::default();
        let pose = Pose::new(&m, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
        let sol = inverse_kinematics_mode(&m, &pose, WorkingMode::OOO).unwrap();
        let deg = sol.theta.map(f64::to_degrees);
        // SPEC prints (−27.83, −32.40, −43.99); the exact third angle is −43.9955°, so the
        // printed values agree to within 0.006° (the last one is truncated, not rounded).
        for (got, want) in deg.iter().zip([-27.83, -32.40, -43.99]) {
            assert!((got - want).abs() < 0.006, "{deg:?}");
        }
        assert_eq!(
            WorkingMode::of(&sol.theta, &sol.phi),
            Some(WorkingMode::OOO)
        );
    }

    #[test]
    fn every_solution_closes_every_leg_in_its_mode() {
        let m = Model::default();
        let pose = Pose::new(&m, 1.0, 0.2, -0.1).unwrap();
        let s = pose.sphere_centres();
        for sol in inverse_kinematics(&m, &pose).unwrap() {
            assert_eq!(WorkingMode::of(&sol.theta, &sol.phi), Some(sol.mode));
            for (i, s_i) in s.iter().enumerate() {
                let u = m.radial(i);
                let (st, ct) = sol.theta[i].sin_cos();
                let (sp, cp) = sol.phi[i].sin_cos();
                let leg = m.base_joint(i)
                    + u * (m.l1() * ct + m.l2() * cp)
                    + Vector3::z() * (-m.l1() * st - m.l2() * sp);
                assert!((leg - s_i).norm() < 1e-14, "{}", (leg - s_i).norm());
            }
        }
    }

    /// The one-mode solution is the selection of that mode from every solution, bit for bit,
    /// and is left to the general solver exactly where a leg is out of reach or at its edge.
    #[test]
    fn one_mode_is_the_selection_of_every_solution() {
        let m = Model::default();
        let reach = m.l1() + m.l2();
        let (mut some, mut none) = (0, 0);
        for iz in 0..=400 {
            let z = reach * (0.3 + 0.8 * iz as f64 / 400.0);
            for (a, b) in [(0.0, 0.0), (0.3, -0.2), (-0.1, 0.45)] {
                let pose = Pose::new(&m, z, a, b).unwrap();
                let s = pose.sphere_centres();
                let algebraic = (0..3).all(|i| LegPlane::of_sphere(&m, i, &s[i]).decides());
                let all = inverse_kinematics(&m, &pose);
                for mode in WorkingMode::all() {
                    match mode_cos_sin(&m, &pose, mode) {
                        Some(one) => {
                            assert!(algebraic);
                            assert_eq!(one, all.as_ref().unwrap().cos_sin(mode));
                            some += 1;
                        }
                        None => {
                            assert!(!algebraic);
                            none += 1;
                        }
                    }
                }
            }
        }
        assert!(some > 5000 && none > 1000, "{some} solved, {none} not");
    }

    #[test]
    fn the_mode_constant_is_the_mode_order() {
        assert_eq!(MODES, WorkingMode::all());
    }

    #[test]
    fn mode_strings_round_trip() {
        for (k, mode) in WorkingMode::all().iter().enumerate() {
            assert_eq!(mode.index(), k);
            assert_eq!(mode.to_string().parse::<WorkingMode>().unwrap(), *mode);
        }
        assert_eq!(WorkingMode::from_index(1).to_string(), "ooi");
        assert!("oox".parse::<WorkingMode>().is_err());
        assert!("oo".parse::<WorkingMode>().is_err());
    }

    #[test]
    fn unreachable_pose_names_leg_and_shortfall() {
        let m = Model::default();
        let pose = Pose::new(&m, 3.0, 0.0, 0.0).unwrap();
        match inverse_kinematics(&m, &pose).unwrap_err() {
            KinematicsError::OutOfReach { leg, shortfall, .. } => {
                assert_eq!(leg, 1);
                assert!((shortfall - (3.0 - 1.475)).abs() < 1e-12);
            }
            e => panic!("{e}"),
        }
    }

    /// A sphere centre inside the leg's least reach |l1 − l2| is too close, not too far:
    /// whether it lies on the active axis itself (d = 0) or next to it.
    #[test]
    fn sphere_inside_the_least_reach_cannot_be_folded_to() {
        let m = Model::default();
        let min_reach = (m.l1() - m.l2()).abs();
        let axis = m.radial(0) * m.b();
        for offset in [0.0, 0.3 * min_reach] {
            let s = axis + Vector3::z() * offset;
            match solve_leg(&m, 0, &s).unwrap_err() {
                e @ KinematicsError::OutOfReach {
                    leg,
                    shortfall,
                    distance,
                    too_far,
                    ..
                } => {
                    assert_eq!((leg, too_far), (1, false), "{e}");
                    assert!((distance - offset).abs() < 1e-15, "{e}");
                    assert!((shortfall - (min_reach - offset)).abs() < 1e-15, "{e}");
                    assert!(
                        e.to_string().contains("leg 1 cannot fold close enough"),
                        "{e}"
                    );
                }
                e => panic!("{e}"),
            }
        }
    }

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    }

    /// Against the half-angle formula of SPEC §3.1, θ = 2 atan2(−B ± √(A² + B² − C²), C − A),
    /// on poses spread over the workspace (away from C − A = 0, where it divides by zero).
    #[test]
    fn agrees_with_the_half_angle_formula() {
        let m = Model::default();
        let mut n = 0;
        for iz in 0..12 {
            for ia in -4..=4 {
                for ib in -4..=4 {
                    let z = 0.5 + 0.07 * iz as f64;
                    let Ok(pose) = Pose::new(&m, z, 0.08 * ia as f64, 0.08 * ib as f64) else {
                        continue;
                    };
                    let s = pose.sphere_centres();
                    for (i, s_i) in s.iter().enumerate() {
                        let Ok(leg) = solve_leg(&m, i, s_i) else {
                            continue;
                        };
                        let (rho, zz) = leg_plane_coordinates(&m, i, s_i);
                        let (a, b) = (-2.0 * m.l1() * rho, 2.0 * m.l1() * zz);
                        let c = rho * rho + zz * zz + m.l1().powi(2) - m.l2().powi(2);
                        let root = (a * a + b * b - c * c).sqrt();
                        if (c - a).abs() < 1e-3 {
                            continue;
                        }
                        let mut spec = [
                            2.0 * (-b + root).atan2(c - a),
                            2.0 * (-b - root).atan2(c - a),
                        ]
                        .map(wrap_angle);
                        spec.sort_by(f64::total_cmp);
                        let mut ours = leg.theta;
                        ours.sort_by(f64::total_cmp);
                        for k in 0..2 {
                            let d = wrap_angle(ours[k] - spec[k]).abs();
                            assert!(d < 1e-12, "leg {i} at z = {z}: {ours:?} vs {spec:?}");
                        }
                        n += 1;
                    }
                }
            }
        }
        assert!(n > 1000, "only {n} legs compared");
    }
}
