//! Pose features for the pose distance of Lee et al. 2002 (the paper's reference \[3\], used in its
//! section 4.1).
//!
//! Each analysis frame is reduced to what the distance compares: the local rotation of every joint
//! with a non-zero weight, the pelvis's tilt (its world rotation with the heading removed), the
//! pelvis height, and, for the velocity term, every weighted joint's angular velocity and the pelvis's
//! linear velocity in its own heading frame. Horizontal position and heading are dropped, so the
//! distance does not depend on where the performer stands or which way they face. Lengths are divided
//! by the skeleton's leg length, so one set of weights serves CMU units and centimetres alike.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::motion::rotation::{rotation_angle_between, split_heading};
use crate::motion::{Motion, Pose, Skeleton};

/// The body part a joint name denotes, which decides its default weight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BodyPart {
    /// The pelvis (`Hips`, `Pelvis`).
    Pelvis,
    /// Hip joints, the upper legs (`LeftUpLeg`, `UpperLeg_L`, `Thigh`).
    UpperLeg,
    /// Knees, the lower legs (`LeftLeg`, `LowerLeg_L`, `Shin`).
    LowerLeg,
    /// The spine (`LowerBack`, `Spine`, `Spine1`).
    Spine,
    /// The chest (`Chest`).
    Chest,
    /// Shoulder joints, the upper arms (`LeftArm`, `UpperArm_L`).
    UpperArm,
    /// Elbows, the forearms (`LeftForeArm`, `LowerArm_L`).
    Forearm,
    /// Wrists and hands.
    Hand,
    /// Ankles and feet.
    Foot,
    /// Toes.
    Toe,
    /// The neck.
    Neck,
    /// The head.
    Head,
    /// Clavicles (`LeftShoulder`, `Shoulder_L`, `Clavicle`).
    Clavicle,
    /// Fingers and thumbs.
    Finger,
    /// CMU's hip sockets (`LHipJoint`), fixed to the pelvis.
    HipSocket,
    /// Anything else.
    Other,
}

impl BodyPart {
    /// Classifies a joint by its name; both the CMU and the Bandai naming schemes are understood.
    pub fn from_joint_name(name: &str) -> Self {
        let n = name.to_ascii_lowercase();
        let has = |s: &str| n.contains(s);
        if ["finger", "thumb", "index", "middle", "ring", "pinky"]
            .iter()
            .any(|s| has(s))
        {
            BodyPart::Finger
        } else if has("toe") {
            BodyPart::Toe
        } else if has("forearm") || has("lowerarm") || has("elbow") {
            BodyPart::Forearm
        } else if has("upperarm") || n.ends_with("arm") || n.contains("arm_") {
            BodyPart::UpperArm
        } else if has("shoulder") || has("clavicle") || has("collar") {
            BodyPart::Clavicle
        } else if has("hand") || has("wrist") {
            BodyPart::Hand
        } else if has("foot") || has("ankle") {
            BodyPart::Foot
        } else if has("upleg") || has("upperleg") || has("thigh") {
            BodyPart::UpperLeg
        } else if has("hipjoint") {
            BodyPart::HipSocket
        } else if has("lowerleg")
            || has("knee")
            || has("shin")
            || has("calf")
            || n.ends_with("leg")
            || n.contains("leg_")
        {
            BodyPart::LowerLeg
        } else if has("neck") {
            BodyPart::Neck
        } else if has("head") {
            BodyPart::Head
        } else if has("spine") || has("back") || has("abdomen") || has("torso") {
            BodyPart::Spine
        } else if has("chest") {
            BodyPart::Chest
        } else if has("hip") || has("pelvis") {
            BodyPart::Pelvis
        } else {
            BodyPart::Other
        }
    }

