//! Scoring a per-frame classification against ground-truth label files.
//!
//! This module implements the section "Label files and scores" of `shared/data/README.md`:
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
//! The assignment solver is the shortest-augmenting-path form of the Hungarian method with row and
//! column potentials (Kuhn 1955; Munkres 1957; the O(n³) organisation of Jonker and Volgenant,
//! "A shortest augmenting path algorithm for dense and sparse linear assignment problems",
//! Computing 38 (1987)), written here from those descriptions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The header line every label file starts with.
const HEADER: &str = "start_frame,end_frame,label";

/// Half-width of the implicit window around each interior boundary, in seconds.
const IMPLICIT_WINDOW_HALF_SECS: f64 = 0.5;

/// Name used for the source of labels built in memory rather than parsed from a file.
const IN_MEMORY: &str = "<labels>";

/// One labelled run of frames.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LabelSpan {
    /// First frame of the span, 0-based.
    pub start_frame: usize,
    /// One past the last frame of the span (end exclusive).
    pub end_frame: usize,
    /// The label; one starting with `~` marks a window around a boundary.
    pub label: String,
}

impl LabelSpan {
    /// Whether this span is a `~` window rather than an ordinary label.
    pub fn is_window(&self) -> bool {
        is_window_label(&self.label)
    }

    /// Number of frames in the span.
    pub fn length_frames(&self) -> usize {
        self.end_frame.saturating_sub(self.start_frame)
    }
}

/// The ground truth of one capture: labelled spans covering every frame.
///
/// # Invariants
///
/// [`Labels::parse`] guarantees these; [`score`] checks them again because the fields are public:
/// - there is at least one span;
/// - the first span starts at frame 0 and each span starts where the previous one ends;
/// - every span is non-empty and has a non-empty label;
/// - a `~` span has an ordinary (non-`~`) span on each side, so it is neither first nor last and
///   never next to another `~` span.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Labels {
    /// The spans in frame order.
    pub spans: Vec<LabelSpan>,
}

/// What is wrong with one span of a [`Labels`], independent of where it came from.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SpanProblem {
    /// The span does not start where the previous one ended (or at 0 for the first).
    #[error(
        "span starts at frame {found} but must start at frame {expected} (spans are contiguous from 0)"
    )]
    NotContiguous {
        /// The frame it should start at.
        expected: usize,
        /// The frame it starts at.
        found: usize,
    },
    /// The span has no frames, or ends before it starts.
    #[error("span {start_frame}..{end_frame} is empty (the end frame is exclusive)")]
    Empty {
        /// Its start frame.
        start_frame: usize,
        /// Its end frame.
        end_frame: usize,
    },
    /// The label text is empty.
    #[error("the label is empty")]
    EmptyLabel,
    /// A `~` window lacks an ordinary label on one of its sides.
    #[error(
        "window `{label}` needs an ordinary label on each side (not first, last, or next to another window)"
    )]
    UnboundedWindow {
        /// The window's label.
        label: String,
    },
}

