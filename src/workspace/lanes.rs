//! The map cells four at a time: [`Evaluator::measure_node`]'s trigonometry-free measures in
//! the structure-of-arrays form of [`crate::dynamics::batch_simd`] (lane k = cell k of a group
//! of four along a map row), run as compiled for AVX2 where the processor has it.
//!
//! Per lane, as the scalar cell path computes it:
//!
//! - the pose, the sphere centres, their leg-plane coordinates, d and the factored
//!   discriminant Δ by the very operations of `Pose::from_sin_cos`, `Pose::sphere_centres`,
//!   `leg_plane_coordinates` and `LegPlane::new`, so that the leg reaches and the reach
//!   decisions are theirs bit for bit;
//! - the cosines and sines of θ and φ of the working mode from the circle intersection, the
//!   rows of A and J_θ, J_φ from the first-order maps of the platform, and the static torques
//!   by virtual work at rest (the link loads reduced to g cos θ and g cos φ, the platform
//!   bodies and the external load as one wrench about O7, Cramer's rule);
//! - σ_max and σ_min of Â and Ĵ from the trigonometric solution of the characteristic cubic
//!   of MᵀM (the vector `acos` and `sin_cos`), σ_min
//!   from |det M| = σ1σ2σ3.
//!
//! A lane goes to the scalar [`Evaluator::measure_node`] (which decides it, with the reference
//! where needed) wherever that path would not answer by its own algebra or the answer is a
//! matter of rounding: the tilt at its limit, a leg not decided by the algebra (out of reach
//! or at its edge), an elbow sine below `CLOSURE_MARGIN`, singular values closer than the
//! separation of [`super::measures`], a measure within `MARGIN` of its threshold, or a
//! torque that is not finite. Every lane depends on its own inputs only, so a cell has the
//! same bits whichever group it is computed in: [`Evaluator::measure`] runs the same kernel
//! on a group of one (its cell in every lane).

use nalgebra::Vector3;

use super::kernel::MARGIN;
use super::measures::{Evaluator, GridAngle, PoseMeasures, SEPARATION};
use crate::dynamics::batch_simd::{run_lanes, LaneKernel, PlatformLanes, F, M, V};
use crate::kinematics::velocity::CLOSURE_MARGIN;
use crate::model::LEG_DIRECTIONS;
use crate::state::LegMode;
use crate::Model;

/// The model's constants as the kernel reads them (no allocation).
#[derive(Debug, Clone, Copy)]
struct Constants {
    b: f64,
    p: f64,
    l1: f64,
    l2: f64,
    /// σ = −1 (elbow out) or +1 (elbow in) of each leg in the working mode.
    sigma: [f64; 3],
    /// (m1 d1 + m2 l1) g and m2 d2 g (N·m): the joint loads of gravity per cos θ, cos φ.
    load_theta: f64,
    load_phi: f64,
    /// Σ m g⃗ + F_ext (N, base frame).
    force: Vector3<f64>,
    /// The platform bodies: mass g (N) and centre of mass in uvw (m).
    bodies: [(f64, Vector3<f64>); 2],
    n_bodies: usize,
    min_serial: f64,
    min_parallel: f64,
}

impl Constants {
    fn new(model: &Model, ev: &Evaluator) -> Constants {
        let (lo, up) = (model.lower_link(), model.upper_link());
        let g = model.gravity();
        let mut bodies = [(0.0, Vector3::zeros()); 2];
        let mut n_bodies = 0;
        let mut force = model.external_force();
        for body in model.platform_bodies().take(2) {
            bodies[n_bodies] = (body.mass * g, body.com_uvw());
            force.z -= body.mass * g;
            n_bodies += 1;
        }
        let mode = ev.mode();
        let th = ev.thresholds();
        Constants {
            b: model.b(),
            p: model.p(),
            l1: model.l1(),
            l2: model.l2(),
            sigma: std::array::from_fn(|i| if mode.0[i] == LegMode::In { 1.0 } else { -1.0 }),
            load_theta: (lo.mass * lo.com_distance + up.mass * model.l1()) * g,
            load_phi: up.mass * up.com_distance * g,
            force,
            bodies,
            n_bodies,
            min_serial: th.min_serial,
            min_parallel: th.min_parallel,
        }
    }
}