    /// The default weight of this part's rotation, dimensionless: 1 for pelvis, upper and lower legs,
    /// spine, chest, upper arms and forearms; 0 for everything else.
    pub fn default_weight(self) -> f64 {
        match self {
            BodyPart::Pelvis
            | BodyPart::UpperLeg
            | BodyPart::LowerLeg
            | BodyPart::Spine
            | BodyPart::Chest
            | BodyPart::UpperArm
            | BodyPart::Forearm => 1.0,
            _ => 0.0,
        }
    }
}

/// What the pose distance compares of each weighted joint other than the pelvis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum JointCompare {
    /// Its local rotation, by geodesic angle (the paper's reference \[3\]).
    #[default]
    Rotations,
    /// The direction of its bone (towards its children) in the pelvis's heading frame, by chord
    /// length: blind to twist about the bone, and to how a skeleton's rest pose sets up its joint
    /// frames, which may differ between the skeletons of one rig.
    Directions,
}

/// Parameters of the pose features and the pose distance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FeatureParams {
    /// Weight of the squared difference in pelvis height, per squared leg length. Default 1.0.
    pub height_weight: f64,
    /// Weight of the whole velocity term, in s² (velocities are per second). Default 0.01.
    pub velocity_weight: f64,
    /// Weight of the pelvis's linear velocity inside the velocity term, per squared leg length
    /// (the angular velocities inside it carry their joint's weight). Default 1.0.
    pub root_velocity_weight: f64,
    /// Joint weights by exact joint name, overriding the body-part defaults
    /// ([`BodyPart::default_weight`]). Dimensionless.
    pub joint_weights: BTreeMap<String, f64>,
    /// What is compared of each weighted joint but the pelvis (whose tilt is always compared as
    /// a rotation). Default [`JointCompare::Rotations`].
    pub compare: JointCompare,
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            height_weight: 1.0,
            velocity_weight: 0.01,
            root_velocity_weight: 1.0,
            joint_weights: BTreeMap::new(),
            compare: JointCompare::Rotations,
        }
    }
}

/// Errors in the feature parameters.
#[derive(Debug, Error, PartialEq)]
pub enum FeatureError {
    /// A weight is negative or not finite.
    #[error("weight {name} = {value} must be a finite number >= 0")]
    BadWeight {
        /// Which weight.
        name: String,
        /// Its value.
        value: f64,
    },
    /// A joint weight names a joint the skeleton does not have.
    #[error("joint weight for {0:?}: the skeleton has no joint of that name")]
    UnknownJoint(String),
    /// The motion has no frames.
    #[error("the motion has no frames")]
    NoFrames,
    /// Mirroring needs every compared joint's counterpart compared with the same weight.
    #[error("cannot mirror: joint {joint} and its counterpart {counterpart} differ in weight")]
    Asymmetric {
        /// The joint.
        joint: String,
        /// Its left/right counterpart.
        counterpart: String,
    },
}

impl FeatureParams {
    /// Checks every weight is finite and non-negative.
    pub fn check(&self) -> Result<(), FeatureError> {
        let named = [
            ("height_weight", self.height_weight),
            ("velocity_weight", self.velocity_weight),
            ("root_velocity_weight", self.root_velocity_weight),
        ];
        let joints = self.joint_weights.iter().map(|(n, &w)| (n.as_str(), w));
        for (name, value) in named.into_iter().chain(joints) {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FeatureError::BadWeight {
                    name: name.to_string(),
                    value,
                });
            }
        }
        Ok(())
    }

    /// The weight of each joint of `skeleton`, by name override or by body part.
    pub fn joint_weights_for(&self, skeleton: &Skeleton) -> Result<Vec<f64>, FeatureError> {
        for name in self.joint_weights.keys() {
            if skeleton.find(name).is_none() {
                return Err(FeatureError::UnknownJoint(name.clone()));
            }
        }
        Ok(skeleton
            .joints()
            .iter()
            .map(|j| {
                self.joint_weights
                    .get(&j.name)
                    .copied()
                    .unwrap_or_else(|| BodyPart::from_joint_name(&j.name).default_weight())
            })
            .collect())
    }
}

