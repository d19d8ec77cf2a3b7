//! The timeline model: an ordered list of clips cut from the classes of the open captures (each
//! clip names its capture), each with its in and out points, a repeat count and the blend window of the junction before it, and an undo
//! history of whole timelines (they are small, so a snapshot per edit is simpler and safer than
//! inverse operations, as in Blender's undo stack).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The default blend window at a junction, in seconds.
pub const DEFAULT_BLEND_SECS: f64 = 0.25;

/// The longest blend a junction may ask for: a minute (the builder caps a junction at half of
/// either clip anyway).
pub const MAX_BLEND_SECS: f64 = 60.0;

/// One clip: frames `start_frame..end_frame` of one of the open captures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    /// The capture it plays, an index into the open captures (a classification's `captures`);
    /// 0 in projects from before several captures.
    #[serde(default)]
    pub capture: usize,
    /// The class it came from.
    pub class: usize,
    /// The segment of the classification it came from (its medoid, or a member).
    pub segment: usize,
    /// First source frame played (the in point).
    pub start_frame: usize,
    /// One past the last source frame played (the out point).
    pub end_frame: usize,
    /// The segment's own range, which trimming stays inside.
    pub segment_range: (usize, usize),
    /// How many times the clip plays in a row, at least 1.
    pub repeat: usize,
    /// Seconds of blending at the junction before this clip, at least (ignored for the first
    /// clip; 0 is a hard cut).
    pub blend_secs: f64,
}

impl Clip {
    /// A clip of a whole segment of the first capture, played once, with the default blend.
    pub fn of_segment(class: usize, segment: usize, start_frame: usize, end_frame: usize) -> Self {
        Self {
            capture: 0,
            class,
            segment,
            start_frame,
            end_frame,
            segment_range: (start_frame, end_frame),
            repeat: 1,
            blend_secs: DEFAULT_BLEND_SECS,
        }
    }

    /// The same clip, of capture `capture`.
    pub fn in_capture(self, capture: usize) -> Self {
        Self { capture, ..self }
    }

    /// Frames per play.
    pub fn len_frames(&self) -> usize {
        self.end_frame.saturating_sub(self.start_frame)
    }
}

/// An edit that can be undone.
#[derive(Clone, Debug, PartialEq)]
pub enum Edit {
    /// Insert a clip before index `at` (`at == len` appends).
    Insert {
        /// Where.
        at: usize,
        /// What.
        clip: Clip,
    },
    /// Move the clip at `from` so it ends up at index `to`.
    Move {
        /// The clip's index.
        from: usize,
        /// Its new index.
        to: usize,
    },
    /// Remove the clip at an index.
    Remove(usize),
    /// Insert a copy of the clip at an index right after it.
    Duplicate(usize),
    /// Set a clip's repeat count.
    Repeat {
        /// The clip.
        index: usize,
        /// Plays in a row, at least 1.
        times: usize,
    },
    /// Set a clip's in and out points, inside its segment.
    Trim {
        /// The clip.
        index: usize,
        /// New first frame.
        start_frame: usize,
        /// New end frame (exclusive).
        end_frame: usize,
    },
    /// Set the blend window of the junction before a clip.
    Blend {
        /// The clip.
        index: usize,
        /// Seconds, at least 0.
        secs: f64,
    },
    /// Remove every clip.
    Clear,
}

/// Edits that cannot apply.
#[derive(Debug, Error, PartialEq)]
pub enum TimelineError {
    /// An index past the clips.
    #[error("there is no clip {index} (the timeline has {len})")]
    NoClip {
        /// The index.
        index: usize,
        /// Clips on the timeline.
        len: usize,
    },
    /// An empty or outside trim.
    #[error("frames {start}..{end} are not a non-empty part of the clip's segment {lo}..{hi}")]
    BadTrim {
        /// Asked start.
        start: usize,
        /// Asked end.
        end: usize,
        /// Segment start.
        lo: usize,
        /// Segment end.
        hi: usize,
    },
    /// A repeat count of 0 or more than [`super::project::MAX_REPEAT`].
    #[error("a clip plays at least once and at most 100 times in a row")]
    ZeroRepeat,
    /// A negative or non-finite blend.
    #[error("blend {0} s must be a number of seconds from 0 to {max}", max = MAX_BLEND_SECS)]
    BadBlend(f64),
    /// An empty clip inserted.
    #[error("a clip needs at least one frame")]
    EmptyClip,
    /// The edit would take the timeline past [`super::build::MAX_PLAYS`] plays.
    #[error(
        "the timeline would play {plays} clips, repeats counted, more than the {limit} it may \
         hold"
    )]
    TooManyPlays {
        /// Plays the edit would make.
        plays: usize,
        /// The limit.
        limit: usize,
    },
}

