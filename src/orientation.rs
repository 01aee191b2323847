//! Platform orientation by tilt and azimuth.
//!
//! The platform normal is w = R e_z = (sin ψy, −sin ψx cos ψy, cos ψx cos ψy) (SPEC §2.1,
//! R = X(ψx)·Y(ψy)·Z(ψz)). Its tilt is the angle from the vertical, tilt = acos(w_z), and its
//! azimuth the direction it leans to, azimuth = atan2(w_y, w_x). Since ψz follows from
//! (ψx, ψy) (SPEC §2.2), (tilt, azimuth) fix the orientation uniquely (zero torsion), for
//! tilt ∈ [0, π/2) and ψx, ψy ∈ (−π/2, π/2).
//!
//! Inverse: from w = (sin t cos a, sin t sin a, cos t), cos ψy > 0 gives
//! ψx = atan2(−sin t sin a, cos t) and ψy = atan2(sin t cos a, √((sin t sin a)² + cos² t)).

/// (tilt, azimuth) (rad) of the platform orientation (ψx, ψy) (rad). Tilt ∈ [0, π] is the
/// angle between w and the base z axis; azimuth ∈ (−π, π] is the direction of w's horizontal
/// part from the base x axis (0 at zero tilt).
#[inline]
#[must_use]
pub fn tilt_azimuth(psi_x: f64, psi_y: f64) -> (f64, f64) {
    let (sa, ca) = psi_x.sin_cos();
    let (sb, cb) = psi_y.sin_cos();
    let (wx, wy, wz) = (sb, -sa * cb, ca * cb);
    // atan2 of the horizontal part keeps the tilt accurate near zero, where acos loses digits.
    let horizontal = (wx * wx + wy * wy).sqrt();
    let azimuth = if horizontal == 0.0 { 0.0 } else { wy.atan2(wx) };
    (horizontal.atan2(wz), azimuth)
}

/// (ψx, ψy) (rad) of the orientation with the given tilt (rad, in [0, π/2)) and azimuth (rad).
#[inline]
#[must_use]
pub fn psi_of_tilt(tilt: f64, azimuth: f64) -> (f64, f64) {
    let (st, ct) = tilt.sin_cos();
    let (sa, ca) = azimuth.sin_cos();
    let (wx, wy) = (st * ca, st * sa);
    let psi_x = (-wy).atan2(ct);
    let psi_y = wx.atan2((wy * wy + ct * ct).sqrt());
    (psi_x, psi_y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Model, Pose};

    #[test]
    fn both_ways_round_trip_and_match_the_rotation() {
        let m = Model::default();
        for i in 0..40 {
            for k in 0..36 {
                let t = 1.5 * i as f64 / 40.0;
                let a = -3.1 + 6.2 * k as f64 / 36.0;
                let (px, py) = psi_of_tilt(t, a);
                let pose = Pose::new(&m, 0.9, px, py).unwrap();
                let w = pose.w();
                assert!((w.z - t.cos()).abs() < 1e-15);
                assert!((w.x - t.sin() * a.cos()).abs() < 1e-15);
                assert!((w.y - t.sin() * a.sin()).abs() < 1e-15);
                let (t2, a2) = tilt_azimuth(px, py);
                assert!((t2 - t).abs() < 1e-15, "{t} {t2}");
                if t > 0.0 {
                    let d = crate::kinematics::inverse::wrap_angle(a2 - a);
                    assert!(d.abs() < 1e-14, "{a} {a2}");
                }
            }
        }
        assert_eq!(tilt_azimuth(0.0, 0.0), (0.0, 0.0));
    }
}
