//! Strict and tolerant scores of a per-frame classification against [`Labels`]: purity,
//! Hungarian accuracy and NMI, as defined in the [module docs](crate::eval).

use std::collections::BTreeMap;

use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;
use serde::{Deserialize, Serialize};

use super::labels::{LabelSpan, Labels, LabelsError};

/// Half-width of the implicit window around each interior boundary, in seconds.
const IMPLICIT_WINDOW_HALF_SECS: f64 = 0.5;

/// The three scores of one comparison, each in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Fraction of frames correct when every class maps to its majority label (many-to-one).
    pub purity: f64,
    /// Fraction of frames correct under the best one-to-one class-to-label mapping.
    pub hungarian: f64,
    /// Normalised mutual information `I(C; L) / sqrt(H(C) H(L))`.
    pub nmi: f64,
}

/// Strict and tolerant scores of a prediction against a label file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Scores with window frames split between their neighbours' labels.
    pub strict: Metrics,
    /// Scores with window frames counted as correct and left out of the mapping and NMI.
    pub tolerant: Metrics,
    /// Number of frames compared.
    pub frames: usize,
    /// Number of distinct predicted classes.
    pub classes: usize,
    /// Number of distinct ordinary labels (not counting `~` windows).
    pub labels: usize,
}

/// Per-frame ground truth prepared for scoring.
#[derive(Debug, Clone, PartialEq)]
struct FrameTruth {
    /// Index into [`Labels::label_names`] of each frame's strict label.
    strict: Vec<usize>,
    /// Whether each frame lies in a window (explicit `~` or implicit around a boundary).
    window: Vec<bool>,
}

/// Builds the strict label and window flag of every frame. `labels` must satisfy its invariants.
fn frame_truth(labels: &Labels, frame_time_secs: f64) -> FrameTruth {
    let names = labels.label_names();
    let index_of = |label: &str| names.iter().position(|name| name == label).unwrap_or(0);
    let frames = labels.frames();
    let mut strict = vec![0; frames];
    let mut window = vec![false; frames];
    let spans = &labels.spans;
    let has_explicit = spans.iter().any(LabelSpan::is_window);

    for (i, span) in spans.iter().enumerate() {
        let range = span.start_frame..span.end_frame;
        if span.is_window() {
            // The invariants guarantee ordinary neighbours; `get` keeps this panic-free anyway.
            let before = i.checked_sub(1).and_then(|j| spans.get(j));
            let after = spans.get(i + 1);
            let before = before.map_or(0, |s| index_of(&s.label));
            let after = after.map_or(before, |s| index_of(&s.label));
            let middle = span.start_frame + span.length_frames() / 2;
            for f in range {
                strict[f] = if f < middle { before } else { after };
                window[f] = true;
            }
        } else {
            strict[range].fill(index_of(&span.label));
        }
    }

    if !has_explicit {
        let half = (IMPLICIT_WINDOW_HALF_SECS / frame_time_secs).round();
        // A non-finite or huge half-width just covers the neighbouring spans entirely.
        let half = if half.is_finite() && half < usize::MAX as f64 {
            half as usize
        } else {
            usize::MAX
        };
        for pair in spans.windows(2) {
            let boundary = pair[1].start_frame;
            let start = boundary.saturating_sub(half).max(pair[0].start_frame);
            let end = boundary.saturating_add(half).min(pair[1].end_frame);
            window[start..end].fill(true);
        }
    }
    FrameTruth { strict, window }
}

/// Computes the three metrics from class-by-label frame counts over the counted frames, with
/// `bonus_frames` window frames counted as correct and `total_frames` frames in all.
fn metrics(counts: &[Vec<usize>], bonus_frames: usize, total_frames: usize) -> Metrics {
    let total = total_frames.max(1) as f64;
    let majority: usize = counts
        .iter()
        .map(|row| row.iter().copied().max().unwrap_or(0))
        .sum();
    let matched: usize = hungarian_max(counts)
        .iter()
        .enumerate()
        .filter_map(|(class, label)| label.map(|label| counts[class][label]))
        .sum();
    Metrics {
        purity: (majority + bonus_frames) as f64 / total,
        hungarian: (matched + bonus_frames) as f64 / total,
        nmi: nmi(counts),
    }
}

/// Normalised mutual information of a contingency table (rows classes, columns labels).
fn nmi(counts: &[Vec<usize>]) -> f64 {
    let labels = counts.iter().map(Vec::len).max().unwrap_or(0);
    let row_sums: Vec<usize> = counts.iter().map(|row| row.iter().sum()).collect();
    let mut col_sums = vec![0usize; labels];
    for row in counts {
        for (sum, &n) in col_sums.iter_mut().zip(row) {
            *sum += n;
        }
    }
    let n: usize = row_sums.iter().sum();
    if n == 0 {
        // No frames to compare: both distributions are degenerate.
        return 1.0;
    }
    let n = n as f64;
    let entropy = |sums: &[usize]| -> f64 {
        sums.iter()
            .filter(|&&s| s > 0)
            .map(|&s| {
                let p = s as f64 / n;
                -p * p.ln()
            })
            .sum()
    };
    let h_classes = entropy(&row_sums);
    let h_labels = entropy(&col_sums);
    match (h_classes > 0.0, h_labels > 0.0) {
        (false, false) => return 1.0,
        (true, false) | (false, true) => return 0.0,
        (true, true) => {}
    }
    let mut mutual = 0.0;
    for (row, &a) in counts.iter().zip(&row_sums) {
        for (&nij, &b) in row.iter().zip(&col_sums) {
            if nij > 0 {
                let nij = nij as f64;
                mutual += nij / n * (nij * n / (a as f64 * b as f64)).ln();
            }
        }
    }
    // Rounding can push a perfect match a hair past 1 or an independent one below 0.
    (mutual / (h_classes * h_labels).sqrt()).clamp(0.0, 1.0)
}