/// The clips in play order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    /// The clips.
    pub clips: Vec<Clip>,
}

impl Timeline {
    /// Applies an edit, or explains why it cannot (the timeline is then unchanged).
    pub fn apply(&mut self, edit: &Edit) -> Result<(), TimelineError> {
        let len = self.clips.len();
        let check = |index: usize| {
            if index < len {
                Ok(())
            } else {
                Err(TimelineError::NoClip { index, len })
            }
        };
        // The plays an edit that adds some would make, checked before it applies.
        let plays: usize = self.clips.iter().map(|c| c.repeat).sum();
        let added = match edit {
            Edit::Insert { clip, .. } => clip.repeat,
            Edit::Duplicate(i) => self.clips.get(*i).map_or(0, |c| c.repeat),
            Edit::Repeat { index, times } => self
                .clips
                .get(*index)
                .map_or(0, |c| times.saturating_sub(c.repeat)),
            _ => 0,
        };
        let limit = super::build::MAX_PLAYS;
        if added > 0 && plays.saturating_add(added) > limit {
            return Err(TimelineError::TooManyPlays {
                plays: plays.saturating_add(added),
                limit,
            });
        }
        match edit {
            Edit::Insert { at, clip } => {
                if clip.len_frames() == 0 {
                    return Err(TimelineError::EmptyClip);
                }
                if clip.repeat == 0 || clip.repeat > super::project::MAX_REPEAT {
                    return Err(TimelineError::ZeroRepeat);
                }
                if !(clip.blend_secs.is_finite()
                    && (0.0..=MAX_BLEND_SECS).contains(&clip.blend_secs))
                {
                    return Err(TimelineError::BadBlend(clip.blend_secs));
                }
                self.clips.insert((*at).min(len), clip.clone());
            }
            Edit::Move { from, to } => {
                check(*from)?;
                let clip = self.clips.remove(*from);
                self.clips.insert((*to).min(len - 1), clip);
            }
            Edit::Remove(i) => {
                check(*i)?;
                self.clips.remove(*i);
            }
            Edit::Duplicate(i) => {
                check(*i)?;
                let copy = self.clips[*i].clone();
                self.clips.insert(i + 1, copy);
            }
            Edit::Repeat { index, times } => {
                check(*index)?;
                if *times == 0 || *times > super::project::MAX_REPEAT {
                    return Err(TimelineError::ZeroRepeat);
                }
                self.clips[*index].repeat = *times;
            }
            Edit::Trim {
                index,
                start_frame,
                end_frame,
            } => {
                check(*index)?;
                let c = &mut self.clips[*index];
                let (lo, hi) = c.segment_range;
                if !(lo <= *start_frame && start_frame < end_frame && *end_frame <= hi) {
                    return Err(TimelineError::BadTrim {
                        start: *start_frame,
                        end: *end_frame,
                        lo,
                        hi,
                    });
                }
                c.start_frame = *start_frame;
                c.end_frame = *end_frame;
            }
            Edit::Blend { index, secs } => {
                check(*index)?;
                if !(secs.is_finite() && (0.0..=MAX_BLEND_SECS).contains(secs)) {
                    return Err(TimelineError::BadBlend(*secs));
                }
                self.clips[*index].blend_secs = *secs;
            }
            Edit::Clear => self.clips.clear(),
        }
        Ok(())
    }

    /// The requested blend of each junction in frames at `fps`, capped at half of either
    /// neighbouring play so a junction cannot swallow a clip (the builder may lengthen it up to
    /// that cap: see [`crate::authoring::build::junction_blends`]). Entry `i` is the junction
    /// before play `i` of [`Timeline::plays`]; entry 0 is always 0.
    pub fn blend_frames(&self, fps: f64) -> Vec<usize> {
        let plays = self.plays();
        let mut out = Vec::with_capacity(plays.len());
        for (i, p) in plays.iter().enumerate() {
            if i == 0 {
                out.push(0);
                continue;
            }
            let prev = &plays[i - 1];
            let want = (p.blend_secs * fps).round() as usize;
            let cap = (prev.len_frames() / 2).min(p.len_frames() / 2);
            out.push(want.min(cap));
        }
        out
    }

    /// Every play in order, repeats unrolled: what the builder joins.
    pub fn plays(&self) -> Vec<Clip> {
        self.clips
            .iter()
            .flat_map(|c| std::iter::repeat_n(c.clone(), c.repeat.max(1)))
            .collect()
    }