/// The pelvis: the topmost joint whose channels move over the motion (a file's ROOT may be a static
/// placeholder, as in most Bandai Namco clips). Ties in depth go to the earlier joint; a motion in
/// which nothing moves takes joint 0.
pub fn find_pelvis(motion: &Motion) -> usize {
    let skeleton = motion.skeleton();
    let poses = motion.poses();
    let Some(first) = poses.first() else {
        return 0;
    };
    let moves = |j: usize| {
        poses.iter().any(|p| {
            p.translations[j].distance(first.translations[j]) > 1e-6
                || rotation_angle_between(p.rotations[j], first.rotations[j]) > 1e-6
        })
    };
    let depth = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = skeleton.joints()[j].parent {
            j = p;
            d += 1;
        }
        d
    };
    (0..skeleton.len())
        .filter(|&j| moves(j))
        .min_by_key(|&j| (depth(j), j))
        .unwrap_or(0)
}

/// The leg length in file units, measured on a pose: the length of the chain from the first upper
/// leg joint to its foot (knee plus shin). Falls back to half the pose's height, then to 1.
pub fn leg_length(skeleton: &Skeleton, pose: &Pose) -> f64 {
    let parts: Vec<BodyPart> = skeleton
        .joints()
        .iter()
        .map(|j| BodyPart::from_joint_name(&j.name))
        .collect();
    if let Some(foot) = parts.iter().position(|&p| p == BodyPart::Foot) {
        let mut length = 0.0;
        let mut j = foot;
        while let Some(parent) = skeleton.joints()[j].parent {
            length += pose.translations[j].length();
            if parts[parent] == BodyPart::UpperLeg {
                if length > 1e-9 {
                    return length;
                }
                break;
            }
            j = parent;
        }
    }
    let positions = pose.world_positions(skeleton);
    let (lo, hi) = positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let half_height = (hi - lo) / 2.0;
    if half_height.is_finite() && half_height > 1e-9 {
        half_height
    } else {
        1.0
    }
}

/// The features of every analysis frame, stored flat for a fast distance loop.
///
/// # Invariants
/// `rotations.len() == frames * weights.len()`, `angular_velocities` likewise, `heights` and
/// `root_velocities` have `frames` entries, `bones.len() == frames * bone_weights.len()` and
/// `bone_velocities` likewise.
#[derive(Clone, Debug)]
pub struct PoseFeatures {
    /// The number of analysis frames.
    pub frames: usize,
    /// Weight of each compared rotation (only joints with a non-zero weight are kept).
    pub weights: Vec<f64>,
    /// Names of the compared joints, in the order of `weights` (the pelvis is its tilt).
    pub joint_names: Vec<String>,
    /// Skeleton indices of the compared joints, in the order of `weights`.
    pub joints: Vec<usize>,
    /// Compared rotations, frame-major.
    pub rotations: Vec<DQuat>,
    /// Angular velocities in rad/s, frame-major, in each joint's local frame.
    pub angular_velocities: Vec<DVec3>,
    /// Pelvis height in leg lengths.
    pub heights: Vec<f64>,
    /// Pelvis linear velocity in its heading frame, leg lengths per second.
    pub root_velocities: Vec<DVec3>,
    /// Weight of each compared bone direction ([`JointCompare::Directions`]; empty otherwise).
    pub bone_weights: Vec<f64>,
    /// Skeleton indices of the joints whose bones are compared, in the order of `bone_weights`.
    pub bone_joints: Vec<usize>,
    /// Bone directions, frame-major: unit vectors in the pelvis's heading frame.
    pub bones: Vec<DVec3>,
    /// Their rates of change, per second, frame-major.
    pub bone_velocities: Vec<DVec3>,
    /// The pelvis joint index.
    pub pelvis: usize,
    /// The leg length in file units used to normalise lengths.
    pub leg_length: f64,
    /// Copied from the parameters.
    pub height_weight: f64,
    /// Copied from the parameters.
    pub velocity_weight: f64,
    /// Copied from the parameters.
    pub root_velocity_weight: f64,
}

