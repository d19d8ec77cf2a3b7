//! Building the authored motion from a timeline: each play cut from the capture, moved so it
//! starts where the sequence is ("match offsets": root position on the ground plane and heading
//! aligned, height kept), and blended into the previous play over the junction's window with
//! quaternion slerp for every joint's rotation and a linear blend of the root position.
//!
//! Alignment: play `i` is turned about the vertical axis and moved on the ground so that its
//! first frame's root stands where the previous play's root stands at the start of the junction,
//! facing the same way (with no blend, that is the previous play's last frame). Over the next `b`
//! frames both are played together and mixed with a smooth weight that goes from 0 to 1.
//!
//! A fixed window is too short when the two poses differ a lot (an arm down at the end of one
//! clip, up at the start of the next: 0.25 s moves it faster than the performer ever did). So
//! [`junctions`] checks each window against the fastest any joint turns inside the two clips and
//! takes the nearest window and weight profile that stay within it. Measured on the bundled
//! sample and CMU 86_01 (`tests/authoring.rs`): with fixed 0.25 s smoothstep windows the worst
//! junction turned a joint 18 % faster than anything inside the clips; with the search, none
//! does.

use glam::{DQuat, DVec3};
use thiserror::Error;

use super::timeline::Timeline;
use crate::motion::rotation::split_heading;
use crate::motion::{Motion, MotionError, Pose};

/// Building failures.
#[derive(Debug, Error, PartialEq)]
pub enum BuildError {
    /// No clips.
    #[error("the timeline is empty: add a class to it first")]
    Empty,
    /// A clip outside the capture.
    #[error("clip {index} plays frames {start}..{end}, but the capture has {frames}")]
    OutOfRange {
        /// The clip's index on the timeline.
        index: usize,
        /// Its first frame.
        start: usize,
        /// Its end frame.
        end: usize,
        /// The capture's frames.
        frames: usize,
    },
    /// The timeline has more plays than [`MAX_PLAYS`].
    #[error("the timeline plays {plays} clips (repeats unrolled), more than the limit of {limit}")]
    TooManyPlays {
        /// Plays, repeats unrolled.
        plays: usize,
        /// The limit.
        limit: usize,
    },
    /// The built motion would hold more joint poses than [`MAX_POSE_JOINTS`].
    #[error(
        "the built motion would have about {frames} frames of {joints} joints, more than the \
         limit of {limit} joint poses (about 1 GiB): play fewer or shorter clips"
    )]
    TooLong {
        /// Frames before blending (an upper bound on the result).
        frames: usize,
        /// Joints per frame.
        joints: usize,
        /// The limit on frames times joints.
        limit: usize,
    },
    /// The motion could not be assembled.
    #[error(transparent)]
    Motion(#[from] MotionError),
}

/// The most plays (repeats unrolled) a timeline may have for [`build`]: a hundred times more
/// than a screen of clips, and few enough that finding every junction stays quick.
pub const MAX_PLAYS: usize = 10_000;

/// The most joint poses (frames times joints) [`build`] makes: 20 million, about 1 GiB (56
/// bytes each), or over three hours of a 31-joint capture at 60 fps. The check comes before
/// anything is allocated, so an overlong sequence is an error, not an abort.
pub const MAX_POSE_JOINTS: usize = 20_000_000;

/// Checks the timeline's size against [`MAX_PLAYS`] and [`MAX_POSE_JOINTS`] without unrolling
/// it.
pub fn check_size(source: &Motion, timeline: &Timeline) -> Result<(), BuildError> {
    let plays = timeline
        .clips
        .iter()
        .fold(0usize, |n, c| n.saturating_add(c.repeat.max(1)));
    if plays > MAX_PLAYS {
        return Err(BuildError::TooManyPlays {
            plays,
            limit: MAX_PLAYS,
        });
    }
    let frames = timeline.clips.iter().fold(0usize, |n, c| {
        n.saturating_add(c.len_frames().saturating_mul(c.repeat.max(1)))
    });
    let joints = source.skeleton().len();
    if frames.saturating_mul(joints) > MAX_POSE_JOINTS {
        return Err(BuildError::TooLong {
            frames,
            joints,
            limit: MAX_POSE_JOINTS,
        });
    }
    Ok(())
}