/// Errors in reading label files and in scoring against them.
#[derive(Debug, Error)]
pub enum LabelsError {
    /// The label file could not be read.
    #[error("cannot read label file {}: {source}", path.display())]
    Io {
        /// The file's path.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The first line is not the header `start_frame,end_frame,label`.
    #[error("{file}, line {line}: expected the header `{HEADER}`, found `{found}`")]
    MissingHeader {
        /// The file the labels come from.
        file: String,
        /// 1-based line number.
        line: usize,
        /// The text found instead.
        found: String,
    },
    /// A line does not have exactly three comma-separated fields.
    #[error("{file}, line {line}: expected 3 comma-separated fields, found {found}")]
    FieldCount {
        /// The file the labels come from.
        file: String,
        /// 1-based line number.
        line: usize,
        /// The number of fields found.
        found: usize,
    },
    /// A frame field is not a non-negative integer.
    #[error("{file}, line {line}: {field} `{text}` is not a non-negative integer")]
    BadFrame {
        /// The file the labels come from.
        file: String,
        /// 1-based line number.
        line: usize,
        /// Which field: `start_frame` or `end_frame`.
        field: &'static str,
        /// The text of the field.
        text: String,
    },
    /// A span breaks one of the [`Labels`] invariants.
    #[error("{file}, line {line}: {problem}")]
    Span {
        /// The file the labels come from.
        file: String,
        /// 1-based line number of the span.
        line: usize,
        /// What is wrong.
        problem: SpanProblem,
    },
    /// The file has a header but no spans.
    #[error("{file}: no spans after the header")]
    NoSpans {
        /// The file the labels come from.
        file: String,
    },
    /// Labels built in memory (not parsed) break an invariant; `index` counts spans from 0.
    #[error("{IN_MEMORY}: span {index}: {problem}")]
    InvalidSpan {
        /// 0-based index of the span.
        index: usize,
        /// What is wrong.
        problem: SpanProblem,
    },
    /// Labels built in memory have no spans.
    #[error("{IN_MEMORY}: there are no spans")]
    Empty,
    /// The prediction does not have one class per labelled frame.
    #[error("the prediction has {predicted} frames but the labels cover {frames}")]
    LengthMismatch {
        /// Frames in the prediction.
        predicted: usize,
        /// Frames in the labels.
        frames: usize,
    },
    /// The frame time is not a positive finite number of seconds.
    #[error("frame time {0} s is not a positive finite number")]
    BadFrameTime(f64),
    /// A segment does not start where the previous one ended (or at 0 for the first).
    #[error("segment {index} starts at frame {found} but must start at frame {expected}")]
    SegmentNotContiguous {
        /// 0-based index of the segment.
        index: usize,
        /// The frame it should start at.
        expected: usize,
        /// The frame it starts at.
        found: usize,
    },
    /// A segment has no frames or ends before it starts.
    #[error("segment {index} ({start_frame}..{end_frame}) is empty")]
    EmptySegment {
        /// 0-based index of the segment.
        index: usize,
        /// Its start frame.
        start_frame: usize,
        /// Its end frame.
        end_frame: usize,
    },
    /// The segments do not end exactly at the last frame.
    #[error("the segments cover frames 0..{covered} but the capture has {frames} frames")]
    SegmentsCoverage {
        /// One past the last frame covered.
        covered: usize,
        /// Frames in the capture.
        frames: usize,
    },
}

/// Whether a label names a `~` window.
fn is_window_label(label: &str) -> bool {
    label.starts_with('~')
}

/// Checks the [`Labels`] invariants, returning the index of the first bad span and its problem.
fn check_spans(spans: &[LabelSpan]) -> Result<(), (usize, SpanProblem)> {
    let mut expected = 0;
    for (index, span) in spans.iter().enumerate() {
        if span.start_frame != expected {
            return Err((
                index,
                SpanProblem::NotContiguous {
                    expected,
                    found: span.start_frame,
                },
            ));
        }
        if span.end_frame <= span.start_frame {
            return Err((
                index,
                SpanProblem::Empty {
                    start_frame: span.start_frame,
                    end_frame: span.end_frame,
                },
            ));
        }
        if span.label.is_empty() {
            return Err((index, SpanProblem::EmptyLabel));
        }
        if span.is_window() {
            // A window sits between two ordinary spans: the span before it and the span after it
            // must both exist and not be windows themselves.
            let before_ok = index > 0 && !spans[index - 1].is_window();
            let after_ok = spans.get(index + 1).is_some_and(|next| !next.is_window());
            if !before_ok || !after_ok {
                return Err((
                    index,
                    SpanProblem::UnboundedWindow {
                        label: span.label.clone(),
                    },
                ));
            }
        }
        expected = span.end_frame;
    }
    Ok(())
}

impl Labels {
    /// Parses the text of a `*.labels.csv` file.
    ///
    /// `source` names the file in error messages. The first line must be the header
    /// `start_frame,end_frame,label`; each further line is one span. Whitespace around fields and
    /// `\r\n` line endings are accepted, and blank lines are skipped (line numbers in errors still
    /// count them). Labels cannot contain commas: there is no quoting.
    pub fn parse(text: &str, source: &str) -> Result<Labels, LabelsError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, line)| (i + 1, line.trim()));
        let header = lines.next().map(|(_, line)| line).unwrap_or("");
        if header != HEADER {
            return Err(LabelsError::MissingHeader {
                file: source.to_owned(),
                line: 1,
                found: header.to_owned(),
            });
        }

        let mut spans = Vec::new();
        let mut line_numbers = Vec::new();
        for (line, content) in lines {
            if content.is_empty() {
                continue;
            }
            let fields: Vec<&str> = content.split(',').map(str::trim).collect();
            let [start, end, label] = fields[..] else {
                return Err(LabelsError::FieldCount {
                    file: source.to_owned(),
                    line,
                    found: fields.len(),
                });
            };
            let frame = |field: &'static str, text: &str| {
                text.parse::<usize>().map_err(|_| LabelsError::BadFrame {
                    file: source.to_owned(),
                    line,
                    field,
                    text: text.to_owned(),
                })
            };
            spans.push(LabelSpan {
                start_frame: frame("start_frame", start)?,
                end_frame: frame("end_frame", end)?,
                label: label.to_owned(),
            });
            line_numbers.push(line);
        }

        if spans.is_empty() {
            return Err(LabelsError::NoSpans {
                file: source.to_owned(),
            });
        }
        check_spans(&spans).map_err(|(index, problem)| LabelsError::Span {
            file: source.to_owned(),
            line: line_numbers[index],
            problem,
        })?;
        Ok(Labels { spans })
    }

    /// Reads and parses a `*.labels.csv` file; errors name the file by its path.
    pub fn load(path: impl AsRef<Path>) -> Result<Labels, LabelsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| LabelsError::Io {
            path: path.to_owned(),
            source,
        })?;
        Labels::parse(&text, &path.display().to_string())
    }

    /// Writes the labels in the file form that [`Labels::parse`] reads, with `\n` line endings.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(HEADER.len() + 1 + 24 * self.spans.len());
        out.push_str(HEADER);
        out.push('\n');
        for span in &self.spans {
            out.push_str(&format!(
                "{},{},{}\n",
                span.start_frame, span.end_frame, span.label
            ));
        }
        out
    }

    /// Number of frames covered: the end of the last span (0 when there are no spans).
    pub fn frames(&self) -> usize {
        self.spans.last().map_or(0, |span| span.end_frame)
    }

    /// The distinct ordinary labels in order of first appearance; `~` windows are not labels.
    pub fn label_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for span in &self.spans {
            if !span.is_window() && !names.contains(&span.label) {
                names.push(span.label.clone());
            }
        }
        names
    }

    /// "The number of labels": distinct ordinary labels, not counting `~` windows.
    pub fn num_labels(&self) -> usize {
        self.label_names().len()
    }

    /// Checks the invariants of labels that may have been built in memory.
    fn check(&self) -> Result<(), LabelsError> {
        if self.spans.is_empty() {
            return Err(LabelsError::Empty);
        }
        check_spans(&self.spans)
            .map_err(|(index, problem)| LabelsError::InvalidSpan { index, problem })
    }
}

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
    let profit: Vec<Vec<f64>> = counts
        .iter()
        .map(|row| row.iter().map(|&n| n as f64).collect())
        .collect();
    let matched: usize = hungarian_max(&profit)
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

    // Dense class indices in increasing order of the predicted values.
    let class_index: BTreeMap<usize, usize> = {
        let mut map = BTreeMap::new();
        for &class in predicted {
            map.insert(class, 0);
        }
        for (dense, slot) in map.values_mut().enumerate() {
            *slot = dense;
        }
        map
    };
    let classes: Vec<usize> = predicted
        .iter()
        .map(|class| class_index.get(class).copied().unwrap_or(0))
        .collect();
    let num_classes = class_index.len();
    let num_labels = labels.num_labels();
    let truth = frame_truth(labels, frame_time_secs);

    let mut strict_counts = vec![vec![0usize; num_labels]; num_classes];
    let mut tolerant_counts = vec![vec![0usize; num_labels]; num_classes];
    let mut window_frames = 0;
    for ((&class, &label), &in_window) in classes.iter().zip(&truth.strict).zip(&truth.window) {
        strict_counts[class][label] += 1;
        if in_window {
            window_frames += 1;
        } else {
            tolerant_counts[class][label] += 1;
        }
    }

    Ok(Scores {
        strict: metrics(&strict_counts, 0, frames),
        tolerant: metrics(&tolerant_counts, window_frames, frames),
        frames,
        classes: num_classes,
        labels: num_labels,
    })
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

