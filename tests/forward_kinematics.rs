//! Forward kinematics (SPEC §3.2) certified by independent means.
//!
//! The reference here shares no code with `rrs3::kinematics::forward`: it builds the sphere
//! centres in the base frame from SPEC §2.1 and finds the roots of the three distance
//! equations |S_i − S_k|² = 3p² in (φ1, φ2, φ3) by
//! - a dense multistart Newton (a grid of starts on the torus, distinct converged roots), and
//! - a sweep over φ3: for each φ3 the circle-sphere intersections give φ1 (from |S3 − S1|) and
//!   φ2 (from |S2 − S3|), and sign changes of |S1 − S2|² − 3p² along each of the four branches
//!   bracket the roots;
//!
//! and, for the root-isolation step alone, by a companion-matrix eigen-solve (nalgebra Schur)
//! of the same degree-16 polynomial.
//!
//! `RRS3_FK_STRESS=N cargo test --test forward_kinematics` raises the number of random
//! geometries (default 300) and adds N symmetric-θ cases: 6000 and 3000 have been run clean.

mod common;

use std::f64::consts::PI;

use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::kinematics::forward::{
    elimination_polynomial, forward_kinematics_gated, FkSolution, FkSolutions,
};
use rrs3::kinematics::inverse::{inverse_kinematics, wrap_angle, WorkingMode};
use rrs3::kinematics::poly;
use rrs3::model::Geometry;
use rrs3::state::JointConfiguration;
use rrs3::{KinematicsError, Model, Pose};

// ---------------------------------------------------------------------------------------------
// The gate of the proof
// ---------------------------------------------------------------------------------------------

thread_local! {
    /// (calls, modes that got the full Newton–Kantorovich test with the gate, without it).
    static GATE_TALLY: std::cell::Cell<(usize, usize, usize)> = const { std::cell::Cell::new((0, 0, 0)) };
}

/// `rrs3::kinematics::forward::forward_kinematics`, checked on every call of every test in this
/// file: the result equals, bit for bit (poses, φ, residuals, multiplicities, flags) or as the
/// same error, the result with the gate off (every mode through the full Newton–Kantorovich
/// test). Tallies the full tests of this thread in [`GATE_TALLY`].
fn forward_kinematics(model: &Model, theta: &[f64; 3]) -> Result<FkSolutions, KinematicsError> {
    let plain = rrs3::kinematics::forward::forward_kinematics(model, theta);
    let gated = forward_kinematics_gated(model, theta, true);
    let full = forward_kinematics_gated(model, theta, false);
    match (&gated, &full) {
        (Ok((a, na)), Ok((b, nb))) => {
            assert_eq!(a, b, "theta {theta:?}: the gate changes the result");
            assert!(na <= nb, "theta {theta:?}: {na} > {nb}");
            GATE_TALLY.with(|t| {
                let (c, x, y) = t.get();
                t.set((c + 1, x + na, y + nb));
            });
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "theta {theta:?}"),
        _ => panic!("theta {theta:?}: gated {gated:?} vs full {full:?}"),
    }
    let gated = gated.map(|(s, _)| s);
    assert_eq!(
        format!("{plain:?}"),
        format!("{gated:?}"),
        "theta {theta:?}: forward_kinematics is not the gated path"
    );
    if let Ok(fk) = &plain {
        check_output(theta, fk);
    }
    check_against_kept_reference(model, theta, &plain);
    plain
}

/// The fast kernels of `forward_kinematics` against the kept reference code
/// (`forward_kinematics_reference`), on every call of this file (random geometries, folds,
/// multiple roots, φ near ±180°): the same error, or the same number of modes in the same
/// order with the same multiplicities, flags and working modes, and poses, angles and
/// residuals equal to 1e-13 (absolute for angles, modulo 2π, relative to L and L² for lengths
/// and residuals), divided by the reciprocal condition number σ_min/σ_max of the closure
/// Jacobian (of the independent reference below, at the reference's angles) where it is
/// below 1: the two routes stop Newton's method at different steps, and the rounding left in
/// a root grows like the condition number (the Euler angles also divided by cos ψy, their
/// conditioning as functions of R near gimbal lock). Modes whose first sort key O7z ties to that
/// tolerance (symmetric θ, where the 120° symmetry maps modes onto modes of equal O7z) may
/// come in either order within their tie: there each fast mode is matched with a distinct
/// reference mode of the tie. A leg exactly stretched or folded (elbow sine zero to the
/// tolerance, flagged serial-singular in both) may get either letter.
fn check_against_kept_reference(
    model: &Model,
    theta: &[f64; 3],
    fast: &Result<FkSolutions, KinematicsError>,
) {
    let reference = rrs3::kinematics::forward::forward_kinematics_reference(model, theta);
    let (fast, reference) = match (fast, &reference) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string(), "theta {theta:?}");
            return;
        }
        _ => panic!("theta {theta:?}: fast {fast:?} vs reference {reference:?}"),
    };
    assert_eq!(fast.len(), reference.len(), "theta {theta:?}");
    let length = model.b().max(model.p()).max(model.l1()).max(model.l2());
    let legs = Legs::new(model, theta);
    let rcond: Vec<f64> = reference
        .iter()
        .map(|b| {
            let sv = legs.jac(&b.joints.phi).singular_values();
            (sv.min() / sv.max()).min(1.0)
        })
        .collect();
    // Whether fast mode `a` is reference mode `k` to the tolerance of `k`.
    let same = |a: &FkSolution, k: usize| {
        let (b, rc) = (&reference[k], rcond[k]);
        let close = |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-13 * scale / rc;
        let close_angle = |x: f64, y: f64| {
            let d = (x - y).rem_euclid(2.0 * PI);
            d.min(2.0 * PI - d) <= 1e-13 / rc
        };
        // The Euler angles are functions of R conditioned like 1/cos ψy (gimbal lock).
        let close_euler = |x: f64, y: f64| {
            let d = (x - y).rem_euclid(2.0 * PI);
            d.min(2.0 * PI - d) <= 1e-13 / (rc * b.pose.psi_y.cos())
        };
        // A leg's letter where its elbow sine sin(φ_i − θ_i) is zero to the tolerance (a leg
        // exactly stretched or folded, flagged serial-singular in both) is the sign of
        // round-off: compared elsewhere.
        // (`mode` is `None` when one is exactly zero.)
        let zero = |i: usize| (b.joints.phi[i] - b.joints.theta[i]).sin().abs() <= 1e-13 / rc;
        let letters_agree = (0..3).all(|i| zero(i) || a.joints.mode.0[i] == b.joints.mode.0[i])
            && ((0..3).any(zero) || a.mode == b.mode);
        a.multiplicity == b.multiplicity
            && a.singular == b.singular
            && letters_agree
            && a.joints.leg_singular == b.joints.leg_singular
            && a.joints.theta == b.joints.theta
            && (0..3).all(|i| {
                close_angle(a.joints.phi[i], b.joints.phi[i])
                    && close(a.pose.o7[i], b.pose.o7[i], length)
            })
            && close_euler(a.pose.psi_x, b.pose.psi_x)
            && close_euler(a.pose.psi_y, b.pose.psi_y)
            && close_euler(a.pose.psi_z(), b.pose.psi_z())
            && (a.pose.rotation - b.pose.rotation).amax() <= 1e-13 / rc
            && close(a.residual, b.residual, length * length)
    };
    // Ties of O7z among the reference modes: [tie_start[k], tie_end[k]) holds mode k.
    let n = reference.len();
    let ties = |k: usize, m: usize| {
        let tol = 1e-13 * length / rcond[k].min(rcond[m]);
        (reference[k].pose.o7.z - reference[m].pose.o7.z).abs() <= tol
    };
    let mut used = vec![false; n];
    for (k, a) in fast.iter().enumerate() {
        let what = format!(
            "theta {theta:?} (rcond {:e}): fast {a:?} vs reference {:?}",
            rcond[k], reference[k]
        );
        let mut lo = k;
        while lo > 0 && ties(lo - 1, lo) {
            lo -= 1;
        }
        let mut hi = k + 1;
        while hi < n && ties(hi - 1, hi) {
            hi += 1;
        }
        let found = if !used[k] && same(a, k) {
            Some(k)
        } else {
            (lo..hi).find(|&m| !used[m] && same(a, m))
        };
        let Some(m) = found else {
            panic!("{what}");
        };
        used[m] = true;
    }
}