/// The rigid motion about the vertical axis that places one pose's root where another's is:
/// `world = rotation * p + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// A rotation about +y.
    pub rotation: DQuat,
    /// The translation, with y = 0 (height is kept).
    pub translation: DVec3,
}

impl Placement {
    /// No change.
    pub const IDENTITY: Self = Self {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// The placement that puts `from`'s root on `to`'s on the ground plane, facing `to`'s
    /// heading.
    pub fn matching(from: &Pose, to: &Pose) -> Self {
        let (h_from, _) = split_heading(from.rotations[0]);
        let (h_to, _) = split_heading(to.rotations[0]);
        let rotation = (h_to * h_from.conjugate()).normalize();
        let turned = rotation * from.translations[0];
        let target = to.translations[0];
        Self {
            rotation,
            translation: DVec3::new(target.x - turned.x, 0.0, target.z - turned.z),
        }
    }

    /// A pose moved by this placement: only the root changes.
    pub fn apply(&self, pose: &Pose) -> Pose {
        let mut p = pose.clone();
        p.translations[0] = self.rotation * pose.translations[0] + self.translation;
        p.rotations[0] = (self.rotation * pose.rotations[0]).normalize();
        p
    }
}

/// Mixes two poses: slerp of every rotation (along the shorter arc), linear root position.
pub fn blend(a: &Pose, b: &Pose, t: f64) -> Pose {
    let rotations = a
        .rotations
        .iter()
        .zip(&b.rotations)
        .map(|(&qa, &qb)| {
            let qb = if qa.dot(qb) < 0.0 { -qb } else { qb };
            qa.slerp(qb, t).normalize()
        })
        .collect();
    let translations = a
        .translations
        .iter()
        .zip(&b.translations)
        .map(|(&pa, &pb)| pa.lerp(pb, t))
        .collect();
    Pose {
        translations,
        rotations,
    }
}

/// How the incoming play's weight rises over a junction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// Smoothstep: no jump in speed at either end of the window. The default.
    Smooth,
    /// Linear: the lowest peak speed for a given pose difference, used where a smooth blend
    /// of the longest allowed window would still turn a joint too fast.
    Linear,
}

impl Profile {
    /// The weight of the incoming play at step `i` of an `n`-frame junction, strictly between
    /// 0 and 1.
    pub fn weight(self, i: usize, n: usize) -> f64 {
        let x = (i as f64 + 1.0) / (n as f64 + 1.0);
        match self {
            Profile::Smooth => x * x * (3.0 - 2.0 * x),
            Profile::Linear => x,
        }
    }
}

/// [`Profile::Smooth`]'s weight at step `i` of an `n`-frame junction.
pub fn blend_weight(i: usize, n: usize) -> f64 {
    Profile::Smooth.weight(i, n)
}

/// A junction as built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Junction {
    /// Frames of overlap (0: a hard cut).
    pub frames: usize,
    /// How the weight rises.
    pub profile: Profile,
    /// Whether every joint turns across the junction no faster than it does inside either clip
    /// at its fastest; `false` only where no window [`junctions`] tries does so, and the
    /// junction may show as a pop.
    pub within_limit: bool,
}

/// The blend of each junction as built, in frames (one entry per play, 0 before the first).
/// See [`junctions`].
pub fn junction_blends(source: &Motion, timeline: &Timeline) -> Vec<usize> {
    junctions(source, timeline)
        .iter()
        .map(|j| j.frames)
        .collect()
}

