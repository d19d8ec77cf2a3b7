//! The versioned JSON form of a classification (`repertoire.classification/1`), written by
//! `repertoire classify --json` and read by `repertoire eval`, the app and the tests.
//!
//! Segments are in source frames, 0-based, end exclusive, and cover the capture without gaps.
//! `medoid_segment` and `members` index `segments`; members include the medoid. Class ids are
//! numbered by first appearance in time.

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::analysis::Prepared;
use crate::analysis::ga::{GenerationReport, StopReason};
use crate::analysis::sweep::{RunResult, SweepPoint};
use crate::motion::Motion;

/// The schema tag of this version.
pub const SCHEMA: &str = "repertoire.classification/1";

/// The capture a classification was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureInfo {
    /// The path as given.
    pub path: String,
    /// Source frames.
    pub frames: usize,
    /// Source seconds per frame.
    pub frame_time_secs: f64,
}

impl CaptureInfo {
    /// The capture `motion`, read from `path`.
    pub fn of(path: &Path, motion: &Motion) -> Self {
        Self {
            path: path.display().to_string(),
            frames: motion.len_frames(),
            frame_time_secs: motion.frame_time_secs(),
        }
    }
}

/// One segment of the result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SegmentOut {
    /// First source frame.
    pub start_frame: usize,
    /// One past the last source frame.
    pub end_frame: usize,
    /// Class id.
    pub class: usize,
}

/// One class of the result.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassOut {
    /// Class id, by first appearance in time.
    pub id: usize,
    /// Index into `segments` of the class's medoid.
    pub medoid_segment: usize,
    /// Indices into `segments` of every member, the medoid included, in time order.
    pub members: Vec<usize>,
}

/// One generation of the chosen run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryOut {
    /// Generation number (0 is the initial population).
    pub generation: usize,
    /// Best fitness so far.
    pub best_fitness: f64,
    /// Mean fitness of the generation.
    pub mean_fitness: f64,
}

impl From<&GenerationReport> for HistoryOut {
    fn from(r: &GenerationReport) -> Self {
        Self {
            generation: r.generation,
            best_fitness: r.best_fitness,
            mean_fitness: r.mean_fitness,
        }
    }
}

/// A whole classification result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The capture.
    pub capture: CaptureInfo,
    /// Every option the run used, echoed.
    pub params: serde_json::Value,
    /// The chosen number of classes.
    pub k: usize,
    /// The objective of the mode that ran (Eq. 5 for the faithful mode).
    pub fitness: f64,
    /// Eq. 3.
    pub compression: f64,
    /// Eq. 4.
    pub reconstruction_error: f64,
    /// Why the chosen run stopped: `generations`, `stalled`, or `baseline` (no search).
    pub stop_reason: String,
    /// The segments, in time order.
    pub segments: Vec<SegmentOut>,
    /// The classes, by id.
    pub classes: Vec<ClassOut>,
    /// Best fitness per K swept (one point when K was given).
    pub sweep: Vec<SweepPoint>,
    /// Best and mean fitness per generation of the chosen run.
    pub history: Vec<HistoryOut>,
}

