//! Label files (`*.labels.csv`): reading, checking and writing the ground truth of a capture.
//! See the [module docs](crate::eval) for the file form and what its `~` windows mean.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The header line every label file starts with.
const HEADER: &str = "start_frame,end_frame,label";

/// Name used for the source of labels built in memory rather than parsed from a file.
const IN_MEMORY: &str = "<labels>";

/// The largest label file [`Labels::load`] reads, in bytes (64 MiB, a million spans and more); a
/// larger one is refused by its size, unread.
pub const MAX_LABELS_BYTES: u64 = 64 * 1024 * 1024;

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
/// [`Labels::parse`] guarantees these; [`score`](crate::eval::score) checks them again because the fields are public:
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
    /// The label file could not be read: a directory, a device, larger than
    /// [`MAX_LABELS_BYTES`], or an operating-system error.
    #[error("cannot read label file {cause}")]
    Io {
        /// The file's path.
        path: PathBuf,
        /// The cause, which names the path (in the message, not a `source`: see
        /// [`crate::files`]).
        cause: crate::files::ReadError,
    },
    /// The label file is not UTF-8 text.
    #[error("{}:{line}: not UTF-8 text (byte {offset}, column {column})", path.display())]
    NotUtf8 {
        /// The file's path.
        path: PathBuf,
        /// The 0-based offset of the first bad byte.
        offset: usize,
        /// Its line, from 1.
        line: usize,
        /// Its column in bytes, from 1.
        column: usize,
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
    /// One capture of several is wrong: `capture` is its 0-based index among the parts scored
    /// together, `error` what is wrong with it.
    #[error("capture {capture}: {error}")]
    InCapture {
        /// 0-based index of the capture.
        capture: usize,
        /// What is wrong with it.
        error: Box<LabelsError>,
    },
    /// Several captures were to be scored together, but there were none.
    #[error("there are no captures to score")]
    NoCaptures,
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
                found: crate::files::excerpt(header, 80),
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
                    text: crate::files::excerpt(text, 80),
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
        let bytes =
            crate::files::read_capped(path, MAX_LABELS_BYTES, &|_| {}).map_err(|cause| {
                LabelsError::Io {
                    path: path.to_owned(),
                    cause,
                }
            })?;
        let text = crate::files::utf8_text(bytes).map_err(|bad| LabelsError::NotUtf8 {
            path: path.to_owned(),
            offset: bad.offset,
            line: bad.line,
            column: bad.column,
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
    pub(crate) fn check(&self) -> Result<(), LabelsError> {
        if self.spans.is_empty() {
            return Err(LabelsError::Empty);
        }
        check_spans(&self.spans)
            .map_err(|(index, problem)| LabelsError::InvalidSpan { index, problem })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::test_support::{DATA, labels};

    #[test]
    fn a_file_that_is_not_utf8_is_refused_by_line_and_column() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("l.csv");
        std::fs::write(&path, b"start_frame,end_frame,label\n0,10,a\xff\n").unwrap();
        let e = Labels::load(&path).unwrap_err().to_string();
        assert!(
            e.ends_with("l.csv:2: not UTF-8 text (byte 34, column 7)"),
            "{e}"
        );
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
        for folder in ["cmu86", "cmu_exercise"] {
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
        assert_eq!(checked, 1 + 3);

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