/// Maximum-profit assignment of rows to columns (Kuhn–Munkres), for any rectangular matrix.
///
/// Returns, for each row, the column it is assigned to. Exactly `min(rows, columns)` rows are
/// assigned, each to a different column, so that the sum of their profits is as large as possible;
/// when there are more rows than columns the rest get `None`. Rows may differ in length: the matrix
/// has as many columns as its longest row, and missing or non-finite entries count as profit 0.
/// Runs in O(n² m) time for n = min(rows, columns) and m = max(rows, columns).
pub fn hungarian_max(profit: &[Vec<f64>]) -> Vec<Option<usize>> {
    let rows = profit.len();
    let cols = profit.iter().map(Vec::len).max().unwrap_or(0);
    let entry = |r: usize, c: usize| {
        profit
            .get(r)
            .and_then(|row| row.get(c))
            .copied()
            .filter(|p| p.is_finite())
            .unwrap_or(0.0)
    };
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    if rows <= cols {
        // Maximising profit is minimising its negation.
        let cost: Vec<Vec<f64>> = (0..rows)
            .map(|r| (0..cols).map(|c| -entry(r, c)).collect())
            .collect();
        min_cost_assignment(&cost).into_iter().map(Some).collect()
    } else {
        // Solve the transposed problem (columns as rows) and invert the assignment.
        let cost: Vec<Vec<f64>> = (0..cols)
            .map(|c| (0..rows).map(|r| -entry(r, c)).collect())
            .collect();
        let mut out = vec![None; rows];
        for (c, r) in min_cost_assignment(&cost).into_iter().enumerate() {
            if let Some(slot) = out.get_mut(r) {
                *slot = Some(c);
            }
        }
        out
    }
}

