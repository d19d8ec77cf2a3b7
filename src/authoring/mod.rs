//! Authoring: a new animation made of the repertoire's classes. [`timeline`] is the editable
//! model with undo, [`build`] joins its clips into one motion (match offsets, slerp blends), and
//! [`project`] saves and opens the whole session as versioned JSON.

pub mod build;
pub mod project;
pub mod timeline;

use thiserror::Error;

use crate::report::Classification;
use timeline::{Clip, Timeline};

/// A class id that the classification does not have.
#[derive(Debug, Error, PartialEq)]
#[error("class {id} does not exist: the classification has {}", class_span(*.classes))]
pub struct NoSuchClass {
    /// The id asked for.
    pub id: usize,
    /// How many classes there are.
    pub classes: usize,
}

/// "8 classes, 0 to 7", "1 class, 0", "no classes".
fn class_span(classes: usize) -> String {
    match classes {
        0 => "no classes".into(),
        1 => "1 class, 0".into(),
        n => format!("{n} classes, 0 to {}", n - 1),
    }
}

/// A `--sequence` that cannot be built.
#[derive(Debug, Error, PartialEq)]
pub enum SequenceError {
    /// A class id that the classification does not have.
    #[error(transparent)]
    NoSuchClass(#[from] NoSuchClass),
    /// More ids than [`MAX_SEQUENCE`].
    #[error("the sequence has {len} class ids, more than the limit of {limit}")]
    TooLong {
        /// Ids given.
        len: usize,
        /// The limit.
        limit: usize,
    },
    /// No ids.
    #[error("the sequence is empty: give at least one class id")]
    Empty,
}

/// The most class ids [`medoid_sequence`] takes: the builder's own limit on plays
/// ([`build::MAX_PLAYS`]).
pub const MAX_SEQUENCE: usize = build::MAX_PLAYS;

/// A clip of class `id`'s medoid segment, in the medoid's capture.
pub fn medoid_clip(c: &Classification, id: usize) -> Result<Clip, NoSuchClass> {
    let class = c.classes.get(id).ok_or(NoSuchClass {
        id,
        classes: c.classes.len(),
    })?;
    let s = c.segments[class.medoid_segment];
    Ok(
        Clip::of_segment(id, class.medoid_segment, s.start_frame, s.end_frame)
            .in_capture(s.capture),
    )
}

/// A timeline of the medoids of `ids` in order, each junction blended over `blend_secs`.
pub fn medoid_sequence(
    c: &Classification,
    ids: &[usize],
    blend_secs: f64,
) -> Result<Timeline, SequenceError> {
    if ids.len() > MAX_SEQUENCE {
        return Err(SequenceError::TooLong {
            len: ids.len(),
            limit: MAX_SEQUENCE,
        });
    }
    if ids.is_empty() {
        return Err(SequenceError::Empty);
    }
    let clips = ids
        .iter()
        .map(|&id| {
            medoid_clip(c, id).map(|mut clip| {
                clip.blend_secs = blend_secs;
                clip
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Timeline { clips })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_class_says_how_many_there_are() {
        let e = NoSuchClass { id: 9, classes: 8 };
        assert_eq!(
            e.to_string(),
            "class 9 does not exist: the classification has 8 classes, 0 to 7"
        );
        let e = NoSuchClass { id: 1, classes: 1 };
        assert_eq!(
            e.to_string(),
            "class 1 does not exist: the classification has 1 class, 0"
        );
    }
}