/// The output stage against its plain definition, on every call of this file: the joints are
/// exactly `JointConfiguration::from_angles` of θ and the reported φ (each φ is wrap_angle of
/// itself), and the order is the stable sort by (−O7z, ψx, ψy, ψz).
fn check_output(theta: &[f64; 3], fk: &FkSolutions) {
    for s in fk.iter() {
        assert_eq!(
            s.joints,
            JointConfiguration::from_angles(*theta, s.joints.phi),
            "theta {theta:?}"
        );
        for &p in &s.joints.phi {
            assert_eq!(p.to_bits(), wrap_angle(p).to_bits(), "theta {theta:?}");
        }
    }
    let key = |s: &FkSolution| [-s.pose.o7.z, s.pose.psi_x, s.pose.psi_y, s.pose.psi_z()];
    for w in fk.windows(2) {
        let (a, b) = (key(&w[0]), key(&w[1]));
        let ord = a
            .iter()
            .zip(&b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal);
        assert!(ord.is_le(), "theta {theta:?}: not sorted");
    }
}

#[test]
fn the_gate_skips_the_full_proof_at_regular_roots_only() {
    // Regular θ on several geometries: the gate decides nearly every mode, and (checked in the
    // wrapper) its answer is the full test's.
    GATE_TALLY.with(|t| t.set((0, 0, 0)));
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for model in geometries().into_iter().take(12) {
        for _ in 0..100 {
            if let Some((t, _)) = random_theta_from_pose(&model, &mut rng) {
                let _ = forward_kinematics(&model, &t);
            }
        }
    }
    let (calls, gated, full) = GATE_TALLY.with(|t| t.get());
    eprintln!("regular: {calls} calls, full tests {gated} gated vs {full} ungated");
    assert!(calls >= 300 && full >= 4 * calls, "{calls} {full}");
    // Measured: 104 of 2870 modes (3.6 %) get the full test, those whose Jacobian is
    // ill-conditioned (reciprocal condition number below 2·SINGULAR_TOL).
    assert!(
        gated * 10 <= full,
        "the gate decides too few modes: {gated} of {full}"
    );
    // The worked example: no full test at all.
    let model = Model::default();
    let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
    let theta = rrs3::kinematics::inverse::inverse_kinematics_mode(&model, &pose, WorkingMode::OOO)
        .unwrap()
        .theta;
    let (fk, n) = forward_kinematics_gated(&model, &theta, true).unwrap();
    assert_eq!(n, 0, "{fk:?}");
    // The reproducers at an exact multiple root and next to folds: the gate hands every
    // ill-conditioned mode to the full test (the results agree: checked in the wrapper).
    for t in [
        [-116.56051986449755, 14.114212526983257, -116.56051986449732],
        [165.2766230509245, -117.64143935456858, 79.14057071258158],
        [51.87758134044178, 98.20835044621656, -140.76026991970346],
    ] {
        let theta = deg(t);
        let fk = forward_kinematics(&model, &theta).unwrap();
        let (_, n) = forward_kinematics_gated(&model, &theta, true).unwrap();
        let singular = fk.iter().filter(|s| s.singular).count();
        assert!(
            singular >= 1 && n >= singular,
            "{t:?}: {n} full tests, {fk:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Independent reference
// ---------------------------------------------------------------------------------------------

/// The three legs with θ fixed: elbows E_i and the plane directions, straight from SPEC §2.1.
struct Legs {
    elbow: [Vector3<f64>; 3],
    radial: [Vector3<f64>; 3],
    l2: f64,
    side2: f64,
}

impl Legs {
    fn new(m: &Model, theta: &[f64; 3]) -> Legs {
        let alpha = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];
        let radial = alpha.map(|a: f64| Vector3::new(a.cos(), a.sin(), 0.0));
        let elbow = std::array::from_fn(|i| {
            radial[i] * (m.b() + m.l1() * theta[i].cos()) - Vector3::z() * (m.l1() * theta[i].sin())
        });
        Legs {
            elbow,
            radial,
            l2: m.l2(),
            side2: 3.0 * m.p() * m.p(),
        }
    }
    /// S_i = E_i + Z(α_i)·(l2 cos φ, 0, −l2 sin φ).
    fn sphere(&self, i: usize, phi: f64) -> Vector3<f64> {
        self.elbow[i] + (self.radial[i] * phi.cos() - Vector3::z() * phi.sin()) * self.l2
    }
    fn dsphere(&self, i: usize, phi: f64) -> Vector3<f64> {
        (-self.radial[i] * phi.sin() - Vector3::z() * phi.cos()) * self.l2
    }
    /// (|S1 − S2|², |S2 − S3|², |S3 − S1|²) − 3p² (m²).
    fn f(&self, phi: &[f64; 3]) -> Vector3<f64> {
        let s = [0, 1, 2].map(|i| self.sphere(i, phi[i]));
        Vector3::new(
            (s[0] - s[1]).norm_squared() - self.side2,
            (s[1] - s[2]).norm_squared() - self.side2,
            (s[2] - s[0]).norm_squared() - self.side2,
        )
    }
    fn jac(&self, phi: &[f64; 3]) -> Matrix3<f64> {
        let s = [0, 1, 2].map(|i| self.sphere(i, phi[i]));
        let d = [0, 1, 2].map(|i| self.dsphere(i, phi[i]));
        let mut j = Matrix3::zeros();
        for (q, (i, k)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
            j[(q, i)] = 2.0 * (s[i] - s[k]).dot(&d[i]);
            j[(q, k)] = -2.0 * (s[i] - s[k]).dot(&d[k]);
        }
        j
    }
    /// Damped Newton; the root (wrapped) if it converges to max|f| ≤ 1e-13 m².
    fn newton(&self, start: [f64; 3]) -> Option<[f64; 3]> {
        let mut phi = start;
        for _ in 0..60 {
            let f = self.f(&phi);
            if f.amax() <= 1e-13 {
                return Some(phi.map(wrap_angle));
            }
            let step = self.jac(&phi).lu().solve(&(-f))?;
            let scale = (0.5 / step.amax()).min(1.0);
            for i in 0..3 {
                phi[i] += scale * step[i];
            }
        }
        None
    }
    /// Roots of the leg-i circle at distance √3p from the point q: a cos φ + b sin φ = c.
    fn circle_points(&self, i: usize, q: &Vector3<f64>) -> Option<[f64; 2]> {
        // |E + l2 d(φ) − q|² = 3p²  ⇔  2 l2 (E − q)·d(φ) = 3p² − |E − q|² − l2².
        let w = self.elbow[i] - q;
        let a = 2.0 * self.l2 * w.dot(&self.radial[i]);
        let b = -2.0 * self.l2 * w.z;
        let c = self.side2 - w.norm_squared() - self.l2 * self.l2;
        let r = a.hypot(b);
        if r == 0.0 || c.abs() > r {
            return None;
        }
        let g = b.atan2(a);
        let d = (c / r).acos();
        Some([g + d, g - d])
    }
    /// Sweep over φ3 with `n` samples along each of the four branches.
    fn sweep(&self, n: usize) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        // For each φ3: the 4 branch values of |S1 − S2|² − 3p², with (φ1, φ2).
        let branch = |phi3: f64| -> [Option<(f64, f64, f64)>; 4] {
            let s3 = self.sphere(2, phi3);
            let p1 = self.circle_points(0, &s3);
            let p2 = self.circle_points(1, &s3);
            let mut o = [None; 4];
            if let (Some(p1), Some(p2)) = (p1, p2) {
                for a in 0..2 {
                    for b in 0..2 {
                        let g = (self.sphere(0, p1[a]) - self.sphere(1, p2[b])).norm_squared()
                            - self.side2;
                        o[2 * a + b] = Some((g, p1[a], p2[b]));
                    }
                }
            }
            o
        };
        let h = 2.0 * PI / n as f64;
        let mut prev = branch(-PI);
        for k in 1..=n {
            let x1 = -PI + k as f64 * h;
            let cur = branch(x1);
            for br in 0..4 {
                if let (Some(p), Some(c)) = (prev[br], cur[br]) {
                    if p.0 * c.0 <= 0.0 {
                        // Bisection on φ3 along this branch, then Newton on the full system.
                        let (mut lo, mut hi, mut glo) = (x1 - h, x1, p.0);
                        let mut ok = true;
                        for _ in 0..60 {
                            let mid = 0.5 * (lo + hi);
                            match branch(mid)[br] {
                                Some(v) if v.0 * glo > 0.0 => {
                                    lo = mid;
                                    glo = v.0;
                                }
                                Some(_) => hi = mid,
                                None => {
                                    ok = false;
                                    break;
                                }
                            }
                        }
                        if let (true, Some(v)) = (ok, branch(0.5 * (lo + hi))[br]) {
                            if let Some(r) = self.newton([v.1, v.2, 0.5 * (lo + hi)]) {
                                push_distinct(&mut out, r);
                            }
                        }
                    }
                }
            }
            prev = cur;
        }
        out
    }
    /// Multistart Newton from an n³ grid of starts.
    fn multistart(&self, n: usize) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let g = |k: usize| -PI + (k as f64 + 0.5) * 2.0 * PI / n as f64;
        for a in 0..n {
            for b in 0..n {
                for c in 0..n {
                    if let Some(r) = self.newton([g(a), g(b), g(c)]) {
                        push_distinct(&mut out, r);
                    }
                }
            }
        }
        out
    }
    /// The reference root set: union of the sweep and the multistart.
    fn reference(&self) -> Vec<[f64; 3]> {
        let mut all = self.sweep(720);
        for r in self.multistart(12) {
            push_distinct(&mut all, r);
        }
        all
    }
    /// Smallest singular value of the Jacobian at a root (m²/rad): 0 at a double root.
    fn sigma_min(&self, phi: &[f64; 3]) -> f64 {
        self.jac(phi).singular_values().min()
    }
}