/// Minimum-cost assignment of every row of an `n x m` matrix (`n <= m`, all rows of length `m`,
/// finite entries) to distinct columns; returns each row's column.
///
/// Rows are added one at a time; each addition grows a shortest-path tree over the columns with
/// reduced costs `cost[i][j] - u[i] - v[j]` (Dijkstra on non-negative reduced costs), then flips
/// the augmenting path it finds. The potentials `u`, `v` stay dual-feasible throughout, which is
/// what makes the final assignment optimal. Index 0 of the column arrays is a virtual column that
/// holds the row being inserted; real columns are `1..=m`, real rows `1..=n`.
fn min_cost_assignment(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    let m = cost.first().map_or(0, Vec::len);
    let c = |i: usize, j: usize| cost[i - 1][j - 1];
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    // row_of[j]: the row assigned to column j (0 = none); way[j]: previous column on the path.
    let mut row_of = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];

    for i in 1..=n {
        row_of[0] = i;
        let mut j0 = 0;
        let mut min_reduced = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if used[j] {
                    continue;
                }
                let reduced = c(i0, j) - u[i0] - v[j];
                if reduced < min_reduced[j] {
                    min_reduced[j] = reduced;
                    way[j] = j0;
                }
                if min_reduced[j] < delta {
                    delta = min_reduced[j];
                    j1 = j;
                }
            }
            if j1 == 0 {
                // Unreachable with n <= m and finite costs: there is always a free column left.
                break;
            }
            for j in 0..=m {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_reduced[j] -= delta;
                }
            }
            j0 = j1;
            if row_of[j0] == 0 {
                break;
            }
        }
        // Flip the augmenting path back to the virtual column.
        while j0 != 0 {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
        }
    }

    let mut col_of = vec![0usize; n];
    for (j, &row) in row_of.iter().enumerate().skip(1) {
        if let Some(slot) = row.checked_sub(1).and_then(|r| col_of.get_mut(r)) {
            *slot = j - 1;
        }
    }
    col_of
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data");

    fn labels(spans: &[(usize, usize, &str)]) -> Labels {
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
    fn parse_and_round_trip() {
        let text = "start_frame,end_frame,label\r\n0, 4 ,a\r\n4,8,~transition\r\n\r\n8,12,b\r\n";
        let parsed = Labels::parse(text, "t.csv").unwrap();
        assert_eq!(
            parsed,
            labels(&[(0, 4, "a"), (4, 8, "~transition"), (8, 12, "b")])
        );
        assert_eq!(parsed.frames(), 12);
        assert_eq!(parsed.label_names(), vec!["a", "b"]);
        assert_eq!(parsed.num_labels(), 2);
        assert_eq!(
            parsed.to_csv(),
            "start_frame,end_frame,label\n0,4,a\n4,8,~transition\n8,12,b\n"
        );
        assert_eq!(Labels::parse(&parsed.to_csv(), "again").unwrap(), parsed);
    }

    #[test]
    fn label_names_are_distinct_in_first_appearance_order() {
        let l = labels(&[(0, 2, "walk"), (2, 3, "~t"), (3, 5, "jump"), (5, 6, "walk")]);
        assert_eq!(l.label_names(), vec!["walk", "jump"]);
        assert_eq!(l.num_labels(), 2);
    }

    #[test]
    fn parse_errors_name_file_and_line() {
        let cases: [(&str, usize); 9] = [
            ("start,end,label\n0,4,a\n", 1),
            ("", 1),
            ("start_frame,end_frame,label\n0,4\n", 2),
            ("start_frame,end_frame,label\n0,4,a\n4,x,b\n", 3),
            ("start_frame,end_frame,label\n0,4,a\n\n5,8,b\n", 4),
            ("start_frame,end_frame,label\n1,4,a\n", 2),
            ("start_frame,end_frame,label\n0,4,a\n4,4,b\n", 3),
            ("start_frame,end_frame,label\n0,4,a\n4,6,~transition\n", 3),
            (
                "start_frame,end_frame,label\n0,4,a\n4,6,~t\n6,7,~t\n7,9,b\n",
                3,
            ),
        ];
        for (text, line) in cases {
            let err = Labels::parse(text, "f.labels.csv").unwrap_err();
            let message = err.to_string();
            assert!(
                message.starts_with(&format!("f.labels.csv, line {line}:")),
                "{text:?} gave {message}"
            );
        }
        let err = Labels::parse("frame,label\n", "h.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "h.csv, line 1: expected the header `start_frame,end_frame,label`, found `frame,label`"
        );
        let err = Labels::parse("start_frame,end_frame,label\n", "g.csv").unwrap_err();
        assert!(matches!(err, LabelsError::NoSpans { ref file } if file == "g.csv"));
        let err = Labels::parse("start_frame,end_frame,label\n0,4,a\n5,8,b\n", "g").unwrap_err();
        assert!(matches!(
            err,
            LabelsError::Span {
                line: 3,
                problem: SpanProblem::NotContiguous {
                    expected: 4,
                    found: 5
                },
                ..
            }
        ));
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
        let profit = vec![vec![9.0, 8.0], vec![7.0, 1.0]];
        assert_eq!(hungarian_max(&profit), vec![Some(1), Some(0)]);
        // More rows than columns: the weakest row is left out.
        let profit = vec![vec![1.0, 0.0], vec![5.0, 4.0], vec![0.0, 6.0]];
        assert_eq!(hungarian_max(&profit), vec![None, Some(0), Some(1)]);
        // More columns than rows.
        let profit = vec![vec![1.0, 3.0, 2.0]];
        assert_eq!(hungarian_max(&profit), vec![Some(1)]);
        assert_eq!(hungarian_max(&[]), Vec::<Option<usize>>::new());
        assert_eq!(hungarian_max(&[vec![], vec![]]), vec![None, None]);
    }

    /// Best total profit over all assignments of exactly `min(rows, cols)` pairs.
    fn brute_force(profit: &[Vec<f64>], row: usize, used: &mut Vec<bool>, skips: usize) -> f64 {
        if row == profit.len() {
            return 0.0;
        }
        let mut best = f64::NEG_INFINITY;
        if skips > 0 {
            best = brute_force(profit, row + 1, used, skips - 1);
        }
        for col in 0..used.len() {
            if !used[col] {
                used[col] = true;
                let total = profit[row][col] + brute_force(profit, row + 1, used, skips);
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
            let profit: Vec<Vec<f64>> = (0..rows)
                .map(|_| {
                    (0..cols)
                        .map(|_| {
                            // Small integers make ties common; half the trials use real values,
                            // including negative ones.
                            if trial % 2 == 0 {
                                f64::from(rng.random_range(0..4u8))
                            } else {
                                rng.random_range(-10.0..10.0)
                            }
                        })
                        .collect()
                })
                .collect();
            let assignment = hungarian_max(&profit);
            assert_eq!(assignment.len(), rows);
            let assigned: Vec<usize> = assignment.iter().flatten().copied().collect();
            assert_eq!(assigned.len(), rows.min(cols));
            let mut distinct = assigned.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(distinct.len(), assigned.len(), "columns used twice");
            let total: f64 = assignment
                .iter()
                .enumerate()
                .filter_map(|(r, c)| c.map(|c| profit[r][c]))
                .sum();
            let best = brute_force(&profit, 0, &mut vec![false; cols], rows - rows.min(cols));
            assert!(
                (total - best).abs() < 1e-9,
                "trial {trial}: {total} vs {best} for {profit:?}"
            );
        }
    }

    /// The frame count from a BVH file's `Frames:` line (space or tab after the colon).
    fn bvh_frames(path: &Path) -> usize {
        let text = std::fs::read_to_string(path).unwrap();
        let line = text
            .lines()
            .find_map(|line| line.trim().strip_prefix("Frames:"))
            .unwrap();
        line.trim().parse().unwrap()
    }

    #[test]
    fn real_label_files_parse_and_span_their_captures() {
        let mut checked = 0;
        for folder in ["cmu86", "cmu_exercise", "bandai"] {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(format!("{DATA}/{folder}"))
                .unwrap()
                .map(|entry| entry.unwrap().path())
                .filter(|path| path.to_string_lossy().ends_with(".labels.csv"))
                .collect();
            entries.sort();
            assert!(!entries.is_empty(), "no label files in {folder}");
            for path in entries {
                let l = Labels::load(&path).unwrap();
                let name = path.to_string_lossy();
                let bvh = PathBuf::from(name.replace(".labels.csv", ".bvh"));
                assert_eq!(l.frames(), bvh_frames(&bvh), "{name}");
                assert_eq!(Labels::parse(&l.to_csv(), &name).unwrap(), l);
                checked += 1;
            }
        }
        assert_eq!(checked, 1 + 3 + 19);

        let l = Labels::load(format!("{DATA}/cmu86/86_01.labels.csv")).unwrap();
        assert_eq!(l.label_names(), vec!["walk", "jump", "punch", "leg_kick"]);
        assert_eq!(l.spans.iter().filter(|s| s.is_window()).count(), 6);
    }

    #[test]
    fn load_error_names_the_path() {
        let err = Labels::load(format!("{DATA}/no_such.labels.csv")).unwrap_err();
        assert!(matches!(err, LabelsError::Io { .. }));
        assert!(err.to_string().contains("no_such.labels.csv"));
    }
}