/// Each junction as built (one entry per play; the first is a 0-frame cut): the requested
/// blend where that keeps every joint within the fastest it turns inside either clip; else the
/// nearest window that does, trying longer ones first (up to half of either clip), then shorter
/// ones (down to half the request). No window reaches into frames of a clip that the junction
/// before it blends already, so a short clip gets shorter windows; each with the smooth and then the linear profile; if none
/// does, the one that turns slowest, marked not [`Junction::within_limit`]. A requested 0 stays a
/// hard cut.
pub fn junctions(source: &Motion, timeline: &Timeline) -> Vec<Junction> {
    let plays = timeline.plays();
    let requested = timeline.blend_frames(source.fps());
    let poses = source.poses();
    let mut out: Vec<Junction> = requested
        .iter()
        .map(|&frames| Junction {
            frames,
            profile: Profile::Smooth,
            within_limit: true,
        })
        .collect();
    for i in 1..plays.len() {
        if requested[i] == 0 {
            continue;
        }
        let (a, b) = (&plays[i - 1], &plays[i]);
        if a.end_frame > poses.len() || b.end_frame > poses.len() {
            continue;
        }
        // The frames of `a` that the junction before it has not blended already: two windows
        // must not overlap, or the motion built would differ from the window measured here.
        let room = a
            .len_frames()
            .saturating_sub(out[i - 1].frames)
            .min(b.len_frames());
        let wanted = requested[i].min(room);
        out[i].frames = wanted;
        if wanted == 0 {
            continue;
        }
        let cap = (a.len_frames() / 2)
            .min(b.len_frames() / 2)
            .max(wanted)
            .min(room);
        let limit = max_angular_speed(source, a.start_frame..a.end_frame)
            .max(max_angular_speed(source, b.start_frame..b.end_frame));
        let tail = &poses[a.start_frame..a.end_frame];
        let head = &poses[b.start_frame..b.end_frame];
        // The requested window first, then longer ones up to the cap, then shorter ones down
        // to half the request (which moves the window's first step off a spike in the clip).
        // At most 64 longer windows are tried, so a long clip's search stays short.
        let longest = cap.min(wanted + 64);
        let lengths = (wanted..=longest).chain((wanted.div_ceil(2)..wanted).rev());
        let mut best: Option<(f64, Junction)> = None;
        'search: for frames in lengths {
            for profile in [Profile::Smooth, Profile::Linear] {
                let mut j = Junction {
                    frames,
                    profile,
                    within_limit: true,
                };
                let peak = window_peak(tail, head, j, source.fps());
                if peak <= limit {
                    best = Some((peak, j));
                    break 'search;
                }
                j.within_limit = false;
                if best.is_none_or(|(p, _)| peak < p) {
                    best = Some((peak, j));
                }
            }
        }
        if let Some((_, j)) = best {
            out[i] = j;
        }
    }
    out
}

/// The largest joint angular speed, in radians per second, of `tail` blended into `head` over
/// junction `j`, from the frame before the window to the frame after it.
fn window_peak(tail: &[Pose], head: &[Pose], j: Junction, fps: f64) -> f64 {
    let n = j.frames;
    let junction = tail.len() - n;
    let place = Placement::matching(&head[0], &tail[junction]);
    let mut window: Vec<Pose> = Vec::with_capacity(n + 2);
    window.push(tail[junction.saturating_sub(1)].clone());
    for k in 0..n {
        window.push(blend(
            &tail[junction + k],
            &place.apply(&head[k]),
            j.profile.weight(k, n),
        ));
    }
    if let Some(after) = head.get(n) {
        window.push(place.apply(after));
    }
    peak_angular_speed(&window, fps)
}

/// The largest angular speed of any joint between consecutive poses, in radians per second.
fn peak_angular_speed(poses: &[Pose], fps: f64) -> f64 {
    let mut peak: f64 = 0.0;
    for w in poses.windows(2) {
        for (a, b) in w[0].rotations.iter().zip(&w[1].rotations) {
            peak = peak.max(crate::motion::rotation::rotation_angle_between(*a, *b) * fps);
        }
    }
    peak
}

/// Builds the authored motion of `timeline` from `source`: same skeleton and frame time, the
/// junctions blended over [`junction_blends`].
pub fn build(source: &Motion, timeline: &Timeline) -> Result<Motion, BuildError> {
    check_size(source, timeline)?;
    build_with(source, timeline, &junctions(source, timeline))
}