fn angle_dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3)
        .map(|i| wrap_angle(a[i] - b[i]).abs())
        .fold(0.0, f64::max)
}

fn push_distinct(v: &mut Vec<[f64; 3]>, r: [f64; 3]) {
    if !v.iter().any(|x| angle_dist(x, &r) < 1e-6) {
        v.push(r);
    }
}

// ---------------------------------------------------------------------------------------------
// Inputs
// ---------------------------------------------------------------------------------------------

fn model_with(b: f64, p: f64, l1: f64, l2: f64) -> Option<Model> {
    let d = Model::default();
    Model::new(
        d.gravity(),
        Geometry {
            base_radius: b,
            platform_radius: p,
            lower_link_length: l1,
            upper_link_length: l2,
        },
        *d.lower_link(),
        *d.upper_link(),
        *d.platform(),
        None,
        None,
    )
    .ok()
}

/// Several geometries, b = p (the default) and b ≠ p.
fn geometries() -> Vec<Model> {
    vec![
        Model::default(),
        model_with(0.8, 0.3, 0.5, 0.9).unwrap(),
        model_with(0.25, 0.6, 0.7, 0.5).unwrap(),
        model_with(1.2, 0.9, 0.35, 0.4).unwrap(),
        model_with(0.05, 0.08, 0.1, 0.12).unwrap(),
    ]
}

/// A random reachable θ of `model`: IK of a random pose in a random working mode.
fn random_theta_from_pose(model: &Model, rng: &mut ChaCha8Rng) -> Option<([f64; 3], Pose)> {
    let reach = model.l1() + model.l2();
    let z = rng.random_range(-0.2 * reach..0.95 * reach);
    let psi_x = rng.random_range(-0.7..0.7);
    let psi_y = rng.random_range(-0.7..0.7);
    let pose = Pose::new(model, z, psi_x, psi_y).ok()?;
    let sols = inverse_kinematics(model, &pose).ok()?;
    let k = rng.random_range(0..8);
    Some((sols.get(k).theta, pose))
}

fn fk_phis(fk: &[FkSolution]) -> Vec<[f64; 3]> {
    fk.iter().map(|s| s.joints.phi).collect()
}

#[derive(Default, Debug)]
struct Stats {
    cases: usize,
    certified: usize,
    near_singular: usize,
    no_assembly: usize,
    histogram: [usize; 17],
    worst_residual: f64,
}

/// Compares FK with the independent reference on one θ; returns false when the case is too
/// close to a double root for an exact count (then only the one-sided checks apply).
fn check_against_reference(model: &Model, theta: &[f64; 3], stats: &mut Stats) {
    stats.cases += 1;
    let legs = Legs::new(model, theta);
    let reference = legs.reference();
    let fk = forward_kinematics(model, theta);
    let fk_list: Vec<FkSolution> = match &fk {
        Ok(s) => s.to_vec(),
        Err(KinematicsError::NoAssembly { .. }) => Vec::new(),
        Err(e) => panic!("theta {theta:?}: {e}"),
    };
    let side2 = 3.0 * model.p() * model.p();
    // Every FK solution is real: residual recomputed here, and the reported one, are tiny.
    for s in &fk_list {
        let f = legs.f(&s.joints.phi).amax();
        assert!(
            f <= 1e-12 * side2 && s.residual <= 1e-12 * side2,
            "theta {theta:?}: residual {f} / {}",
            s.residual
        );
        stats.worst_residual = stats.worst_residual.max(s.residual);
    }
    // Distinct.
    for (i, a) in fk_list.iter().enumerate() {
        for b in &fk_list[..i] {
            assert!(
                angle_dist(&a.joints.phi, &b.joints.phi) > 1e-7,
                "theta {theta:?}: duplicate"
            );
        }
    }
    // A case is near-singular if some root has a nearly singular Jacobian (a double root
    // close by) or two reference roots are close; its exact count is then not certified
    // by sign changes, but FK must still contain every well-conditioned reference root.
    let scale = side2 * model.l2().max(model.l1());
    let singular = reference
        .iter()
        .chain(fk_phis(&fk_list).iter())
        .any(|r| legs.sigma_min(r) < 1e-4 * scale);
    let fk_phi = fk_phis(&fk_list);
    for r in &reference {
        let hit = fk_phi.iter().any(|p| angle_dist(p, r) < 1e-6);
        assert!(
            hit || (singular && legs.sigma_min(r) < 1e-3 * scale),
            "theta {theta:?} {:?}: reference root {r:?} missing from FK ({} vs {} roots)\nFK: {fk_phi:?}\nref: {reference:?}",
            model.geometry(),
            fk_phi.len(),
            reference.len()
        );
    }
    // A multiple mode is flagged singular; a reference root with a well-conditioned Jacobian
    // is a simple mode of FK.
    for s in &fk_list {
        assert!(
            s.multiplicity >= 1 && (s.multiplicity == 1 || s.singular),
            "{s:?}"
        );
    }
    for r in reference
        .iter()
        .filter(|r| legs.sigma_min(r) > 1e-1 * scale)
    {
        assert!(
            fk_list
                .iter()
                .any(|s| angle_dist(&s.joints.phi, r) < 1e-6 && s.multiplicity == 1),
            "theta {theta:?}: reference root {r:?} not a simple mode"
        );
    }
    if singular {
        stats.near_singular += 1;
    } else {
        assert!(
            fk_list.iter().all(|s| s.multiplicity == 1),
            "theta {theta:?}: multiple mode away from any singularity"
        );
        assert_eq!(
            fk_list.len(),
            reference.len(),
            "theta {theta:?}: FK {fk_phi:?} vs reference {reference:?}"
        );
        stats.certified += 1;
    }
    if fk_list.is_empty() {
        stats.no_assembly += 1;
    }
    stats.histogram[fk_list.len()] += 1;
}

#[test]
fn counts_certified_by_multistart_and_sweep() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut stats = Stats::default();
    for model in geometries() {
        for k in 0..130 {
            let theta = if k % 4 == 3 {
                // Uniform θ: often no assembly at all, or few modes.
                [0, 1, 2].map(|_| rng.random_range(-PI..PI))
            } else {
                match random_theta_from_pose(&model, &mut rng) {
                    Some((t, _)) => t,
                    None => continue,
                }
            };
            check_against_reference(&model, &theta, &mut stats);
        }
    }
    eprintln!("{stats:?}");
    assert!(stats.certified >= 500, "{stats:?}");
    assert!(stats.near_singular * 20 <= stats.cases, "{stats:?}");
    assert!(stats.no_assembly > 10, "{stats:?}");
    // Cases with fewer than 8 modes and with more are both present.
    assert!(
        stats.histogram[1..8].iter().sum::<usize>() > 20,
        "{stats:?}"
    );
    assert!(stats.histogram[9..].iter().sum::<usize>() > 0, "{stats:?}");
}

// ---------------------------------------------------------------------------------------------
// The root isolation against a companion-matrix eigen-solve of the same polynomial
// ---------------------------------------------------------------------------------------------

