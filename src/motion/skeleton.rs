//! The runtime skeleton and motion: a flat joint list in depth-first order, parents first, and one
//! [`Pose`] of local transforms per frame.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use thiserror::Error;

/// A coordinate axis of a BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis (up in every capture we have seen).
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// The unit vector along this axis.
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// 0, 1 or 2 for x, y or z.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The axis letter as BVH writes it (`X`, `Y`, `Z`).
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Whether a channel moves a joint or turns it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ChannelKind {
    /// A translation in file units (`Xposition`, ...).
    Position,
    /// A rotation, stored in degrees in the file and radians everywhere else (`Xrotation`, ...).
    Rotation,
}

/// One BVH channel: a kind and an axis, such as `Zrotation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Channel {
    /// Translation or rotation.
    pub kind: ChannelKind,
    /// The axis it acts along or about.
    pub axis: Axis,
}

impl Channel {
    /// The BVH name of the channel, such as `Xposition` or `Zrotation`.
    pub fn bvh_name(self) -> String {
        let kind = match self.kind {
            ChannelKind::Position => "position",
            ChannelKind::Rotation => "rotation",
        };
        format!("{}{kind}", self.axis.letter())
    }
}

/// One joint of a [`Skeleton`].
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The joint's name as the file gives it.
    pub name: String,
    /// The parent joint's index, `None` for the root. Always smaller than the joint's own index.
    pub parent: Option<usize>,
    /// The joint's rest translation relative to its parent, in file units. When the joint has
    /// position channels, those replace this offset frame by frame.
    pub offset: DVec3,
    /// The joint's channels in file order.
    pub channels: Vec<Channel>,
    /// The `End Site` offset, in file units, when the joint ends a chain.
    pub end_site: Option<DVec3>,
}

impl Joint {
    /// The rotation axes of the joint's channels, in file order.
    pub fn rotation_axes(&self) -> Vec<Axis> {
        self.channels
            .iter()
            .filter(|c| c.kind == ChannelKind::Rotation)
            .map(|c| c.axis)
            .collect()
    }

    /// Whether the joint has position channels (which then replace its offset).
    pub fn has_position_channels(&self) -> bool {
        self.channels
            .iter()
            .any(|c| c.kind == ChannelKind::Position)
    }
}

/// Errors in building a skeleton or motion from parts.
#[derive(Debug, Error, PartialEq)]
pub enum MotionError {
    /// The skeleton has no joints.
    #[error("the skeleton has no joints")]
    EmptySkeleton,
    /// A joint's parent does not come before it.
    #[error("joint {index} ({name}) has parent {parent}, which does not come before it")]
    BadParent {
        /// The joint's index.
        index: usize,
        /// The joint's name.
        name: String,
        /// The parent index it claims.
        parent: usize,
    },
    /// A joint other than the first has no parent, or the first has one.
    #[error("joint {index} ({name}): only the first joint may be the root")]
    BadRoot {
        /// The joint's index.
        index: usize,
        /// The joint's name.
        name: String,
    },
    /// The frame time is not a positive finite number of seconds.
    #[error("frame time {0} s is not a positive finite number")]
    BadFrameTime(f64),
    /// A pose has the wrong number of joints.
    #[error("frame {frame} has {got} joints, the skeleton {expected}")]
    PoseSize {
        /// The frame index.
        frame: usize,
        /// The skeleton's joint count.
        expected: usize,
        /// The pose's joint count.
        got: usize,
    },
    /// A pose holds a NaN or infinite value.
    #[error("frame {frame}, joint {joint}: a value is not finite")]
    NonFinite {
        /// The frame index.
        frame: usize,
        /// The joint index.
        joint: usize,
    },
    /// An operation needs at least one frame.
    #[error("the motion has no frames")]
    NoFrames,
}

/// A skeleton in runtime form.
///
/// # Invariants
/// - There is at least one joint; joint 0 is the root and the only joint without a parent.
/// - Every joint's parent index is smaller than its own index (depth-first, parents first), so a
///   single forward pass computes world transforms.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
}

impl Skeleton {
    /// Builds a skeleton, checking its invariants.
    pub fn new(joints: Vec<Joint>) -> Result<Self, MotionError> {
        if joints.is_empty() {
            return Err(MotionError::EmptySkeleton);
        }
        for (index, joint) in joints.iter().enumerate() {
            match (index, joint.parent) {
                (0, None) => {}
                (0, Some(_)) | (_, None) => {
                    return Err(MotionError::BadRoot {
                        index,
                        name: joint.name.clone(),
                    });
                }
                (_, Some(parent)) if parent >= index => {
                    return Err(MotionError::BadParent {
                        index,
                        name: joint.name.clone(),
                        parent,
                    });
                }
                _ => {}
            }
        }
        Ok(Self { joints })
    }

