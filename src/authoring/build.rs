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
//!
//! Several captures: clips may come from any capture with the first clip's joint hierarchy and
//! frame rate ([`build_from`]). The motion built has the first clip's skeleton; a clip of another
//! capture plays its rotations on it, with its root translation scaled by the ratio of the two
//! figures' leg lengths, so a step of a shorter performer covers the first figure's stride.

use std::borrow::Cow;

use glam::{DQuat, DVec3};
use thiserror::Error;

use super::timeline::Timeline;
use crate::motion::rotation::split_heading;
use crate::motion::{Motion, MotionError, Pose, Skeleton};

/// Building failures.
#[derive(Debug, Error, PartialEq)]
pub enum BuildError {
    /// No clips.
    #[error("the timeline is empty: add a class to it first")]
    Empty,
    /// A clip outside its capture.
    #[error("clip {index} plays frames {start}..{end}, but its capture ({capture}) has {frames}")]
    OutOfRange {
        /// The clip's index on the timeline.
        index: usize,
        /// Its capture.
        capture: usize,
        /// Its first frame.
        start: usize,
        /// Its end frame.
        end: usize,
        /// The capture's frames.
        frames: usize,
    },
    /// A clip of a capture that is not open.
    #[error("clip {index} plays capture {capture}, but {captures} are open")]
    NoCapture {
        /// The clip's index on the timeline.
        index: usize,
        /// Its capture.
        capture: usize,
        /// Captures given.
        captures: usize,
    },
    /// A clip of a capture whose joint hierarchy differs from the first clip's.
    #[error(
        "clip {index} plays capture {capture}, whose joint hierarchy differs from capture \
         {first}'s (clip 0): {difference}"
    )]
    Hierarchy {
        /// The clip's index on the timeline.
        index: usize,
        /// Its capture.
        capture: usize,
        /// The first clip's capture.
        first: usize,
        /// How the hierarchies differ.
        difference: String,
    },
    /// A clip of a capture whose frame rate differs from the first clip's.
    #[error(
        "clip {index} plays capture {capture} at {fps:.3} fps, but capture {first} (clip 0) runs \
         at {first_fps:.3} fps: clips of one timeline share a frame rate"
    )]
    FrameRate {
        /// The clip's index on the timeline.
        index: usize,
        /// Its capture.
        capture: usize,
        /// Its capture's frame rate.
        fps: f64,
        /// The first clip's capture.
        first: usize,
        /// That capture's frame rate.
        first_fps: f64,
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

/// A clip's frames as the built motion plays them: in the skeleton of the first clip's capture
/// (see [`build_from`]), with the frame before the clip when there is one, for the speed limit.
struct Piece<'a> {
    poses: Cow<'a, [Pose]>,
    /// 1 when `poses` starts with the frame before the clip, else 0.
    lead: usize,
}

impl Piece<'_> {
    /// The clip's own frames.
    fn clip(&self) -> &[Pose] {
        &self.poses[self.lead..]
    }

    /// The fastest any joint turns inside the clip (from the frame before it), in radians per
    /// second: what [`max_angular_speed`] says of the clip's range in its capture.
    fn max_speed(&self, fps: f64) -> f64 {
        peak_angular_speed(&self.poses, fps)
    }
}