    /// The built sequence's length in frames with the requested blends at `fps`.
    pub fn len_frames(&self, fps: f64) -> usize {
        self.len_frames_with(&self.blend_frames(fps))
    }

    /// The built sequence's length in frames with the given blend of each junction (one entry
    /// per play, as [`Timeline::blend_frames`] gives): every play, less each junction's overlap.
    pub fn len_frames_with(&self, blends: &[usize]) -> usize {
        let plays: usize = self.plays().iter().map(Clip::len_frames).sum();
        plays.saturating_sub(blends.iter().sum())
    }

    /// Where each clip (not play) starts in the built sequence, in frames, and its length there
    /// with its repeats (overlaps taken into account), with the requested blends at `fps`.
    pub fn layout(&self, fps: f64) -> Vec<(usize, usize)> {
        self.layout_with(&self.blend_frames(fps))
    }

    /// [`Timeline::layout`] with the given blend of each junction (what the builder used): what
    /// the timeline panel draws.
    pub fn layout_with(&self, blends: &[usize]) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(self.clips.len());
        let (mut at, mut play) = (0usize, 0usize);
        for c in &self.clips {
            let start = at.saturating_sub(blends.get(play).copied().unwrap_or(0));
            let mut end = start;
            for r in 0..c.repeat.max(1) {
                let overlap = if r == 0 {
                    0
                } else {
                    blends.get(play + r).copied().unwrap_or(0)
                };
                end = end + c.len_frames() - overlap;
            }
            play += c.repeat.max(1);
            at = end;
            out.push((start, end - start));
        }
        out
    }
}

/// A timeline with undo and redo.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct History {
    /// The timeline now.
    pub current: Timeline,
    undo: Vec<Timeline>,
    redo: Vec<Timeline>,
}

/// Undo steps kept.
pub const UNDO_LIMIT: usize = 200;

impl History {
    /// A history starting at `timeline`, with nothing to undo.
    pub fn new(timeline: Timeline) -> Self {
        Self {
            current: timeline,
            undo: Vec::new(),
            redo: Vec::new(),
        }
    }