/// Real roots in [−lim, lim] of Σ c_j x^j from the eigenvalues of its companion matrix, and
/// the smallest |Im| among the non-real eigenvalues whose real part lies in that range (a
/// measure of how ambiguous the real count is).
fn companion_real_roots(c: &[f64; 17], lim: f64) -> Option<(Vec<f64>, f64)> {
    let n = 16;
    let lead = c[16];
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if lead.abs() < 1e-12 * scale {
        return None;
    }
    let mut m = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        m[(i, n - 1)] = -c[i] / lead;
    }
    balance(&mut m);
    let schur = nalgebra::linalg::Schur::try_new(m, 1e-15, 10_000)?;
    let eig = schur.complex_eigenvalues();
    let mut real = Vec::new();
    let mut min_im = f64::INFINITY;
    for z in eig.iter() {
        if z.re.abs() > lim + 1e-6 {
            continue;
        }
        if z.im.abs() <= 1e-9 * (1.0 + z.re.abs()) {
            // A few Newton steps on the polynomial polish the eigenvalue (which for a close
            // pair is only accurate to about √ε).
            let mut x = z.re;
            for _ in 0..8 {
                let (mut p, mut dp) = (0.0, 0.0);
                for &cj in c.iter().rev() {
                    dp = dp * x + p;
                    p = p * x + cj;
                }
                if dp != 0.0 {
                    x -= p / dp;
                }
            }
            real.push(if (x - z.re).abs() < 1e-3 { x } else { z.re });
        } else {
            min_im = min_im.min(z.im.abs());
        }
    }
    Some((real, min_im))
}

