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
#[error("class {id} does not exist: the classification has classes 0..{classes}")]
pub struct NoSuchClass {
    /// The id asked for.
    pub id: usize,
    /// How many classes there are.
    pub classes: usize,
}

/// A clip of class `id`'s medoid segment.
pub fn medoid_clip(c: &Classification, id: usize) -> Result<Clip, NoSuchClass> {
    let class = c.classes.get(id).ok_or(NoSuchClass {
        id,
        classes: c.classes.len(),
    })?;
    let s = c.segments[class.medoid_segment];
    Ok(Clip::of_segment(
        id,
        class.medoid_segment,
        s.start_frame,
        s.end_frame,
    ))
}

/// A timeline of the medoids of `ids` in order, each junction blended over `blend_secs`.
pub fn medoid_sequence(
    c: &Classification,
    ids: &[usize],
    blend_secs: f64,
) -> Result<Timeline, NoSuchClass> {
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