/// Scores a per-frame classification against labels, strictly and tolerantly.
///
/// `predicted[f]` is the class of frame `f` (any `usize` values; only equality matters), and must
/// have exactly [`Labels::frames`] entries. `frame_time_secs` sets the width of the implicit
/// windows, `round(0.5 / frame_time_secs)` frames on each side of each interior boundary, used only
/// when the labels have no `~` span. See the module docs for the definitions.
pub fn score(
    predicted: &[usize],
    labels: &Labels,
    frame_time_secs: f64,
) -> Result<Scores, LabelsError> {
    check_part(predicted, labels, frame_time_secs)?;
    Ok(Joint::of(&[(predicted, labels, frame_time_secs)]).scores())
}

/// One capture's part of a joint comparison: its predicted class per frame, its labels and its
/// frame time in seconds, as [`score`] takes them.
pub type Part<'a> = (&'a [usize], &'a Labels, f64);

/// Scores one classification of several captures against their labels, strictly and tolerantly.
///
/// `parts[i]` is capture `i`'s predicted classes, labels and frame time, as [`score`] takes them
/// for one capture. A class is the same class in every capture it appears in (class values are
/// compared across parts), and a label is the same label in every capture whose file names it.
/// Each capture's windows are its own: the `~` spans of its file, or, when its file has none, the
/// implicit windows around its interior boundaries (at its own frame time); the joins between
/// captures are not boundaries and get no window. The metrics are then those of [`score`] over
/// all frames of all captures together: one mapping of classes to labels, one NMI.
///
/// For one part this is exactly [`score`], except that an error is wrapped in
/// [`LabelsError::InCapture`] naming the part; so is every error here, with the first bad part's
/// 0-based index. No parts is [`LabelsError::NoCaptures`].
pub fn score_captures(parts: &[Part<'_>]) -> Result<Scores, LabelsError> {
    check_parts(parts)?;
    Ok(Joint::of(parts).scores())
}

/// How consistently the classes hold one label from capture to capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelConsistency {
    /// The label.
    pub label: String,
    /// The capture, a 0-based index into the parts.
    pub capture: usize,
    /// The label's frames in this capture (strict labels: a `~` window's halves go to its
    /// neighbours).
    pub frames: usize,
    /// The class (as predicted) that holds most of the label's frames over all captures.
    pub class: usize,
    /// The share of the label's frames in this capture that fall in that class, in `[0, 1]`.
    pub share: f64,
}

/// For each label found in two or more captures, and each capture it is found in, the share of
/// its frames there that fall in the class holding most of that label's frames overall.
///
/// Labels are the strict ones, as in the strict scores: every frame counts, and a `~` window's
/// first half belongs to the label before it, its second half to the label after it. A tie for
/// the class holding most frames goes to the smallest class value. The entries come label by
/// label, in order of first appearance over the captures, and capture by capture within a label;
/// labels found in one capture only have none. The parts are checked as [`score_captures`] checks
/// them.
pub fn cross_capture_consistency(parts: &[Part<'_>]) -> Result<Vec<LabelConsistency>, LabelsError> {
    check_parts(parts)?;
    Ok(Joint::of(parts).consistency())
}

/// Everything `eval` reports about a classification of several captures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointScores {
    /// The scores over all frames of all captures together ([`score_captures`]); in JSON its
    /// fields sit at the top level, as [`Scores`]' own do.
    #[serde(flatten)]
    pub all: Scores,
    /// Each capture scored on its own ([`score`]), with its own mapping of classes to labels.
    pub captures: Vec<Scores>,
    /// The per-label consistency across captures ([`cross_capture_consistency`]).
    pub consistency: Vec<LabelConsistency>,
    /// The smallest `share` in `consistency`, or `None` when no label is in two captures.
    pub min_consistency: Option<f64>,
}

/// Scores several captures at once: [`score_captures`], [`score`] on each part alone, and
/// [`cross_capture_consistency`], with the same checks and errors as [`score_captures`].
pub fn score_joint(parts: &[Part<'_>]) -> Result<JointScores, LabelsError> {
    check_parts(parts)?;
    let joint = Joint::of(parts);
    let consistency = joint.consistency();
    let min_consistency = consistency.iter().map(|c| c.share).reduce(f64::min);
    Ok(JointScores {
        all: joint.scores(),
        captures: parts
            .iter()
            .map(|&part| Joint::of(&[part]).scores())
            .collect(),
        consistency,
        min_consistency,
    })
}

/// Checks one part: valid labels, a usable frame time, one prediction per labelled frame.
fn check_part(
    predicted: &[usize],
    labels: &Labels,
    frame_time_secs: f64,
) -> Result<(), LabelsError> {
    labels.check()?;
    if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
        return Err(LabelsError::BadFrameTime(frame_time_secs));
    }
    let frames = labels.frames();
    if predicted.len() != frames {
        return Err(LabelsError::LengthMismatch {
            predicted: predicted.len(),
            frames,
        });
    }
    Ok(())
}