/// The motion the first clip plays (whose skeleton and frame time the built motion takes), and
/// every clip's frames fitted to it: a clip of another capture gets the first one's bone offsets
/// and its joints with position channels (the root) scaled by the ratio of the two leg lengths
/// ([`crate::analysis::features::leg_length`] on each capture's first frame). Refuses an empty
/// timeline, a clip of a capture not given or outside its capture, and a clip of a capture whose
/// joint hierarchy or frame time differs from the first clip's.
fn pieces<'a>(
    sources: &[&'a Motion],
    timeline: &Timeline,
) -> Result<(&'a Motion, Vec<Piece<'a>>), BuildError> {
    let first = timeline.clips.first().ok_or(BuildError::Empty)?;
    let source_of = |index: usize, capture: usize| {
        sources.get(capture).copied().ok_or(BuildError::NoCapture {
            index,
            capture,
            captures: sources.len(),
        })
    };
    let target = source_of(0, first.capture)?;
    let target_leg = leg_of(target);
    let mut out = Vec::with_capacity(timeline.clips.len());
    for (index, c) in timeline.clips.iter().enumerate() {
        let source = source_of(index, c.capture)?;
        let frames = source.len_frames();
        if c.len_frames() == 0 || c.end_frame > frames {
            return Err(BuildError::OutOfRange {
                index,
                capture: c.capture,
                start: c.start_frame,
                end: c.end_frame,
                frames,
            });
        }
        let lead = usize::from(c.start_frame > 0);
        let range = &source.poses()[c.start_frame - lead..c.end_frame];
        if c.capture == first.capture {
            out.push(Piece {
                poses: Cow::Borrowed(range),
                lead,
            });
            continue;
        }
        if let Some(difference) = target.skeleton().hierarchy_difference(source.skeleton()) {
            return Err(BuildError::Hierarchy {
                index,
                capture: c.capture,
                first: first.capture,
                difference,
            });
        }
        let (a, b) = (source.frame_time_secs(), target.frame_time_secs());
        if (a - b).abs() > 1e-6 * b {
            return Err(BuildError::FrameRate {
                index,
                capture: c.capture,
                fps: source.fps(),
                first: first.capture,
                first_fps: target.fps(),
            });
        }
        let ratio = target_leg / leg_of(source);
        let skeleton = target.skeleton();
        let fitted = range.iter().map(|p| fit(p, skeleton, ratio)).collect();
        out.push(Piece {
            poses: Cow::Owned(fitted),
            lead,
        });
    }
    Ok((target, out))
}

/// The leg length of a motion's figure, in its file units, on its first frame (as the pose
/// features measure it); 1 for a motion without frames.
fn leg_of(motion: &Motion) -> f64 {
    let leg = motion.poses().first().map_or(1.0, |p| {
        crate::analysis::features::leg_length(motion.skeleton(), p)
    });
    if leg.is_finite() && leg > 0.0 {
        leg
    } else {
        1.0
    }
}

/// A pose of another capture with the same joint hierarchy, fitted to `skeleton`: its bone
/// offsets, and the translations of joints with position channels scaled by `ratio`.
fn fit(pose: &Pose, skeleton: &Skeleton, ratio: f64) -> Pose {
    let mut p = pose.clone();
    for (t, joint) in p.translations.iter_mut().zip(skeleton.joints()) {
        *t = if joint.has_position_channels() {
            *t * ratio
        } else {
            joint.offset
        };
    }
    p
}

/// The clip each play of the timeline plays (its index in `timeline.clips`).
fn play_clips(timeline: &Timeline) -> Vec<usize> {
    timeline
        .clips
        .iter()
        .enumerate()
        .flat_map(|(i, c)| std::iter::repeat_n(i, c.repeat.max(1)))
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
    junctions_from(&[source], timeline)
}

/// [`junctions`] of a timeline whose clips come from several captures (`sources`, indexed by
/// each clip's `capture`), as [`build_from`] joins them. A timeline that cannot be built gets
/// the requested blends.
pub fn junctions_from(sources: &[&Motion], timeline: &Timeline) -> Vec<Junction> {
    let plain = |fps: f64| {
        timeline
            .blend_frames(fps)
            .into_iter()
            .map(|frames| Junction {
                frames,
                profile: Profile::Smooth,
                within_limit: true,
            })
            .collect()
    };
    match pieces(sources, timeline) {
        Ok((target, pieces)) => junctions_of(&pieces, timeline, target.fps()),
        Err(_) => plain(
            timeline
                .clips
                .first()
                .and_then(|c| sources.get(c.capture))
                .map_or(30.0, |m| m.fps()),
        ),
    }
}