/// The measures of one group of four cells, valid in the lanes of `ok`.
struct Cells {
    ok: u32,
    leg_reach: [F; 3],
    serial: F,
    parallel: F,
    det_a: F,
    speed_max: F,
    speed_min: F,
    conditioning: F,
    tau: [F; 3],
}

/// σ_max, σ1σ2 = √(λ1 λ2), det M and the mask of the lanes where the eigenvalues of MᵀM are
/// well separated (as `well_separated_singular_values` requires), for M of rows `r`.
#[inline(always)]
fn singular_values(r: &[V; 3]) -> (F, F, F, M) {
    let c = |k: usize| {
        let pick = |v: &V| match k {
            0 => v.x,
            1 => v.y,
            _ => v.z,
        };
        V::new(pick(&r[0]), pick(&r[1]), pick(&r[2]))
    };
    let (c0, c1, c2) = (c(0), c(1), c(2));
    let (g00, g11, g22) = (c0.dot(c0), c1.dot(c1), c2.dot(c2));
    let (g01, g02, g12) = (c0.dot(c1), c0.dot(c2), c1.dot(c2));
    let q = (g00 + g11 + g22) * F::splat(1.0 / 3.0);
    let off = g01 * g01 + g02 * g02 + g12 * g12;
    let (a, b, cc) = (g00 - q, g11 - q, g22 - q);
    let dev = a * a + b * b + cc * cc + F::splat(2.0) * off;
    let pp = (dev * F::splat(1.0 / 6.0)).sqrt();
    let big = F::splat(f64::MAX);
    let zero = F::splat(0.0);
    let mut ok = q.simd_le(big) & pp.simd_le(big) & q.simd_gt(zero);
    ok &= pp.simd_gt(F::splat(1e-15) * q);
    // det(G − qI) of the symmetric G.
    let det_b =
        a * (b * cc - g12 * g12) - g01 * (g01 * cc - g12 * g02) + g02 * (g01 * g12 - b * g02);
    let inv_pp = F::splat(1.0) / pp;
    let r_cubic = (det_b * (F::splat(0.5) * inv_pp * inv_pp * inv_pp))
        .max(F::splat(-1.0))
        .min(F::splat(1.0));
    let angle = r_cubic.acos() * F::splat(1.0 / 3.0);
    let (sin_a, cos_a) = angle.sin_cos();
    let two_pp = F::splat(2.0) * pp;
    let l1 = q + two_pp * cos_a;
    // cos(a + 2π/3) = −cos a / 2 − (√3/2) sin a.
    let l3 = q - pp * (cos_a + F::splat(3f64.sqrt()) * sin_a);
    let l2 = (F::splat(3.0) * q - l1 - l3).max(zero);
    let sep = F::splat(SEPARATION) * l1;
    ok &= sep.simd_le(l1 - l2) & sep.simd_le(l2 - l3) & sep.simd_le(l2);
    let det = r[0].dot(r[1].cross(r[2]));
    (l1.sqrt(), (l1 * l2).sqrt(), det, ok)
}