/// Checks every part, naming the first bad one.
fn check_parts(parts: &[Part<'_>]) -> Result<(), LabelsError> {
    if parts.is_empty() {
        return Err(LabelsError::NoCaptures);
    }
    for (capture, &(predicted, labels, frame_time_secs)) in parts.iter().enumerate() {
        check_part(predicted, labels, frame_time_secs).map_err(|error| LabelsError::InCapture {
            capture,
            error: Box::new(error),
        })?;
    }
    Ok(())
}

/// The class-by-label frame counts of checked parts, over labels unified by name.
struct Joint {
    /// The predicted class values, in increasing order; a class's dense index is its place here.
    class_values: Vec<usize>,
    /// The ordinary labels of all parts, in order of first appearance.
    label_names: Vec<String>,
    /// Per part, `[class][label]` counts of every frame under its strict label.
    strict: Vec<Vec<Vec<usize>>>,
    /// Per part, `[class][label]` counts of the frames outside windows.
    tolerant: Vec<Vec<Vec<usize>>>,
    /// Frames inside windows, all parts together.
    window_frames: usize,
    /// Frames, all parts together.
    frames: usize,
}

impl Joint {
    /// Counts checked parts (see [`check_part`]).
    fn of(parts: &[Part<'_>]) -> Joint {
        // Dense class indices in increasing order of the predicted values.
        let class_index: BTreeMap<usize, usize> = {
            let mut map = BTreeMap::new();
            for &(predicted, _, _) in parts {
                for &class in predicted {
                    map.insert(class, 0);
                }
            }
            for (dense, slot) in map.values_mut().enumerate() {
                *slot = dense;
            }
            map
        };
        let class_values: Vec<usize> = class_index.keys().copied().collect();
        let mut label_names: Vec<String> = Vec::new();
        for &(_, labels, _) in parts {
            for name in labels.label_names() {
                if !label_names.contains(&name) {
                    label_names.push(name);
                }
            }
        }
        let num_classes = class_values.len();
        let num_labels = label_names.len();

        let mut joint = Joint {
            class_values,
            label_names,
            strict: Vec::with_capacity(parts.len()),
            tolerant: Vec::with_capacity(parts.len()),
            window_frames: 0,
            frames: 0,
        };
        for &(predicted, labels, frame_time_secs) in parts {
            // The part's own label indices, turned into indices into the shared names.
            let shared: Vec<usize> = labels
                .label_names()
                .iter()
                .map(|name| {
                    joint
                        .label_names
                        .iter()
                        .position(|n| n == name)
                        .unwrap_or(0)
                })
                .collect();
            let truth = frame_truth(labels, frame_time_secs);
            let mut strict_counts = vec![vec![0usize; num_labels]; num_classes];
            let mut tolerant_counts = vec![vec![0usize; num_labels]; num_classes];
            for ((class, &label), &in_window) in
                predicted.iter().zip(&truth.strict).zip(&truth.window)
            {
                let class = class_index.get(class).copied().unwrap_or(0);
                let label = shared.get(label).copied().unwrap_or(0);
                strict_counts[class][label] += 1;
                if in_window {
                    joint.window_frames += 1;
                } else {
                    tolerant_counts[class][label] += 1;
                }
            }
            joint.frames += predicted.len();
            joint.strict.push(strict_counts);
            joint.tolerant.push(tolerant_counts);
        }
        joint
    }

    /// The `[class][label]` counts of all parts added up.
    fn total(per_part: &[Vec<Vec<usize>>], classes: usize, labels: usize) -> Vec<Vec<usize>> {
        let mut sum = vec![vec![0usize; labels]; classes];
        for counts in per_part {
            for (sum_row, row) in sum.iter_mut().zip(counts) {
                for (s, &n) in sum_row.iter_mut().zip(row) {
                    *s += n;
                }
            }
        }
        sum
    }

    /// The strict and tolerant metrics over all parts together.
    fn scores(&self) -> Scores {
        let classes = self.class_values.len();
        let labels = self.label_names.len();
        let strict = Joint::total(&self.strict, classes, labels);
        let tolerant = Joint::total(&self.tolerant, classes, labels);
        Scores {
            strict: metrics(&strict, 0, self.frames),
            tolerant: metrics(&tolerant, self.window_frames, self.frames),
            frames: self.frames,
            classes,
            labels,
        }
    }

    /// See [`cross_capture_consistency`].
    fn consistency(&self) -> Vec<LabelConsistency> {
        let classes = self.class_values.len();
        let strict = Joint::total(&self.strict, classes, self.label_names.len());
        let mut out = Vec::new();
        for (label, name) in self.label_names.iter().enumerate() {
            // The label's frames in each part.
            let frames: Vec<usize> = self
                .strict
                .iter()
                .map(|counts| counts.iter().map(|row| row[label]).sum())
                .collect();
            if frames.iter().filter(|&&n| n > 0).count() < 2 {
                continue;
            }
            // The first of the classes with the most frames: `max_by_key` would take the last.
            let mut best = 0;
            for class in 1..classes {
                if strict[class][label] > strict[best][label] {
                    best = class;
                }
            }
            for (capture, (counts, &n)) in self.strict.iter().zip(&frames).enumerate() {
                if n > 0 {
                    out.push(LabelConsistency {
                        label: name.clone(),
                        capture,
                        frames: n,
                        class: self.class_values[best],
                        share: counts[best][label] as f64 / n as f64,
                    });
                }
            }
        }
        out
    }
}

/// Turns segments `(start_frame, end_frame_exclusive, class)` into one class per frame.
///
/// The segments must be in order, non-empty, start at 0, follow one another without gap or
/// overlap, and end exactly at `frames`; otherwise an error names the first bad segment.
pub fn frames_from_segments(
    segments: &[(usize, usize, usize)],
    frames: usize,
) -> Result<Vec<usize>, LabelsError> {
    let mut out = Vec::with_capacity(frames);
    for (index, &(start_frame, end_frame, class)) in segments.iter().enumerate() {
        if start_frame != out.len() {
            return Err(LabelsError::SegmentNotContiguous {
                index,
                expected: out.len(),
                found: start_frame,
            });
        }
        if end_frame <= start_frame {
            return Err(LabelsError::EmptySegment {
                index,
                start_frame,
                end_frame,
            });
        }
        if end_frame > frames {
            return Err(LabelsError::SegmentsCoverage {
                covered: end_frame,
                frames,
            });
        }
        out.resize(end_frame, class);
    }
    if out.len() != frames {
        return Err(LabelsError::SegmentsCoverage {
            covered: out.len(),
            frames,
        });
    }
    Ok(out)
}

/// The one-to-one class-to-label mapping that matches the most frames (Kuhn–Munkres).
///
/// `counts[class][label]` is the number of frames of `class` that carry `label`. Returns, for each
/// class, the label it maps to: exactly `min(classes, labels)` classes get one, each a different
/// label, so that the frames they match add up to as much as possible; when there are more
/// classes than labels the rest get `None`. Rows may differ in length: the table has as many
/// labels as its longest row, and a missing entry counts as 0 frames. All counts together must not
/// exceed `i64::MAX`, which counts of frames held in memory never do. Runs in O(n² m) time for
/// n = min(classes, labels) and m = max(classes, labels).
pub fn hungarian_max(counts: &[Vec<usize>]) -> Vec<Option<usize>> {
    let classes = counts.len();
    let labels = counts.iter().map(Vec::len).max().unwrap_or(0);
    if classes == 0 || labels == 0 {
        return vec![None; classes];
    }
    // Integer weights keep the solver exact: no rounding can make two different totals tie.
    let weight = |class: usize, label: usize| {
        counts[class]
            .get(label)
            .map_or(0, |&n| i64::try_from(n).unwrap_or(i64::MAX))
    };
    if classes <= labels {
        let (_, label_of) = kuhn_munkres(&Matrix::from_fn(classes, labels, |(c, l)| weight(c, l)));
        label_of.into_iter().map(Some).collect()
    } else {
        // The solver assigns every row, so it needs no more rows than columns: give each label a
        // class instead, and turn the answer round.
        let (_, class_of) = kuhn_munkres(&Matrix::from_fn(labels, classes, |(l, c)| weight(c, l)));
        let mut label_of = vec![None; classes];
        for (label, class) in class_of.into_iter().enumerate() {
            if let Some(slot) = label_of.get_mut(class) {
                *slot = Some(label);
            }
        }
        label_of
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::test_support::{DATA, labels};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn assert_close(actual: f64, expected: f64) {
        assert!(
            (actual - expected).abs() < 1e-12,
            "{actual} is not {expected}"
        );
    }

    fn assert_metrics(actual: Metrics, purity: f64, hungarian: f64, nmi: f64) {
        assert_close(actual.purity, purity);
        assert_close(actual.hungarian, hungarian);
        assert_close(actual.nmi, nmi);
    }

    /// `-sum p ln p` over the given probabilities.
    fn h(ps: &[f64]) -> f64 {
        -ps.iter().map(|p| p * p.ln()).sum::<f64>()
    }

    #[test]
    fn explicit_window_halves_odd_length() {
        // A 3-frame window: floor(3/2) = 1 frame takes the label before, 2 the label after.
        let l = labels(&[(0, 2, "a"), (2, 5, "~transition"), (5, 7, "b")]);
        let truth = frame_truth(&l, 1.0 / 120.0);
        assert_eq!(truth.strict, vec![0, 0, 0, 1, 1, 1, 1]);
        assert_eq!(
            truth.window,
            vec![false, false, true, true, true, false, false]
        );
    }

    #[test]
    fn implicit_windows_are_clamped_and_may_overlap() {
        // Half-width round(0.5 / 0.25) = 2 frames. Boundary 3: [1, 5) clamped to b's end, [1, 4).
        // Boundary 4: [2, 6) clamped to b's start, [3, 6). Union: frames 1..6.
        let l = labels(&[(0, 3, "a"), (3, 4, "b"), (4, 8, "c")]);
        let truth = frame_truth(&l, 0.25);
        assert_eq!(truth.strict, vec![0, 0, 0, 1, 2, 2, 2, 2]);
        assert_eq!(
            truth.window,
            vec![false, true, true, true, true, true, false, false]
        );
        // At 120 fps the half-width is 60 frames, and there is none at the file's ends.
        let l = labels(&[(0, 100, "a"), (100, 300, "b")]);
        let truth = frame_truth(&l, 1.0 / 120.0);
        let windowed: Vec<usize> = (0..300).filter(|&f| truth.window[f]).collect();
        assert_eq!(windowed, (40..160).collect::<Vec<_>>());
    }

    #[test]
    fn purity_differs_from_hungarian_when_two_classes_share_a_label() {
        // Frame time 2 s: half-width round(0.25) = 0, so no windows and strict == tolerant.
        let l = labels(&[(0, 6, "a"), (6, 8, "b")]);
        let predicted = [0, 0, 0, 1, 1, 1, 2, 2];
        let s = score(&predicted, &l, 2.0).unwrap();
        // Purity: c0 -> a (3), c1 -> a (3), c2 -> b (2): 8/8. Hungarian: only one of c0, c1 gets
        // a: (3 + 2)/8. Labels are a function of classes, so I = H(L) and
        // NMI = H(L) / sqrt(H(C) H(L)) = sqrt(H(L) / H(C)).
        let h_l = h(&[0.75, 0.25]);
        let h_c = h(&[0.375, 0.375, 0.25]);
        let nmi = (h_l / h_c).sqrt();
        assert_metrics(s.strict, 1.0, 0.625, nmi);
        assert_metrics(s.tolerant, 1.0, 0.625, nmi);
        assert_eq!((s.frames, s.classes, s.labels), (8, 3, 2));
    }

    #[test]
    fn strict_and_tolerant_with_transition_window() {
        // Window 4..8: frames 4, 5 count as a and 6, 7 as b when strict.
        let l = labels(&[(0, 4, "a"), (4, 8, "~transition"), (8, 12, "b")]);
        let predicted = [0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1];
        let s = score(&predicted, &l, 1.0 / 120.0).unwrap();
        // Strict table: c0 = {a: 3}, c1 = {a: 3, b: 6}. Purity and Hungarian: (3 + 6)/12.
        let h_c = h(&[3.0 / 12.0, 9.0 / 12.0]);
        let h_l = h(&[0.5, 0.5]);
        let i = 3.0 / 12.0 * (2.0f64).ln()
            + 3.0 / 12.0 * ((3.0 * 12.0) / (9.0 * 6.0f64)).ln()
            + 6.0 / 12.0 * ((6.0 * 12.0) / (9.0 * 6.0f64)).ln();
        assert_metrics(s.strict, 0.75, 0.75, i / (h_c * h_l).sqrt());
        // Tolerant: outside the window c0 = {a: 3}, c1 = {a: 1, b: 4}; the 4 window frames count
        // as correct: (3 + 4 + 4)/12.
        let n = 8.0;
        let h_c = h(&[3.0 / n, 5.0 / n]);
        let h_l = h(&[4.0 / n, 4.0 / n]);
        let i = 3.0 / n * ((3.0 * n) / (3.0 * 4.0f64)).ln()
            + 1.0 / n * (n / (5.0 * 4.0f64)).ln()
            + 4.0 / n * ((4.0 * n) / (5.0 * 4.0f64)).ln();
        assert_metrics(s.tolerant, 11.0 / 12.0, 11.0 / 12.0, i / (h_c * h_l).sqrt());
        assert_eq!((s.frames, s.classes, s.labels), (12, 2, 2));
    }

    #[test]
    fn strict_and_tolerant_with_implicit_windows() {
        // Half-width 2 frames. Windows [3, 7) around 5 and [8, 11) around 10 (clamped to c's end);
        // the frames outside them are 0, 1, 2 (a) and 7 (b).
        let l = labels(&[(0, 5, "a"), (5, 10, "b"), (10, 11, "c")]);
        let predicted = [0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1];
        let s = score(&predicted, &l, 0.25).unwrap();
        // Strict (own labels): c0 = {a: 2}, c1 = {a: 3, b: 5, c: 1}; c0 -> a, c1 -> b: 7/11.
        let n = 11.0;
        let h_c = h(&[2.0 / n, 9.0 / n]);
        let h_l = h(&[5.0 / n, 5.0 / n, 1.0 / n]);
        let i = 2.0 / n * ((2.0 * n) / (2.0 * 5.0f64)).ln()
            + 3.0 / n * ((3.0 * n) / (9.0 * 5.0f64)).ln()
            + 5.0 / n * ((5.0 * n) / (9.0 * 5.0f64)).ln()
            + 1.0 / n * (n / 9.0f64).ln();
        assert_metrics(s.strict, 7.0 / 11.0, 7.0 / 11.0, i / (h_c * h_l).sqrt());
        // Tolerant: outside windows c0 = {a: 2}, c1 = {a: 1, b: 1}; 7 window frames.
        // Purity (2 + 1 + 7)/11, Hungarian c0 -> a, c1 -> b: (2 + 1 + 7)/11.
        let h_c = (2.0f64).ln();
        let h_l = h(&[0.75, 0.25]);
        let i = 0.5 * (4.0f64 / 3.0).ln() + 0.25 * (2.0f64 / 3.0).ln() + 0.25 * (2.0f64).ln();
        assert_metrics(s.tolerant, 10.0 / 11.0, 10.0 / 11.0, i / (h_c * h_l).sqrt());
        assert_eq!((s.frames, s.classes, s.labels), (11, 2, 3));
    }

    #[test]
    fn nmi_degenerate_cases() {
        let l = labels(&[(0, 4, "a")]);
        // One class, one label: both entropies 0.
        let s = score(&[7, 7, 7, 7], &l, 0.1).unwrap();
        assert_metrics(s.strict, 1.0, 1.0, 1.0);
        // Two classes, one label: only H(L) is 0. Hungarian matches one class only.
        let s = score(&[0, 0, 0, 1], &l, 0.1).unwrap();
        assert_metrics(s.strict, 1.0, 0.75, 0.0);
        // One class, two labels: only H(C) is 0.
        let l = labels(&[(0, 2, "a"), (2, 4, "b")]);
        let s = score(&[3, 3, 3, 3], &l, 2.0).unwrap();
        assert_metrics(s.strict, 0.5, 0.5, 0.0);
    }

    #[test]
    fn perfect_and_renamed_predictions_score_one() {
        let files = [
            ("cmu86/86_01.labels.csv", 1.0 / 120.0),
            ("cmu_exercise/13_29.labels.csv", 1.0 / 120.0),
        ];
        for (file, frame_time) in files {
            let l = Labels::load(format!("{DATA}/{file}")).unwrap();
            let truth = frame_truth(&l, frame_time);
            for predicted in [
                truth.strict.clone(),
                truth.strict.iter().map(|&c| 1000 - 7 * c).collect(),
            ] {
                let s = score(&predicted, &l, frame_time).unwrap();
                assert_metrics(s.strict, 1.0, 1.0, 1.0);
                assert_metrics(s.tolerant, 1.0, 1.0, 1.0);
                assert_eq!(s.classes, l.num_labels());
            }
        }
        let l = labels(&[(0, 3, "a"), (3, 5, "~t"), (5, 9, "b"), (9, 10, "a")]);
        let s = score(&[5, 5, 5, 5, 2, 2, 2, 2, 2, 5], &l, 0.5).unwrap();
        assert_metrics(s.strict, 1.0, 1.0, 1.0);
        assert_metrics(s.tolerant, 1.0, 1.0, 1.0);
    }

    #[test]
    fn score_rejects_bad_input() {
        let l = labels(&[(0, 2, "a"), (2, 4, "b")]);
        assert!(matches!(
            score(&[0, 0, 1], &l, 0.1),
            Err(LabelsError::LengthMismatch {
                predicted: 3,
                frames: 4
            })
        ));
        assert!(matches!(
            score(&[0, 0, 1, 1], &l, 0.0),
            Err(LabelsError::BadFrameTime(_))
        ));
        let gap = labels(&[(0, 2, "a"), (3, 4, "b")]);
        assert!(matches!(
            score(&[0, 0, 1, 1], &gap, 0.1),
            Err(LabelsError::InvalidSpan { index: 1, .. })
        ));
        assert!(matches!(
            score(&[], &labels(&[]), 0.1),
            Err(LabelsError::Empty)
        ));
    }

    /// The strict labels (as shared names) and windows of parts, capture after capture.
    fn joint_truth(parts: &[(&Labels, f64)]) -> (Vec<String>, Vec<bool>) {
        let mut names: Vec<String> = Vec::new();
        let mut windows = Vec::new();
        for &(l, frame_time) in parts {
            let truth = frame_truth(l, frame_time);
            let own = l.label_names();
            names.extend(truth.strict.iter().map(|&i| own[i].clone()));
            windows.extend(truth.window);
        }
        (names, windows)
    }

    #[test]
    fn windows_stay_in_their_capture() {
        // Frame time 0.5 s: implicit half-width 1 frame. A has no `~` span, so it gets the window
        // [2, 4) around its boundary 3; B has one, so its `~t` is its only window; the join between
        // them (frames 4 | 5) gets none.
        let a = labels(&[(0, 3, "a"), (3, 5, "b")]);
        let b = labels(&[(0, 2, "c"), (2, 4, "~t"), (4, 6, "a")]);
        let (names, windows) = joint_truth(&[(&a, 0.5), (&b, 0.5)]);
        assert_eq!(
            names,
            ["a", "a", "a", "b", "b", "c", "c", "c", "a", "a", "a"]
        );
        let w: Vec<usize> = (0..windows.len()).filter(|&f| windows[f]).collect();
        assert_eq!(w, vec![2, 3, 7, 8]);
        // A prediction wrong on those window frames (9) and on the two frames at the join (8).
        let pa = [0, 0, 9, 9, 8];
        let pb = [8, 2, 9, 9, 0, 0];
        let parts = [(&pa[..], &a, 0.5), (&pb[..], &b, 0.5)];
        assert_eq!(Joint::of(&parts).window_frames, 4);
        let s = score_captures(&parts).unwrap();
        // Tolerant: the 4 window frames count as right. Outside them class 0 = {a: 4},
        // class 8 = {b: 1, c: 1}, class 2 = {c: 1}: 6 right either way, (6 + 4)/11. A window at
        // the join would forgive frames 4 and 5 as well.
        assert_close(s.tolerant.purity, 10.0 / 11.0);
        assert_close(s.tolerant.hungarian, 10.0 / 11.0);
        assert_eq!((s.frames, s.classes, s.labels), (11, 4, 3));
    }

    #[test]
    fn no_window_at_a_capture_join() {
        // Frame time 0.25 s: half-width 2 frames. Each capture has one label, so neither has a
        // boundary and no frame is in a window: strict and tolerant agree, 7 of 8 frames right.
        let a = labels(&[(0, 4, "a")]);
        let b = labels(&[(0, 4, "b")]);
        let pa = [0, 0, 0, 1];
        let pb = [1, 1, 1, 1];
        let s = score_captures(&[(&pa, &a, 0.25), (&pb, &b, 0.25)]).unwrap();
        assert_metrics(s.strict, 7.0 / 8.0, 7.0 / 8.0, s.strict.nmi);
        assert_eq!(s.tolerant, s.strict);
        // One capture of the same frames would have a window [2, 6) at frame 4, where the
        // mistake is, and forgive it.
        let joined = labels(&[(0, 4, "a"), (4, 8, "b")]);
        let one = score(&[0, 0, 0, 1, 1, 1, 1, 1], &joined, 0.25).unwrap();
        assert_eq!(one.strict, s.strict);
        assert_metrics(one.tolerant, 1.0, 1.0, 1.0);
    }

    #[test]
    fn the_same_label_in_two_captures_is_one_label() {
        // No windows (half-width round(0.25) = 0). The labels come in a different order in each
        // file, so their own indices disagree: `a` is label 1 in A and label 0 in B.
        let a = labels(&[(0, 2, "b"), (2, 4, "a")]);
        let b = labels(&[(0, 4, "a")]);
        let pa = [1, 1, 0, 0];
        let pb = [0, 0, 0, 0];
        let s = score_captures(&[(&pa, &a, 2.0), (&pb, &b, 2.0)]).unwrap();
        assert_eq!((s.frames, s.classes, s.labels), (8, 2, 2));
        assert_metrics(s.strict, 1.0, 1.0, 1.0);
        // Had B's `a` stayed a label of its own, class 0 could map to only one of the two `a`s.
        let apart = labels(&[(0, 4, "a2")]);
        let s = score_captures(&[(&pa, &a, 2.0), (&pb, &apart, 2.0)]).unwrap();
        assert_eq!(s.labels, 3);
        assert_close(s.strict.hungarian, 6.0 / 8.0);
    }

    #[test]
    fn metrics_are_taken_over_all_frames_together() {
        // Each capture alone is perfect, but class 0 is `a` in A and `b` in B: one mapping over
        // both matches only one of them, plus class 1's 2 frames of `b` in A.
        let a = labels(&[(0, 4, "a"), (4, 6, "b")]);
        let b = labels(&[(0, 3, "b")]);
        let pa = [0, 0, 0, 0, 1, 1];
        let pb = [0, 0, 0];
        let one_a = score(&pa, &a, 2.0).unwrap();
        let one_b = score(&pb, &b, 2.0).unwrap();
        assert_metrics(one_a.strict, 1.0, 1.0, 1.0);
        assert_metrics(one_b.strict, 1.0, 1.0, 1.0);
        let s = score_captures(&[(&pa, &a, 2.0), (&pb, &b, 2.0)]).unwrap();
        // Purity: class 0 = {a: 4, b: 3} -> a, class 1 = {b: 2} -> b: 6/9; Hungarian the same.
        assert_close(s.strict.purity, 6.0 / 9.0);
        assert_close(s.strict.hungarian, 6.0 / 9.0);
        let joint = score_joint(&[(&pa, &a, 2.0), (&pb, &b, 2.0)]).unwrap();
        assert_eq!(joint.all, s);
        assert_eq!(joint.captures, vec![one_a, one_b]);
    }

    #[test]
    fn one_part_is_exactly_score() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for (file, frame_time) in [
            ("cmu86/86_01.labels.csv", 1.0 / 120.0),
            ("cmu_exercise/13_29.labels.csv", 1.0 / 120.0),
        ] {
            let l = Labels::load(format!("{DATA}/{file}")).unwrap();
            let truth = frame_truth(&l, frame_time);
            // The truth with a fifth of the frames moved to random classes.
            let predicted: Vec<usize> = truth
                .strict
                .iter()
                .map(|&c| {
                    if rng.random_range(0..5) == 0 {
                        rng.random_range(0..8)
                    } else {
                        c
                    }
                })
                .collect();
            let one = score(&predicted, &l, frame_time).unwrap();
            assert!(one.strict.hungarian < 1.0);
            assert_eq!(
                score_captures(&[(&predicted, &l, frame_time)]).unwrap(),
                one
            );
            let joint = score_joint(&[(&predicted, &l, frame_time)]).unwrap();
            assert_eq!((joint.all, joint.captures), (one, vec![one]));
            assert_eq!((joint.consistency, joint.min_consistency), (vec![], None));
        }
    }

    #[test]
    fn two_real_captures_score_as_their_frames_together() {
        // 86_01 and 13_29 share no label, so a prediction perfect on each is perfect on both,
        // and a wrong frame in one is one wrong frame of the 9171.
        let a = Labels::load(format!("{DATA}/cmu86/86_01.labels.csv")).unwrap();
        let b = Labels::load(format!("{DATA}/cmu_exercise/13_29.labels.csv")).unwrap();
        let ft = 1.0 / 120.0;
        let pa = frame_truth(&a, ft).strict;
        let mut pb: Vec<usize> = frame_truth(&b, ft).strict.iter().map(|c| c + 10).collect();
        let s = score_captures(&[(&pa, &a, ft), (&pb, &b, ft)]).unwrap();
        assert_eq!((s.frames, s.classes, s.labels), (4579 + 4592, 10, 10));
        assert_metrics(s.strict, 1.0, 1.0, 1.0);
        // Frame 0 of 13_29 (JumpJack, outside any window) moved to 86_01's `walk` class.
        pb[0] = 0;
        let s = score_captures(&[(&pa, &a, ft), (&pb, &b, ft)]).unwrap();
        assert_close(s.strict.hungarian, 9170.0 / 9171.0);
        assert_close(s.tolerant.hungarian, 9170.0 / 9171.0);
    }

    #[test]
    fn consistency_uses_the_class_holding_most_of_the_label_overall() {
        // No windows. `a` is in both captures: class 0 holds 3 of its 4 frames in A, class 1 holds
        // 4 of its 6 in B, and overall class 1 has 5 of them against class 0's 4. So A's share is
        // class 1's 1 of 4, not its own majority's 3 of 4. `b` and `c` are in one capture each.
        let a = labels(&[(0, 4, "a"), (4, 6, "b")]);
        let b = labels(&[(0, 6, "a"), (6, 8, "c")]);
        let pa = [0, 0, 1, 0, 2, 2];
        let pb = [1, 1, 0, 1, 1, 7, 2, 2];
        let parts = [(&pa[..], &a, 2.0), (&pb[..], &b, 2.0)];
        let c = cross_capture_consistency(&parts).unwrap();
        let expected = |capture, frames, share| LabelConsistency {
            label: "a".to_owned(),
            capture,
            frames,
            class: 1,
            share,
        };
        assert_eq!(c, vec![expected(0, 4, 0.25), expected(1, 6, 4.0 / 6.0)]);
        assert_eq!(score_joint(&parts).unwrap().min_consistency, Some(0.25));
    }

    #[test]
    fn consistency_ties_and_windows() {
        // `a`'s frames: A has 2 in class 5 and B 2 in class 3, a tie overall that goes to the
        // smaller class value, 3. B's `~t` window (frames 2..4) gives its first frame to `a`,
        // which class 3 holds too.
        let a = labels(&[(0, 2, "a"), (2, 4, "b")]);
        let b = labels(&[(0, 1, "a"), (1, 3, "~t"), (3, 5, "b")]);
        let pa = [5, 5, 6, 6];
        let pb = [3, 3, 6, 6, 6];
        let c = cross_capture_consistency(&[(&pa, &a, 2.0), (&pb, &b, 2.0)]).unwrap();
        let shares: Vec<(&str, usize, usize, usize, f64)> = c
            .iter()
            .map(|c| (c.label.as_str(), c.capture, c.frames, c.class, c.share))
            .collect();
        assert_eq!(
            shares,
            vec![
                ("a", 0, 2, 3, 0.0),
                ("a", 1, 2, 3, 1.0),
                ("b", 0, 2, 6, 1.0),
                ("b", 1, 3, 6, 1.0),
            ]
        );
    }

    #[test]
    fn several_captures_refuse_bad_parts_by_index() {
        let a = labels(&[(0, 2, "a"), (2, 4, "b")]);
        let b = labels(&[(0, 4, "a")]);
        let good = [0, 0, 1, 1];
        let short = [0, 0, 1];
        let err = score_captures(&[(&good, &a, 0.1), (&short, &b, 0.1)]).unwrap_err();
        assert!(
            matches!(
                err,
                LabelsError::InCapture { capture: 1, ref error }
                    if matches!(**error, LabelsError::LengthMismatch { predicted: 3, frames: 4 })
            ),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            "capture 1: the prediction has 3 frames but the labels cover 4"
        );
        for err in [
            cross_capture_consistency(&[(&good, &a, 0.1), (&short, &b, 0.1)]).unwrap_err(),
            score_joint(&[(&good, &a, 0.1), (&short, &b, 0.1)]).unwrap_err(),
        ] {
            assert!(matches!(err, LabelsError::InCapture { capture: 1, .. }));
        }
        let err = score_captures(&[(&good, &a, 0.0), (&good, &b, 0.1)]).unwrap_err();
        assert!(matches!(
            err,
            LabelsError::InCapture { capture: 0, ref error }
                if matches!(**error, LabelsError::BadFrameTime(_))
        ));
        let gap = labels(&[(0, 2, "a"), (3, 4, "b")]);
        let err = score_captures(&[(&good, &a, 0.1), (&good, &gap, 0.1)]).unwrap_err();
        assert!(
            err.to_string().starts_with("capture 1: <labels>: span 1:"),
            "{err}"
        );
        assert!(matches!(score_captures(&[]), Err(LabelsError::NoCaptures)));
        assert!(matches!(score_joint(&[]), Err(LabelsError::NoCaptures)));
        // One part alone keeps `score`'s unwrapped errors only through `score`.
        assert!(matches!(
            score(&short, &b, 0.1),
            Err(LabelsError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn joint_scores_json_keeps_the_one_capture_fields_at_the_top() {
        let a = labels(&[(0, 2, "a"), (2, 4, "b")]);
        let b = labels(&[(0, 4, "a")]);
        let p = [0, 0, 1, 1];
        let joint = score_joint(&[(&p, &a, 2.0), (&p, &b, 2.0)]).unwrap();
        let value = serde_json::to_value(&joint).unwrap();
        assert_eq!(value["frames"], 8);
        assert_eq!(value["strict"]["hungarian"], joint.all.strict.hungarian);
        assert_eq!(value["captures"].as_array().unwrap().len(), 2);
        assert_eq!(value["min_consistency"], 0.5);
        let back: JointScores = serde_json::from_value(value).unwrap();
        assert_eq!(back, joint);
    }

    #[test]
    fn segments_to_frames() {
        assert_eq!(
            frames_from_segments(&[(0, 2, 4), (2, 5, 1), (5, 6, 4)], 6).unwrap(),
            vec![4, 4, 1, 1, 1, 4]
        );
        assert!(matches!(
            frames_from_segments(&[(0, 2, 0), (3, 6, 1)], 6),
            Err(LabelsError::SegmentNotContiguous {
                index: 1,
                expected: 2,
                found: 3
            })
        ));
        assert!(matches!(
            frames_from_segments(&[(0, 2, 0), (2, 2, 1), (2, 6, 1)], 6),
            Err(LabelsError::EmptySegment { index: 1, .. })
        ));
        assert!(matches!(
            frames_from_segments(&[(0, 2, 0)], 6),
            Err(LabelsError::SegmentsCoverage {
                covered: 2,
                frames: 6
            })
        ));
        assert!(matches!(
            frames_from_segments(&[(0, 8, 0)], 6),
            Err(LabelsError::SegmentsCoverage {
                covered: 8,
                frames: 6
            })
        ));
        assert_eq!(frames_from_segments(&[], 0).unwrap(), Vec::<usize>::new());
    }

    #[test]
    fn hungarian_small_cases() {
        // Greedy would take 9 and then 1; the optimum is 8 + 7.
        let counts = vec![vec![9, 8], vec![7, 1]];
        assert_eq!(hungarian_max(&counts), vec![Some(1), Some(0)]);
        // More rows than columns: the weakest row is left out.
        let counts = vec![vec![1, 0], vec![5, 4], vec![0, 6]];
        assert_eq!(hungarian_max(&counts), vec![None, Some(0), Some(1)]);
        // More columns than rows.
        let counts = vec![vec![1, 3, 2]];
        assert_eq!(hungarian_max(&counts), vec![Some(1)]);
        // Rows of different lengths: the missing entries count as 0.
        let counts = vec![vec![2], vec![1, 5]];
        assert_eq!(hungarian_max(&counts), vec![Some(0), Some(1)]);
        assert_eq!(hungarian_max(&[]), Vec::<Option<usize>>::new());
        assert_eq!(hungarian_max(&[vec![], vec![]]), vec![None, None]);
    }

    /// Most frames matched by any assignment of exactly `min(rows, cols)` pairs, trying them all.
    fn brute_force(counts: &[Vec<usize>], row: usize, used: &mut Vec<bool>, skips: usize) -> usize {
        if row == counts.len() {
            return 0;
        }
        let mut best = 0;
        if skips > 0 {
            best = brute_force(counts, row + 1, used, skips - 1);
        }
        for col in 0..used.len() {
            if !used[col] {
                used[col] = true;
                let total = counts[row][col] + brute_force(counts, row + 1, used, skips);
                best = best.max(total);
                used[col] = false;
            }
        }
        best
    }

    #[test]
    fn hungarian_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(86);
        for trial in 0..400 {
            let rows = rng.random_range(1..=6);
            let cols = rng.random_range(1..=6);
            let counts: Vec<Vec<usize>> = (0..rows)
                .map(|_| {
                    (0..cols)
                        .map(|_| {
                            // Small counts make ties common; half the trials use counts as large
                            // as a real capture's, where ties are rare.
                            if trial % 2 == 0 {
                                rng.random_range(0..4)
                            } else {
                                rng.random_range(0..20_000)
                            }
                        })
                        .collect()
                })
                .collect();
            let assignment = hungarian_max(&counts);
            assert_eq!(assignment.len(), rows);
            let assigned: Vec<usize> = assignment.iter().flatten().copied().collect();
            assert_eq!(assigned.len(), rows.min(cols));
            let mut distinct = assigned.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(distinct.len(), assigned.len(), "columns used twice");
            let total: usize = assignment
                .iter()
                .enumerate()
                .filter_map(|(r, c)| c.map(|c| counts[r][c]))
                .sum();
            let best = brute_force(&counts, 0, &mut vec![false; cols], rows - rows.min(cols));
            assert_eq!(total, best, "trial {trial}: {counts:?}");
        }
    }
}