/// [`junctions`] on the clips' fitted frames, at `fps`.
fn junctions_of(pieces: &[Piece<'_>], timeline: &Timeline, fps: f64) -> Vec<Junction> {
    let plays = timeline.plays();
    let clip_of = play_clips(timeline);
    let requested = timeline.blend_frames(fps);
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
        let (pa, pb) = (&pieces[clip_of[i - 1]], &pieces[clip_of[i]]);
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
        let limit = pa.max_speed(fps).max(pb.max_speed(fps));
        let tail = pa.clip();
        let head = pb.clip();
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
                let peak = window_peak(tail, head, j, fps);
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
/// junctions blended over [`junction_blends`]. The one-capture form of [`build_from`].
pub fn build(source: &Motion, timeline: &Timeline) -> Result<Motion, BuildError> {
    build_from(&[source], timeline)
}

/// Builds the authored motion of a timeline whose clips come from several captures: `sources`
/// are the captures, indexed by each clip's `capture`. The motion has the skeleton and frame
/// time of the first clip's capture; a clip of another capture plays its joint rotations on that
/// skeleton, its root translation scaled by the ratio of the two figures' leg lengths (so a
/// shorter performer's steps grow to the first one's stride). A clip whose capture has another
/// joint hierarchy or frame rate is refused, naming the clip and the difference.
pub fn build_from(sources: &[&Motion], timeline: &Timeline) -> Result<Motion, BuildError> {
    let joins = junctions_from(sources, timeline);
    build_with_from(sources, timeline, &joins)
}

/// [`build`] with junctions already found by [`junctions`] for this timeline.
pub fn build_with(
    source: &Motion,
    timeline: &Timeline,
    joins: &[Junction],
) -> Result<Motion, BuildError> {
    build_with_from(&[source], timeline, joins)
}

/// [`build_from`] with junctions already found by [`junctions_from`] for this timeline.
pub fn build_with_from(
    sources: &[&Motion],
    timeline: &Timeline,
    joins: &[Junction],
) -> Result<Motion, BuildError> {
    let first = timeline.clips.first().ok_or(BuildError::Empty)?;
    let size_of = sources
        .get(first.capture)
        .copied()
        .ok_or(BuildError::NoCapture {
            index: 0,
            capture: first.capture,
            captures: sources.len(),
        })?;
    check_size(size_of, timeline)?;
    let (target, pieces) = pieces(sources, timeline)?;
    let plays = timeline.plays();
    let clip_of = play_clips(timeline);
    let blends: Vec<usize> = joins.iter().map(|j| j.frames).collect();
    if plays.is_empty() || blends.len() != plays.len() {
        return Err(BuildError::Empty);
    }
    let mut out: Vec<Pose> = Vec::with_capacity(timeline.len_frames_with(&blends));
    for (i, &c) in clip_of.iter().enumerate() {
        let clip = pieces[c].clip();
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
        target.skeleton().clone(),
        target.frame_time_secs(),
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

    /// A hip with position and rotation channels over one leg of two bones of `bone` units
    /// each (a leg of `2 bone`), the leg's first joint named `upper`.
    fn legged(bone: f64, upper: &str) -> Arc<Skeleton> {
        use crate::motion::{Axis, Channel, ChannelKind};
        let rot = |axis| Channel {
            kind: ChannelKind::Rotation,
            axis,
        };
        let pos = |axis| Channel {
            kind: ChannelKind::Position,
            axis,
        };
        let rotations = vec![rot(Axis::Z), rot(Axis::X), rot(Axis::Y)];
        let joint = |name: &str, parent, offset, end_site| Joint {
            name: name.into(),
            parent,
            offset,
            channels: rotations.clone(),
            end_site,
        };
        let mut hips = joint("Hips", None, DVec3::ZERO, None);
        hips.channels = [pos(Axis::X), pos(Axis::Y), pos(Axis::Z)]
            .into_iter()
            .chain(rotations.clone())
            .collect();
        Arc::new(
            Skeleton::new(vec![
                hips,
                joint(upper, Some(0), DVec3::new(0.1 * bone, 0.0, 0.0), None),
                joint("LeftLeg", Some(1), DVec3::new(0.0, -bone, 0.0), None),
                joint(
                    "LeftFoot",
                    Some(2),
                    DVec3::new(0.0, -bone, 0.0),
                    Some(DVec3::new(0.0, 0.0, 0.2 * bone)),
                ),
            ])
            .unwrap(),
        )
    }

    /// The figure of `legged` walking along +x at a tenth of its leg a frame, hips at leg height,
    /// the knee bending, at `fps`.
    fn legged_walk(skeleton: Arc<Skeleton>, frames: usize, fps: f64) -> Motion {
        let leg = 2.0 * skeleton.joints()[2].offset.length();
        let poses = (0..frames)
            .map(|f| {
                let mut p = skeleton.rest_pose();
                p.translations[0] = DVec3::new(0.1 * leg * f as f64, leg, 0.0);
                p.rotations[2] = DQuat::from_rotation_x(0.02 * f as f64);
                p
            })
            .collect();
        Motion::new(skeleton, 1.0 / fps, poses).unwrap()
    }

    /// Clips of `(capture, start, end)`, joined with hard cuts.
    fn clips_of(clips: &[(usize, usize, usize)]) -> Timeline {
        let mut t = Timeline::default();
        for (at, &(capture, s, e)) in clips.iter().enumerate() {
            let mut c = Clip::of_segment(0, 0, s, e).in_capture(capture);
            c.blend_secs = 0.0;
            t.apply(&Edit::Insert { at, clip: c }).unwrap();
        }
        t
    }

    #[test]
    fn a_clip_of_a_taller_figure_walks_at_the_first_figures_scale() {
        // Legs of 2 and of 5 units: the second capture's steps and hip height are 2.5 times
        // the first's, and must come out at the first's.
        let short = legged_walk(legged(1.0, "LeftUpLeg"), 20, 30.0);
        let tall = legged_walk(legged(2.5, "LeftUpLeg"), 20, 30.0);
        let t = clips_of(&[(0, 0, 10), (1, 0, 10), (0, 10, 20)]);
        let built = build_from(&[&short, &tall], &t).unwrap();
        assert_eq!(built.len_frames(), 30);
        assert_eq!(built.skeleton(), short.skeleton());
        let root = |f: usize| built.poses()[f].translations[0];
        for f in 1..30 {
            let step = root(f) - root(f - 1);
            // A tenth of the short leg a frame (0 across each hard cut).
            let expected = if f == 10 || f == 20 { 0.0 } else { 0.2 };
            assert!((step.x - expected).abs() < 1e-9, "frame {f}: {step}");
            assert!(
                (root(f).y - 2.0).abs() < 1e-9,
                "frame {f}: hips at {}",
                root(f).y
            );
        }
        // The tall clip's bones are the short figure's; its knee still bends as it did.
        for f in 10..20 {
            let p = &built.poses()[f];
            assert_eq!(p.translations[2], DVec3::new(0.0, -1.0, 0.0));
            let knee = tall.poses()[f - 10].rotations[2];
            assert!(p.rotations[2].angle_between(knee) < 1e-9);
        }
        // The other way round, the tall figure sets the scale.
        let t = clips_of(&[(1, 0, 10), (0, 0, 10)]);
        let built = build_from(&[&short, &tall], &t).unwrap();
        assert_eq!(built.skeleton(), tall.skeleton());
        let step = built.poses()[15].translations[0] - built.poses()[14].translations[0];
        assert!((step.x - 0.5).abs() < 1e-9, "{step}");
        // One capture: `build` is `build_from` of it alone.
        let t = clips_of(&[(0, 0, 10), (0, 5, 15)]);
        let (a, b) = (
            build(&short, &t).unwrap(),
            build_from(&[&short], &t).unwrap(),
        );
        assert_eq!(a.poses(), b.poses());
    }

    #[test]
    fn a_clip_of_another_hierarchy_or_frame_rate_is_refused_by_name() {
        let first = legged_walk(legged(1.0, "LeftUpLeg"), 20, 30.0);
        let renamed = legged_walk(legged(1.0, "LeftThigh"), 20, 30.0);
        let faster = legged_walk(legged(1.0, "LeftUpLeg"), 20, 60.0);
        let t = clips_of(&[(0, 0, 10), (0, 10, 20), (1, 0, 10)]);
        let e = build_from(&[&first, &renamed], &t).unwrap_err();
        assert!(
            matches!(
                &e,
                BuildError::Hierarchy {
                    index: 2,
                    capture: 1,
                    first: 0,
                    ..
                }
            ),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(
            text.contains("clip 2") && text.contains("'LeftUpLeg'") && text.contains("'LeftThigh'"),
            "{text}"
        );
        let e = build_from(&[&first, &faster], &t).unwrap_err();
        assert!(matches!(e, BuildError::FrameRate { index: 2, .. }), "{e:?}");
        assert!(e.to_string().contains("60.000 fps"), "{e}");
        // A capture that is not given, and frames past a capture's end.
        let e = build_from(&[&first], &t).unwrap_err();
        assert_eq!(
            e,
            BuildError::NoCapture {
                index: 2,
                capture: 1,
                captures: 1
            }
        );
        let t = clips_of(&[(0, 0, 10), (1, 15, 25)]);
        let e = build_from(&[&first, &first], &t).unwrap_err();
        assert!(matches!(
            e,
            BuildError::OutOfRange {
                index: 1,
                capture: 1,
                frames: 20,
                ..
            }
        ));
        // The junctions of a timeline that cannot be built are the requested ones.
        assert_eq!(junctions_from(&[&first], &t).len(), 2);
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