/// The measures of the cells (z, ψx = `x`, ψy = `y[k]`), lane k.
#[inline(always)]
fn cells(k: &Constants, z: f64, x: &GridAngle, y: [&GridAngle; 4]) -> Cells {
    #[inline(always)]
    fn lane(y: &[&GridAngle; 4], f: impl Fn(&GridAngle) -> f64) -> F {
        F::new([f(y[0]), f(y[1]), f(y[2]), f(y[3])])
    }
    let (one, zero) = (F::splat(1.0), F::splat(0.0));
    let (sa, ca) = (F::splat(x.sin_cos.0), F::splat(x.sin_cos.1));
    let (sb, cb) = (lane(&y, |a| a.sin_cos.0), lane(&y, |a| a.sin_cos.1));
    let sum = F::splat(x.cos) + lane(&y, |a| a.cos);
    let mut ok = sum.simd_gt(F::splat(1e-9));

    // The pose (`Pose::from_sin_cos`: the same operations) and its first order.
    let PlatformLanes {
        u,
        v,
        w,
        o7,
        om_x,
        om_y,
        ox_x,
        ox_y,
        oy_x,
        oy_y,
        ..
    } = PlatformLanes::new(k.p, F::splat(z), (sa, ca), (sb, cb), sum);

    // The legs (`LegPlane::new` up to the disc; then the mode's solution).
    let (l1, l2) = (k.l1, k.l2);
    let (fl1, inv_l2) = (F::splat(l1), F::splat(1.0 / l2));
    let reach_norm = F::splat(1.0 / (2.0 * l1 * l2).powi(2));
    let disc_min = F::splat(1e-10 * (l1 + l2).powi(4));
    let inv_2l1 = F::splat(0.5 / l1);
    let l_sq = F::splat(l1 * l1 - l2 * l2);
    let inv_2l1l2 = F::splat(1.0 / (2.0 * l1 * l2));
    let (load_theta, load_phi) = (F::splat(k.load_theta), F::splat(k.load_phi));
    let mut leg_reach = [zero; 3];
    let mut a_hat = [V::new(zero, zero, zero); 3];
    let mut jt = [V::new(zero, zero, zero); 3];
    let mut serial = F::splat(f64::INFINITY);
    let mut rhs = V::new(zero, zero, zero);
    let inv_p = F::splat(1.0 / k.p);
    for i in 0..3 {
        let (ci, si) = LEG_DIRECTIONS[i];
        let (fc, fs) = (F::splat(ci), F::splat(si));
        let q = u.scale(F::splat(k.p * ci)).add(v.scale(F::splat(k.p * si)));
        let s = o7.add(q);
        let rho = fc * s.x + fs * s.y - F::splat(k.b);
        let zeta = s.z;
        let d2 = rho * rho + zeta * zeta;
        let d = d2.sqrt();
        let disc = (F::splat(l1 + l2) - d)
            * (F::splat(l2 - l1) + d)
            * (F::splat(l1 - l2) + d)
            * (F::splat(l1 + l2) + d);
        leg_reach[i] = disc * reach_norm;
        ok &= disc.simd_gt(disc_min) & d.abs().simd_gt(zero);
        let inv_d = one / d;
        let inv_r = inv_2l1 * inv_d;
        let (cg, sg) = (-rho * inv_d, zeta * inv_d);
        let cd = (-(d2 + l_sq) * inv_r).max(-one).min(one);
        let root = disc.max(zero).sqrt();
        ok &= F::splat(CLOSURE_MARGIN).simd_le(root * inv_2l1l2);
        let sd = root * inv_r;
        let sigma = F::splat(k.sigma[i]);
        let ct = cg * cd - sigma * sg * sd;
        let st = sg * cd + sigma * cg * sd;
        let cp = (rho - fl1 * ct) * inv_l2;
        let sp = -((zeta + fl1 * st) * inv_l2);
        let sin_pt = sp * ct - cp * st;
        let cos_pt = cp * ct + sp * st;
        serial = serial.min(sin_pt.abs());
        let e_phi = V::new(cp * fc, cp * fs, -sp);
        let de_phi = V::new(-sp * fc, -sp * fs, -cp);
        // J_S = J_O7 − [q]× J_ω: columns ẑ, (ox_x, oy_x, 0) + om_x × q, (ox_y, oy_y, 0) + om_y × q.
        let js1 = V::new(ox_x, oy_x, zero).add(om_x.cross(q));
        let js2 = V::new(ox_y, oy_y, zero).add(om_y.cross(q));
        let a = V::new(e_phi.z, e_phi.dot(js1), e_phi.dot(js2));
        let jti = a.scale(one / (fl1 * sin_pt));
        let jpi = V::new(de_phi.z, de_phi.dot(js1), de_phi.dot(js2))
            .sub(jti.scale(fl1 * cos_pt))
            .scale(inv_l2);
        rhs = rhs
            .add(jti.scale(load_theta * ct))
            .add(jpi.scale(load_phi * cp));
        a_hat[i] = V::new(a.x, a.y * inv_p, a.z * inv_p);
        jt[i] = jti;
    }

    // The platform bodies and the external force as one wrench about O7.
    let mut moment = V::new(zero, zero, zero);
    for &(weight, c) in &k.bodies[..k.n_bodies] {
        let q = u
            .scale(F::splat(c.x))
            .add(v.scale(F::splat(c.y)))
            .add(w.scale(F::splat(c.z)));
        // q × (0, 0, −m g).
        let wt = F::splat(weight);
        moment = moment.add(V::new(-(q.y * wt), q.x * wt, zero));
    }
    let force = V::splat(&k.force);
    rhs = rhs.add(V::new(
        force.z,
        ox_x * force.x + oy_x * force.y + om_x.dot(moment),
        ox_y * force.x + oy_y * force.y + om_y.dot(moment),
    ));

    // The singularity measures, conditioning and speed ratios.
    let (a1, a12, det_ah, ok_a) = singular_values(&a_hat);
    let j_hat = jt.map(|r| V::new(r.x, r.y * inv_p, r.z * inv_p));
    let (s1, s12, det_j, ok_j) = singular_values(&j_hat);
    ok &= ok_a & ok_j;
    let parallel = (det_ah.abs() / (a12 * a1)).min(one).max(zero);
    let ratio = (det_j.abs() / (s12 * s1)).min(one);
    let rows2 = a_hat[0].dot(a_hat[0]) * a_hat[1].dot(a_hat[1]) * a_hat[2].dot(a_hat[2]);
    let det_a = det_ah / rows2.sqrt();
    let margin = F::splat(MARGIN);
    ok &= margin.simd_le((serial - F::splat(k.min_serial)).abs());
    ok &= margin.simd_le((parallel - F::splat(k.min_parallel)).abs());

    // J_θᵀ τ = −rhs by Cramer's rule: τ_i = −rhs·(jt_j × jt_k) / det, (i, j, k) cyclic.
    let c0 = jt[1].cross(jt[2]);
    let c1 = jt[2].cross(jt[0]);
    let c2 = jt[0].cross(jt[1]);
    let inv_det = -(one / jt[0].dot(c0));
    let tau = [
        rhs.dot(c0) * inv_det,
        rhs.dot(c1) * inv_det,
        rhs.dot(c2) * inv_det,
    ];
    let big = F::splat(f64::MAX);
    for t in &tau {
        ok &= t.abs().simd_le(big);
    }
    Cells {
        ok: ok.to_bitmask(),
        leg_reach,
        serial,
        parallel,
        det_a,
        speed_max: s1,
        speed_min: ratio * s1,
        conditioning: ratio,
        tau,
    }
}

