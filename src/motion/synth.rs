//! The synthetic sample capture: a procedural performer on a CMU-like skeleton who walks, does
//! jumping jacks, punches, squats, kicks and circles the arms, in seeded blocks with known labels.
//!
//! The app bundles no recorded motion (the real captures in `tests/data/` are for the tests), so
//! this module makes a labelled capture of its own for demos, tests and the first-run experience.
//! It is built in three layers:
//!
//! 1. A *schedule*: rounds of the six movement types, each round a seeded permutation, so that
//!    every type appears in at least two blocks and no two neighbouring blocks share a type. Block
//!    lengths are drawn in 4-7 s and scaled to fill [`SynthParams::duration_secs`].
//! 2. A *body pose* per movement and time: a handful of anatomical angles (hip flexion, knee
//!    flexion, arm elevation, ...) read from periodic keyframe curves, scaled by the block's
//!    amplitude, sped up or slowed by its tempo, and perturbed by smooth seeded noise. The angles
//!    become local joint rotations in the skeleton's axes: knees and elbows are single-axis hinges.
//!    Across a block boundary the two blocks' rotations are slerped over [`BLEND_SECS`].
//! 3. A *root solver* that places the pelvis: it sets the height so that the lowest foot point
//!    touches the ground (plus the movement's flight height, for the jumps), and it moves the root
//!    horizontally so that the foot points in contact with the ground stay where they were on the
//!    previous frame (a weighted least-squares fit). Walking forward, pivoting on the stance foot
//!    when turning, and the hips moving back in a squat all come out of that one rule, and the root
//!    never jumps because it only ever moves by a foot's frame-to-frame motion.
//!
//! Conventions of the skeleton, which are CMU's: y is up, the performer faces +z at zero heading,
//! their left is +x, units are CMU's (about 0.0564 m; the hips stand 18 units above the ground).
//! In the local joint axes a positive x rotation swings a leg bone backward (so hip flexion is
//! negative and knee flexion positive), the arms rest sideways along ±x (the T-pose) and the
//! elbow hinges about the upper arm's local y axis.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use super::{Axis, Channel, ChannelKind, Joint, Motion, MotionError, Pose, Skeleton};

/// Seconds over which one block's motion is blended into the next one's.
pub const BLEND_SECS: f64 = 0.4;

/// The shortest capture [`generate`] makes: two rounds of the six movements at 2 s a block.
pub const MIN_DURATION_SECS: f64 = 24.0;

/// Parameters of the synthetic capture.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthParams {
    /// Seed of the ChaCha8 generator behind the schedule, tempos, amplitudes and noise. The same
    /// parameters always give the same capture. Default 1.
    pub seed: u64,
    /// Frames per second, in `[10, 240]`. Default 30, which keeps the default capture's BVH file
    /// (24 joints, 75 channels, 6 decimals) near 2 MB; 60 would double it.
    pub fps: f64,
    /// Length of the capture in seconds, in `[24, 3600]`. Default 90.
    pub duration_secs: f64,
}

impl Default for SynthParams {
    fn default() -> Self {
        Self {
            seed: 1,
            fps: 30.0,
            duration_secs: 90.0,
        }
    }
}

impl SynthParams {
    /// Checks that the frame rate and duration are finite and in range.
    pub fn check(&self) -> Result<(), SynthError> {
        if !(self.fps.is_finite() && (10.0..=240.0).contains(&self.fps)) {
            return Err(SynthError::BadFps(self.fps));
        }
        if !(self.duration_secs.is_finite()
            && (MIN_DURATION_SECS..=3600.0).contains(&self.duration_secs))
        {
            return Err(SynthError::BadDuration(self.duration_secs));
        }
        Ok(())
    }
}