/// The velocities at each analysis frame (one `pelvis_world` entry per frame, `dt` seconds apart)
/// by central differences, one-sided at the ends; a single frame has zero velocity. Returns the
/// angular velocity of each of the `c` compared rotations (frame-major, in the joint's local frame)
/// and the pelvis velocity in its heading frame, in leg lengths (`leg`) per second.
fn velocities(
    rotations: &[DQuat],
    c: usize,
    pelvis_world: &[(DQuat, DVec3)],
    dt: f64,
    leg: f64,
) -> (Vec<DVec3>, Vec<DVec3>) {
    let frames = pelvis_world.len();
    let neighbours = |f: usize| {
        let a = f.saturating_sub(1);
        let b = (f + 1).min(frames - 1);
        (a, b, (b - a) as f64 * dt)
    };
    let mut angular_velocities = Vec::with_capacity(frames * c);
    let mut root_velocities = Vec::with_capacity(frames);
    for f in 0..frames {
        let (a, b, span) = neighbours(f);
        for k in 0..c {
            if span > 0.0 {
                let relative = rotations[a * c + k].conjugate() * rotations[b * c + k];
                angular_velocities.push(log_quat(relative) / span);
            } else {
                angular_velocities.push(DVec3::ZERO);
            }
        }
        if span > 0.0 {
            let (heading, _) = pelvis_world[f];
            let velocity = (pelvis_world[b].1 - pelvis_world[a].1) / span / leg;
            root_velocities.push(heading.conjugate() * velocity);
        } else {
            root_velocities.push(DVec3::ZERO);
        }
    }
    (angular_velocities, root_velocities)
}

/// Where a bone ends: at a child joint, or at an end site (an offset in the joint's frame).
#[derive(Clone, Copy, Debug)]
enum BoneEnd {
    Child(usize),
    Site(DVec3),
}

type BoneEnds = Vec<BoneEnd>;

/// The ends of joint `j`'s bone: the nearest joints below it that sit away from it (through
/// children at its own place, as CMU's `Spine1` reaches its neck and shoulders), a bone towards
/// several ends pointing at their mean; or, for a joint without children, its end site. Empty
/// when the joint has no bone of non-zero length.
fn bone_ends(skeleton: &Skeleton, j: usize) -> BoneEnds {
    let away = |v: DVec3| v.length() > 1e-9;
    let joints = skeleton.joints();
    if skeleton.children(j).next().is_none() {
        return match joints[j].end_site {
            Some(site) if away(site) => vec![BoneEnd::Site(site)],
            _ => Vec::new(),
        };
    }
    let mut ends = Vec::new();
    let mut stack: Vec<usize> = skeleton.children(j).collect();
    stack.reverse();
    while let Some(c) = stack.pop() {
        if away(joints[c].offset) {
            ends.push(BoneEnd::Child(c));
        } else {
            let below = stack.len();
            stack.extend(skeleton.children(c));
            stack[below..].reverse();
        }
    }
    ends
}

/// The rate of change of each of the `d` bone directions per frame (`frames` of them, `dt`
/// seconds apart), by central differences, one-sided at the ends; zero for a single frame.
fn bone_rates(bones: &[DVec3], d: usize, frames: usize, dt: f64) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(frames * d);
    for f in 0..frames {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
        let span = (b - a) as f64 * dt;
        for k in 0..d {
            out.push(if span > 0.0 {
                (bones[b * d + k] - bones[a * d + k]) / span
            } else {
                DVec3::ZERO
            });
        }
    }
    out
}

