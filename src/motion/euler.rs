//! Euler angles in any BVH channel order, to and from quaternions.
//!
//! BVH composes a joint's rotation channels in the order they are listed: channels
//! `Zrotation Xrotation Yrotation` with angles `(a, b, c)` mean `R = Rz(a) * Rx(b) * Ry(c)`, applied
//! to a vector on the right. The decomposition is Shoemake's (Graphics Gems IV) for Tait-Bryan
//! orders, with the gimbal-lock case handled so that the angles always reproduce the rotation.

use glam::{DMat3, DQuat};

use super::Axis;

/// The rotation about one axis by `angle_rad`.
pub fn axis_rotation(axis: Axis, angle_rad: f64) -> DQuat {
    DQuat::from_axis_angle(axis.unit(), angle_rad)
}

/// The rotation that a list of rotation channels with these angles (radians, file order) means.
/// Works for any number of axes, repeated or not.
pub fn quat_from_channels(axes: &[Axis], angles_rad: &[f64]) -> DQuat {
    axes.iter()
        .zip(angles_rad)
        .fold(DQuat::IDENTITY, |q, (&axis, &angle)| {
            q * axis_rotation(axis, angle)
        })
}

/// Whether three axes are all different (a Tait-Bryan order, as every BVH file uses).
pub fn is_tait_bryan(order: [Axis; 3]) -> bool {
    order[0] != order[1] && order[1] != order[2] && order[0] != order[2]
}

/// The angles `(a, b, c)` in radians with `Ri(a) * Rj(b) * Rk(c) == q` for the order `[i, j, k]`,
/// which must be a Tait-Bryan order (three different axes). The middle angle lies in
/// `[-pi/2, pi/2]`; at gimbal lock the last angle is zero.
pub fn euler_from_quat(order: [Axis; 3], q: DQuat) -> [f64; 3] {
    debug_assert!(is_tait_bryan(order));
    let m = DMat3::from_quat(q.normalize());
    // glam matrices are column-major: element (row r, column c) is m.col(c)[r].
    let at = |r: usize, c: usize| m.col(c)[r];
    let (i, j, k) = (order[0].index(), order[1].index(), order[2].index());
    // An even permutation of (x, y, z) has sign +1.
    let sign = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let sin_b = (sign * at(i, k)).clamp(-1.0, 1.0);
    let b = sin_b.asin();
    let cos_b = at(i, i).hypot(at(i, j));
    if cos_b > 1e-12 {
        let a = (-sign * at(j, k)).atan2(at(k, k));
        let c = (-sign * at(i, j)).atan2(at(i, i));
        [a, b, c]
    } else {
        // Gimbal lock: only a + c (or a - c) is defined; put it all in the first angle.
        let a = (sign * at(k, j)).atan2(at(j, j));
        [a, b, 0.0]
    }
}

/// The angle in radians of the rotation taking `a` to `b` (the geodesic distance on SO(3)).
/// Computed from the relative rotation's vector part with `atan2`, which stays accurate for tiny
/// angles where `acos` of the dot product loses half its digits.
pub fn rotation_angle_between(a: DQuat, b: DQuat) -> f64 {
    let r = a.conjugate() * b;
    2.0 * glam::DVec3::new(r.x, r.y, r.z).length().atan2(r.w.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    const ORDERS: [[Axis; 3]; 6] = [
        [Axis::X, Axis::Y, Axis::Z],
        [Axis::X, Axis::Z, Axis::Y],
        [Axis::Y, Axis::X, Axis::Z],
        [Axis::Y, Axis::Z, Axis::X],
        [Axis::Z, Axis::X, Axis::Y],
        [Axis::Z, Axis::Y, Axis::X],
    ];

    #[test]
    fn composition_follows_channel_order() {
        // Rz(90) * Rx(90) applied to +y: Rx turns +y into +z, Rz leaves +z alone.
        let q = quat_from_channels(
            &[Axis::Z, Axis::X],
            &[90f64.to_radians(), 90f64.to_radians()],
        );
        let v = q * glam::DVec3::Y;
        assert!((v - glam::DVec3::Z).length() < 1e-12, "{v}");
    }

    #[test]
    fn every_order_round_trips_random_rotations() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for order in ORDERS {
            for _ in 0..2000 {
                let angles: [f64; 3] = std::array::from_fn(|_| {
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
                });
                let q = quat_from_channels(&order, &angles);
                let back = euler_from_quat(order, q);
                let q2 = quat_from_channels(&order, &back);
                assert!(
                    rotation_angle_between(q, q2) < 1e-9,
                    "{order:?} {angles:?} -> {back:?}"
                );
            }
        }
    }

    #[test]
    fn gimbal_lock_still_reproduces_the_rotation() {
        for order in ORDERS {
            for b in [90f64, -90.0] {
                let angles = [0.7, b.to_radians(), -0.4];
                let q = quat_from_channels(&order, &angles);
                let back = euler_from_quat(order, q);
                let q2 = quat_from_channels(&order, &back);
                assert!(rotation_angle_between(q, q2) < 1e-7, "{order:?} {back:?}");
            }
        }
    }

    #[test]
    fn small_angles_come_back_unchanged() {
        let order = [Axis::Z, Axis::Y, Axis::X];
        let angles = [0.1, -0.2, 0.3];
        let back = euler_from_quat(order, quat_from_channels(&order, &angles));
        for (a, b) in angles.iter().zip(back) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
