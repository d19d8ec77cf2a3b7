//! Motion data: the flat runtime skeleton, per-frame poses, BVH read and write, rotation helpers
//! (Euler angles, heading), and the synthetic sample capture.
//!
//! Two forms exist, as in ozz-animation: the file form (what a BVH file says, handled by [`bvh`]) and
//! the runtime form ([`Skeleton`] and [`Motion`]), in which joints are stored depth-first with parents
//! before children and rotations are quaternions in radians. Degrees appear only at the BVH edge.

pub mod bvh;
pub mod rotation;
pub mod skeleton;
pub mod synth;

pub use skeleton::{Axis, Channel, ChannelKind, Joint, Motion, MotionError, Pose, Skeleton};