impl PoseFeatures {
    /// Extracts the features of every `stride`-th frame of `motion` (frames 0, stride, 2 stride, ...).
    pub fn extract(
        motion: &Motion,
        stride: usize,
        params: &FeatureParams,
    ) -> Result<Self, FeatureError> {
        params.check()?;
        let stride = stride.max(1);
        let skeleton = motion.skeleton();
        let weights_all = params.joint_weights_for(skeleton)?;
        let first = motion.poses().first().ok_or(FeatureError::NoFrames)?;
        let pelvis = find_pelvis(motion);
        let leg = leg_length(skeleton, first);
        let weighted = (0..skeleton.len()).filter(|&j| weights_all[j] > 0.0);
        let (compared, bones): (Vec<usize>, Vec<(usize, BoneEnds)>) = match params.compare {
            JointCompare::Rotations => (weighted.collect(), Vec::new()),
            JointCompare::Directions => {
                let (pelvis_only, others): (Vec<usize>, Vec<usize>) =
                    weighted.partition(|&j| j == pelvis);
                let bones = others
                    .into_iter()
                    .map(|j| (j, bone_ends(skeleton, j)))
                    .filter(|(_, ends)| !ends.is_empty())
                    .collect();
                (pelvis_only, bones)
            }
        };
        let (bone_joints, ends): (Vec<usize>, Vec<BoneEnds>) = bones.into_iter().unzip();
        let poses: Vec<&Pose> = motion.poses().iter().step_by(stride).collect();
        let frames = poses.len();
        let dt = motion.frame_time_secs() * stride as f64;

        // Per frame: the compared rotations (the pelvis as its tilt), the compared bones'
        // directions, pelvis height and position.
        let mut rotations = Vec::with_capacity(frames * compared.len());
        let mut bones = Vec::with_capacity(frames * bone_joints.len());
        let mut heights = Vec::with_capacity(frames);
        let mut pelvis_world = Vec::with_capacity(frames);
        for pose in &poses {
            let world = pose.world_transforms(skeleton);
            let (pelvis_rotation, pelvis_position) = world[pelvis];
            let (heading, tilt) = split_heading(pelvis_rotation);
            for &j in &compared {
                rotations.push(if j == pelvis { tilt } else { pose.rotations[j] });
            }
            for (&j, ends) in bone_joints.iter().zip(&ends) {
                let (rotation, position) = world[j];
                let end = ends.iter().fold(DVec3::ZERO, |sum, e| match e {
                    BoneEnd::Child(c) => sum + world[*c].1,
                    BoneEnd::Site(offset) => sum + position + rotation * *offset,
                }) / ends.len() as f64;
                let direction = (end - position).try_normalize().unwrap_or(DVec3::Y);
                bones.push(heading.conjugate() * direction);
            }
            heights.push(pelvis_position.y / leg);
            pelvis_world.push((heading, pelvis_position));
        }

        let (angular_velocities, root_velocities) =
            velocities(&rotations, compared.len(), &pelvis_world, dt, leg);
        let bone_velocities = bone_rates(&bones, bone_joints.len(), frames, dt);

        Ok(Self {
            frames,
            weights: compared.iter().map(|&j| weights_all[j]).collect(),
            joint_names: compared
                .iter()
                .map(|&j| skeleton.joints()[j].name.clone())
                .collect(),
            joints: compared.clone(),
            rotations,
            angular_velocities,
            heights,
            root_velocities,
            bone_weights: bone_joints.iter().map(|&j| weights_all[j]).collect(),
            bone_joints,
            bones,
            bone_velocities,
            pelvis,
            leg_length: leg,
            height_weight: params.height_weight,
            velocity_weight: params.velocity_weight,
            root_velocity_weight: params.root_velocity_weight,
        })
    }