/// [`build`] with junctions already found by [`junctions`] for this timeline.
pub fn build_with(
    source: &Motion,
    timeline: &Timeline,
    joins: &[Junction],
) -> Result<Motion, BuildError> {
    check_size(source, timeline)?;
    let frames = source.len_frames();
    for (index, c) in timeline.clips.iter().enumerate() {
        if c.len_frames() == 0 || c.end_frame > frames {
            return Err(BuildError::OutOfRange {
                index,
                start: c.start_frame,
                end: c.end_frame,
                frames,
            });
        }
    }
    let plays = timeline.plays();
    if plays.is_empty() {
        return Err(BuildError::Empty);
    }
    let blends: Vec<usize> = joins.iter().map(|j| j.frames).collect();
    if blends.len() != plays.len() {
        return Err(BuildError::Empty);
    }
    let poses = source.poses();
    let mut out: Vec<Pose> = Vec::with_capacity(timeline.len_frames_with(&blends));
    for (i, play) in plays.iter().enumerate() {
        let clip = &poses[play.start_frame..play.end_frame];
        if i == 0 {
            out.extend(clip.iter().cloned());
            continue;
        }
        let b = blends[i];
        // The previous play's frames from the start of the junction on.
        let junction = out.len() - b;
        let anchor = if b == 0 {
            &out[out.len() - 1]
        } else {
            &out[junction]
        };
        let place = Placement::matching(&clip[0], anchor);
        for (k, pose) in clip.iter().enumerate() {
            let placed = place.apply(pose);
            if k < b {
                let mixed = blend(&out[junction + k], &placed, joins[i].profile.weight(k, b));
                out[junction + k] = mixed;
            } else {
                out.push(placed);
            }
        }
    }
    Ok(Motion::new(
        source.skeleton().clone(),
        source.frame_time_secs(),
        out,
    )?)
}