/// Errors reading a classification.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The JSON is malformed or not a classification.
    #[error("{path}:{line}:{column}: {message}")]
    Json {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The schema tag is not one this version reads.
    #[error("{path}: schema {found:?} is not {SCHEMA:?}")]
    Schema {
        /// The file.
        path: String,
        /// The tag found.
        found: String,
    },
    /// The classes do not match the segments.
    #[error("{path}: {message}")]
    Classes {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The segments do not tile the capture.
    #[error("{path}: segment {index} does not continue the previous one or the capture's frames")]
    Gap {
        /// The file.
        path: String,
        /// The offending segment.
        index: usize,
    },
}

impl Classification {
    /// Builds the result of `run` on a prepared capture, mapping analysis frames back to source
    /// frames and numbering classes by first appearance.
    pub fn new(
        capture: CaptureInfo,
        prepared: &Prepared,
        run: &RunResult,
        sweep: Vec<SweepPoint>,
        params: serde_json::Value,
    ) -> Self {
        let eval = &run.best;
        // Cluster index -> class id, by first appearance in time.
        let mut id_of = vec![usize::MAX; eval.medoids.len()];
        let mut next = 0;
        for &c in &eval.assignment {
            if id_of[c] == usize::MAX {
                id_of[c] = next;
                next += 1;
            }
        }
        let segments: Vec<SegmentOut> = eval
            .segments
            .iter()
            .zip(&eval.assignment)
            .map(|(s, &c)| SegmentOut {
                start_frame: prepared.source_frame(s.start_frame),
                end_frame: prepared.source_frame(s.end_frame),
                class: id_of[c],
            })
            .collect();
        let mut classes: Vec<ClassOut> = (0..eval.medoids.len())
            .filter(|&c| id_of[c] != usize::MAX)
            .map(|c| ClassOut {
                id: id_of[c],
                medoid_segment: eval.medoids[c],
                members: (0..segments.len())
                    .filter(|&i| eval.assignment[i] == c)
                    .collect(),
            })
            .collect();
        classes.sort_by_key(|c| c.id);
        Self {
            schema: SCHEMA.to_string(),
            capture,
            params,
            k: run.k,
            fitness: eval.fitness,
            compression: eval.compression,
            reconstruction_error: eval.reconstruction_error,
            stop_reason: match run.stop_reason {
                Some(StopReason::Generations) => "generations",
                Some(StopReason::Stalled) => "stalled",
                None => "baseline",
            }
            .to_string(),
            segments,
            classes,
            sweep,
            history: run.history.iter().map(HistoryOut::from).collect(),
        }
    }

    /// Whether this is a best-so-far classification of a search still running.
    pub fn is_running(&self) -> bool {
        self.stop_reason == "running"
    }

    /// How the run chose K, when the file says so.
    pub fn k_select(&self) -> Option<crate::analysis::sweep::KSelection> {
        serde_json::from_value(self.params["k_select"].clone()).ok()
    }

    /// The seconds of capture a class covers, all its members together; 0 for no such class.
    pub fn class_secs(&self, class: usize) -> f64 {
        self.classes.get(class).map_or(0.0, |cl| {
            let frames: usize = cl
                .members
                .iter()
                .map(|&i| self.segments[i].end_frame - self.segments[i].start_frame)
                .sum();
            frames as f64 * self.capture.frame_time_secs
        })
    }

    /// The class of every source frame.
    pub fn frame_classes(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.capture.frames);
        for s in &self.segments {
            out.extend(std::iter::repeat_n(s.class, s.end_frame - s.start_frame));
        }
        out
    }

    /// Reads and checks a classification file.
    pub fn load(path: &Path) -> Result<Self, ReportError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            path: name.clone(),
            source,
        })?;
        Self::parse(&text, &name)
    }

    /// Parses and checks a classification; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, ReportError> {
        let c: Self = serde_json::from_str(text).map_err(|e| ReportError::Json {
            path: source.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        if c.schema != SCHEMA {
            return Err(ReportError::Schema {
                path: source.to_string(),
                found: c.schema,
            });
        }
        c.check_segments().map_err(|index| ReportError::Gap {
            path: source.to_string(),
            index,
        })?;
        c.check_classes().map_err(|message| ReportError::Classes {
            path: source.to_string(),
            message,
        })?;
        Ok(c)
    }

    /// Checks that the segments tile the capture, each non-empty and continuing the one before;
    /// the error is the index of the first that does not (`segments.len()` when they stop short
    /// of the capture's end).
    pub fn check_segments(&self) -> Result<(), usize> {
        let mut at = 0;
        for (index, s) in self.segments.iter().enumerate() {
            if s.start_frame != at || s.end_frame <= s.start_frame {
                return Err(index);
            }
            at = s.end_frame;
        }
        if at != self.capture.frames {
            return Err(self.segments.len());
        }
        Ok(())
    }

    /// Checks that every class id, medoid and member index points where it should: class `i`
    /// has id `i`, its medoid is one of its members, members index `segments` and each segment
    /// belongs to exactly the class it names.
    pub fn check_classes(&self) -> Result<(), String> {
        let n = self.segments.len();
        for (i, class) in self.classes.iter().enumerate() {
            if class.id != i {
                return Err(format!("class {i} has id {}", class.id));
            }
            if let Some(&bad) = class.members.iter().find(|&&m| m >= n) {
                return Err(format!("class {i} lists segment {bad} of {n}"));
            }
            if !class.members.contains(&class.medoid_segment) {
                return Err(format!(
                    "class {i}'s medoid, segment {}, is not one of its members",
                    class.medoid_segment
                ));
            }
            if let Some(&m) = class.members.iter().find(|&&m| self.segments[m].class != i) {
                return Err(format!(
                    "segment {m} is listed in class {i} but names another"
                ));
            }
        }
        if let Some((index, s)) = self
            .segments
            .iter()
            .enumerate()
            .find(|(_, s)| s.class >= self.classes.len())
        {
            return Err(format!(
                "segment {index} names class {} of {}",
                s.class,
                self.classes.len()
            ));
        }
        Ok(())
    }
}