    /// The pose distance between analysis frames `a` and `b`:
    /// `sum_j w_j theta_j^2 + w_h (h_a - h_b)^2 + nu (sum_j w_j |omega_a,j - omega_b,j|^2 + w_v |v_a - v_b|^2)`,
    /// with `theta_j` the geodesic angle between the two rotations of joint `j`; a compared bone
    /// direction `u_j` adds `w_j |u_a,j - u_b,j|^2` and its rate `nu w_j |u'_a,j - u'_b,j|^2`.
    ///
    ///
    /// This is the definition in double precision; the table is built by the equivalent
    /// single-precision [`super::distance::RowKernel`], which the tests hold to it.
    pub fn distance(&self, a: usize, b: usize) -> f64 {
        if a == b {
            return 0.0;
        }
        let c = self.weights.len();
        let (ra, rb) = (&self.rotations[a * c..][..c], &self.rotations[b * c..][..c]);
        let (va, vb) = (
            &self.angular_velocities[a * c..][..c],
            &self.angular_velocities[b * c..][..c],
        );
        let mut pose = 0.0;
        let mut velocity = 0.0;
        for k in 0..c {
            let angle = rotation_angle_between(ra[k], rb[k]);
            pose += self.weights[k] * angle * angle;
            velocity += self.weights[k] * (va[k] - vb[k]).length_squared();
        }
        let d = self.bone_weights.len();
        for (k, w) in self.bone_weights.iter().enumerate() {
            pose += w * (self.bones[a * d + k] - self.bones[b * d + k]).length_squared();
            velocity += w
                * (self.bone_velocities[a * d + k] - self.bone_velocities[b * d + k])
                    .length_squared();
        }
        let dh = self.heights[a] - self.heights[b];
        pose += self.height_weight * dh * dh;
        velocity += self.root_velocity_weight
            * (self.root_velocities[a] - self.root_velocities[b]).length_squared();
        pose + self.velocity_weight * velocity
    }
}