    /// The joints, depth-first, parents before children.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The number of joints (never zero).
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: a skeleton has at least one joint. Present for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The index of the joint with this exact name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The indices of a joint's children, in order.
    pub fn children(&self, index: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(index))
            .map(|(i, _)| i)
    }

    /// The first way `other` differs from this skeleton in its joint hierarchy (names, parents,
    /// channel layouts; bone lengths may differ), said in words; `None` when they agree, so that
    /// poses of one compare directly with poses of the other.
    pub fn hierarchy_difference(&self, other: &Skeleton) -> Option<String> {
        self.hierarchy_difference_named(other, ["one", "the other"])
    }

    /// [`hierarchy_difference`](Self::hierarchy_difference), naming this skeleton's file
    /// `names[0]` and `other`'s `names[1]` (printed as they are given).
    pub fn hierarchy_difference_named(
        &self,
        other: &Skeleton,
        [this, that]: [&str; 2],
    ) -> Option<String> {
        let printable = crate::files::printable;
        for (i, (a, b)) in self.joints.iter().zip(&other.joints).enumerate() {
            if a.name != b.name {
                return Some(format!(
                    "joint {i} is '{}' in {this} and '{}' in {that}",
                    printable(&a.name),
                    printable(&b.name)
                ));
            }
            if a.parent != b.parent {
                let parent = |p: Option<usize>| {
                    p.map_or("none (the root)".to_string(), |p| {
                        format!("'{}'", printable(&self.joints[p.min(self.len() - 1)].name))
                    })
                };
                return Some(format!(
                    "joint '{}' hangs from {} in {this} and from {} in {that}",
                    printable(&a.name),
                    parent(a.parent),
                    parent(b.parent)
                ));
            }
            if a.channels != b.channels {
                let names = |j: &Joint| {
                    if j.channels.is_empty() {
                        return "none".to_string();
                    }
                    j.channels
                        .iter()
                        .map(|c| c.bvh_name())
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                return Some(format!(
                    "joint '{}' has channels {} in {this} and {} in {that}",
                    printable(&a.name),
                    names(a),
                    names(b)
                ));
            }
        }
        if self.len() != other.len() {
            return Some(format!(
                "{this} has {} joints and {that} {}",
                self.len(),
                other.len()
            ));
        }
        None
    }

    /// The number of channel values one frame holds.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The rest pose: every joint at its offset, unrotated.
    pub fn rest_pose(&self) -> Pose {
        Pose {
            translations: self.joints.iter().map(|j| j.offset).collect(),
            rotations: vec![DQuat::IDENTITY; self.joints.len()],
        }
    }
}

/// One frame: every joint's local transform relative to its parent (`parent_from_joint`).
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// Local translations in file units: the offset, or the position channels where the joint has
    /// them. For the root this is the root position in the world.
    pub translations: Vec<DVec3>,
    /// Local rotations, unit quaternions.
    pub rotations: Vec<DQuat>,
}

impl Pose {
    /// World transforms of every joint: `(world_from_joint rotation, joint position in world)`.
    pub fn world_transforms(&self, skeleton: &Skeleton) -> Vec<(DQuat, DVec3)> {
        let mut out: Vec<(DQuat, DVec3)> = Vec::with_capacity(skeleton.len());
        for (i, joint) in skeleton.joints().iter().enumerate() {
            let local_rotation = self.rotations[i];
            let local_translation = self.translations[i];
            let world = match joint.parent {
                None => (local_rotation, local_translation),
                Some(p) => {
                    let (parent_rotation, parent_position) = out[p];
                    (
                        parent_rotation * local_rotation,
                        parent_position + parent_rotation * local_translation,
                    )
                }
            };
            out.push(world);
        }
        out
    }

    /// World positions of every joint, in file units.
    pub fn world_positions(&self, skeleton: &Skeleton) -> Vec<DVec3> {
        self.world_transforms(skeleton)
            .into_iter()
            .map(|(_, p)| p)
            .collect()
    }
}