/// Diagonal similarity scaling by powers of 2 that equalises row and column norms
/// (Parlett–Reinsch balancing, as LAPACK's gebal): companion matrices of polynomials whose
/// coefficients span many orders of magnitude need it for accurate eigenvalues.
fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    loop {
        let mut done = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&j| j != i).map(|j| m[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| m[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc > rr * 2.0 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if (cc + rr) < 0.95 * (c + r) {
                done = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if done {
            return;
        }
    }
}

/// φ3 (rad) from roots in the t-chart (|t| ≤ 1) and the s-chart (|s| < 1); a root within
/// round-off of |t| = 1 could be seen by both, and is then merged.
fn phi3_of_chart_roots(t_roots: &[f64], s_roots: &[f64]) -> Vec<f64> {
    let mut phi3: Vec<f64> = t_roots
        .iter()
        .filter(|t| t.abs() <= 1.0)
        .map(|t| 2.0 * t.atan())
        .collect();
    for s in s_roots.iter().filter(|s| s.abs() < 1.0) {
        let p = wrap_angle(PI - 2.0 * s.atan());
        let twin =
            (s.abs() - 1.0).abs() < 1e-6 && phi3.iter().any(|q| wrap_angle(q - p).abs() < 1e-6);
        if !twin {
            phi3.push(p);
        }
    }
    phi3.sort_by(f64::total_cmp);
    phi3
}

/// The largest difference between two sorted angle lists of equal length, over every cyclic
/// shift (the wrap at ±π).
fn angle_list_distance(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    if n == 0 {
        return 0.0;
    }
    (0..n)
        .map(|shift| {
            (0..n)
                .map(|i| wrap_angle(a[(i + shift) % n] - b[i]).abs())
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn isolation_agrees_with_companion_eigenvalues() {
    // The real roots that `poly::real_roots` isolates (Bernstein subdivision) must be exactly
    // the real eigenvalues of the companion matrices of the same polynomial (t-chart) and of
    // its reversal (s-chart); and the φ3 of the FK solutions must be those roots. Where the
    // polynomial cannot resolve a tight cluster of φ3 (several modes within ~0.02 rad: its
    // values there are at the rounding level of double precision), FK finds more modes than
    // the polynomial has real roots, by its sweep on the original equations; those cases must
    // then pass the independent multistart/sweep certification instead.
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let (mut certified, mut ambiguous, mut unresolved) = (0, 0, 0);
    for model in geometries() {
        for _ in 0..200 {
            let theta = match random_theta_from_pose(&model, &mut rng) {
                Some((t, _)) => t,
                None => continue,
            };
            let c = elimination_polynomial(&model, &theta);
            let mut r = c;
            r.reverse();
            let (Some((t_eig, im_t)), Some((s_eig, im_s))) =
                (companion_real_roots(&c, 1.0), companion_real_roots(&r, 1.0))
            else {
                ambiguous += 1;
                continue;
            };
            // Nearly real pairs make the count ambiguous for any floating-point method.
            if im_t.min(im_s) < 1e-3 {
                ambiguous += 1;
                continue;
            }
            let eig = phi3_of_chart_roots(&t_eig, &s_eig);
            let iso_t = poly::real_roots(&c, -1.0, 1.0);
            let iso_s = poly::real_roots(&r, -1.0, 1.0);
            let iso = phi3_of_chart_roots(iso_t.roots.as_slice(), iso_s.roots.as_slice());
            // The forward error bound ε Σ|c_j||x|^j / |P′(x)| of each isolated root: above 1e-6
            // the polynomial does not locate that root (a tight cluster), only counts it.
            let cond = |coeffs: &[f64; 17], roots: &[f64]| {
                roots
                    .iter()
                    .map(|&x| {
                        f64::EPSILON * poly::eval_abs(coeffs, x)
                            / poly::eval_with_derivative(coeffs, x).1.abs()
                    })
                    .fold(0.0, f64::max)
            };
            let resolved =
                cond(&c, iso_t.roots.as_slice()).max(cond(&r, iso_s.roots.as_slice())) < 1e-6;
            assert_eq!(
                iso.len(),
                eig.len(),
                "theta {theta:?}: isolation {iso:?} vs eigen {eig:?}"
            );
            assert!(
                !resolved || angle_list_distance(&iso, &eig) < 1e-3,
                "theta {theta:?}: isolation {iso:?} vs eigen {eig:?}"
            );
            let fk = forward_kinematics(&model, &theta).unwrap();
            let mut fk_phi3: Vec<f64> = fk.iter().map(|s| s.joints.phi[2]).collect();
            fk_phi3.sort_by(f64::total_cmp);
            if resolved && fk_phi3.len() == eig.len() {
                // Eigenvalues of close pairs are accurate only to about √ε relative.
                assert!(
                    angle_list_distance(&fk_phi3, &eig) < 1e-3,
                    "theta {theta:?} {:?}: FK phi3 {fk_phi3:?} vs eigen {eig:?}",
                    model.geometry()
                );
                certified += 1;
            } else {
                assert!(
                    !resolved || fk_phi3.len() > eig.len(),
                    "theta {theta:?} {:?}: FK phi3 {fk_phi3:?} vs eigen {eig:?}",
                    model.geometry()
                );
                let mut stats = Stats::default();
                check_against_reference(&model, &theta, &mut stats);
                assert_eq!(stats.certified, 1, "theta {theta:?}: {stats:?}");
                unresolved += 1;
            }
        }
    }
    eprintln!(
        "companion check: {certified} certified, {unresolved} beyond the polynomial's resolution, {ambiguous} ambiguous"
    );
    assert!(certified >= 650, "{certified}");
    assert!(
        (ambiguous + unresolved) * 10 <= certified,
        "{ambiguous} {unresolved}"
    );
}

// ---------------------------------------------------------------------------------------------
// φ near ±180°, double roots, no assembly, bad input
// ---------------------------------------------------------------------------------------------

/// A geometry and θ for which the pose `pose_of(model)` is assembled with leg `k`'s upper link
/// at angle `phi_k`: the elbow is placed at S_k − l2·(cos φ_k, −sin φ_k) in the leg plane and
/// l1 is chosen as its distance from the active axis.
fn configuration_with_phi(
    k: usize,
    phi_k: f64,
    b: f64,
    p: f64,
    l2: f64,
    task: (f64, f64, f64),
) -> Option<(Model, [f64; 3], Pose)> {
    let probe = model_with(b, p, 1.0, l2)?;
    let pose = Pose::new(&probe, task.0, task.1, task.2).ok()?;
    let s = pose.sphere_centres()[k];
    let alpha = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0][k];
    let r = alpha.cos() * s.x + alpha.sin() * s.y;
    let (er, ez) = (r - l2 * phi_k.cos(), s.z + l2 * phi_k.sin());
    let l1 = (er - b).hypot(ez);
    let model = model_with(b, p, l1, l2)?;
    let pose = Pose::new(&model, task.0, task.1, task.2).ok()?;
    let ik = inverse_kinematics(&model, &pose).ok()?;
    let mut theta = ik.get(0).theta;
    theta[k] = (-ez).atan2(er - b);
    Some((model, theta, pose))
}

#[test]
fn upper_link_angle_near_180_degrees() {
    let mut cases = 0;
    for k in 0..3 {
        for phi_k in [
            PI,
            -PI,
            PI - 1e-12,
            -PI + 1e-12,
            PI - 1e-8,
            -PI + 1e-8,
            PI - 1e-4,
            -PI + 1e-3,
        ] {
            for task in [(0.45, 0.1, -0.2), (0.3, -0.25, 0.15)] {
                let Some((model, theta, pose)) =
                    configuration_with_phi(k, phi_k, 0.6, 0.35, 0.5, task)
                else {
                    panic!("construction failed for leg {k}, phi {phi_k}");
                };
                let fk = forward_kinematics(&model, &theta).unwrap();
                let hit = fk
                    .iter()
                    .find(|s| {
                        (s.pose.o7 - pose.o7).norm() < 1e-9
                            && (s.pose.rotation - pose.rotation).norm() < 1e-9
                    })
                    .unwrap_or_else(|| panic!("leg {k} phi {phi_k}: pose not found in {fk:?}"));
                assert!(
                    wrap_angle(hit.joints.phi[k] - phi_k).abs() < 1e-9,
                    "{} vs {phi_k}",
                    hit.joints.phi[k]
                );
                assert!(hit.joints.phi[k] > -PI && hit.joints.phi[k] <= PI);
                // And the whole set is certified by the independent reference.
                let mut stats = Stats::default();
                check_against_reference(&model, &theta, &mut stats);
                cases += 1;
            }
        }
    }
    assert_eq!(cases, 48);
}

#[test]
fn near_double_root_where_two_modes_merge() {
    // Along θ1 from the worked-example θ, two assembly modes merge between +0.03 and +0.04
    // rad (8 modes become 6). Bisection on the count finds the fold λ*; on the 8-mode side,
    // ever closer to it, FK must keep finding both merging modes, and they must approach
    // each other like √(λ* − λ) at a configuration whose Jacobian becomes singular.
    let model = Model::default();
    let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
    let theta0 = inverse_kinematics(&model, &pose).unwrap().get(0).theta;
    let at = |l: f64| [theta0[0] + l, theta0[1], theta0[2]];
    let count = |l: f64| forward_kinematics(&model, &at(l)).map_or(0, |s| s.len());
    let (mut lo, mut hi) = (0.03, 0.04);
    assert_eq!((count(lo), count(hi)), (8, 6));
    while hi - lo > 1e-13 {
        let mid = 0.5 * (lo + hi);
        if count(mid) == 8 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let far = forward_kinematics(&model, &at(hi + 1e-3)).unwrap();
    let mut last_gap = f64::INFINITY;
    for d in [1e-4, 1e-6, 1e-8, 1e-10] {
        let theta = at(lo - d);
        let fk = forward_kinematics(&model, &theta).unwrap();
        assert_eq!(fk.len(), 8, "at lambda* - {d}");
        // The two solutions that have no counterpart on the 6-mode side are the merging pair.
        let pair: Vec<&FkSolution> = fk
            .iter()
            .filter(|s| {
                !far.iter()
                    .any(|f| angle_dist(&f.joints.phi, &s.joints.phi) < 0.05)
            })
            .collect();
        assert_eq!(pair.len(), 2, "at lambda* - {d}: {:?}", fk_phis(&fk));
        let gap = angle_dist(&pair[0].joints.phi, &pair[1].joints.phi);
        let legs = Legs::new(&model, &theta);
        for s in &pair {
            assert!(legs.f(&s.joints.phi).amax() <= 1e-12 && s.residual <= 1e-12);
        }
        // √ law: the gap shrinks by about 10 per factor 100 in d.
        assert!(
            gap < last_gap / 5.0 && gap < 50.0 * d.sqrt(),
            "d {d}: gap {gap}"
        );
        last_gap = gap;
        // A fold of the assembly: the constraint Jacobian is nearly singular there.
        let mid: [f64; 3] = std::array::from_fn(|i| {
            pair[0].joints.phi[i] + 0.5 * wrap_angle(pair[1].joints.phi[i] - pair[0].joints.phi[i])
        });
        let scale = legs.jac(&pair[0].joints.phi).norm();
        assert!(
            legs.sigma_min(&mid) < 1e-2 * scale * gap.max(1e-6).sqrt().max(gap),
            "d {d}"
        );
        if d >= 1e-6 {
            // Independent certification of all 8 while the pair is still resolvable.
            let mut stats = Stats::default();
            check_against_reference(&model, &theta, &mut stats);
        }
    }
    // Just past the fold the pair is gone and nothing spurious appears.
    for d in [1e-10, 1e-6] {
        assert_eq!(count(hi + d), 6, "at lambda* + {d}");
    }
}

#[test]
fn no_real_assembly_is_an_error() {
    // b + l1 − l2 = 0.4 > p = 0.3: with θ = 0 every sphere has radial coordinate ≥ 0.4, so
    // |S_i − S_k|² = r_i² + r_k² + r_i r_k + Δz² ≥ 3·0.4² > 3p²: no assembly can exist.
    let model = model_with(0.8, 0.3, 0.5, 0.9).unwrap();
    let theta = [0.0, 0.0, 0.0];
    match forward_kinematics(&model, &theta) {
        Err(KinematicsError::NoAssembly { theta: t }) => assert_eq!(t, theta),
        other => panic!("{other:?}"),
    }
    let legs = Legs::new(&model, &theta);
    assert!(legs.reference().is_empty());
    let msg = forward_kinematics(&model, &theta).unwrap_err().to_string();
    assert!(
        msg.contains("no real assembly mode") && !msg.contains('\n'),
        "{msg}"
    );
    // The geometry is not degenerate: other θ assemble.
    let pose = Pose::new(&model, 0.3, 0.1, 0.0).unwrap();
    let t = inverse_kinematics(&model, &pose).unwrap().get(0).theta;
    assert!(!forward_kinematics(&model, &t).unwrap().is_empty());
}

#[test]
fn non_finite_theta_is_rejected() {
    let model = Model::default();
    for bad in [
        [f64::NAN, 0.0, 0.0],
        [0.0, f64::INFINITY, 0.0],
        [0.0, 0.0, f64::NEG_INFINITY],
    ] {
        assert!(matches!(
            forward_kinematics(&model, &bad),
            Err(KinematicsError::NotFinite { .. })
        ));
    }
}

#[test]
fn solutions_are_sorted_wrapped_and_consistent() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let model = model_with(0.7, 0.45, 0.6, 0.8).unwrap();
    for _ in 0..200 {
        let Some((theta, _)) = random_theta_from_pose(&model, &mut rng) else {
            continue;
        };
        let fk = forward_kinematics(&model, &theta).unwrap();
        for w in fk.windows(2) {
            assert!(w[0].pose.o7.z >= w[1].pose.o7.z);
        }
        for s in fk.iter() {
            assert!(s.joints.phi.iter().all(|p| *p > -PI && *p <= PI));
            assert_eq!(s.mode, WorkingMode::of(&theta, &s.joints.phi));
            // The pose is a proper placement satisfying the leg-plane constraints (SPEC §2.2).
            let r = s.pose.rotation;
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            assert!((r[(1, 0)] - r[(0, 1)]).abs() < 1e-12);
            let o7x = model.p() * (r[(0, 0)] - r[(1, 1)]) / 2.0;
            assert!(
                (s.pose.o7.x - o7x).abs() < 1e-12
                    && (s.pose.o7.y + model.p() * r[(1, 0)]).abs() < 1e-12
            );
            // Its sphere centres are the legs' ones.
            let legs = Legs::new(&model, &theta);
            for (i, c) in s.pose.sphere_centres().iter().enumerate() {
                assert!((c - legs.sphere(i, s.joints.phi[i])).norm() < 1e-12);
            }
        }
        // Deterministic: the same call gives the same bits.
        assert_eq!(fk, forward_kinematics(&model, &theta).unwrap());
    }
}
#[test]
fn two_modes_with_nearly_equal_phi3() {
    // Found by the companion cross-check: two assembly modes on different branches (φ1, φ2
    // far apart) whose φ3 differ by only 3.8e-7 rad, so that the polynomial roots of both lie
    // closer to each other than to the true φ3. Both must be found.
    let model = model_with(0.05, 0.08, 0.1, 0.12).unwrap();
    let theta = [
        -2.7637811387741786,
        -2.3073831479116444,
        -0.04026810540599013,
    ];
    let legs = Legs::new(&model, &theta);
    let reference = legs.reference();
    let close: Vec<_> = reference
        .iter()
        .filter(|p| (p[2] + 2.48937).abs() < 1e-5)
        .collect();
    assert_eq!(close.len(), 2, "{reference:?}");
    assert!((close[0][2] - close[1][2]).abs() < 1e-6);
    let fk = forward_kinematics(&model, &theta).unwrap();
    for r in &close {
        assert!(
            fk.iter().any(|s| angle_dist(&s.joints.phi, r) < 1e-9),
            "{r:?} missing"
        );
    }
    let mut stats = Stats::default();
    check_against_reference(&model, &theta, &mut stats);
    assert_eq!(fk.len(), 12);
}

#[test]
fn random_geometries_certified() {
    // A fresh random geometry for every case, b/p from 0.2 to 5, links from 0.3 to 3 times p.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut stats = Stats::default();
    let n: usize = std::env::var("RRS3_FK_STRESS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    while stats.cases < n {
        let p = rng.random_range(0.1..1.0);
        let b = p * rng.random_range(0.2f64..5.0);
        let l1 = p * rng.random_range(0.3..3.0);
        let l2 = p * rng.random_range(0.3..3.0);
        let Some(model) = model_with(b, p, l1, l2) else {
            continue;
        };
        let theta = if stats.cases % 3 == 2 {
            [0, 1, 2].map(|_| rng.random_range(-PI..PI))
        } else {
            let Some((theta, _)) = random_theta_from_pose(&model, &mut rng) else {
                continue;
            };
            theta
        };
        check_against_reference(&model, &theta, &mut stats);
    }
    eprintln!("{stats:?}");
    assert!(stats.near_singular * 20 <= stats.cases, "{stats:?}");
}

// ---------------------------------------------------------------------------------------------
// Command line
// ---------------------------------------------------------------------------------------------

fn rrs3() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("rrs3").unwrap()
}

#[test]
fn cli_fk_json_recovers_the_worked_example() {
    let out = rrs3()
        .args(["fk", "--theta", "-27.83,-32.40,-43.99", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let theta: Vec<f64> = serde_json::from_value(v["theta"].clone()).unwrap();
    for (t, d) in theta.iter().zip([-27.83f64, -32.40, -43.99]) {
        assert!((t - d.to_radians()).abs() < 1e-15);
    }
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 8);
    for s in sols {
        assert!(s["residual"].as_f64().unwrap() <= 1e-12);
        assert_eq!(s["phi"].as_array().unwrap().len(), 3);
        for key in ["x", "y", "z", "psi_x", "psi_y", "psi_z"] {
            assert!(s["pose"][key].as_f64().is_some(), "{key}");
        }
    }
    // SPEC §3.1: x = (0.9 m, −10°, 15°) in mode "ooo" gives θ ≈ (−27.83, −32.40, −43.99)°; the
    // θ on the command line is rounded to 0.01°, hence the tolerances.
    let hit = sols.iter().find(|s| {
        let p = &s["pose"];
        (p["z"].as_f64().unwrap() - 0.9).abs() < 1e-3
            && (p["psi_x"].as_f64().unwrap().to_degrees() + 10.0).abs() < 0.05
            && (p["psi_y"].as_f64().unwrap().to_degrees() - 15.0).abs() < 0.05
    });
    assert_eq!(hit.expect("worked-example pose")["mode"], "ooo");
}

#[test]
fn cli_fk_table_and_equals_form() {
    let out = rrs3()
        .args(["fk", "--theta=-27.83,-32.40,-43.99"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("8 assembly modes"), "{text}");
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_end().ends_with("ooo"))
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    // Row 1 (highest O7z) is the worked example: z in m and ψ in degrees.
    assert!(
        rows[0].contains("0.900020") && rows[0].contains("-9.9917") && rows[0].contains("14.9966"),
        "{text}"
    );
}

#[test]
fn cli_fk_bad_input_is_one_line_on_stderr() {
    for args in [
        vec!["fk", "--theta", "1,2"],
        vec!["fk", "--theta", "1,x,3"],
        vec!["fk", "--theta", "nan,0,0"],
        vec!["fk", "--theta", "1,2,3,4"],
    ] {
        let out = rrs3().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("--theta") && !err.contains("panicked"),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn cli_fk_no_assembly_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.toml");
    let text = Model::default()
        .to_toml()
        .replace("base_radius = 0.544", "base_radius = 0.8")
        .replace("platform_radius = 0.544", "platform_radius = 0.3")
        .replace("lower_link_length = 0.7", "lower_link_length = 0.5")
        .replace("upper_link_length = 0.775", "upper_link_length = 0.9");
    assert!(
        text.contains("base_radius = 0.8") && text.contains("upper_link_length = 0.9"),
        "{text}"
    );
    std::fs::write(&path, text).unwrap();
    let out = rrs3()
        .args(["fk", "--theta", "0,0,0", "--model", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no real assembly mode"), "{err}");
}

#[test]
fn equal_joint_angles_give_multiple_roots() {
    // θ1 = θ2 = θ3: the 120° symmetry maps assembly modes onto modes with permuted φ, so
    // several modes share one φ3 and the polynomial has exact multiple roots there (a triple
    // root for the default model at θ = 0). Every mode must still be found, and certified.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut stats = Stats::default();
    let mut shared = 0;
    for model in geometries() {
        for k in 0..60 {
            // θ1 = θ2 = θ3, then pairs of equal angles (a mirror symmetry exchanges the two
            // legs, so modes pair up with equal φ of the third leg).
            let t = if k == 0 {
                0.0
            } else {
                rng.random_range(-PI..PI)
            };
            let u = rng.random_range(-PI..PI);
            let theta = match k % 4 {
                0 | 1 => [t, t, t],
                2 => [t, t, u],
                _ => [u, t, t],
            };
            check_against_reference(&model, &theta, &mut stats);
            if let Ok(fk) = forward_kinematics(&model, &theta) {
                for (i, a) in fk.iter().enumerate() {
                    shared += fk[..i]
                        .iter()
                        .filter(|b| wrap_angle(a.joints.phi[2] - b.joints.phi[2]).abs() < 1e-9)
                        .count();
                }
            }
        }
    }
    let n: usize = std::env::var("RRS3_FK_STRESS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    for _ in 0..n {
        let p = rng.random_range(0.1..1.0);
        let Some(model) = model_with(
            p * rng.random_range(0.2f64..5.0),
            p,
            p * rng.random_range(0.3..3.0),
            p * rng.random_range(0.3..3.0),
        ) else {
            continue;
        };
        let (t, u) = (rng.random_range(-PI..PI), rng.random_range(-PI..PI));
        let theta = match rng.random_range(0..4) {
            0 => [t, t, t],
            1 => [t, t, u],
            2 => [u, t, t],
            _ => [t, u, t],
        };
        check_against_reference(&model, &theta, &mut stats);
    }
    eprintln!("{stats:?}, {shared} pairs of modes sharing phi3");
    assert!(shared > 100);
    assert!(stats.certified + stats.near_singular == stats.cases);
    assert!(stats.near_singular * 10 <= stats.cases, "{stats:?}");
}

// ---------------------------------------------------------------------------------------------
// Multiple roots and folds: one row per distinct pose, multiplicities, no ghosts
// ---------------------------------------------------------------------------------------------

fn deg(t: [f64; 3]) -> [f64; 3] {
    t.map(f64::to_radians)
}

/// The number of eigenvalues of the companion matrix of Σ c_j x^j within `radius` of x0 (complex
/// roots included): the order of the root cluster of the elimination polynomial there.
fn companion_roots_near(c: &[f64; 17], x0: f64, radius: f64) -> usize {
    let n = 16;
    let lead = c[16];
    let mut m = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        m[(i, n - 1)] = -c[i] / lead;
    }
    balance(&mut m);
    let schur = nalgebra::linalg::Schur::try_new(m, 1e-15, 10_000).unwrap();
    schur
        .complex_eigenvalues()
        .iter()
        .filter(|z| (z.re - x0).hypot(z.im) <= radius)
        .count()
}

#[test]
fn exact_multiple_roots_are_reported_once_with_their_multiplicity() {
    // Links horizontal at equal height: φ1 = φ3 = 180° on two poses, one of them with φ2 = 180°
    // too. The old output had 12 rows: the first pose four times, the second twice.
    let model = Model::default();
    let theta = deg([-116.56051986449755, 14.114212526983257, -116.56051986449732]);
    let fk = forward_kinematics(&model, &theta).unwrap();
    assert_eq!(fk.len(), 8, "{:?}", fk_phis(&fk));
    let mults: Vec<usize> = fk.iter().map(|s| s.multiplicity).collect();
    assert_eq!(mults.iter().sum::<usize>(), 10, "{mults:?}");
    let legs = Legs::new(&model, &theta);
    let scale = 3.0 * model.p() * model.p() * model.l2();
    for s in fk.iter() {
        // Distinct poses.
        assert!(
            fk.iter()
                .filter(|o| angle_dist(&o.joints.phi, &s.joints.phi) < 1e-3)
                .count()
                == 1
        );
        // The flag and the multiplicity agree with the reference Jacobian's rank deficiency.
        let sigma = legs.sigma_min(&s.joints.phi) / scale;
        if s.multiplicity > 1 {
            assert!(s.singular && sigma < 1e-5, "{s:?}: sigma {sigma}");
        } else {
            assert!(!s.singular && sigma > 1e-2, "{s:?}: sigma {sigma}");
        }
    }
    // Two double roots (corank 1 with a non-zero second derivative of the reduced equation).
    let doubles: Vec<&FkSolution> = fk.iter().filter(|s| s.multiplicity == 2).collect();
    assert_eq!(doubles.len(), 2, "{mults:?}");
    for phi in [[PI, -100.0743f64.to_radians(), PI], [PI; 3]] {
        assert!(
            doubles
                .iter()
                .any(|s| angle_dist(&s.joints.phi, &phi) < 1e-4),
            "{phi:?}"
        );
    }
    // Independently: both share φ3 = 180° (s = cot(φ3/2) = 0), where the elimination polynomial
    // has a root of order 2 + 2 (companion eigenvalues, Schur); the two simple modes at
    // φ3 = −179.86° are 1.2e-3 away in s.
    let mut rev = elimination_polynomial(&model, &theta);
    rev.reverse();
    assert_eq!(companion_roots_near(&rev, 0.0, 1e-3), 4);
    // Every root of the multistart/sweep reference is one of the reported poses.
    for r in legs.reference() {
        assert!(
            fk.iter().any(|s| angle_dist(&s.joints.phi, &r) < 1e-4),
            "{r:?} missing"
        );
    }
    // JSON carries both fields per mode.
    let out = rrs3()
        .args([
            "fk",
            "--theta",
            "-116.56051986449755,14.114212526983257,-116.56051986449732",
            "--json",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 8);
    let total: u64 = sols
        .iter()
        .map(|s| s["multiplicity"].as_u64().unwrap())
        .sum();
    assert_eq!(total, 10);
    assert_eq!(
        sols.iter()
            .filter(|s| s["singular"].as_bool().unwrap())
            .count(),
        2
    );
    let out = rrs3()
        .args([
            "fk",
            "--theta",
            "-116.56051986449755,14.114212526983257,-116.56051986449732",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("8 assembly modes (2 multiple, 10 with multiplicity)")
            && text.contains("mult  singular"),
        "{text}"
    );
}

/// The fold system of the test's own equations along θ(λ) = θ0 + λ e: F(φ, λ) = 0 and
/// det J(φ, λ) = 0, solved by Newton with a finite-difference 4×4 Jacobian from (φ, λ).
fn refine_fold(
    model: &Model,
    theta_at: &dyn Fn(f64) -> [f64; 3],
    phi: [f64; 3],
    lambda: f64,
) -> ([f64; 3], f64) {
    let g = |x: &nalgebra::Vector4<f64>| {
        let legs = Legs::new(model, &theta_at(x[3]));
        let phi = [x[0], x[1], x[2]];
        let f = legs.f(&phi);
        nalgebra::Vector4::new(f[0], f[1], f[2], legs.jac(&phi).determinant())
    };
    let mut x = nalgebra::Vector4::new(phi[0], phi[1], phi[2], lambda);
    for _ in 0..30 {
        let r = g(&x);
        let mut j = nalgebra::Matrix4::zeros();
        for c in 0..4 {
            let h = 1e-7;
            let (mut xp, mut xm) = (x, x);
            xp[c] += h;
            xm[c] -= h;
            j.set_column(c, &((g(&xp) - g(&xm)) / (2.0 * h)));
        }
        let Some(step) = j.lu().solve(&(-r)) else {
            break;
        };
        x += step;
        if step.amax() < 1e-15 {
            break;
        }
    }
    ([x[0], x[1], x[2]], x[3])
}

/// The number of real roots of the distance equations near a fold point φ* (0 or 2), by the
/// reduction to one equation (Lyapunov–Schmidt): with J(φ*) = U Σ Vᵀ, φ(s) = φ* + s v3 + a v1 + b v2
/// where (a, b) solve u1ᵀF = u2ᵀF = 0 (a regular 2×2 system), and g(s) = u3ᵀ F(φ(s)). Near
/// the fold g ≈ κ (s − s0)² + m: two real roots when m and κ have opposite signs, bracketed by
/// sign changes of g on both sides of s0 (a proof by the intermediate value theorem), none when
/// they have the same sign and |m| is far above the rounding of g. `None` when neither is clear.
fn real_roots_near_fold(legs: &Legs, fold_phi: &[f64; 3], fold_legs: &Legs) -> Option<usize> {
    let svd = fold_legs.jac(fold_phi).svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let k = svd.singular_values.imin();
    let others: Vec<usize> = (0..3).filter(|&i| i != k).collect();
    let v = |i: usize| vt.row(i).transpose();
    let g = |s: f64| -> f64 {
        let mut ab = [0.0f64; 2];
        let at = |ab: &[f64; 2]| {
            let d = v(k) * s + v(others[0]) * ab[0] + v(others[1]) * ab[1];
            [fold_phi[0] + d[0], fold_phi[1] + d[1], fold_phi[2] + d[2]]
        };
        for _ in 0..20 {
            let phi = at(&ab);
            let f = legs.f(&phi);
            let j = legs.jac(&phi);
            let r =
                nalgebra::Vector2::new(u.column(others[0]).dot(&f), u.column(others[1]).dot(&f));
            let m = nalgebra::Matrix2::from_fn(|p, q| u.column(others[p]).dot(&(j * v(others[q]))));
            let Some(step) = m.lu().solve(&(-r)) else {
                break;
            };
            ab[0] += step[0];
            ab[1] += step[1];
            if step.amax() < 1e-17 {
                break;
            }
        }
        u.column(k).dot(&legs.f(&at(&ab)))
    };
    // The extremum s0 by two parabola fits, then the curvature κ.
    let mut s0 = 0.0;
    for h in [1e-4, 1e-6] {
        let (gm, g0, gp) = (g(s0 - h), g(s0), g(s0 + h));
        let den = gm - 2.0 * g0 + gp;
        if den != 0.0 {
            s0 += 0.5 * h * (gm - gp) / den;
        }
    }
    let h = 1e-3;
    let kappa = (g(s0 - h) - 2.0 * g(s0) + g(s0 + h)) / (h * h);
    let m = g(s0);
    // g is a combination of differences |S_i − S_k|² − 3p², each rounded to a few ulps of 3p².
    let noise = 4.0 * f64::EPSILON * legs.side2;
    if m.abs() <= noise {
        return None;
    }
    if m * kappa > 0.0 {
        return Some(0);
    }
    let w = 10.0 * (m / kappa).abs().sqrt();
    let (gl, gr) = (g(s0 - w), g(s0 + w));
    (gl * m < 0.0 && gr * m < 0.0 && gl.abs() > noise && gr.abs() > noise).then_some(2)
}

#[test]
fn near_fold_family_reports_no_ghosts() {
    // θ moved off a located fold by 1e-6° … 1e-12° on both sides, on several geometries
    // (b = p and b ≠ p): on the real side two modes or one double, on the complex side none or
    // one flagged double, the flag always set near the fold; the truth (2 or 0 real roots)
    // comes from the test's own one-dimensional reduction of the distance equations.
    let mut rng = ChaCha8Rng::seed_from_u64(1717);
    let mut folds = 0;
    let (mut cases, mut certified) = (0, 0);
    let mut geometries_with_folds = std::collections::BTreeSet::new();
    let mut outcomes = [0usize; 4]; // real: two, real: double, complex: none, complex: double
    let offsets: [f64; 7] = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];
    for (gi, model) in geometries().into_iter().enumerate() {
        let mut found_here = 0;
        for _ in 0..40 {
            if found_here >= 2 {
                break;
            }
            let Some((theta0, _)) = random_theta_from_pose(&model, &mut rng) else {
                continue;
            };
            let axis = rng.random_range(0..3usize);
            let theta_at = move |l: f64| {
                let mut t = theta0;
                t[axis] += l;
                t
            };
            let count = |l: f64| forward_kinematics(&model, &theta_at(l)).map_or(0, |s| s.len());
            // A change of the count by 2 between steps of 0.02 rad.
            let Some(step) = (0..25).find(|&k| {
                let (a, b) = (count(0.02 * k as f64), count(0.02 * (k + 1) as f64));
                a.abs_diff(b) == 2
            }) else {
                continue;
            };
            let (mut lo, mut hi) = (0.02 * step as f64, 0.02 * (step + 1) as f64);
            let (n_lo, n_hi) = (count(lo), count(hi));
            let real_is_lo = n_lo > n_hi;
            while hi - lo > 1e-9 {
                let mid = 0.5 * (lo + hi);
                if count(mid) == n_lo {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            // The merging pair on the real side: the modes without a counterpart past the fold.
            let l_real = if real_is_lo { lo } else { hi };
            let l_far = if real_is_lo { hi + 0.01 } else { lo - 0.01 };
            let near_side = forward_kinematics(&model, &theta_at(l_real)).unwrap();
            let far =
                forward_kinematics(&model, &theta_at(l_far)).map_or(Vec::new(), |s| s.to_vec());
            let pair: Vec<&FkSolution> = near_side
                .iter()
                .filter(|s| {
                    !far.iter()
                        .any(|f| angle_dist(&f.joints.phi, &s.joints.phi) < 0.05)
                })
                .collect();
            if pair.len() != 2 {
                continue;
            }
            let mid: [f64; 3] = std::array::from_fn(|i| {
                pair[0].joints.phi[i]
                    + 0.5 * wrap_angle(pair[1].joints.phi[i] - pair[0].joints.phi[i])
            });
            let (fold_phi, fold_l) = refine_fold(&model, &theta_at, mid, 0.5 * (lo + hi));
            let fold_legs = Legs::new(&model, &theta_at(fold_l));
            assert!(fold_legs.f(&fold_phi).amax() < 1e-13, "fold not located");
            if (fold_l - 0.5 * (lo + hi)).abs() > 1e-7 {
                continue;
            }
            folds += 1;
            found_here += 1;
            geometries_with_folds.insert(gi);
            let sign = if real_is_lo { -1.0 } else { 1.0 };
            for d_deg in offsets {
                let d = d_deg.to_radians();
                for (real_side, l) in [(true, fold_l + sign * d), (false, fold_l - sign * d)] {
                    let theta = theta_at(l);
                    let legs = Legs::new(&model, &theta);
                    let truth = real_roots_near_fold(&legs, &fold_phi, &fold_legs);
                    let what = format!(
                        "geometry {gi} theta {theta:?} fold {fold_phi:?} d {d_deg}° real side {real_side}"
                    );
                    if let Some(t) = truth {
                        assert_eq!(t, if real_side { 2 } else { 0 }, "{what}");
                        certified += 1;
                    }
                    cases += 1;
                    let fk = forward_kinematics(&model, &theta).map_or(Vec::new(), |s| s.to_vec());
                    let near: Vec<&FkSolution> = fk
                        .iter()
                        .filter(|s| angle_dist(&s.joints.phi, &fold_phi) < 0.01)
                        .collect();
                    for s in &near {
                        assert!(s.singular, "{what}: {s:?}");
                        assert!(legs.f(&s.joints.phi).amax() <= 1e-12 * legs.side2, "{what}");
                    }
                    let mults: Vec<usize> = near.iter().map(|s| s.multiplicity).collect();
                    if real_side {
                        match mults.as_slice() {
                            [1, 1] => outcomes[0] += 1,
                            [2] => outcomes[1] += 1,
                            _ => panic!("{what}: near the fold {mults:?}"),
                        }
                        if mults.len() == 2 {
                            // Two distinct exact roots, each polished by the reference Newton.
                            for s in &near {
                                let r = legs.newton(s.joints.phi).expect("reference Newton");
                                assert!(angle_dist(&r, &s.joints.phi) < 1e-7, "{what}");
                            }
                        }
                    } else {
                        match mults.as_slice() {
                            [] => outcomes[2] += 1,
                            [2] => outcomes[3] += 1,
                            _ => panic!("{what}: near the fold {mults:?}"),
                        }
                    }
                    // Away from the fold: exactly the simple modes of the far side.
                    let away: Vec<&FkSolution> = fk
                        .iter()
                        .filter(|s| angle_dist(&s.joints.phi, &fold_phi) >= 0.01)
                        .collect();
                    assert_eq!(away.len(), far.len(), "{what}");
                    assert!(away.iter().all(|s| s.multiplicity == 1), "{what}");
                }
            }
        }
    }
    eprintln!(
        "{folds} folds on geometries {geometries_with_folds:?}; {certified} of {cases} counts \
         certified by the reduction; real side two/double {:?}, complex side none/double {:?}",
        &outcomes[..2],
        &outcomes[2..]
    );
    assert!(folds >= 6, "{folds}");
    // b ≠ p among them, and the independent count decided for nearly every case.
    assert!(geometries_with_folds.iter().any(|&g| g > 0) && geometries_with_folds.contains(&0));
    assert!(certified * 10 >= cases * 9, "{certified} of {cases}");
}

#[test]
fn ghost_modes_next_to_folds_are_not_reported_as_modes() {
    // Two θ within ~1e-10° of a fold on the complex side, where a pair of complex modes passes
    // so close to the real torus that Newton stalls at a residual below the tolerance.
    let model = Model::default();
    for (t, real) in [
        (
            [165.2766230509245, -117.64143935456858, 79.14057071258158],
            10,
        ),
        (
            [51.87758134044178, 98.20835044621656, -140.76026991970346],
            4,
        ),
    ] {
        let theta = deg(t);
        let fk = forward_kinematics(&model, &theta).unwrap();
        let simple: Vec<&FkSolution> = fk.iter().filter(|s| s.multiplicity == 1).collect();
        let doubles: Vec<&FkSolution> = fk.iter().filter(|s| s.multiplicity > 1).collect();
        // The real modes, certified by the reference, each once and simple; at most one
        // flagged double for the ghost pair.
        assert_eq!(simple.len(), real, "{t:?}: {fk:?}");
        assert!(doubles.len() <= 1 && doubles.iter().all(|s| s.multiplicity == 2 && s.singular));
        let legs = Legs::new(&model, &theta);
        let reference = legs.reference();
        for s in &simple {
            assert!(
                reference
                    .iter()
                    .any(|r| angle_dist(r, &s.joints.phi) < 1e-7),
                "{t:?}: {s:?}"
            );
        }
        for r in &reference {
            assert!(
                fk.iter().any(|s| angle_dist(r, &s.joints.phi) < 1e-5),
                "{t:?}: {r:?}"
            );
        }
    }
}

#[test]
fn fast_kernels_equal_the_kept_reference_on_the_leg_length_variants() {
    // Seeded θ on the default machine and the leg-length variants: uniform over the torus,
    // from random poses in random working modes, all three equal (exact multiple roots), two
    // equal, and within 1e-9 rad of all equal (clusters). Each call goes through
    // `forward_kinematics` above, which compares the fast kernels with
    // `forward_kinematics_reference` (`check_against_kept_reference`).
    let d = Model::default();
    let mut models = vec![d.clone()];
    models.extend(common::leg_length_variants(&d).into_iter().map(|(_, m)| m));
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mut cases, mut modes) = (0, 0);
    for model in &models {
        for k in 0..300 {
            let t = rng.random_range(-PI..PI);
            let theta = match k % 5 {
                0 => std::array::from_fn(|_| rng.random_range(-PI..PI)),
                1 => match random_theta_from_pose(model, &mut rng) {
                    Some((theta, _)) => theta,
                    None => continue,
                },
                2 => [t; 3],
                3 => [t, t, rng.random_range(-PI..PI)],
                _ => std::array::from_fn(|_| t + rng.random_range(-1e-9..1e-9)),
            };
            cases += 1;
            if let Ok(fk) = forward_kinematics(model, &theta) {
                modes += fk.len();
            }
        }
    }
    assert!(cases > 1000 && modes > 2000, "{cases} cases, {modes} modes");
}