    /// Applies an edit as one undo step; a failed edit changes nothing.
    pub fn apply(&mut self, edit: &Edit) -> Result<(), TimelineError> {
        let mut next = self.current.clone();
        next.apply(edit)?;
        if next != self.current {
            self.undo.push(std::mem::replace(&mut self.current, next));
            if self.undo.len() > UNDO_LIMIT {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
        Ok(())
    }

    /// Steps back; false when there is nothing to undo.
    pub fn undo(&mut self) -> bool {
        step(&mut self.current, &mut self.undo, &mut self.redo)
    }

    /// Steps forward again; false when there is nothing to redo.
    pub fn redo(&mut self) -> bool {
        step(&mut self.current, &mut self.redo, &mut self.undo)
    }

    /// Whether [`History::undo`] would do something.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether [`History::redo`] would do something.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

/// Makes the newest timeline of `from` current, keeping the current one on `to`; false when
/// `from` is empty. Undo and redo are this, each way round.
fn step(current: &mut Timeline, from: &mut Vec<Timeline>, to: &mut Vec<Timeline>) -> bool {
    match from.pop() {
        Some(t) => {
            to.push(std::mem::replace(current, t));
            true
        }
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip(class: usize, start: usize, end: usize) -> Clip {
        Clip::of_segment(class, class, start, end)
    }

    /// Inserts `clip` at `at`, which must succeed.
    fn insert(t: &mut Timeline, at: usize, clip: Clip) {
        t.apply(&Edit::Insert { at, clip }).unwrap();
    }

    fn classes(t: &Timeline) -> Vec<usize> {
        t.clips.iter().map(|c| c.class).collect()
    }

    #[test]
    fn insert_move_remove_duplicate() {
        let mut t = Timeline::default();
        insert(&mut t, 0, clip(0, 0, 30));
        insert(&mut t, 1, clip(1, 30, 60));
        insert(&mut t, 0, clip(2, 60, 90));
        assert_eq!(classes(&t), [2, 0, 1]);
        t.apply(&Edit::Move { from: 0, to: 2 }).unwrap();
        assert_eq!(classes(&t), [0, 1, 2]);
        t.apply(&Edit::Move { from: 2, to: 0 }).unwrap();
        assert_eq!(classes(&t), [2, 0, 1]);
        t.apply(&Edit::Duplicate(1)).unwrap();
        assert_eq!(classes(&t), [2, 0, 0, 1]);
        t.apply(&Edit::Remove(0)).unwrap();
        assert_eq!(classes(&t), [0, 0, 1]);
        assert_eq!(
            t.apply(&Edit::Remove(3)),
            Err(TimelineError::NoClip { index: 3, len: 3 })
        );
        // Past the end appends.
        insert(&mut t, 99, clip(4, 0, 5));
        assert_eq!(classes(&t), [0, 0, 1, 4]);
        assert_eq!(
            t.apply(&Edit::Insert {
                at: 0,
                clip: clip(5, 7, 7)
            }),
            Err(TimelineError::EmptyClip)
        );
    }

    #[test]
    fn trim_stays_inside_the_segment_and_repeat_unrolls() {
        let mut t = Timeline::default();
        insert(&mut t, 0, clip(0, 100, 160));
        t.apply(&Edit::Trim {
            index: 0,
            start_frame: 110,
            end_frame: 150,
        })
        .unwrap();
        assert_eq!(t.clips[0].len_frames(), 40);
        assert!(matches!(
            t.apply(&Edit::Trim {
                index: 0,
                start_frame: 90,
                end_frame: 150
            }),
            Err(TimelineError::BadTrim {
                lo: 100,
                hi: 160,
                ..
            })
        ));
        assert!(
            t.apply(&Edit::Trim {
                index: 0,
                start_frame: 120,
                end_frame: 120
            })
            .is_err()
        );
        assert_eq!(t.clips[0].start_frame, 110);
        t.apply(&Edit::Repeat { index: 0, times: 3 }).unwrap();
        assert_eq!(t.plays().len(), 3);
        assert_eq!(
            t.apply(&Edit::Repeat { index: 0, times: 0 }),
            Err(TimelineError::ZeroRepeat)
        );
    }

    #[test]
    fn lengths_count_each_overlap_once() {
        let mut t = Timeline::default();
        // Two clips of 30 and 60 frames at 30 fps with a 0.25 s (8-frame) blend between.
        insert(&mut t, 0, clip(0, 0, 30));
        insert(&mut t, 1, clip(1, 30, 90));
        assert_eq!(t.blend_frames(30.0), [0, 8]);
        assert_eq!(t.len_frames(30.0), 30 + 60 - 8);
        assert_eq!(t.layout(30.0), [(0, 30), (22, 60)]);
        // A blend longer than half a clip is capped at half of the shorter neighbour.
        t.apply(&Edit::Blend {
            index: 1,
            secs: 5.0,
        })
        .unwrap();
        assert_eq!(t.blend_frames(30.0), [0, 15]);
        t.apply(&Edit::Blend {
            index: 1,
            secs: 0.0,
        })
        .unwrap();
        t.apply(&Edit::Repeat { index: 0, times: 2 }).unwrap();
        assert_eq!(t.plays().len(), 3);
        // Repeats of the first clip blend with each other (8 frames) but not with the next (0).
        assert_eq!(t.blend_frames(30.0), [0, 8, 0]);
        assert_eq!(t.layout(30.0), [(0, 52), (52, 60)]);
        assert_eq!(t.len_frames(30.0), 112);
        assert!(
            t.apply(&Edit::Blend {
                index: 1,
                secs: -1.0
            })
            .is_err()
        );
    }

    #[test]
    fn undo_and_redo_walk_every_edit() {
        let mut h = History::default();
        assert!(!h.can_undo());
        h.apply(&Edit::Insert {
            at: 0,
            clip: clip(0, 0, 30),
        })
        .unwrap();
        h.apply(&Edit::Insert {
            at: 1,
            clip: clip(1, 30, 60),
        })
        .unwrap();
        h.apply(&Edit::Move { from: 1, to: 0 }).unwrap();
        assert_eq!(classes(&h.current), [1, 0]);
        assert!(h.undo());
        assert_eq!(classes(&h.current), [0, 1]);
        assert!(h.undo());
        assert_eq!(classes(&h.current), [0]);
        assert!(h.redo());
        assert_eq!(classes(&h.current), [0, 1]);
        // A new edit drops what could have been redone.
        h.apply(&Edit::Duplicate(0)).unwrap();
        assert!(!h.can_redo());
        assert_eq!(classes(&h.current), [0, 0, 1]);
        // A failed edit and a no-op leave no undo step.
        assert!(h.apply(&Edit::Remove(9)).is_err());
        h.apply(&Edit::Repeat { index: 0, times: 1 }).unwrap();
        assert!(h.undo());
        assert_eq!(classes(&h.current), [0, 1]);
        assert!(h.undo() && h.undo());
        assert!(h.current.clips.is_empty());
        assert!(!h.undo());
    }
}