/// A motion: a skeleton and its poses sampled at a fixed rate.
///
/// # Invariants
/// - `frame_time_secs` is positive and finite.
/// - Every pose has exactly one translation and one rotation per skeleton joint, all finite, and the
///   rotations are unit quaternions.
#[derive(Clone, Debug)]
pub struct Motion {
    skeleton: Arc<Skeleton>,
    frame_time_secs: f64,
    poses: Vec<Pose>,
    /// [`Motion::fingerprint`], computed once: a motion never changes after it is built.
    fingerprint: std::sync::OnceLock<u64>,
}

impl Motion {
    /// Builds a motion, checking its invariants. Rotations are normalised.
    pub fn new(
        skeleton: Arc<Skeleton>,
        frame_time_secs: f64,
        mut poses: Vec<Pose>,
    ) -> Result<Self, MotionError> {
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(MotionError::BadFrameTime(frame_time_secs));
        }
        for (frame, pose) in poses.iter_mut().enumerate() {
            for got in [pose.translations.len(), pose.rotations.len()] {
                if got != skeleton.len() {
                    return Err(MotionError::PoseSize {
                        frame,
                        expected: skeleton.len(),
                        got,
                    });
                }
            }
            for joint in 0..skeleton.len() {
                let q = pose.rotations[joint];
                if !pose.translations[joint].is_finite() || !q.is_finite() || q.length() < 1e-9 {
                    return Err(MotionError::NonFinite { frame, joint });
                }
                pose.rotations[joint] = q.normalize();
            }
        }
        Ok(Self {
            skeleton,
            frame_time_secs,
            poses,
            fingerprint: std::sync::OnceLock::new(),
        })
    }

    /// The skeleton, shared.
    pub fn skeleton(&self) -> &Arc<Skeleton> {
        &self.skeleton
    }

    /// Seconds between frames.
    pub fn frame_time_secs(&self) -> f64 {
        self.frame_time_secs
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_secs
    }

    /// The poses, one per frame.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// The number of frames.
    pub fn len_frames(&self) -> usize {
        self.poses.len()
    }

    /// The duration in seconds (frames times frame time).
    pub fn duration_secs(&self) -> f64 {
        self.poses.len() as f64 * self.frame_time_secs
    }

    /// A 64-bit digest of everything the motion holds: the joints (names, parents, offsets,
    /// channels, end sites), the frame time and every pose, bit for bit. A result records it for
    /// each capture, so that a capture changed since (another take saved under the same name, with
    /// as many frames) is refused rather than read as the one classified. It tells changes apart,
    /// not adversaries: it is no cryptographic hash. Computed on the first call (about a tenth
    /// of a second for 30 minutes at 120 fps) and kept.
    pub fn fingerprint(&self) -> u64 {
        *self.fingerprint.get_or_init(|| self.digest())
    }

    fn digest(&self) -> u64 {
        let mut h = Digest::default();
        h.word(self.skeleton.len() as u64);
        for j in self.skeleton.joints() {
            h.bytes(j.name.as_bytes());
            h.word(j.parent.map_or(u64::MAX, |p| p as u64));
            h.vec(j.offset);
            h.word(j.channels.len() as u64);
            for c in &j.channels {
                h.bytes(c.bvh_name().as_bytes());
            }
            match j.end_site {
                Some(e) => {
                    h.word(1);
                    h.vec(e);
                }
                None => h.word(0),
            }
        }
        h.word(self.frame_time_secs.to_bits());
        h.word(self.poses.len() as u64);
        for pose in &self.poses {
            for t in &pose.translations {
                h.vec(*t);
            }
            for q in &pose.rotations {
                for v in q.to_array() {
                    h.word(v.to_bits());
                }
            }
        }
        h.finish()
    }
}

/// The mixing of [`Motion::fingerprint`]: a multiply-rotate step per word, as FxHash does, and a
/// final avalanche (SplitMix64's) so that a change in any bit moves every bit of the result.
#[derive(Default)]
struct Digest(u64);

impl Digest {
    fn word(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517C_C1B7_2722_0A95);
    }

    fn vec(&mut self, v: DVec3) {
        for x in v.to_array() {
            self.word(x.to_bits());
        }
    }

    fn bytes(&mut self, b: &[u8]) {
        self.word(b.len() as u64);
        for chunk in b.chunks(8) {
            let mut w = [0u8; 8];
            w[..chunk.len()].copy_from_slice(chunk);
            self.word(u64::from_le_bytes(w));
        }
    }

    fn finish(&self) -> u64 {
        let mut z = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}