impl PoseFeatures {
    /// The features of the mirrored performance: every left joint swapped with its right
    /// counterpart and every rotation reflected through the body's sagittal plane, so that a left
    /// punch becomes a right punch. Heights are unchanged.
    ///
    /// BVH rotations are relative to the all-zero pose, in which every joint frame is aligned, so
    /// a local rotation mirrors by conjugation with the reflection of the skeleton's lateral axis
    /// (`q = (w, v)` becomes `(w, -S v)`). The pelvis tilt maps the pelvis frame to the heading
    /// frame, whose lateral axis may differ (Bandai skeletons lie on their side in the zero
    /// pose), so it is reflected on both sides: `T' = S_heading T S_pelvis`.
    pub fn mirrored(&self, motion: &Motion) -> Result<PoseFeatures, FeatureError> {
        let skeleton = motion.skeleton();
        let pairs = counterparts(skeleton);
        let first = motion.poses().first().ok_or(FeatureError::NoFrames)?;
        let lateral = lateral_axis(&pairs, first);
        let slot: Vec<Option<usize>> = (0..skeleton.len())
            .map(|j| self.joints.iter().position(|&k| k == j))
            .collect();
        let c = self.joints.len();
        let mut source = Vec::with_capacity(c);
        for (k, &j) in self.joints.iter().enumerate() {
            let other = slot[pairs[j]].ok_or_else(|| FeatureError::Asymmetric {
                joint: skeleton.joints()[j].name.clone(),
                counterpart: skeleton.joints()[pairs[j]].name.clone(),
            })?;
            if (self.weights[other] - self.weights[k]).abs() > 0.0 {
                return Err(FeatureError::Asymmetric {
                    joint: skeleton.joints()[j].name.clone(),
                    counterpart: skeleton.joints()[pairs[j]].name.clone(),
                });
            }
            source.push(other);
        }
        let d = self.bone_joints.len();
        let mut bone_source = Vec::with_capacity(d);
        for (k, &j) in self.bone_joints.iter().enumerate() {
            let asymmetric = || FeatureError::Asymmetric {
                joint: skeleton.joints()[j].name.clone(),
                counterpart: skeleton.joints()[pairs[j]].name.clone(),
            };
            let other = self
                .bone_joints
                .iter()
                .position(|&b| b == pairs[j])
                .ok_or_else(asymmetric)?;
            if self.bone_weights[other] != self.bone_weights[k] {
                return Err(asymmetric());
            }
            bone_source.push(other);
        }
        let pelvis_slot = slot[self.pelvis];
        // The performer's lateral axis in the heading frame: the pelvis's lateral axis carried by
        // the tilt, laid flat, averaged over the capture.
        let mut heading_lateral = DVec3::ZERO;
        if let Some(p) = pelvis_slot {
            for f in 0..self.frames {
                let v = self.rotations[f * c + p] * lateral.unit();
                heading_lateral += DVec3::new(v.x, 0.0, v.z);
            }
        }
        // Snapped to the nearest horizontal world axis when close (within 30 degrees), as it is
        // for any rig whose zero pose stands square to the axes.
        let heading_lateral = heading_lateral.try_normalize().unwrap_or(DVec3::X);
        let heading_lateral = [DVec3::X, -DVec3::X, DVec3::Z, -DVec3::Z]
            .into_iter()
            .find(|axis| axis.dot(heading_lateral) > 30f64.to_radians().cos())
            .unwrap_or(heading_lateral);
        let reflect_local = |q: DQuat| {
            let v = -reflect(DVec3::new(q.x, q.y, q.z), lateral.unit());
            DQuat::from_xyzw(v.x, v.y, v.z, q.w)
        };
        let reflect_tilt = |q: DQuat| {
            let m = glam::DMat3::from_quat(q);
            let s_heading = glam::DMat3::IDENTITY - 2.0 * outer(heading_lateral, heading_lateral);
            let s_pelvis = glam::DMat3::IDENTITY - 2.0 * outer(lateral.unit(), lateral.unit());
            DQuat::from_mat3(&(s_heading * m * s_pelvis)).normalize()
        };
        let mut out = self.clone();
        for f in 0..self.frames {
            for (k, &other) in source.iter().enumerate() {
                let from = f * c + other;
                out.rotations[f * c + k] = if Some(k) == pelvis_slot {
                    reflect_tilt(self.rotations[from])
                } else {
                    reflect_local(self.rotations[from])
                };
                out.angular_velocities[f * c + k] =
                    -reflect(self.angular_velocities[from], lateral.unit());
            }
            out.root_velocities[f] = reflect(self.root_velocities[f], heading_lateral);
            for (k, &other) in bone_source.iter().enumerate() {
                let from = f * d + other;
                out.bones[f * d + k] = reflect(self.bones[from], heading_lateral);
                out.bone_velocities[f * d + k] =
                    reflect(self.bone_velocities[from], heading_lateral);
            }
        }
        Ok(out)
    }
}

/// `v` reflected through the plane normal to the unit vector `n`.
fn reflect(v: DVec3, n: DVec3) -> DVec3 {
    v - 2.0 * v.dot(n) * n
}

fn outer(a: DVec3, b: DVec3) -> glam::DMat3 {
    glam::DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Each joint's left/right counterpart by name (itself for joints on the midline): `Left`/`Right`
/// anywhere in the name, a leading `L`/`R` before a capital (CMU's `LHipJoint`, `RThumb`), or a
/// trailing `_L`/`_R`, `.L`/`.R`, `_l`/`_r`.
pub fn counterparts(skeleton: &Skeleton) -> Vec<usize> {
    let swap = |name: &str| -> Option<String> {
        if name.contains("Left") {
            return Some(name.replacen("Left", "Right", 1));
        }
        if name.contains("Right") {
            return Some(name.replacen("Right", "Left", 1));
        }
        for (a, b) in [
            ("_L", "_R"),
            ("_R", "_L"),
            (".L", ".R"),
            (".R", ".L"),
            ("_l", "_r"),
            ("_r", "_l"),
        ] {
            if let Some(stem) = name.strip_suffix(a) {
                return Some(format!("{stem}{b}"));
            }
        }
        let mut chars = name.chars();
        match (chars.next(), chars.next()) {
            (Some('L'), Some(c)) if c.is_ascii_uppercase() => Some(format!("R{}", &name[1..])),
            (Some('R'), Some(c)) if c.is_ascii_uppercase() => Some(format!("L{}", &name[1..])),
            _ => None,
        }
    };
    skeleton
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            swap(&j.name)
                .and_then(|other| skeleton.find(&other))
                .unwrap_or(i)
        })
        .collect()
}

