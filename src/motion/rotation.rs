//! Rotations at the edges of the runtime form: Euler angles in any BVH channel order to and from
//! quaternions, the angle between two rotations, and the split of a rotation into heading and tilt.
//!
//! BVH composes a joint's rotation channels in the order they are listed: channels
//! `Zrotation Xrotation Yrotation` with angles `(a, b, c)` mean `R = Rz(a) * Rx(b) * Ry(c)`, applied
//! to a vector on the right. That is glam's intrinsic [`EulerRot`] of the same name
//! (`EulerRot::ZXY`), and [`euler_rot`] maps a channel order to it. The loader accepts the six
//! Tait-Bryan orders only (three different axes, [`is_tait_bryan`]): no capture we know uses a
//! repeated axis, and the writer could not express one.

use glam::{DMat3, DQuat, DVec3, EulerRot};

use super::Axis;

/// The rotation about one axis by `angle_rad`.
pub fn axis_rotation(axis: Axis, angle_rad: f64) -> DQuat {
    DQuat::from_axis_angle(axis.unit(), angle_rad)
}

/// The rotation that a list of rotation channels with these angles (radians, file order) means.
/// Works for any number of axes, repeated or not.
///
/// This stays a product of one quaternion per channel rather than glam's
/// [`DQuat::from_euler`] with [`euler_rot`]: glam's closed form rounds differently. On the shared
/// captures 599,356 of 907,376 joint rotations differ in their last bits (at most 6.2e-16 rad),
/// which would change every loaded motion (`docs/bvh-reader.md`).
pub fn quat_from_channels(axes: &[Axis], angles_rad: &[f64]) -> DQuat {
    axes.iter()
        .zip(angles_rad)
        .fold(DQuat::IDENTITY, |q, (&axis, &angle)| {
            q * axis_rotation(axis, angle)
        })
}

/// The six orders of three different axes, the rotation channel orders the loader accepts.
pub const TAIT_BRYAN_ORDERS: [[Axis; 3]; 6] = [
    [Axis::X, Axis::Y, Axis::Z],
    [Axis::X, Axis::Z, Axis::Y],
    [Axis::Y, Axis::X, Axis::Z],
    [Axis::Y, Axis::Z, Axis::X],
    [Axis::Z, Axis::X, Axis::Y],
    [Axis::Z, Axis::Y, Axis::X],
];

/// Whether three axes are all different (a Tait-Bryan order, as every BVH file uses).
pub fn is_tait_bryan(order: [Axis; 3]) -> bool {
    euler_rot(order).is_some()
}

/// glam's intrinsic Euler order for three BVH rotation channels listed in `order`, or `None` for
/// an order with a repeated axis (which the loader refuses).
pub fn euler_rot(order: [Axis; 3]) -> Option<EulerRot> {
    use Axis::{X, Y, Z};
    Some(match order {
        [X, Y, Z] => EulerRot::XYZ,
        [X, Z, Y] => EulerRot::XZY,
        [Y, X, Z] => EulerRot::YXZ,
        [Y, Z, X] => EulerRot::YZX,
        [Z, X, Y] => EulerRot::ZXY,
        [Z, Y, X] => EulerRot::ZYX,
        _ => return None,
    })
}

/// The angles `(a, b, c)` in radians with `Ri(a) * Rj(b) * Rk(c) == q` for the order `[i, j, k]`,
/// which must be a Tait-Bryan order (three different axes). The middle angle lies in
/// `[-pi/2, pi/2]`; at gimbal lock the last angle is zero.
///
/// The decomposition is Shoemake's (Graphics Gems IV), with the gimbal-lock case handled so that
/// the angles always reproduce the rotation. glam's [`DQuat::to_euler`] is the same method but
/// takes the middle angle from `atan2` rather than `asin` and handles gimbal lock differently: on
/// the shared captures its angles differ by up to 6.9e-12 degrees, enough to change 58 written
/// six-decimal values in 11 files, so the exporter keeps this one (`docs/bvh-reader.md`).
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
/// angles where `acos` of the dot product (glam's `DQuat::angle_between`) loses half its digits.
pub fn rotation_angle_between(a: DQuat, b: DQuat) -> f64 {
    let r = a.conjugate() * b;
    2.0 * DVec3::new(r.x, r.y, r.z).length().atan2(r.w.abs())
}

/// Splits a world rotation into heading (about the world up axis, y) and tilt: `q = heading * tilt`.
pub fn split_heading(q: DQuat) -> (DQuat, DQuat) {
    let twist = DQuat::from_xyzw(0.0, q.y, 0.0, q.w);
    let length = twist.length();
    let heading = if length > 1e-9 {
        twist / length
    } else {
        DQuat::IDENTITY
    };
    (heading, heading.conjugate() * q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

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
        for order in TAIT_BRYAN_ORDERS {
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
        for order in TAIT_BRYAN_ORDERS {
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

    #[test]
    fn glam_orders_mean_the_same_rotations() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for order in TAIT_BRYAN_ORDERS {
            let rot = euler_rot(order).unwrap();
            for _ in 0..200 {
                let [a, b, c]: [f64; 3] = std::array::from_fn(|_| {
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
                });
                let ours = quat_from_channels(&order, &[a, b, c]);
                let glams = DQuat::from_euler(rot, a, b, c);
                assert!(rotation_angle_between(ours, glams) < 1e-12, "{order:?}");
            }
        }
        assert_eq!(euler_rot([Axis::Z, Axis::X, Axis::Z]), None);
        assert!(!is_tait_bryan([Axis::Y, Axis::Y, Axis::X]));
    }

    #[test]
    fn heading_split_removes_only_yaw() {
        let yaw = DQuat::from_rotation_y(1.2);
        let tilt = DQuat::from_rotation_x(0.3);
        let (h, t) = split_heading(yaw * tilt);
        assert!(rotation_angle_between(h, yaw) < 1e-9);
        assert!(rotation_angle_between(t, tilt) < 1e-9);
    }
}