/// One map row (or one cell): the cells (z, ψx = `x`, ψy = `ys[j]`) into `out[j]`, with the
/// tilt and azimuth `orient[j]` of each.
pub(crate) struct RowJob<'a, 'm> {
    pub(crate) ev: &'a Evaluator<'m>,
    pub(crate) z: f64,
    pub(crate) x: &'a GridAngle,
    pub(crate) ys: &'a [GridAngle],
    pub(crate) orient: &'a [(f64, f64)],
    pub(crate) out: &'a mut [PoseMeasures],
}

impl LaneKernel for RowJob<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        let RowJob {
            ev,
            z,
            x,
            ys,
            orient,
            out,
        } = self;
        assert!(ys.len() == out.len() && orient.len() == out.len());
        if !z.is_finite() {
            for ((cell, y), o) in out.iter_mut().zip(ys).zip(orient) {
                ev.measure_node(z, x, y, *o, cell);
            }
            return;
        }
        let k = Constants::new(ev.model(), ev);
        let limits = ev.has_limits().iter().any(|&l| l);
        let n = ys.len();
        for start in (0..n).step_by(4) {
            // The tail padded with its last cell; only its own lanes are written.
            let y: [&GridAngle; 4] = std::array::from_fn(|l| &ys[(start + l).min(n - 1)]);
            let c = cells(&k, z, x, y);
            let arr = |f: F| f.to_array();
            let (reach, tau) = (c.leg_reach.map(arr), c.tau.map(arr));
            let (serial, parallel, det_a) = (arr(c.serial), arr(c.parallel), arr(c.det_a));
            let (smax, smin, cond) = (arr(c.speed_max), arr(c.speed_min), arr(c.conditioning));
            for l in 0..4.min(n - start) {
                let j = start + l;
                let cell = &mut out[j];
                let margins = if c.ok & (1 << l) == 0 {
                    None
                } else if limits {
                    ev.node_margins(z, x, y[l])
                } else {
                    Some(([f64::NAN; 3], [0; 3]))
                };
                let Some((margins, margin_legs)) = margins else {
                    ev.measure_node(z, x, y[l], orient[j], cell);
                    continue;
                };
                let usable = serial[l] >= k.min_serial
                    && parallel[l] >= k.min_parallel
                    && !margins.iter().any(|m| *m < 0.0);
                *cell = PoseMeasures {
                    z,
                    psi_x: x.psi,
                    psi_y: y[l].psi,
                    tilt: orient[j].0,
                    azimuth: orient[j].1,
                    reachable: true,
                    unreachable_leg: 0,
                    usable,
                    serial: serial[l],
                    parallel: parallel[l],
                    conditioning: cond[l],
                    speed_ratio_max: smax[l],
                    speed_ratio_min: smin[l],
                    margins,
                    margin_legs,
                    tau_static: [tau[0][l], tau[1][l], tau[2][l]],
                    det_a: det_a[l],
                    leg_reach: [reach[0][l], reach[1][l], reach[2][l]],
                };
            }
        }
    }
}