/// The skeleton's lateral axis in the zero pose: the axis along which paired left and right
/// joints sit furthest apart, measured on a pose's local translations.
pub fn lateral_axis(pairs: &[usize], pose: &Pose) -> crate::motion::Axis {
    use crate::motion::Axis;
    let mut spread = [0.0f64; 3];
    for (j, &c) in pairs.iter().enumerate() {
        if c != j {
            let d = pose.translations[j] - pose.translations[c];
            for (axis, s) in spread.iter_mut().enumerate() {
                *s += d[axis].abs();
            }
        }
    }
    let best = (0..3).fold(0, |b, a| if spread[a] > spread[b] { a } else { b });
    [Axis::X, Axis::Y, Axis::Z][best]
}

/// The rotation vector (axis times angle, radians) of a unit quaternion, taking the short way round.
pub fn log_quat(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        return v * 2.0;
    }
    v * (2.0 * s.atan2(q.w) / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_naming_schemes_get_the_documented_weights() {
        let ones = [
            "Hips",
            "LeftUpLeg",
            "RightUpLeg",
            "LeftLeg",
            "RightLeg",
            "LowerBack",
            "Spine",
            "Spine1",
            "LeftArm",
            "RightArm",
            "LeftForeArm",
            "RightForeArm",
            "UpperLeg_L",
            "LowerLeg_R",
            "Chest",
            "UpperArm_L",
            "LowerArm_R",
        ];
        let zeros = [
            "LHipJoint",
            "LeftFoot",
            "LeftToeBase",
            "Neck",
            "Neck1",
            "Head",
            "LeftShoulder",
            "LeftHand",
            "LeftFingerBase",
            "LeftHandIndex1",
            "LThumb",
            "LFingers",
            "Foot_L",
            "Toes_R",
            "Shoulder_L",
            "Hand_R",
            "joint_Root",
        ];
        for name in ones {
            assert_eq!(
                BodyPart::from_joint_name(name).default_weight(),
                1.0,
                "{name}"
            );
        }
        for name in zeros {
            assert_eq!(
                BodyPart::from_joint_name(name).default_weight(),
                0.0,
                "{name}"
            );
        }
    }

    #[test]
    fn counterparts_pair_both_naming_schemes() {
        use crate::motion::{Joint, Skeleton};
        let names = [
            "Hips",
            "LHipJoint",
            "LeftUpLeg",
            "RHipJoint",
            "RightUpLeg",
            "UpperArm_L",
            "UpperArm_R",
            "Spine",
        ];
        let joints = names
            .iter()
            .enumerate()
            .map(|(i, n)| Joint {
                name: n.to_string(),
                parent: (i > 0).then_some(0),
                offset: DVec3::ZERO,
                channels: Vec::new(),
                end_site: None,
            })
            .collect();
        let s = Skeleton::new(joints).unwrap();
        assert_eq!(counterparts(&s), vec![0, 3, 4, 1, 2, 6, 5, 7]);
    }

    #[test]
    fn log_quat_is_axis_times_angle() {
        let v = log_quat(DQuat::from_rotation_z(0.5));
        assert!((v - DVec3::new(0.0, 0.0, 0.5)).length() < 1e-12);
        let v = log_quat(-DQuat::from_rotation_x(-2.0));
        assert!((v - DVec3::new(-2.0, 0.0, 0.0)).length() < 1e-12);
    }
}
