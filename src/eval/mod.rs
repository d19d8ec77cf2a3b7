//! Evaluation: scoring a per-frame classification against ground-truth label files.
//!
//! This is not part of the search (which never sees labels): the `eval` command, the quality tests
//! and `benches/quality.sh` use it to measure what the search found. [`labels`] reads, checks and
//! writes label files; [`scores`] compares a classification with them.
//!
//! The two implement these definitions (`tests/data/README.md` describes the label files there):
//!
//! - A label file (`*.labels.csv`) is `start_frame,end_frame,label`, 0-based frame indices into the
//!   BVH MOTION block, end exclusive, covering the whole capture with no gaps ([`Labels`]).
//! - A label starting with `~` (so far only `~transition`) is a *window* in which the true boundary
//!   between its two neighbours lies. In a file with no `~` span, the 0.5 s on each side of every
//!   interior boundary is a window instead (none at the file's start or end), clamped to the two
//!   spans that meet there.
//! - *Strict* scores give a window's first half (`floor(len / 2)` frames) the label of the span
//!   before it and its second half the label of the span after it, then count every frame. For the
//!   implicit windows of a file without `~` spans the frames simply keep their own labels, which is
//!   the same rule with the true boundary in place of the midpoint.
//! - *Tolerant* scores count window frames as correct, in numerator and denominator alike, and
//!   compute the class-to-label mapping and NMI on the frames outside windows only.
//!
//! Three metrics are reported for each ([`Metrics`]):
//!
//! - *purity*: every class maps to the label most of its frames carry (many-to-one);
//! - *Hungarian accuracy*: the one-to-one class-to-label mapping that maximises matched frames,
//!   found with the Kuhn–Munkres algorithm ([`hungarian_max`]); classes left unmatched count as
//!   wrong;
//! - *NMI*: `I(C; L) / sqrt(H(C) H(L))` with natural logarithms, the geometric normalisation of
//!   Strehl and Ghosh, "Cluster Ensembles", JMLR 3 (2002), eq. 2. It is 1 when both entropies are
//!   0 (one class and one label) and 0 when only one of them is.
//!
//! A classification of several captures is scored against one label file per capture
//! ([`score_captures`]): a label is the same label in every file that names it, each capture keeps
//! its own windows (its `~` spans, or its implicit ones; none at the joins between captures), and
//! the metrics are taken over all frames together. [`cross_capture_consistency`] says, for each
//! label in two or more captures, what share of its frames in each capture fall in the class that
//! holds most of its frames overall.
//!
//! The one-to-one mapping is a maximum-weight assignment on the class-by-label table of frame
//! counts, solved by `pathfinding`'s Kuhn–Munkres on those integer counts, so it is exact.

pub mod labels;
pub mod scores;

pub use labels::{LabelSpan, Labels, LabelsError, SpanProblem};
pub use scores::{
    JointScores, LabelConsistency, Metrics, Part, Scores, cross_capture_consistency,
    frames_from_segments, hungarian_max, score, score_captures, score_joint,
};

/// Helpers for the tests of both halves.
#[cfg(test)]
mod test_support {
    use super::{LabelSpan, Labels};

    /// The repository's folder of real captures and their label files.
    pub(super) const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

    /// Labels from `(start_frame, end_frame, label)` triples, unchecked.
    pub(super) fn labels(spans: &[(usize, usize, &str)]) -> Labels {
        Labels {
            spans: spans
                .iter()
                .map(|&(start_frame, end_frame, label)| LabelSpan {
                    start_frame,
                    end_frame,
                    label: label.to_owned(),
                })
                .collect(),
        }
    }
}