/// Runs `job` (AVX2 where the processor has it).
pub(crate) fn measure_row(job: RowJob) {
    run_lanes(job);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::WorkingMode;
    use crate::workspace::map::grid;
    use crate::workspace::Thresholds;

    fn bits(c: &PoseMeasures) -> Vec<u64> {
        let mut v = vec![
            c.z,
            c.psi_x,
            c.psi_y,
            c.tilt,
            c.azimuth,
            c.serial,
            c.parallel,
            c.conditioning,
            c.speed_ratio_max,
            c.speed_ratio_min,
            c.det_a,
        ];
        v.extend(c.margins);
        v.extend(c.tau_static);
        v.extend(c.leg_reach);
        let mut b: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
        b.extend([c.reachable, c.usable].map(u64::from));
        b.push(c.unreachable_leg as u64);
        b.extend(c.margin_legs.map(|l| l as u64));
        b
    }

    /// The kernel decides the great majority of the reachable cells of a map itself (few go
    /// to the scalar path), and its variant chosen at run time (AVX2 where the processor has it)
    /// gives the bits of the variant of the build's target, in every mode, at heights where
    /// legs stretch and lose their reach.
    #[test]
    fn the_row_kernel_decides_most_cells_and_its_variants_agree() {
        let model = Model::default();
        let (mut decided, mut reachable) = (0usize, 0usize);
        for mode in WorkingMode::all() {
            let Ok(ev) = Evaluator::new(&model, mode, Thresholds::default()) else {
                continue;
            };
            let k = Constants::new(&model, &ev);
            let angles: Vec<GridAngle> = grid(0.7, 43).into_iter().map(GridAngle::new).collect();
            let orient = vec![(0.1, 0.2); angles.len()];
            for z in [ev.home()[0], ev.home()[0] + 0.3, ev.home()[0] + 0.55] {
                for x in &angles {
                    let mut fast = vec![PoseMeasures::UNDEFINED; angles.len()];
                    let mut portable = fast.clone();
                    let job = |out| RowJob {
                        ev: &ev,
                        z,
                        x,
                        ys: &angles,
                        orient: &orient,
                        out,
                    };
                    measure_row(job(&mut fast));
                    job(&mut portable).run();
                    for (a, b) in fast.iter().zip(&portable) {
                        assert_eq!(bits(a), bits(b), "{a:?} {b:?}");
                    }
                    for (g, out) in angles.chunks(4).zip(fast.chunks(4)) {
                        let y = std::array::from_fn(|l| &g[l.min(g.len() - 1)]);
                        let ok = cells(&k, z, x, y).ok;
                        decided += (0..g.len()).filter(|l| ok & (1 << l) != 0).count();
                        reachable += out.iter().filter(|c| c.reachable).count();
                    }
                }
            }
        }
        // Of the reachable cells, those near a threshold or a singularity go to the scalar path.
        assert!(
            reachable > 10_000 && decided * 10 > reachable * 8,
            "{decided} of {reachable}"
        );
    }
}