/// Errors in making the synthetic capture.
#[derive(Debug, Error, PartialEq)]
pub enum SynthError {
    /// The frame rate is not a finite number in `[10, 240]`.
    #[error("frame rate {0} is not in [10, 240] frames per second")]
    BadFps(f64),
    /// The duration is not a finite number in `[24, 3600]` seconds.
    #[error("duration {0} s is not in [24, 3600] s")]
    BadDuration(f64),
    /// Building the skeleton or motion failed (a bug in this module, never the caller's input).
    #[error(transparent)]
    Motion(#[from] MotionError),
}

/// A synthetic capture and its ground-truth labels.
#[derive(Clone, Debug)]
pub struct SynthCapture {
    /// The motion on [`cmu_like_skeleton`].
    pub motion: Motion,
    /// `(start_frame, end_frame, label)`: 0-based, end exclusive, in order, tiling every frame of
    /// the motion exactly. The blend into a block belongs to that block.
    pub labels: Vec<(usize, usize, String)>,
}

impl SynthCapture {
    /// The labels in the project's label file format (`tests/data/README.md`): a header line
    /// `start_frame,end_frame,label`, then one line per block.
    pub fn labels_csv(&self) -> String {
        let mut out = String::from("start_frame,end_frame,label\n");
        for (start, end, label) in &self.labels {
            out.push_str(&format!("{start},{end},{label}\n"));
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// The skeleton
// ---------------------------------------------------------------------------------------------

/// Joint indices in [`cmu_like_skeleton`], which the pose code addresses directly.
mod j {
    pub const HIPS: usize = 0;
    /// Hip ball joint, foot (ankle) and toe of the left leg; the right leg's are `+ LEG_STRIDE`.
    pub const L_UP_LEG: usize = 2;
    pub const L_LEG: usize = 3;
    pub const L_FOOT: usize = 4;
    pub const L_TOE: usize = 5;
    pub const LEG_STRIDE: usize = 5;
    pub const LOWER_BACK: usize = 11;
    pub const SPINE: usize = 12;
    pub const SPINE1: usize = 13;
    pub const NECK: usize = 14;
    pub const HEAD: usize = 15;
    /// Clavicle, upper arm, forearm and hand of the left arm; the right arm's are `+ ARM_STRIDE`.
    pub const L_SHOULDER: usize = 16;
    pub const L_ARM: usize = 17;
    pub const L_FORE_ARM: usize = 18;
    pub const L_HAND: usize = 19;
    pub const ARM_STRIDE: usize = 4;
    pub const COUNT: usize = 24;
}

/// One row of the joint table: name, parent, offset and end site.
type JointRow = (&'static str, Option<usize>, [f64; 3], Option<[f64; 3]>);

/// The joint table: CMU's names and proportions with straight legs (CMU's rest pose splays them
/// 20° outward) and without the fingers, thumbs and the second neck joint. 24 joints keep the file
/// small while every joint that a CMU-trained joint weighting names is present.
const JOINT_TABLE: [JointRow; j::COUNT] = [
    ("Hips", None, [0.0, 0.0, 0.0], None),
    ("LHipJoint", Some(0), [0.0, 0.0, 0.0], None),
    ("LeftUpLeg", Some(1), [1.55, -1.95, 0.0], None),
    ("LeftLeg", Some(2), [0.0, -7.55, 0.0], None),
    ("LeftFoot", Some(3), [0.0, -7.5, 0.0], None),
    (
        "LeftToeBase",
        Some(4),
        [0.0, -0.85, 2.0],
        Some([0.0, -0.1, 1.0]),
    ),
    ("RHipJoint", Some(0), [0.0, 0.0, 0.0], None),
    ("RightUpLeg", Some(6), [-1.55, -1.95, 0.0], None),
    ("RightLeg", Some(7), [0.0, -7.55, 0.0], None),
    ("RightFoot", Some(8), [0.0, -7.5, 0.0], None),
    (
        "RightToeBase",
        Some(9),
        [0.0, -0.85, 2.0],
        Some([0.0, -0.1, 1.0]),
    ),
    ("LowerBack", Some(0), [0.0, 0.0, 0.0], None),
    ("Spine", Some(11), [0.0, 2.07, 0.05], None),
    ("Spine1", Some(12), [0.0, 2.06, -0.05], None),
    ("Neck", Some(13), [0.0, 1.5, 0.15], None),
    ("Head", Some(14), [0.0, 1.5, -0.2], Some([0.0, 1.56, -0.1])),
    ("LeftShoulder", Some(13), [0.0, 0.0, 0.0], None),
    ("LeftArm", Some(16), [3.1, 0.85, -0.2], None),
    ("LeftForeArm", Some(17), [5.7, 0.0, 0.0], None),
    ("LeftHand", Some(18), [3.2, 0.0, 0.0], Some([1.1, 0.0, 0.0])),
    ("RightShoulder", Some(13), [0.0, 0.0, 0.0], None),
    ("RightArm", Some(20), [-3.1, 0.85, -0.2], None),
    ("RightForeArm", Some(21), [-5.7, 0.0, 0.0], None),
    (
        "RightHand",
        Some(22),
        [-3.2, 0.0, 0.0],
        Some([-1.1, 0.0, 0.0]),
    ),
];

/// The heel, which the skeleton lacks, as an offset in the `*Foot` (ankle) joint's frame. The
/// heel, the toe base and the toe tip are the three points that touch the ground.
const HEEL_IN_FOOT: DVec3 = DVec3::new(0.0, -0.95, -0.5);

/// Points closer to the ground than this (file units, about 3.4 cm) count as touching it, with a
/// weight falling linearly from 1 at the ground to 0 here.
const CONTACT_UNITS: f64 = 0.6;

/// A CMU-like skeleton of 24 joints: `Hips` with six channels (`Xposition Yposition Zposition
/// Zrotation Yrotation Xrotation`), every other joint `Zrotation Yrotation Xrotation`, y up,
/// facing +z, arms out sideways in the rest pose, hips about 18 units above the feet's soles.
pub fn cmu_like_skeleton() -> Result<Skeleton, MotionError> {
    let rotations = [Axis::Z, Axis::Y, Axis::X].map(|axis| Channel {
        kind: ChannelKind::Rotation,
        axis,
    });
    let positions = [Axis::X, Axis::Y, Axis::Z].map(|axis| Channel {
        kind: ChannelKind::Position,
        axis,
    });
    let joints = JOINT_TABLE
        .iter()
        .map(|&(name, parent, offset, end_site)| {
            let mut channels = Vec::with_capacity(6);
            if parent.is_none() {
                channels.extend(positions);
            }
            channels.extend(rotations);
            Joint {
                name: name.to_string(),
                parent,
                offset: DVec3::from_array(offset),
                channels,
                end_site: end_site.map(DVec3::from_array),
            }
        })
        .collect();
    Skeleton::new(joints)
}

// ---------------------------------------------------------------------------------------------
// Curves and small helpers
// ---------------------------------------------------------------------------------------------

/// A smooth 0-to-1 ramp between `edge0` and `edge1` (cubic, flat at both ends).
fn smoothstep(edge0: f64, edge1: f64, x: f64) -> f64 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A periodic curve through `keys` (`(phase, value)`, phases sorted in `[0, 1)`), read at `phase`
/// modulo 1. Cubic Hermite with monotone (Fritsch-Carlson style) tangents: C1, no overshoot past a
/// local extremum key, so a hold between equal keys stays flat.
fn periodic_curve(keys: &[(f64, f64)], phase: f64) -> f64 {
    let n = keys.len();
    if n == 0 {
        return 0.0;
    }
    let p = phase.rem_euclid(1.0);
    // Key `k` of the unwrapped sequence: the keys repeat with period 1 in phase.
    let key = |k: isize| -> (f64, f64) {
        let len = n as isize;
        let (t, v) = keys[k.rem_euclid(len) as usize];
        (t + k.div_euclid(len) as f64, v)
    };
    let mut i: isize = -1;
    for (k, &(t, _)) in keys.iter().enumerate() {
        if t <= p {
            i = k as isize;
        }
    }
    let (t0, v0) = key(i - 1);
    let (t1, v1) = key(i);
    let (t2, v2) = key(i + 1);
    let (t3, v3) = key(i + 2);
    let tangent = |ta: f64, va: f64, tb: f64, vb: f64, tc: f64, vc: f64| -> f64 {
        let s0 = (vb - va) / (tb - ta);
        let s1 = (vc - vb) / (tc - tb);
        if s0 * s1 <= 0.0 {
            0.0
        } else {
            let m = (vc - va) / (tc - ta);
            m.signum() * m.abs().min(3.0 * s0.abs()).min(3.0 * s1.abs())
        }
    };
    let m1 = tangent(t0, v0, t1, v1, t2, v2);
    let m2 = tangent(t1, v1, t2, v2, t3, v3);
    let h = t2 - t1;
    let u = (p - t1) / h;
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * v1
        + (u3 - 2.0 * u2 + u) * h * m1
        + (-2.0 * u3 + 3.0 * u2) * v2
        + (u3 - u2) * h * m2
}

/// A rotation about the x axis by `deg` degrees.
fn rx(deg: f64) -> DQuat {
    DQuat::from_rotation_x(deg.to_radians())
}

/// A rotation about the y axis by `deg` degrees.
fn ry(deg: f64) -> DQuat {
    DQuat::from_rotation_y(deg.to_radians())
}

/// A rotation about the z axis by `deg` degrees.
fn rz(deg: f64) -> DQuat {
    DQuat::from_rotation_z(deg.to_radians())
}

// ---------------------------------------------------------------------------------------------
// The body pose: anatomical angles, turned into local joint rotations
// ---------------------------------------------------------------------------------------------

/// One leg's angles, in degrees.
#[derive(Clone, Copy, Debug, Default)]
struct Leg {
    /// Thigh angle from vertical in the sagittal plane of the heading frame (not the pelvis's),
    /// positive forward.
    flex_deg: f64,
    /// Thigh angle sideways, positive away from the body's midline.
    abd_deg: f64,
    /// Knee flexion, positive bending the shin backward.
    knee_deg: f64,
    /// Foot pitch in the heading frame, positive toe down; zero is flat on level ground.
    foot_pitch_deg: f64,
    /// Toe bend relative to the foot, negative lifting the toes (as in push-off).
    toe_deg: f64,
}

/// One arm's angles, in degrees, in the chest's frame.
#[derive(Clone, Copy, Debug, Default)]
struct Arm {
    /// Raise forward from hanging (90: pointing forward).
    flex_deg: f64,
    /// Raise sideways from hanging (90: the T-pose, 180: overhead).
    elev_deg: f64,
    /// Horizontal swing toward the midline.
    add_deg: f64,
    /// Elbow flexion, bending the forearm toward the front of the upper arm.
    elbow_deg: f64,
    /// Clavicle elevation (shrug).
    clav_deg: f64,
    /// Wrist bend.
    wrist_deg: f64,
}

/// A whole-body pose before the root is placed: angles in degrees, plus what the root solver
/// needs from the movement.
#[derive(Clone, Copy, Debug, Default)]
struct Body {
    /// Pelvis yaw relative to the heading, positive turning the left hip backward.
    pelvis_yaw_deg: f64,
    /// Pelvis tilt, positive forward.
    pelvis_pitch_deg: f64,
    /// Pelvis roll, positive dropping the right hip.
    pelvis_roll_deg: f64,
    /// Chest yaw relative to the heading (not to the pelvis).
    torso_yaw_deg: f64,
    /// Chest lean relative to the heading, positive forward.
    torso_pitch_deg: f64,
    /// Chest roll relative to the heading.
    torso_roll_deg: f64,
    /// Head yaw relative to the heading.
    head_yaw_deg: f64,
    /// Head pitch relative to the heading, positive looking down.
    head_pitch_deg: f64,
    /// Left and right leg.
    legs: [Leg; 2],
    /// Left and right arm.
    arms: [Arm; 2],
    /// Height of the lowest foot point above the ground, in file units (nonzero only in flight).
    lift_units: f64,
    /// Rate of turning of the heading, radians per second, positive turning left (toward +x
    /// from +z).
    yaw_rate_rad_per_sec: f64,
}

/// The two sides, as indices into `Body::legs` and `Body::arms`: 0 left, 1 right.
const SIDES: [usize; 2] = [0, 1];

/// +1 for the left side, -1 for the right: mirrors x.
const SIDE_SIGN: [f64; 2] = [1.0, -1.0];

impl Body {
    /// Standing relaxed: feet a little apart, knees soft, arms hanging slightly away from the hips.
    fn standing() -> Self {
        let leg = Leg {
            flex_deg: 2.0,
            abd_deg: 3.0,
            knee_deg: 4.0,
            ..Leg::default()
        };
        let arm = Arm {
            flex_deg: 3.0,
            elev_deg: 9.0,
            elbow_deg: 12.0,
            ..Arm::default()
        };
        Self {
            legs: [leg; 2],
            arms: [arm; 2],
            ..Self::default()
        }
    }

    /// The local rotation of every joint; the root's is relative to the heading frame.
    fn to_rotations(self) -> Vec<DQuat> {
        let mut out = vec![DQuat::IDENTITY; j::COUNT];
        let pelvis = ry(self.pelvis_yaw_deg) * rx(self.pelvis_pitch_deg) * rz(self.pelvis_roll_deg);
        let chest = ry(self.torso_yaw_deg) * rx(self.torso_pitch_deg) * rz(self.torso_roll_deg);
        let head = ry(self.head_yaw_deg) * rx(self.head_pitch_deg);
        out[j::HIPS] = pelvis;
        // The chest's rotation relative to the pelvis, spread evenly over the three spine joints
        // (three equal steps about one axis compose to the whole).
        let spine_step = DQuat::IDENTITY.slerp(pelvis.conjugate() * chest, 1.0 / 3.0);
        for joint in [j::LOWER_BACK, j::SPINE, j::SPINE1] {
            out[joint] = spine_step;
        }
        let neck_step = DQuat::IDENTITY.slerp(chest.conjugate() * head, 0.5);
        out[j::NECK] = neck_step;
        out[j::HEAD] = neck_step;
        for (side, s) in SIDE_SIGN.iter().copied().enumerate() {
            let leg = &self.legs[side];
            let base = side * j::LEG_STRIDE;
            // The thigh's angles are in the heading frame: undo the pelvis's turn so that
            // twisting or tilting the pelvis does not swing the legs (and the planted feet).
            out[base + j::L_UP_LEG] = pelvis.conjugate() * rz(s * leg.abd_deg) * rx(-leg.flex_deg);
            out[base + j::L_LEG] = rx(leg.knee_deg);
            // The foot's pitch in the heading frame is -flex + knee + ankle.
            out[base + j::L_FOOT] = rx(leg.foot_pitch_deg + leg.flex_deg - leg.knee_deg);
            out[base + j::L_TOE] = rx(leg.toe_deg);

            let arm = &self.arms[side];
            let base = side * j::ARM_STRIDE;
            let clavicle = rz(s * arm.clav_deg);
            let upper = ry(-s * arm.add_deg) * rx(-arm.flex_deg) * rz(s * (arm.elev_deg - 90.0));
            out[base + j::L_SHOULDER] = clavicle;
            out[base + j::L_ARM] = clavicle.conjugate() * upper;
            out[base + j::L_FORE_ARM] = ry(-s * arm.elbow_deg);
            out[base + j::L_HAND] = rz(s * arm.wrist_deg);
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Movements
// ---------------------------------------------------------------------------------------------

/// The movement types of the sample, in the order of their labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Movement {
    Walk,
    JumpingJack,
    Punch,
    Squat,
    Kick,
    ArmCircle,
}

impl Movement {
    const ALL: [Movement; 6] = [
        Movement::Walk,
        Movement::JumpingJack,
        Movement::Punch,
        Movement::Squat,
        Movement::Kick,
        Movement::ArmCircle,
    ];

    /// The label in the label file.
    fn label(self) -> &'static str {
        match self {
            Movement::Walk => "walk",
            Movement::JumpingJack => "jumping_jack",
            Movement::Punch => "punch",
            Movement::Squat => "squat",
            Movement::Kick => "kick",
            Movement::ArmCircle => "arm_circle",
        }
    }

    /// The nominal length of one cycle in seconds (for punches and kicks, one left and one right).
    fn period_secs(self) -> f64 {
        match self {
            Movement::Walk => 1.1,
            Movement::JumpingJack => 1.1,
            Movement::Punch => 1.5,
            Movement::Squat => 2.8,
            Movement::Kick => 2.6,
            Movement::ArmCircle => 1.7,
        }
    }
}

/// Noise channels, each a sum of two slow sines.
const NOISE_CHANNELS: usize = 16;

/// How one block performs its movement: drawn once per block.
#[derive(Clone, Debug)]
struct Style {
    /// Cycle length multiplier, 0.85-1.15.
    tempo: f64,
    /// Amplitude multiplier, 0.85-1.15.
    amplitude: f64,
    /// Phase offsets of the slow tempo and amplitude drifts, radians.
    drift_phase: [f64; 2],
    /// Per noise channel: two (frequency in Hz, phase in radians) pairs.
    noise: [[(f64, f64); 2]; NOISE_CHANNELS],
    /// Peak turning rate of a walk, degrees per second (its sign is chosen when the walk starts).
    turn_deg_per_sec: f64,
    /// +1 or -1: which side leads (punch, kick) or which way the arms circle.
    lead: f64,
}

impl Style {
    fn draw(rng: &mut ChaCha8Rng) -> Self {
        let tempo = rng.random_range(0.85..1.15);
        let amplitude = rng.random_range(0.85..1.15);
        let drift_phase = [
            rng.random_range(0.0..std::f64::consts::TAU),
            rng.random_range(0.0..std::f64::consts::TAU),
        ];
        let noise = std::array::from_fn(|_| {
            std::array::from_fn(|_| {
                (
                    rng.random_range(0.12..0.6),
                    rng.random_range(0.0..std::f64::consts::TAU),
                )
            })
        });
        let turn_deg_per_sec = rng.random_range(18.0..40.0);
        let lead = if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 };
        Self {
            tempo,
            amplitude,
            drift_phase,
            noise,
            turn_deg_per_sec,
            lead,
        }
    }

    /// Smooth noise in about `[-1, 1]` for channel `k` at time `t_secs`.
    fn noise(&self, k: usize, t_secs: f64) -> f64 {
        let [(f0, p0), (f1, p1)] = self.noise[k % NOISE_CHANNELS];
        0.6 * (std::f64::consts::TAU * f0 * t_secs + p0).sin()
            + 0.4 * (std::f64::consts::TAU * f1 * t_secs + p1).sin()
    }

    /// The cycle phase (in cycles) at `t_secs` for a nominal period: the block's tempo, with a
    /// slow ±4% drift so that no two cycles are quite the same length.
    fn phase(&self, t_secs: f64, period_secs: f64) -> f64 {
        const DRIFT: f64 = 0.04;
        const DRIFT_PERIOD_SECS: f64 = 6.0;
        let w = std::f64::consts::TAU / DRIFT_PERIOD_SECS;
        let p = self.drift_phase[0];
        // The integral of 1 + DRIFT sin(w t + p).
        let warped = t_secs + DRIFT / w * (p.cos() - (w * t_secs + p).cos());
        warped / (period_secs * self.tempo)
    }

    /// The amplitude at `t_secs`: the block's, with a slow ±5% drift.
    fn amp(&self, t_secs: f64) -> f64 {
        self.amplitude
            * (1.0 + 0.05 * (std::f64::consts::TAU * t_secs / 5.0 + self.drift_phase[1]).sin())
    }
}

/// One block of the schedule.
#[derive(Clone, Debug)]
struct Block {
    movement: Movement,
    start_frame: usize,
    end_frame: usize,
    style: Style,
}

/// Walking: the hip, knee and foot curves follow the textbook gait cycle (heel strike at phase 0,
/// toe-off near 0.62), arms swinging against the legs, the pelvis turning with the forward leg.
/// The travel itself comes from the root solver keeping the stance foot planted.
fn walk(style: &Style, t: f64, duration_secs: f64, turn_sign: f64) -> Body {
    const HIP: [(f64, f64); 6] = [
        (0.0, 24.0),
        (0.12, 20.0),
        (0.5, -11.0),
        (0.6, -7.0),
        (0.85, 26.0),
        (0.95, 25.0),
    ];
    const KNEE: [(f64, f64); 7] = [
        (0.0, 4.0),
        (0.14, 15.0),
        (0.4, 5.0),
        (0.6, 36.0),
        (0.72, 50.0),
        (0.86, 22.0),
        (0.96, 3.0),
    ];
    const FOOT: [(f64, f64); 8] = [
        (0.0, -14.0),
        (0.09, 0.0),
        (0.4, 0.0),
        (0.5, 8.0),
        (0.6, 32.0),
        (0.72, 12.0),
        (0.85, -6.0),
        (0.95, -14.0),
    ];
    const TOE: [(f64, f64); 5] = [
        (0.0, 0.0),
        (0.42, 0.0),
        (0.56, -22.0),
        (0.62, -30.0),
        (0.75, 0.0),
    ];
    let a = style.amp(t);
    let phase = style.phase(t, Movement::Walk.period_secs());
    let mut body = Body::standing();
    let mut hips = [0.0; 2];
    for side in SIDES {
        let p = phase + 0.5 * side as f64;
        let hip = a * periodic_curve(&HIP, p);
        hips[side] = hip;
        body.legs[side] = Leg {
            flex_deg: hip,
            abd_deg: 2.0,
            knee_deg: a * periodic_curve(&KNEE, p),
            foot_pitch_deg: periodic_curve(&FOOT, p),
            toe_deg: periodic_curve(&TOE, p),
        };
    }
    for side in SIDES {
        // Each arm swings with the opposite leg, so against its own.
        let swing = -0.7 * (hips[side] - 7.0);
        body.arms[side] = Arm {
            flex_deg: swing,
            elev_deg: 10.0,
            elbow_deg: 14.0 + 0.6 * swing.max(0.0),
            ..Arm::default()
        };
    }
    let forward_left = (hips[0] - hips[1]) / 35.0;
    body.pelvis_yaw_deg = -5.0 * a * forward_left;
    body.torso_yaw_deg = 3.0 * a * forward_left;
    body.pelvis_roll_deg = 2.5 * (std::f64::consts::TAU * 2.0 * phase).sin();
    body.pelvis_pitch_deg = 4.0;
    body.torso_pitch_deg = 3.0;
    body.head_pitch_deg = 5.0;
    // Walk straight, curve through the middle of the block, straighten out again.
    let envelope = (std::f64::consts::PI * (t / duration_secs).clamp(0.0, 1.0)).sin();
    body.yaw_rate_rad_per_sec =
        (turn_sign * style.turn_deg_per_sec * envelope * envelope).to_radians();
    body
}

/// Jumping jacks: hop out to feet apart with the arms overhead, hop back in with the arms down.
fn jumping_jack(style: &Style, t: f64) -> Body {
    let a = style.amp(t);
    let p = style
        .phase(t, Movement::JumpingJack.period_secs())
        .rem_euclid(1.0);
    // 0 with the feet together, 1 apart; the change happens in the air.
    let open = smoothstep(0.14, 0.36, p) - smoothstep(0.64, 0.86, p);
    let hop = |from: f64, to: f64| -> f64 {
        if (from..to).contains(&p) {
            (std::f64::consts::PI * (p - from) / (to - from)).sin()
        } else {
            0.0
        }
    };
    let flight = hop(0.13, 0.37) + hop(0.63, 0.87);
    // Knees give on landing and load before take-off, straight in the air.
    let crouch = 0.5 + 0.5 * (std::f64::consts::TAU * 2.0 * p).cos();
    let mut body = Body::standing();
    for side in SIDES {
        let knee = 5.0 + 22.0 * a * crouch * (1.0 - flight);
        body.legs[side] = Leg {
            flex_deg: 0.5 * knee,
            abd_deg: 3.0 + 13.0 * a * open,
            knee_deg: knee,
            foot_pitch_deg: 22.0 * flight,
            toe_deg: 0.0,
        };
        body.arms[side] = Arm {
            flex_deg: 6.0 * open,
            elev_deg: (10.0 + 158.0 * a * open).min(174.0),
            elbow_deg: 8.0 + 12.0 * (1.0 - open),
            clav_deg: 12.0 * open,
            ..Arm::default()
        };
    }
    // The first hop is a small one, so that a jack started from a walk leaves the ground only
    // once the walk has faded out.
    body.lift_units = 1.9 * a * flight * smoothstep(0.2, 0.9, t);
    body.pelvis_pitch_deg = 3.0;
    body.torso_pitch_deg = 2.0 + 6.0 * crouch * (1.0 - flight);
    body
}

/// The fighting guard used by punches and kicks: fists up by the chin, elbows down.
fn guard() -> Arm {
    Arm {
        flex_deg: 40.0,
        elev_deg: 10.0,
        add_deg: 45.0,
        elbow_deg: 118.0,
        ..Arm::default()
    }
}

/// Straight punches, alternating left and right from a guard, the chest turning into each punch.
fn punch(style: &Style, t: f64) -> Body {
    // One arm's extension over a full left-right cycle: out fast, a short hold, back, then rest
    // while the other arm punches.
    const EXTEND: [(f64, f64); 5] = [(0.0, 0.0), (0.13, 1.0), (0.2, 1.0), (0.4, 0.0), (0.7, 0.0)];
    let a = style.amp(t);
    let phase = style.phase(t, Movement::Punch.period_secs());
    let mut body = Body::standing();
    let mut twist = 0.0;
    for side in SIDES {
        // `lead` picks which fist goes first.
        let offset = if (side == 0) == (style.lead > 0.0) {
            0.0
        } else {
            0.5
        };
        let e = periodic_curve(&EXTEND, phase + offset).clamp(0.0, 1.0) * a.min(1.0);
        let g = guard();
        body.arms[side] = Arm {
            flex_deg: g.flex_deg + (48.0 * a) * e,
            elev_deg: g.elev_deg,
            add_deg: g.add_deg - 28.0 * e,
            elbow_deg: g.elbow_deg - 110.0 * e,
            ..g
        };
        // Punching with the left turns the left shoulder forward (a negative yaw).
        twist += -SIDE_SIGN[side] * 20.0 * a * e;
        body.legs[side] = Leg {
            flex_deg: 9.0,
            abd_deg: 7.0,
            knee_deg: 16.0,
            ..Leg::default()
        };
    }
    body.torso_yaw_deg = twist;
    body.pelvis_yaw_deg = 0.35 * twist;
    body.head_yaw_deg = 0.2 * twist;
    body.pelvis_pitch_deg = 6.0;
    body.torso_pitch_deg = 8.0;
    body
}

/// Squats: sit back and down with the arms reaching forward, hold, stand up, pause.
fn squat(style: &Style, t: f64) -> Body {
    const DEPTH: [(f64, f64); 5] = [
        (0.0, 0.0),
        (0.08, 0.0),
        (0.45, 1.0),
        (0.55, 1.0),
        (0.92, 0.0),
    ];
    let a = style.amp(t);
    let d = periodic_curve(&DEPTH, style.phase(t, Movement::Squat.period_secs()));
    let mut body = Body::standing();
    for side in SIDES {
        body.legs[side] = Leg {
            flex_deg: 2.0 + 72.0 * a * d,
            abd_deg: 7.0,
            knee_deg: 4.0 + 108.0 * a * d,
            ..Leg::default()
        };
        body.arms[side] = Arm {
            flex_deg: 3.0 + 70.0 * d,
            elev_deg: 9.0,
            add_deg: 8.0 * d,
            elbow_deg: 12.0 - 6.0 * d,
            ..Arm::default()
        };
    }
    body.pelvis_pitch_deg = 18.0 * a * d;
    body.torso_pitch_deg = 36.0 * a * d;
    body.head_pitch_deg = 6.0 * d;
    body
}

/// Front kicks, alternating legs: chamber the knee, snap the shin out, recoil, set the foot down.
fn kick(style: &Style, t: f64) -> Body {
    // One leg over a full left-right cycle: the kick fills the first 45%, then it stands.
    const HIP: [(f64, f64); 8] = [
        (0.0, 8.0),
        (0.13, 68.0),
        (0.2, 82.0),
        (0.26, 80.0),
        (0.33, 62.0),
        (0.44, 8.0),
        (0.6, 8.0),
        (0.85, 8.0),
    ];
    const KNEE: [(f64, f64); 8] = [
        (0.0, 12.0),
        (0.12, 100.0),
        (0.2, 8.0),
        (0.25, 10.0),
        (0.31, 95.0),
        (0.44, 12.0),
        (0.6, 12.0),
        (0.85, 12.0),
    ];
    let a = style.amp(t);
    let phase = style.phase(t, Movement::Kick.period_secs());
    let mut body = Body::standing();
    let mut lean = 0.0;
    let mut shift = 0.0;
    for side in SIDES {
        let offset = if (side == 0) == (style.lead > 0.0) {
            0.0
        } else {
            0.5
        };
        let p = phase + offset;
        let hip = 8.0 + (periodic_curve(&HIP, p) - 8.0) * a;
        let knee = periodic_curve(&KNEE, p);
        // How far into its kick this leg is, 0 standing to 1 fully raised.
        let up = ((hip - 8.0) / 74.0).clamp(0.0, 1.0);
        // A standing foot is flat; a raised one points its toes (the ankle extended by up to 25°,
        // where the foot's pitch in the heading frame is ankle - hip + knee).
        let airborne = smoothstep(0.0, 0.15, up);
        body.legs[side] = Leg {
            flex_deg: hip,
            abd_deg: 4.0,
            knee_deg: knee,
            foot_pitch_deg: airborne * (25.0 * up - hip + knee),
            toe_deg: 0.0,
        };
        lean += up;
        // Weight shifts over the other foot: the other side's hip adducts.
        shift += SIDE_SIGN[side] * up;
    }
    for side in SIDES {
        // Standing leg (the one with no kick) adducts so the pelvis moves over it.
        let kicking = if SIDE_SIGN[side] * shift > 0.0 {
            1.0
        } else {
            0.0
        };
        let standing_shift = (1.0 - kicking) * shift.abs();
        body.legs[side].abd_deg -= 2.0 * standing_shift;
        body.arms[side] = guard();
        body.arms[side].elev_deg += 10.0 * lean;
    }
    body.pelvis_pitch_deg = 2.0 - 10.0 * lean;
    body.torso_pitch_deg = 6.0 - 12.0 * lean;
    body.pelvis_roll_deg = 4.0 * shift;
    body
}

/// Arm circles: arms held out sideways, the hands drawing circles forward (or backward).
fn arm_circle(style: &Style, t: f64) -> Body {
    let a = style.amp(t);
    let angle = std::f64::consts::TAU * style.phase(t, Movement::ArmCircle.period_secs());
    let mut body = Body::standing();
    for side in SIDES {
        body.arms[side] = Arm {
            flex_deg: 28.0 * a * (style.lead * angle).sin(),
            elev_deg: 85.0 + 28.0 * a * angle.cos(),
            elbow_deg: 6.0,
            clav_deg: 4.0,
            ..Arm::default()
        };
        body.legs[side].abd_deg = 6.0;
    }
    body.torso_pitch_deg = 1.0;
    body
}

/// The body of a block's movement at `t` seconds into the block, noise included.
fn block_body(block: &Block, t: f64, fps: f64, turn_sign: f64) -> Body {
    let style = &block.style;
    let duration_secs = (block.end_frame - block.start_frame) as f64 / fps;
    let mut body = match block.movement {
        Movement::Walk => walk(style, t, duration_secs, turn_sign),
        Movement::JumpingJack => jumping_jack(style, t),
        Movement::Punch => punch(style, t),
        Movement::Squat => squat(style, t),
        Movement::Kick => kick(style, t),
        Movement::ArmCircle => arm_circle(style, t),
    };
    // Small, slow, independent wobbles (degrees), so that no two repetitions are identical.
    let n = |k: usize| style.noise(k, t);
    body.torso_pitch_deg += 1.5 * n(0);
    body.torso_yaw_deg += 2.0 * n(1);
    body.torso_roll_deg += 1.0 * n(2);
    body.head_pitch_deg += 2.5 * n(3);
    body.head_yaw_deg += 4.0 * n(4);
    body.pelvis_roll_deg += 0.7 * n(5);
    for side in SIDES {
        let k = 6 + 5 * side;
        let arm = &mut body.arms[side];
        arm.flex_deg += 3.0 * n(k);
        arm.elev_deg += 2.0 * n(k + 1);
        arm.elbow_deg = (arm.elbow_deg + 3.0 * n(k + 2)).max(0.0);
        arm.wrist_deg += 6.0 * n(k + 3);
        body.legs[side].knee_deg = (body.legs[side].knee_deg + 1.0 * n(k + 4)).max(0.0);
    }
    body
}

// ---------------------------------------------------------------------------------------------
// Schedule
// ---------------------------------------------------------------------------------------------

/// Rounds of all six movements, each round shuffled, never the same movement twice in a row;
/// lengths drawn in 4-7 s, then scaled to fill the duration exactly.
fn schedule(rng: &mut ChaCha8Rng, fps: f64, duration_secs: f64) -> Vec<Block> {
    let types = Movement::ALL.len();
    let count = ((duration_secs / 5.5).round() as usize).max(2 * types);
    let mut order: Vec<Movement> = Vec::with_capacity(count + types);
    while order.len() < count {
        let mut round = Movement::ALL;
        for i in (1..types).rev() {
            let k = rng.random_range(0..=i);
            round.swap(i, k);
        }
        if order.last() == Some(&round[0]) {
            let k = rng.random_range(1..types);
            round.swap(0, k);
        }
        order.extend(round);
    }
    order.truncate(count);
    let raw: Vec<f64> = (0..count).map(|_| rng.random_range(4.0..7.0)).collect();
    let scale = duration_secs / raw.iter().sum::<f64>();
    let total_frames = (duration_secs * fps).round() as usize;
    let mut blocks = Vec::with_capacity(count);
    let mut elapsed_secs = 0.0;
    let mut start_frame = 0;
    for (i, (movement, secs)) in order.into_iter().zip(raw).enumerate() {
        elapsed_secs += secs * scale;
        let end_frame = if i + 1 == count {
            total_frames
        } else {
            ((elapsed_secs * fps).round() as usize).clamp(start_frame + 1, total_frames)
        };
        blocks.push(Block {
            movement,
            start_frame,
            end_frame,
            style: Style::draw(rng),
        });
        start_frame = end_frame;
    }
    blocks
}

// ---------------------------------------------------------------------------------------------
// Root solver
// ---------------------------------------------------------------------------------------------

/// Time constant in seconds of the fading of the root's ground velocity while both feet are off
/// the ground.
const FLIGHT_DAMPING_SECS: f64 = 0.12;

/// Contact points per frame: heel, toe base and toe tip of each foot.
const CONTACTS: usize = 6;

/// Places the root frame by frame: height from the lowest foot point, horizontal position from
/// the planted foot points, heading from the movement's turning rate.
struct RootSolver {
    skeleton: Arc<Skeleton>,
    /// Heading in radians about +y.
    heading_rad: f64,
    /// Root position on the ground plane (y is zero).
    ground_position: DVec3,
    /// Root ground velocity in units per second, carried through flight.
    ground_velocity: DVec3,
    /// Last frame's contact points in the world and their contact weights.
    previous: Option<[(DVec3, f64); CONTACTS]>,
}

impl RootSolver {
    fn new(skeleton: Arc<Skeleton>) -> Self {
        Self {
            skeleton,
            heading_rad: 0.0,
            ground_position: DVec3::ZERO,
            ground_velocity: DVec3::ZERO,
            previous: None,
        }
    }

    /// The heading's forward direction on the ground.
    fn forward(&self) -> DVec3 {
        DVec3::new(self.heading_rad.sin(), 0.0, self.heading_rad.cos())
    }

    /// The contact points relative to the root position (root rotation applied).
    fn contacts(&self, pose: &Pose) -> [DVec3; CONTACTS] {
        let world = pose.world_transforms(&self.skeleton);
        let end_site = |joint: usize| -> DVec3 {
            self.skeleton.joints()[joint]
                .end_site
                .unwrap_or(DVec3::ZERO)
        };
        let mut out = [DVec3::ZERO; CONTACTS];
        for side in SIDES {
            let (foot_rotation, foot_position) = world[j::L_FOOT + side * j::LEG_STRIDE];
            let toe = j::L_TOE + side * j::LEG_STRIDE;
            let (toe_rotation, toe_position) = world[toe];
            let heel = HEEL_IN_FOOT * DVec3::new(SIDE_SIGN[side], 1.0, 1.0);
            out[3 * side] = foot_position + foot_rotation * heel;
            out[3 * side + 1] = toe_position;
            out[3 * side + 2] = toe_position + toe_rotation * end_site(toe);
        }
        out
    }

    /// One frame: local rotations (the root's relative to the heading), flight height, turning.
    fn step(&mut self, mut rotations: Vec<DQuat>, lift_units: f64, yaw_rate: f64, dt: f64) -> Pose {
        self.heading_rad += yaw_rate * dt;
        rotations[j::HIPS] = DQuat::from_rotation_y(self.heading_rad) * rotations[j::HIPS];
        let mut pose = self.skeleton.rest_pose();
        pose.rotations = rotations;
        pose.translations[j::HIPS] = DVec3::ZERO;
        let relative = self.contacts(&pose);
        let lowest = relative.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let root_height = lift_units - lowest;
        let weights = relative.map(|p| (1.0 - (p.y + root_height) / CONTACT_UNITS).clamp(0.0, 1.0));

        let mut position = self.ground_position;
        if let Some(previous) = &self.previous {
            // Keep the points that were and still are on the ground where they were: the
            // weighted mean of their displacements is the least-squares root move.
            let mut moved = DVec3::ZERO;
            let mut total = 0.0;
            for ((p, w), (before, w_before)) in relative.iter().zip(weights).zip(previous) {
                let w = w.min(*w_before);
                let now = self.ground_position + *p;
                moved += w * (*before - now) * DVec3::new(1.0, 0.0, 1.0);
                total += w;
            }
            if total > 1e-6 {
                position += moved / total;
                self.ground_velocity = (position - self.ground_position) / dt;
            } else {
                // In flight the root coasts, its velocity fading with a time constant of
                // FLIGHT_DAMPING_SECS: the jumps here are on the spot, and a frame-to-frame
                // estimate taken at take-off should not carry the performer away.
                self.ground_velocity *= (-dt / FLIGHT_DAMPING_SECS).exp();
                position += self.ground_velocity * dt;
            }
        }
        self.ground_position = position;
        let root = position + DVec3::Y * root_height;
        self.previous = Some(std::array::from_fn(|k| (root + relative[k], weights[k])));
        pose.translations[j::HIPS] = root;
        pose
    }
}

// ---------------------------------------------------------------------------------------------
// Generation
// ---------------------------------------------------------------------------------------------

/// Makes the synthetic capture: the schedule, the poses with blends between blocks, the labels.
/// The same parameters always give the same capture, bit for bit.
pub fn generate(params: &SynthParams) -> Result<SynthCapture, SynthError> {
    params.check()?;
    let skeleton = Arc::new(cmu_like_skeleton()?);
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let fps = params.fps;
    let dt = 1.0 / fps;
    let blocks = schedule(&mut rng, fps, params.duration_secs);
    // Walks turn toward the start when far from it; near it, a seeded coin picks the way.
    let coins: Vec<f64> = blocks
        .iter()
        .map(|_| if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 })
        .collect();
    let mut turn_signs = vec![1.0; blocks.len()];
    let total_frames = blocks.last().map_or(0, |b| b.end_frame);
    let blend_frames = (BLEND_SECS * fps).round() as usize;

    let mut solver = RootSolver::new(Arc::clone(&skeleton));
    let mut poses = Vec::with_capacity(total_frames);
    let mut b = 0;
    for frame in 0..total_frames {
        while blocks[b].end_frame <= frame {
            b += 1;
        }
        let block = &blocks[b];
        if frame == block.start_frame {
            turn_signs[b] = turn_toward_start(&solver, coins[b]);
        }
        let t = (frame - block.start_frame) as f64 * dt;
        let body = block_body(block, t, fps, turn_signs[b]);
        let mut rotations = body.to_rotations();
        let mut lift = body.lift_units;
        let mut yaw_rate = body.yaw_rate_rad_per_sec;
        let into_block = frame - block.start_frame;
        if b > 0 && into_block < blend_frames {
            // The previous block carries on past its end while it fades out.
            let before = &blocks[b - 1];
            let t_before = (frame - before.start_frame) as f64 * dt;
            let old = block_body(before, t_before, fps, turn_signs[b - 1]);
            let w = smoothstep(
                0.0,
                1.0,
                (into_block + 1) as f64 / (blend_frames + 1) as f64,
            );
            for (q, q_old) in rotations.iter_mut().zip(old.to_rotations()) {
                *q = q_old.slerp(*q, w);
            }
            lift = old.lift_units + w * (lift - old.lift_units);
            yaw_rate = old.yaw_rate_rad_per_sec + w * (yaw_rate - old.yaw_rate_rad_per_sec);
        }
        poses.push(solver.step(rotations, lift, yaw_rate, dt));
    }
    let labels = blocks
        .iter()
        .map(|b| (b.start_frame, b.end_frame, b.movement.label().to_string()))
        .collect();
    let motion = Motion::new(skeleton, dt, poses)?;
    Ok(SynthCapture { motion, labels })
}

/// The turning direction for a walk starting now: toward the start point once more than 25 units
/// (1.4 m) away from it, else `coin`.
fn turn_toward_start(solver: &RootSolver, coin: f64) -> f64 {
    let to_start = -solver.ground_position;
    if to_start.length() < 25.0 {
        return coin;
    }
    let forward = solver.forward();
    // The y component of forward x to_start is positive when the start lies to the left (+yaw).
    let cross = forward.z * to_start.x - forward.x * to_start.z;
    if cross >= 0.0 { 1.0 } else { -1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn capture() -> SynthCapture {
        generate(&SynthParams::default()).unwrap()
    }

    #[test]
    fn skeleton_is_cmu_like() {
        let s = cmu_like_skeleton().unwrap();
        assert!((20..=31).contains(&s.len()));
        for (i, (name, ..)) in JOINT_TABLE.iter().enumerate() {
            assert_eq!(s.find(name), Some(i));
        }
        for name in [
            "Hips",
            "LHipJoint",
            "LeftUpLeg",
            "LeftLeg",
            "LeftFoot",
            "LeftToeBase",
            "RHipJoint",
            "RightUpLeg",
            "RightLeg",
            "RightFoot",
            "RightToeBase",
            "LowerBack",
            "Spine",
            "Spine1",
            "Neck",
            "Head",
            "LeftShoulder",
            "LeftArm",
            "LeftForeArm",
            "LeftHand",
            "RightShoulder",
            "RightArm",
            "RightForeArm",
            "RightHand",
        ] {
            assert!(s.find(name).is_some(), "{name}");
        }
        assert_eq!(s.joints()[0].channels.len(), 6);
        assert!(s.joints()[1..].iter().all(|joint| joint.rotation_axes()
            == vec![Axis::Z, Axis::Y, Axis::X]
            && !joint.has_position_channels()));
        // Hips about 18 units above the sole in the rest pose, legs about 15 units.
        let rest = s.rest_pose().world_positions(&s);
        let sole = rest[j::L_TOE].y - 0.1;
        assert!((rest[j::HIPS].y - sole - 18.0).abs() < 0.5);
        let leg = (rest[j::L_UP_LEG] - rest[j::L_FOOT]).length();
        assert!((14.0..16.0).contains(&leg), "{leg}");
        // Left is +x, the toes point +z.
        assert!(rest[j::L_HAND].x > 8.0 && rest[j::L_HAND + j::ARM_STRIDE].x < -8.0);
        assert!(rest[j::L_TOE].z > rest[j::L_FOOT].z);
    }

    #[test]
    fn curve_passes_through_keys_and_wraps() {
        let keys = [(0.0, 1.0), (0.25, 3.0), (0.5, 3.0), (0.75, -1.0)];
        for (t, v) in keys {
            assert!((periodic_curve(&keys, t) - v).abs() < 1e-12);
            assert!((periodic_curve(&keys, t + 2.0) - v).abs() < 1e-12);
        }
        // A hold between equal keys stays flat (no overshoot).
        assert!((periodic_curve(&keys, 0.4) - 3.0).abs() < 1e-12);
        // Continuous across the wrap.
        let before = periodic_curve(&keys, 1.0 - 1e-9);
        assert!((before - 1.0).abs() < 1e-6);
    }

    #[test]
    fn standing_pose_has_feet_flat_on_the_ground() {
        let s = Arc::new(cmu_like_skeleton().unwrap());
        let mut solver = RootSolver::new(Arc::clone(&s));
        let pose = solver.step(Body::standing().to_rotations(), 0.0, 0.0, 1.0 / 30.0);
        let contacts = solver.contacts(&pose);
        for c in contacts {
            assert!(c.y > -1e-9 && c.y < 0.15, "{c}");
        }
        assert!((pose.translations[0].y - 17.9).abs() < 0.2);
    }

    #[test]
    fn lasts_the_asked_duration() {
        let c = capture();
        assert!(c.motion.duration_secs() >= 60.0);
        assert!((c.motion.duration_secs() - 90.0).abs() < 0.05);
        assert_eq!(c.motion.len_frames(), 2700);
        let short = generate(&SynthParams {
            duration_secs: 61.0,
            ..SynthParams::default()
        })
        .unwrap();
        assert!(short.motion.duration_secs() >= 60.0);
    }

    #[test]
    fn labels_tile_the_frames_and_repeat() {
        for seed in [1, 2, 3, 99] {
            let c = generate(&SynthParams {
                seed,
                duration_secs: 60.0,
                ..SynthParams::default()
            })
            .unwrap();
            let mut next = 0;
            for (start, end, _) in &c.labels {
                assert_eq!(*start, next);
                assert!(end > start);
                let secs = (end - start) as f64 / c.motion.fps();
                assert!((3.0..=8.0).contains(&secs), "block of {secs} s");
                next = *end;
            }
            assert_eq!(next, c.motion.len_frames());
            for pair in c.labels.windows(2) {
                assert_ne!(pair[0].2, pair[1].2, "neighbouring blocks share a label");
            }
            let mut names: Vec<&str> = c.labels.iter().map(|l| l.2.as_str()).collect();
            names.sort_unstable();
            names.dedup();
            assert!(names.len() >= 5);
            for name in names {
                let blocks = c.labels.iter().filter(|l| l.2 == name).count();
                assert!(blocks >= 2, "{name} in {blocks} blocks");
            }
        }
    }

    #[test]
    fn labels_csv_has_the_file_format() {
        let c = capture();
        let csv = c.labels_csv();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("start_frame,end_frame,label"));
        let first = lines.next().unwrap();
        let (s, e, l) = &c.labels[0];
        assert_eq!(first, format!("{s},{e},{l}"));
        assert_eq!(csv.lines().count(), c.labels.len() + 1);
    }

    #[test]
    fn deterministic_per_seed() {
        let a = capture();
        let b = capture();
        assert_eq!(a.labels, b.labels);
        assert_eq!(a.motion.poses(), b.motion.poses());
        let other = generate(&SynthParams {
            seed: 2,
            ..SynthParams::default()
        })
        .unwrap();
        assert_ne!(a.motion.poses(), other.motion.poses());
    }

    #[test]
    fn feet_stay_on_or_above_the_ground() {
        let c = capture();
        let s = c.motion.skeleton();
        let feet = [
            j::L_FOOT,
            j::L_TOE,
            j::L_FOOT + j::LEG_STRIDE,
            j::L_TOE + j::LEG_STRIDE,
        ];
        let mut lowest = f64::INFINITY;
        let mut grounded_frames = 0;
        for pose in c.motion.poses() {
            let world = pose.world_transforms(s);
            let mut frame_lowest = f64::INFINITY;
            for &f in &feet {
                frame_lowest = frame_lowest.min(world[f].1.y);
            }
            for toe in [j::L_TOE, j::L_TOE + j::LEG_STRIDE] {
                let (q, p) = world[toe];
                let tip = p + q * s.joints()[toe].end_site.unwrap();
                frame_lowest = frame_lowest.min(tip.y);
            }
            lowest = lowest.min(frame_lowest);
            if frame_lowest < 0.3 {
                grounded_frames += 1;
            }
        }
        assert!(
            lowest > -0.05,
            "a foot goes {lowest} units below the ground"
        );
        assert!(lowest < 0.2, "the feet never touch the ground: {lowest}");
        assert!(grounded_frames * 10 > c.motion.len_frames() * 8);
    }

    #[test]
    fn root_never_teleports_and_walks_travel() {
        let c = capture();
        let fps = c.motion.fps();
        // 5 m/s in CMU units of 0.0564 m.
        let limit = 5.0 / 0.0564;
        let poses = c.motion.poses();
        for (k, pair) in poses.windows(2).enumerate() {
            let d = pair[1].translations[0] - pair[0].translations[0];
            let speed = DVec3::new(d.x, 0.0, d.z).length() * fps;
            assert!(speed < limit, "frame {k}: {speed} units/s");
            let turn = pair[0].rotations[0].angle_between(pair[1].rotations[0]);
            assert!(
                turn * fps < 6.0,
                "frame {k}: root turns {} rad/s",
                turn * fps
            );
        }
        // Walking moves the root; the other movements stay roughly in place.
        // (Measured after the blend, during which the previous movement still has its say.)
        let blend_frames = (BLEND_SECS * fps).round() as usize;
        for (start, end, label) in &c.labels {
            let a = poses[start + blend_frames].translations[0];
            let b = poses[end - 1].translations[0];
            let travel = DVec3::new(b.x - a.x, 0.0, b.z - a.z).length();
            let secs = (end - start) as f64 / fps;
            if label == "walk" {
                assert!(travel / secs > 8.0, "walk: {travel} units in {secs} s");
            } else {
                // A kick lands a little off where it took off, so in-place movements creep a
                // few units (a few tens of centimetres) over a block.
                assert!(travel < 12.0, "{label}: drifted {travel} units");
            }
        }
    }

    #[test]
    fn other_seeds_keep_feet_up_and_root_slow() {
        for seed in 2..8 {
            let c = generate(&SynthParams {
                seed,
                duration_secs: 60.0,
                ..SynthParams::default()
            })
            .unwrap();
            let s = c.motion.skeleton();
            let poses = c.motion.poses();
            for (k, pose) in poses.iter().enumerate() {
                let world = pose.world_positions(s);
                for f in [
                    j::L_FOOT,
                    j::L_TOE,
                    j::L_FOOT + j::LEG_STRIDE,
                    j::L_TOE + j::LEG_STRIDE,
                ] {
                    assert!(world[f].y > -0.05, "seed {seed} frame {k}");
                }
                if k > 0 {
                    let d = pose.translations[0] - poses[k - 1].translations[0];
                    let speed = DVec3::new(d.x, 0.0, d.z).length() * c.motion.fps();
                    assert!(speed < 5.0 / 0.0564, "seed {seed} frame {k}: {speed}");
                }
            }
        }
    }

    #[test]
    fn poses_are_finite_and_unit() {
        let c = capture();
        for pose in c.motion.poses() {
            assert!(pose.translations.iter().all(|t| t.is_finite()));
            assert!(
                pose.rotations
                    .iter()
                    .all(|q| q.is_finite() && q.is_normalized())
            );
        }
    }

    #[test]
    fn rejects_bad_params() {
        let bad = |fps: f64, duration_secs: f64| {
            generate(&SynthParams {
                seed: 0,
                fps,
                duration_secs,
            })
            .is_err()
        };
        assert!(bad(0.0, 90.0));
        assert!(bad(f64::NAN, 90.0));
        assert!(bad(30.0, 5.0));
        assert!(bad(30.0, f64::INFINITY));
        assert!(!bad(60.0, 60.0));
    }
}