/// The largest angular speed of any joint between consecutive frames `f - 1` and `f` of a
/// motion, in radians per second, over the frames `range`.
pub fn max_angular_speed(motion: &Motion, range: std::ops::Range<usize>) -> f64 {
    let poses = motion.poses();
    let end = range.end.min(poses.len());
    let start = range.start.max(1) - 1;
    if start >= end {
        return 0.0;
    }
    peak_angular_speed(&poses[start..end], motion.fps())
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::authoring::timeline::{Clip, Edit};
    use crate::motion::{Joint, Skeleton};

    fn skeleton() -> Arc<Skeleton> {
        Arc::new(
            Skeleton::new(vec![
                Joint {
                    name: "Hips".into(),
                    parent: None,
                    offset: DVec3::ZERO,
                    channels: Vec::new(),
                    end_site: None,
                },
                Joint {
                    name: "Chest".into(),
                    parent: Some(0),
                    offset: DVec3::new(0.0, 10.0, 0.0),
                    channels: Vec::new(),
                    end_site: Some(DVec3::new(0.0, 5.0, 0.0)),
                },
            ])
            .unwrap(),
        )
    }

    /// Walks along +x at 1 unit a frame while facing `heading` radians, chest bending slowly.
    fn walk(frames: usize, heading: f64) -> Motion {
        let s = skeleton();
        let poses = (0..frames)
            .map(|f| {
                let mut p = s.rest_pose();
                p.translations[0] = DVec3::new(f as f64, 9.0, 2.0);
                p.rotations[0] = DQuat::from_rotation_y(heading);
                p.rotations[1] = DQuat::from_rotation_x(0.01 * f as f64);
                p
            })
            .collect();
        Motion::new(s, 1.0 / 30.0, poses).unwrap()
    }

    #[test]
    fn placement_matches_root_and_heading_and_keeps_height() {
        let m = walk(2, 0.5);
        let mut to = m.poses()[0].clone();
        to.translations[0] = DVec3::new(-4.0, 3.0, 7.0);
        to.rotations[0] = DQuat::from_rotation_y(2.0);
        let placed = Placement::matching(&m.poses()[0], &to).apply(&m.poses()[0]);
        let r = placed.translations[0];
        assert!((r.x + 4.0).abs() < 1e-12 && (r.z - 7.0).abs() < 1e-12);
        assert!((r.y - 9.0).abs() < 1e-12);
        let (h, _) = split_heading(placed.rotations[0]);
        assert!(h.angle_between(DQuat::from_rotation_y(2.0)) < 1e-9);
    }

    #[test]
    fn one_untouched_clip_is_the_capture() {
        let m = walk(40, 0.3);
        let mut t = Timeline::default();
        t.apply(&Edit::Insert {
            at: 0,
            clip: Clip::of_segment(0, 0, 0, 40),
        })
        .unwrap();
        let built = build(&m, &t).unwrap();
        assert_eq!(built.len_frames(), m.len_frames());
        for (a, b) in built.poses().iter().zip(m.poses()) {
            assert_eq!(a.translations, b.translations);
            for (qa, qb) in a.rotations.iter().zip(&b.rotations) {
                assert!(qa.angle_between(*qb) < 1e-7);
            }
        }
    }

    #[test]
    fn a_second_clip_continues_from_where_the_first_ended() {
        let m = walk(60, 0.0);
        let mut t = Timeline::default();
        for (at, (s, e)) in [(0, 30), (10, 40)].into_iter().enumerate() {
            let mut c = Clip::of_segment(0, 0, s, e);
            c.blend_secs = 0.0;
            t.apply(&Edit::Insert { at, clip: c }).unwrap();
        }
        let built = build(&m, &t).unwrap();
        assert_eq!(built.len_frames(), 60);
        // Without a blend the second clip's first frame stands on the first clip's last frame.
        let roots: Vec<f64> = built.poses().iter().map(|p| p.translations[0].x).collect();
        assert_eq!(roots[29], 29.0);
        assert_eq!(roots[30], 29.0);
        assert_eq!(roots[59], 29.0 + 29.0);
    }

    #[test]
    fn a_blend_overlaps_where_the_clips_line_up() {
        // A chest swing with a 22-frame period, cut into 30-frame clips: with an 8-frame blend
        // the second clip's head (frames 0..8) overlaps the first's tail (22..30), the same
        // phase, so the blend must be seamless: no joint faster than inside the clip.
        let s = skeleton();
        let poses = (0..30)
            .map(|f| {
                let mut p = s.rest_pose();
                p.translations[0] = DVec3::new(0.0, 9.0, 0.0);
                let phase = std::f64::consts::TAU * f as f64 / 22.0;
                p.rotations[1] = DQuat::from_rotation_x(0.3 * phase.sin());
                p
            })
            .collect();
        let m = Motion::new(s, 1.0 / 30.0, poses).unwrap();
        let mut t = Timeline::default();
        t.apply(&Edit::Insert {
            at: 0,
            clip: Clip::of_segment(0, 0, 0, 30),
        })
        .unwrap();
        t.apply(&Edit::Repeat { index: 0, times: 2 }).unwrap();
        let built = build(&m, &t).unwrap();
        assert_eq!(built.len_frames(), 60 - 8);
        let inside = max_angular_speed(&m, 0..30);
        let across = max_angular_speed(&built, 15..40);
        assert!(across <= inside * (1.0 + 1e-9), "{across} > {inside}");
        for w in 0..8 {
            assert!(blend_weight(w, 8) > 0.0 && blend_weight(w, 8) < 1.0);
        }
        assert!(blend_weight(3, 8) < blend_weight(4, 8));
        assert!(matches!(
            build(&m, &Timeline::default()),
            Err(BuildError::Empty)
        ));
    }

    #[test]
    fn blending_takes_the_short_way_round() {
        let s = skeleton();
        let a = s.rest_pose();
        let mut b = s.rest_pose();
        // The same rotation written with the opposite sign.
        b.rotations[1] = -DQuat::from_rotation_x(0.2);
        let mid = blend(&a, &b, 0.5);
        assert!(mid.rotations[1].angle_between(DQuat::from_rotation_x(0.1)) < 1e-12);
    }
}
