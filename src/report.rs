//! The versioned JSON form of a classification (`repertoire.classification/2`), written by
//! `repertoire classify --json` and the app, and read by `repertoire eval`, `author`, `sheet`, the
//! app and the tests.
//!
//! A classification covers one or more captures, listed in `captures`. Every segment names its
//! capture (an index into that list) and is in that capture's own source frames, 0-based, end
//! exclusive; segments are listed capture by capture, and each capture's segments tile
//! `[0, frames)` without gaps. `medoid_segment` and `members` index `segments`; members include
//! the medoid. Class ids are numbered by first appearance, capture by capture.
//!
//! A capture's `path` is written relative to the result file's folder when the capture lies under
//! it, and absolute otherwise; [`Classification::load`] resolves it from the file's folder, so a
//! result moved with its captures (or read on another machine) still finds them.
//!
//! `search` records which path the search took, direct or hierarchical, and the chunks of the
//! hierarchical one. A *chunk result* (written by `classify --chunks-only`) covers one chunk of
//! one capture: its `search.chunk` names the chunk, and its segments tile the chunk's frames only.
//!
//! Schema 2 types what schema 1 left loose: `params` is a [`RunParams`] (the resolved
//! [`RunSettings`] and the facts derived from them) and `stop_reason` a [`StopReason`]. Files of
//! schema 1, and schema 2 files from before `captures` (with one `capture` object), still read:
//! [`Classification`]'s deserializer upgrades them (see `upgrade_v1` and `upgrade_one_capture`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use thiserror::Error;

use crate::analysis::Prepared;
use crate::analysis::ga::{self, GenerationReport};
use crate::analysis::sweep::{KSelection, RunResult, SweepPoint};
use crate::motion::Motion;
use crate::motion::bvh::{MAX_FRAME_TIME_SECS, MIN_FRAME_TIME_SECS};
use crate::run::RunSettings;

/// The schema tag of this version.
pub const SCHEMA: &str = "repertoire.classification/2";

/// The schema tag of the first version, which this version still reads.
pub const SCHEMA_V1: &str = "repertoire.classification/1";

/// A capture a classification was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureInfo {
    /// The path: as given in memory; in a file, relative to the file's folder when the capture
    /// lies under it, else absolute. [`Classification::load`] resolves it from the file's folder.
    pub path: String,
    /// Source frames.
    pub frames: usize,
    /// Source seconds per frame.
    pub frame_time_secs: f64,
    /// [`Motion::fingerprint`] of the capture as it was classified, as 16 hex digits. Results
    /// written before it was recorded have none, and are checked by their frame count only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
}

impl CaptureInfo {
    /// The capture `motion`, read from `path`.
    pub fn of(path: &Path, motion: &Motion) -> Self {
        Self {
            path: path.display().to_string(),
            frames: motion.len_frames(),
            frame_time_secs: motion.frame_time_secs(),
            fingerprint: Some(fingerprint_text(motion)),
        }
    }

    /// Why `motion` is not the capture this records, if it is not: another frame count or frame
    /// time, or (where the result recorded one) another fingerprint. `shown` names the capture's file.
    pub fn mismatch(&self, motion: &Motion, shown: &str) -> Option<String> {
        if self.frames != motion.len_frames() {
            return Some(format!(
                "its capture had {} frames, but {shown} has {}",
                self.frames,
                motion.len_frames()
            ));
        }
        // Older files keep the frame time to ten decimals: a relative slack of a millionth.
        let (mine, theirs) = (self.frame_time_secs, motion.frame_time_secs());
        if (mine - theirs).abs() > 1e-6 * theirs {
            return Some(format!(
                "its capture had a frame time of {mine} s, but {shown} has {theirs} s"
            ));
        }
        match &self.fingerprint {
            Some(f) if *f != fingerprint_text(motion) => Some(format!(
                "{shown} has changed since it was classified (the same {} frames, but other \
                 contents): classify it again",
                self.frames
            )),
            _ => None,
        }
    }
}

/// [`Motion::fingerprint`] as the results write it.
fn fingerprint_text(motion: &Motion) -> String {
    format!("{:016x}", motion.fingerprint())
}

/// The settings a run used, and the facts derived from them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunParams {
    /// The settings, with every "mode's choice" filled in ([`RunSettings::resolved`]).
    #[serde(flatten)]
    pub settings: RunSettings,
    /// Source frames per analysis frame.
    pub analysis_stride: usize,
    /// The analysis rate actually used: the source rate over the stride.
    pub effective_analysis_fps: f64,
    /// The K the search ran, in order.
    pub ks_run: Vec<usize>,
}

/// Why the search behind a classification ended, or that it has not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The chosen run ran all its generations.
    Generations,
    /// The chosen run stopped improving for `patience` generations.
    Stalled,
    /// No search ran: a baseline segmentation was clustered.
    Baseline,
    /// The user stopped the search; this is the best found until then.
    Stopped,
    /// The search is still running; this is the best so far.
    Running,
}

impl StopReason {
    /// The reason a finished run stopped; `None` (a baseline) gives [`StopReason::Baseline`].
    pub fn of(run: Option<ga::StopReason>) -> Self {
        match run {
            Some(ga::StopReason::Generations) => Self::Generations,
            Some(ga::StopReason::Stalled) => Self::Stalled,
            None => Self::Baseline,
        }
    }

    /// The name as the JSON spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Generations => "generations",
            Self::Stalled => "stalled",
            Self::Baseline => "baseline",
            Self::Stopped => "stopped",
            Self::Running => "running",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One segment of the result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SegmentOut {
    /// The capture, an index into `captures`.
    pub capture: usize,
    /// First source frame of that capture.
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

/// Which path a search took.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchPath {
    /// One search over the whole capture, with one distance table.
    #[default]
    Direct,
    /// The paper's hierarchical extension: a search per chunk, then the chunks' classes merged.
    Hierarchical,
}

impl SearchPath {
    /// The name as the JSON spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Direct => "direct",
            Self::Hierarchical => "hierarchical",
        }
    }
}

/// One chunk of a hierarchical search: a frame range of one capture, searched on its own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChunkOut {
    /// The capture, an index into `captures`.
    pub capture: usize,
    /// The chunk's index within its capture, from 0.
    pub index: usize,
    /// How many chunks its capture was cut into.
    pub of: usize,
    /// First source frame of the capture.
    pub start_frame: usize,
    /// One past the last source frame.
    pub end_frame: usize,
    /// The number of classes the chunk's search kept.
    pub k: usize,
    /// The seed of the chunk's search.
    pub seed: u64,
    /// The largest pose distance within the chunk (Eq. 4's `d_max` there).
    pub d_max: f64,
}

/// How a search went about it: the path and, for the hierarchical path, its chunks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SearchInfo {
    /// Direct or hierarchical.
    pub path: SearchPath,
    /// Why this path: the rule `--hierarchical auto` applied, or the option given.
    #[serde(default)]
    pub why: String,
    /// The chunks searched, capture by capture (empty on the direct path).
    #[serde(default)]
    pub chunks: Vec<ChunkOut>,
    /// Set in a chunk result (`classify --chunks-only`): the one chunk this file covers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chunk: Option<ChunkOut>,
}

/// A whole classification result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self")]
pub struct Classification {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The captures, in the order the segments list them.
    pub captures: Vec<CaptureInfo>,
    /// Which path the search took, and its chunks.
    pub search: SearchInfo,
    /// The settings the run used, echoed.
    pub params: RunParams,
    /// The chosen number of classes.
    pub k: usize,
    /// The objective of the mode that ran (Eq. 5 for the faithful mode).
    pub fitness: f64,
    /// Eq. 3.
    pub compression: f64,
    /// Eq. 4.
    pub reconstruction_error: f64,
    /// Why the search stopped, or that it is still running.
    pub stop_reason: StopReason,
    /// The segments, in time order.
    pub segments: Vec<SegmentOut>,
    /// The classes, by id.
    pub classes: Vec<ClassOut>,
    /// Best fitness per K swept (one point when K was given).
    pub sweep: Vec<SweepPoint>,
    /// Best and mean fitness per generation of the chosen run.
    pub history: Vec<HistoryOut>,
}

/// The largest classification file [`Classification::load`] reads, in bytes (256 MiB): a million
/// generations of history are about 100 MiB; a larger file is refused by its size, unread.
pub const MAX_RESULT_BYTES: u64 = 256 * 1024 * 1024;

/// The most capture frames a classification file may claim: far beyond what the loader holds
/// (its [`MAX_POSE_BYTES`](crate::motion::bvh::MAX_POSE_BYTES) is a few million frames), and few
/// enough that the per-frame classes of [`Classification::frame_classes`] fit in memory.
pub const MAX_RESULT_FRAMES: usize = 100_000_000;

/// A JSON document that does not parse, or does not have the expected shape, and where.
#[derive(Debug, Error)]
#[error("{path}:{line}:{column}: {message}")]
pub struct JsonError {
    /// The file.
    pub path: String,
    /// 1-based line (0 when the error has no place in the text).
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl JsonError {
    /// The error `e` met reading `path`.
    pub fn new(path: &str, e: &serde_json::Error) -> Self {
        Self {
            path: path.to_string(),
            line: e.line(),
            column: e.column(),
            // serde quotes the text it met (an unknown variant, say): cut and escaped here.
            message: crate::files::excerpt(&e.to_string(), 200),
        }
    }
}

/// Errors reading a classification.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The file could not be read: a directory, a device, larger than [`MAX_RESULT_BYTES`], or
    /// an operating-system error.
    #[error(transparent)]
    Read(#[from] crate::files::ReadError),
    /// The file is not UTF-8 text.
    #[error("{path}:{line}: not UTF-8 text (byte {offset}, column {column})")]
    NotUtf8 {
        /// The file.
        path: String,
        /// The 0-based offset of the first bad byte.
        offset: usize,
        /// Its line, from 1.
        line: usize,
        /// Its column in bytes, from 1.
        column: usize,
    },
    /// The JSON is malformed or not a classification.
    #[error(transparent)]
    Json(#[from] JsonError),
    /// The schema tag is not one this version reads.
    #[error("{path}: schema {found:?} is not {SCHEMA:?} (nor {SCHEMA_V1:?})")]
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
        params: RunParams,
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
                capture: 0,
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
            captures: vec![capture],
            search: SearchInfo {
                path: SearchPath::Direct,
                why: String::new(),
                chunks: Vec::new(),
                chunk: None,
            },
            params,
            k: run.k,
            fitness: eval.fitness,
            compression: eval.compression,
            reconstruction_error: eval.reconstruction_error,
            stop_reason: StopReason::of(run.stop_reason),
            segments,
            classes,
            sweep,
            history: run.history.iter().map(HistoryOut::from).collect(),
        }
    }

    /// Whether this is a best-so-far classification of a search still running.
    pub fn is_running(&self) -> bool {
        self.stop_reason == StopReason::Running
    }

    /// How the run chose K, when the file says so (a schema 1 file from the app may not).
    pub fn k_select(&self) -> Option<KSelection> {
        self.params.settings.k_select
    }

    /// The seconds of capture a class covers, all its members together; 0 for no such class.
    pub fn class_secs(&self, class: usize) -> f64 {
        self.classes.get(class).map_or(0.0, |cl| {
            cl.members
                .iter()
                .map(|&i| self.segment_secs(&self.segments[i]))
                .sum()
        })
    }

    /// The seconds a segment lasts, at its capture's frame time.
    pub fn segment_secs(&self, s: &SegmentOut) -> f64 {
        let frame_time = self
            .captures
            .get(s.capture)
            .map_or(0.0, |c| c.frame_time_secs);
        (s.end_frame - s.start_frame) as f64 * frame_time
    }

    /// The capture of segment `segment`, when both exist.
    pub fn capture_of(&self, segment: usize) -> Option<&CaptureInfo> {
        self.segments
            .get(segment)
            .and_then(|s| self.captures.get(s.capture))
    }

    /// The indices into `segments` of capture `capture`'s segments (contiguous, in time order).
    pub fn segments_of(&self, capture: usize) -> std::ops::Range<usize> {
        let start = self.segments.partition_point(|s| s.capture < capture);
        let end = self.segments.partition_point(|s| s.capture <= capture);
        start..end
    }

    /// The total source frames of every capture.
    pub fn total_frames(&self) -> usize {
        self.captures.iter().map(|c| c.frames).sum()
    }

    /// The frame ranges the segments of capture `capture` tile, in order: the whole capture; in
    /// a chunk result the chunk's frames; in a hierarchical result its chunks of that capture
    /// (all of it once finished; a running or stopped one may lack some).
    pub fn covered(&self, capture: usize) -> Vec<std::ops::Range<usize>> {
        let whole = 0..self.captures.get(capture).map_or(0, |c| c.frames);
        if let Some(chunk) = self.search.chunk {
            return if chunk.capture == capture {
                std::iter::once(chunk.start_frame..chunk.end_frame).collect()
            } else {
                Vec::new()
            };
        }
        if self.search.path == SearchPath::Direct || self.search.chunks.is_empty() {
            return vec![whole];
        }
        let mut mine: Vec<std::ops::Range<usize>> = self
            .search
            .chunks
            .iter()
            .filter(|c| c.capture == capture)
            .map(|c| c.start_frame..c.end_frame)
            .collect();
        mine.sort_by_key(|r| r.start);
        let mut out: Vec<std::ops::Range<usize>> = Vec::new();
        for r in mine {
            match out.last_mut() {
                Some(last) if last.end == r.start => last.end = r.end,
                _ => out.push(r),
            }
        }
        out
    }

    /// Whether every frame of every capture has a class: false only for a hierarchical search
    /// running or stopped before all its chunks were searched.
    pub fn is_complete(&self) -> bool {
        self.search.chunk.is_none()
            && (0..self.captures.len()).all(|i| {
                let whole = 0..self.captures[i].frames;
                self.covered(i) == vec![whole]
            })
    }

    /// Up to `count` members of class `class` other than its medoid, spread evenly over its
    /// members in time: indices into `segments`. Empty for no such class.
    pub fn other_members(&self, class: usize, count: usize) -> Vec<usize> {
        let Some(cl) = self.classes.get(class) else {
            return Vec::new();
        };
        let others: Vec<usize> = cl
            .members
            .iter()
            .copied()
            .filter(|&m| m != cl.medoid_segment)
            .collect();
        if others.len() <= count {
            return others;
        }
        (0..count)
            .map(|i| others[i * (others.len() - 1) / (count - 1).max(1)])
            .collect()
    }

    /// The same classification with its class ids numbered by first appearance in time, as the
    /// search numbers them. The app keeps a class's id steady while the search runs
    /// (`worker::gallery`), so what it shows may be numbered otherwise; a result file it saves
    /// goes through this first.
    pub fn by_first_appearance(&self) -> Self {
        let unset = usize::MAX;
        let mut id_of = vec![unset; self.classes.len()];
        let mut next = 0;
        for s in &self.segments {
            if let Some(slot) = id_of.get_mut(s.class)
                && *slot == unset
            {
                *slot = next;
                next += 1;
            }
        }
        // (A class without segments cannot pass the file's checks; it keeps its order last.)
        for slot in &mut id_of {
            if *slot == unset {
                *slot = next;
                next += 1;
            }
        }
        let mut out = self.clone();
        for s in &mut out.segments {
            if let Some(&id) = id_of.get(s.class) {
                s.class = id;
            }
        }
        for c in &mut out.classes {
            if let Some(&id) = id_of.get(c.id) {
                c.id = id;
            }
        }
        out.classes.sort_by_key(|c| c.id);
        out
    }

    /// The class of every source frame, capture after capture.
    pub fn frame_classes(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.total_frames());
        for s in &self.segments {
            out.extend(std::iter::repeat_n(s.class, s.end_frame - s.start_frame));
        }
        out
    }

    /// The class of every source frame of capture `capture`.
    pub fn capture_frame_classes(&self, capture: usize) -> Vec<usize> {
        let mut out = Vec::new();
        for s in &self.segments[self.segments_of(capture)] {
            out.extend(std::iter::repeat_n(s.class, s.end_frame - s.start_frame));
        }
        out
    }

    /// Checks that every score is a finite number, naming the first that is not: a result with a
    /// NaN or infinite score (an overflow in the distances, say) would be written as `null`,
    /// which no reader takes, so it is refused before it is written.
    pub fn check_finite(&self) -> Result<(), String> {
        let mut scores = vec![
            ("the fitness F", self.k, self.fitness),
            ("the compression R", self.k, self.compression),
            (
                "the reconstruction error E'",
                self.k,
                self.reconstruction_error,
            ),
        ];
        for p in &self.sweep {
            scores.push(("the best fitness F", p.k, p.best_fitness));
            scores.push(("the compression R", p.k, p.compression));
            scores.push(("the reconstruction error E'", p.k, p.reconstruction_error));
            scores.push(("the silhouette", p.k, p.silhouette));
        }
        match scores.iter().find(|(_, _, v)| !v.is_finite()) {
            None => Ok(()),
            Some((what, k, v)) => Err(format!(
                "{what} at K = {k} is {v}, not a finite number: the distances overflowed (huge \
                 values in the capture, or huge weights), so there is no result to write"
            )),
        }
    }

    /// Reads and checks a classification file; its captures' relative paths are resolved from
    /// the file's folder.
    pub fn load(path: &Path) -> Result<Self, ReportError> {
        let name = path.display().to_string();
        let bytes = crate::files::read_capped(path, MAX_RESULT_BYTES, &|_| {})?;
        let text = crate::files::utf8_text(bytes).map_err(|bad| ReportError::NotUtf8 {
            path: name.clone(),
            offset: bad.offset,
            line: bad.line,
            column: bad.column,
        })?;
        let mut c = Self::parse(&text, &name)?;
        c.resolve_paths(path.parent().unwrap_or(Path::new("")));
        Ok(c)
    }

    /// Makes every relative capture path relative to `dir` instead (the folder of the file it
    /// was read from), so that it can be opened from the working directory.
    pub fn resolve_paths(&mut self, dir: &Path) {
        for c in &mut self.captures {
            let p = Path::new(&c.path);
            if p.is_relative() && !dir.as_os_str().is_empty() {
                c.path = dir.join(p).display().to_string();
            }
        }
    }

    /// The JSON text of this classification as a file at `out` holds it: each capture's path
    /// relative to `out`'s folder when the capture lies under it, else absolute.
    pub fn to_json_for(&self, out: &Path) -> Result<String, serde_json::Error> {
        let mut c = self.clone();
        let dir = out.parent().unwrap_or(Path::new(""));
        for capture in &mut c.captures {
            capture.path = crate::files::path_for(Path::new(&capture.path), dir)
                .display()
                .to_string();
        }
        serde_json::to_string_pretty(&c)
    }

    /// Writes this classification to `out` atomically (see [`Classification::to_json_for`]).
    pub fn save(&self, out: &Path) -> std::io::Result<()> {
        let text = self.to_json_for(out).map_err(std::io::Error::other)?;
        crate::files::write_atomic(out, text.as_bytes())
    }

    /// The captures' paths as files: resolved when the classification was loaded.
    pub fn capture_paths(&self) -> Vec<PathBuf> {
        self.captures
            .iter()
            .map(|c| PathBuf::from(&c.path))
            .collect()
    }

    /// Parses and checks a classification; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, ReportError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| JsonError::new(source, &e))?;
        let found = value.get("schema").and_then(|s| s.as_str()).unwrap_or("");
        if found != SCHEMA && found != SCHEMA_V1 {
            return Err(ReportError::Schema {
                path: source.to_string(),
                found: crate::files::excerpt(found, 80),
            });
        }
        // A schema 2 file is read from its text, so that a wrong field names its line; one from
        // before `captures` goes through the upgrade first.
        let c: Self = if found == SCHEMA && value.get("captures").is_some() {
            let mut de = serde_json::Deserializer::from_str(text);
            Self::deserialize(&mut de).and_then(|c| de.end().map(|()| c))
        } else {
            serde_json::from_value(value)
        }
        .map_err(|e| JsonError::new(source, &e))?;
        c.check_capture().map_err(|message| ReportError::Classes {
            path: source.to_string(),
            message,
        })?;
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

    /// Checks the captures' numbers: at least one capture, at most [`MAX_RESULT_FRAMES`] frames
    /// in all (a result is expanded to one class per frame), a frame time each within the bounds
    /// a BVH file's is held to, and a chunk (if any) inside its capture.
    pub fn check_capture(&self) -> Result<(), String> {
        if self.captures.is_empty() {
            return Err("the classification lists no capture".into());
        }
        let mut total = 0usize;
        for (i, c) in self.captures.iter().enumerate() {
            total = total.saturating_add(c.frames);
            if total > MAX_RESULT_FRAMES {
                return Err(format!(
                    "the captures have more than {MAX_RESULT_FRAMES} frames in all, the limit"
                ));
            }
            let (lo, hi) = (MIN_FRAME_TIME_SECS, MAX_FRAME_TIME_SECS);
            if !(c.frame_time_secs.is_finite() && (lo..=hi).contains(&c.frame_time_secs)) {
                return Err(format!(
                    "capture {i}'s frame time {} s is not a number of seconds from {lo} to {hi}, \
                     as a capture's is",
                    c.frame_time_secs
                ));
            }
        }
        for chunk in self.search.chunks.iter().chain(&self.search.chunk) {
            let fits = self.captures.get(chunk.capture).is_some_and(|c| {
                chunk.start_frame < chunk.end_frame && chunk.end_frame <= c.frames
            });
            if !fits {
                return Err(format!(
                    "chunk {} of capture {} (frames {}..{}) is not inside a capture",
                    chunk.index, chunk.capture, chunk.start_frame, chunk.end_frame
                ));
            }
            // Chunk indices are 0-based in the file; messages count from 1, as the chunk files'
            // names do.
            if chunk.index >= chunk.of {
                return Err(format!(
                    "chunk index {} (0-based) of capture {} is past its count of {}",
                    chunk.index,
                    chunk.capture,
                    crate::text::count(chunk.of, "chunk")
                ));
            }
            if !(chunk.d_max.is_finite() && chunk.d_max >= 0.0) {
                return Err(format!(
                    "chunk {} of {} of capture {} has a largest distance of {}, not a \
                     non-negative number",
                    chunk.index + 1,
                    chunk.of,
                    chunk.capture,
                    chunk.d_max
                ));
            }
        }
        Ok(())
    }

    /// Checks that each capture's segments tile it (a chunk result: its chunk), listed capture
    /// by capture, each non-empty and continuing the one before; the error is the index of the
    /// first that does not (`segments.len()` when they stop short of a capture's end).
    pub fn check_segments(&self) -> Result<(), usize> {
        let mut index = 0;
        for capture in 0..self.captures.len() {
            for range in self.covered(capture) {
                let mut at = range.start;
                while at < range.end
                    && let Some(s) = self.segments.get(index).filter(|s| s.capture == capture)
                {
                    if s.start_frame != at
                        || s.end_frame <= s.start_frame
                        || s.end_frame > range.end
                    {
                        return Err(index);
                    }
                    at = s.end_frame;
                    index += 1;
                }
                if at != range.end {
                    return Err(index);
                }
            }
        }
        if index != self.segments.len() {
            return Err(index);
        }
        // Only a search still running, or stopped, may leave frames without a class.
        let partial_allowed = matches!(self.stop_reason, StopReason::Running | StopReason::Stopped);
        if !partial_allowed && self.search.chunk.is_none() && !self.is_complete() {
            return Err(self.segments.len());
        }
        Ok(())
    }

    /// Checks that every class id, medoid and member index points where it should: at most as
    /// many classes as `--k` allows, class `i` has id `i`, its medoid is one of its members,
    /// members index `segments`, and each segment is listed once, in exactly the class it names.
    pub fn check_classes(&self) -> Result<(), String> {
        let n = self.segments.len();
        let (_, most) = RunSettings::count_bounds("--k");
        if self.classes.len() > most {
            return Err(format!(
                "{} classes, more than the {most} a run may have",
                self.classes.len()
            ));
        }
        // Each segment is listed once, in the class it names.
        let mut listed = vec![false; n];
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
            for &m in &class.members {
                if self.segments[m].class != i {
                    return Err(format!(
                        "segment {m} is listed in class {i} but names another"
                    ));
                }
                if std::mem::replace(&mut listed[m], true) {
                    return Err(format!("segment {m} is listed twice (again in class {i})"));
                }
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
        if let Some(m) = listed.iter().position(|&l| !l) {
            return Err(format!(
                "segment {m} names class {} but is not among its members",
                self.segments[m].class
            ));
        }
        Ok(())
    }
}

impl Serialize for Classification {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        Classification::serialize(self, serializer)
    }
}

/// Reads schema 2, and schema 1 upgraded; refuses any other schema.
impl<'de> Deserialize<'de> for Classification {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let mut value = serde_json::Value::deserialize(deserializer)?;
        match value.get("schema").and_then(|s| s.as_str()) {
            Some(SCHEMA) => upgrade_one_capture(&mut value),
            Some(SCHEMA_V1) => {
                upgrade_v1(&mut value);
                upgrade_one_capture(&mut value);
            }
            found => {
                return Err(D::Error::custom(format!(
                    "schema {:?} is not {SCHEMA:?} (nor {SCHEMA_V1:?})",
                    found.unwrap_or("(none)")
                )));
            }
        }
        upgrade_before_context(&mut value);
        Classification::deserialize(value).map_err(D::Error::custom)
    }
}

/// A result written before the pose context and the frame-resolution cuts existed ran without
/// them: its settings say so (0), not today's defaults, which a missing setting would take.
fn upgrade_before_context(value: &mut serde_json::Value) {
    let Some(params) = value.get_mut("params").and_then(|p| p.as_object_mut()) else {
        return;
    };
    for key in ["context_secs", "refine_secs"] {
        params.entry(key).or_insert(serde_json::json!(0.0));
    }
}

/// Rewrites a schema 2 classification of one capture from before `captures` (a `capture`
/// object, segments without `capture`), in place: its capture becomes the list's one entry, each
/// segment names capture 0, and the search is the direct one.
fn upgrade_one_capture(value: &mut serde_json::Value) {
    use serde_json::{Value, json};
    let Some(obj) = value.as_object_mut() else {
        return;
    };
    if obj.contains_key("captures") {
        return;
    }
    let Some(capture) = obj.remove("capture") else {
        return;
    };
    obj.insert("captures".into(), Value::Array(vec![capture]));
    if let Some(Value::Array(segments)) = obj.get_mut("segments") {
        for s in segments {
            if let Some(s) = s.as_object_mut() {
                s.entry("capture").or_insert(json!(0));
            }
        }
    }
    obj.entry("search")
        .or_insert_with(|| json!({ "path": "direct", "why": "", "chunks": [] }));
}

/// Rewrites a schema 1 classification as schema 2, in place. Schema 1 wrote `params` in two
/// shapes: the command line's echo (feature weights nested under `features`) and the app's
/// settings (no `ks_run` nor `effective_analysis_fps`). Both become a [`RunParams`]; a setting
/// the file did not record takes its default, except `k_select`, which stays unknown.
fn upgrade_v1(value: &mut serde_json::Value) {
    use serde_json::{Value, json};
    let frame_time = value
        .pointer("/capture/frame_time_secs")
        .and_then(Value::as_f64);
    let ks: Vec<Value> = value
        .get("sweep")
        .and_then(Value::as_array)
        .map(|s| s.iter().filter_map(|p| p.get("k").cloned()).collect())
        .unwrap_or_default();
    let Some(obj) = value.as_object_mut() else {
        return;
    };
    obj.insert("schema".into(), json!(SCHEMA));
    let params = obj.entry("params").or_insert_with(|| json!({}));
    if !params.is_object() {
        *params = json!({});
    }
    let Some(params) = params.as_object_mut() else {
        return;
    };
    if let Some(Value::Object(features)) = params.remove("features") {
        for key in ["height_weight", "velocity_weight", "root_velocity_weight"] {
            if let Some(v) = features.get(key) {
                params.insert(key.into(), v.clone());
            }
        }
        if let Some(Value::Object(weights)) = features.get("joint_weights") {
            let pairs: Vec<Value> = weights.iter().map(|(n, w)| json!([n, w])).collect();
            params.insert("joint_weights".into(), Value::Array(pairs));
        }
    }
    let stride = params
        .get("analysis_stride")
        .and_then(Value::as_u64)
        .unwrap_or(1)
        .max(1);
    params.insert("analysis_stride".into(), json!(stride));
    if !params.contains_key("effective_analysis_fps")
        && let Some(t) = frame_time.filter(|t| *t > 0.0)
    {
        params.insert(
            "effective_analysis_fps".into(),
            json!(1.0 / t / stride as f64),
        );
    }
    params.entry("ks_run").or_insert(Value::Array(ks));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::fitness::{Engine, Objective, SegmentMetric};
    use crate::analysis::kmedoids::KMedoidsMethod;
    use crate::run::{Baseline, Mode};

    fn take(seed: u64) -> Motion {
        crate::motion::synth::generate(&crate::motion::synth::SynthParams {
            seed,
            fps: 10.0,
            duration_secs: 24.0,
        })
        .unwrap()
        .motion
    }

    #[test]
    fn a_capture_changed_since_it_was_classified_is_told_apart() {
        let (a, b) = (take(1), take(2));
        assert_eq!(a.len_frames(), b.len_frames());
        let info = CaptureInfo::of(Path::new("a.bvh"), &a);
        assert_eq!(info.mismatch(&a, "a.bvh"), None);
        assert_eq!(a.fingerprint(), take(1).fingerprint());
        // Another take of as many frames.
        let why = info.mismatch(&b, "a.bvh").unwrap();
        assert!(
            why.contains("a.bvh has changed since it was classified"),
            "{why}"
        );
        // One value of one frame moved by the least step an f64 has.
        let mut poses = a.poses().to_vec();
        poses[100].translations[0].y = f64::from_bits(poses[100].translations[0].y.to_bits() + 1);
        let nudged = Motion::new(a.skeleton().clone(), a.frame_time_secs(), poses).unwrap();
        assert!(info.mismatch(&nudged, "a.bvh").is_some());
        // Another frame count says so first.
        let shorter = Motion::new(
            a.skeleton().clone(),
            a.frame_time_secs(),
            a.poses()[1..].to_vec(),
        )
        .unwrap();
        let why = info.mismatch(&shorter, "a.bvh").unwrap();
        assert!(why.contains("had 240 frames, but a.bvh has 239"), "{why}");
        // Another frame time, as a file kept to ten decimals would not differ by.
        let slower = Motion::new(
            a.skeleton().clone(),
            a.frame_time_secs() * 2.0,
            a.poses().to_vec(),
        )
        .unwrap();
        let why = info.mismatch(&slower, "a.bvh").unwrap();
        assert!(why.contains("frame time"), "{why}");
        let rounded = CaptureInfo {
            frame_time_secs: (a.frame_time_secs() * 1e10).round() / 1e10,
            ..info.clone()
        };
        assert_eq!(rounded.mismatch(&a, "a.bvh"), None);
        // A result from before fingerprints is checked by its frames only.
        let old = CaptureInfo {
            fingerprint: None,
            ..info.clone()
        };
        assert_eq!(old.mismatch(&b, "a.bvh"), None);
        // The fingerprint goes into the file and comes back.
        let text = serde_json::to_string(&info).unwrap();
        assert!(text.contains(&format!("\"fingerprint\":\"{:016x}\"", a.fingerprint())));
        assert_eq!(serde_json::from_str::<CaptureInfo>(&text).unwrap(), info);
        let text = serde_json::to_string(&old).unwrap();
        assert!(!text.contains("fingerprint"), "{text}");
    }

    #[test]
    fn a_hierarchy_difference_names_each_side() {
        let a = take(1);
        let mut joints = a.skeleton().joints().to_vec();
        joints[3].name = "Other".into();
        let renamed = crate::motion::Skeleton::new(joints.clone()).unwrap();
        let d = a
            .skeleton()
            .hierarchy_difference_named(&renamed, ["a.bvh", "b.bvh"])
            .unwrap();
        let name = &a.skeleton().joints()[3].name;
        assert_eq!(
            d,
            format!("joint 3 is '{name}' in a.bvh and 'Other' in b.bvh")
        );
        joints[3].name = name.clone();
        let last = joints.len() - 1;
        joints[last].channels.clear();
        let bare = crate::motion::Skeleton::new(joints).unwrap();
        let d = a
            .skeleton()
            .hierarchy_difference_named(&bare, ["a.bvh", "b.bvh"])
            .unwrap();
        assert!(d.ends_with("in a.bvh and none in b.bvh"), "{d}");
    }

    /// A small schema 1 classification whose `params` and `stop_reason` are `params` and `stop`.
    fn v1(params: &str, stop: &str) -> String {
        format!(
            r#"{{
  "schema": "repertoire.classification/1",
  "capture": {{ "path": "take.bvh", "frames": 4, "frame_time_secs": 0.0083333333 }},
  "params": {params},
  "k": 2, "fitness": 1.5, "compression": 0.5, "reconstruction_error": 0.25,
  "stop_reason": "{stop}",
  "segments": [
    {{ "start_frame": 0, "end_frame": 2, "class": 0 }},
    {{ "start_frame": 2, "end_frame": 4, "class": 1 }}
  ],
  "classes": [
    {{ "id": 0, "medoid_segment": 0, "members": [0] }},
    {{ "id": 1, "medoid_segment": 1, "members": [1] }}
  ],
  "sweep": [
    {{ "k": 2, "best_fitness": 1.5, "silhouette": 0.1, "compression": 0.5, "reconstruction_error": 0.25 }}
  ],
  "history": []
}}"#
        )
    }

    #[test]
    fn renumbering_by_first_appearance_undoes_a_permutation_and_keeps_the_search_numbering() {
        let text = v1(r#"{ "mode": "default" }"#, "stalled");
        let c = Classification::parse(&text, "c.json").unwrap();
        assert_eq!(c.by_first_appearance(), c);
        let mut swapped = c.clone();
        for s in &mut swapped.segments {
            s.class = 1 - s.class;
        }
        for class in &mut swapped.classes {
            class.id = 1 - class.id;
        }
        swapped.classes.sort_by_key(|class| class.id);
        assert_ne!(swapped, c);
        assert_eq!(swapped.by_first_appearance(), c);
    }

    #[test]
    fn a_schema_1_file_of_the_command_line_reads_typed() {
        // The command line's echo: feature weights nested, every choice spelled out.
        let params = r#"{ "mode": "faithful", "segment_distance": "utw", "mirror": false,
            "engine": "reference", "baseline": "uniform", "k": null, "k_range": [5, 7],
            "runs_per_k": 1, "omega": 0.25, "cut_every_secs": 1.0, "population": 100,
            "generations": 500, "elites": 10, "patience": 100, "seed": 9, "analysis_fps": 30.0,
            "analysis_stride": 4, "effective_analysis_fps": 30.0, "kmedoids": "paper",
            "objective": "floored-compression", "min_medoid_secs": 1.0, "k_select": "fitness",
            "merge_short_tail": false, "ks_run": [5, 6, 7],
            "features": { "height_weight": 2.0, "velocity_weight": 0.01,
                          "root_velocity_weight": 1.0, "joint_weights": { "Hips": 3.0 } } }"#;
        let c = Classification::parse(&v1(params, "baseline"), "old.json").unwrap();
        assert_eq!(c.schema, SCHEMA);
        assert_eq!(c.stop_reason, StopReason::Baseline);
        let s = &c.params.settings;
        assert_eq!(s.mode, Mode::Faithful);
        assert_eq!(s.engine, Engine::Reference);
        assert_eq!(s.baseline, Baseline::Uniform);
        assert_eq!(s.k_range, Some((5, 7)));
        assert_eq!(s.seed, 9);
        assert_eq!(s.segment_distance, Some(SegmentMetric::Utw));
        assert_eq!(s.kmedoids, Some(KMedoidsMethod::Paper));
        assert_eq!(s.objective, Some(Objective::FlooredCompression));
        assert_eq!(s.k_select, Some(KSelection::Fitness));
        assert_eq!(s.height_weight, 2.0);
        assert_eq!(s.velocity_weight, Some(0.01));
        assert_eq!(s.joint_weights, vec![("Hips".to_string(), 3.0)]);
        assert_eq!(c.params.analysis_stride, 4);
        assert_eq!(c.params.ks_run, vec![5, 6, 7]);
    }

    #[test]
    fn a_schema_1_file_of_the_app_reads_typed() {
        // The app wrote its settings, the stride and (later) how K was chosen; nothing else.
        let params = r#"{ "mode": "default", "k": null, "k_range": [2, 20], "runs_per_k": 1,
            "omega": 0.25, "cut_every_secs": 0.5, "population": 100, "generations": 500,
            "elites": 10, "patience": 100, "seed": 1, "analysis_fps": 30.0,
            "analysis_stride": 4 }"#;
        let c = Classification::parse(&v1(params, "running"), "app.json").unwrap();
        assert!(c.is_running());
        // A file that does not say how K was chosen claims nothing.
        assert_eq!(c.k_select(), None);
        assert_eq!(c.params.ks_run, vec![2]);
        assert!((c.params.effective_analysis_fps - 30.0).abs() < 1e-6);
        assert_eq!(c.params.settings.k_range(), (2, 20));
        // Embedded in another document (a project), it reads the same way.
        let inner: Classification = serde_json::from_str(&v1(params, "stalled")).unwrap();
        assert_eq!(inner.stop_reason, StopReason::Stalled);
    }

    #[test]
    fn other_members_spread_over_the_class_and_leave_out_the_medoid() {
        let mut c = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        c.classes[0].members = vec![0, 2, 4, 6, 8, 10];
        c.classes[0].medoid_segment = 4;
        assert_eq!(c.other_members(0, 3), vec![0, 6, 10]);
        assert_eq!(c.other_members(0, 1), vec![0]);
        assert_eq!(c.other_members(0, 9), vec![0, 2, 6, 8, 10]);
        assert_eq!(c.other_members(7, 3), Vec::<usize>::new());
    }

    #[test]
    fn a_result_from_before_the_context_says_it_ran_without_it() {
        // A schema 1 file knew neither.
        let mut c = Classification::parse(&v1("{}", "generations"), "old.json").unwrap();
        assert_eq!(c.params.settings.context_secs, Some(0.0));
        assert_eq!(c.params.settings.refine_secs, Some(0.0));
        // A schema 2 file from before them neither; one that records them keeps them.
        c.params.settings = RunSettings::default().resolved();
        let mut value = serde_json::to_value(&c).unwrap();
        assert_eq!(value["params"]["context_secs"], serde_json::json!(0.5));
        let again: Classification = serde_json::from_value(value.clone()).unwrap();
        assert_eq!(again.params.settings.refine_secs, Some(0.5));
        let params = value["params"].as_object_mut().unwrap();
        params.remove("context_secs");
        params.remove("refine_secs");
        assert_eq!(params["compare_joints"], serde_json::json!("rotations"));
        params.remove("compare_joints");
        let before: Classification = serde_json::from_value(value).unwrap();
        assert_eq!(before.params.settings.context_secs, Some(0.0));
        assert_eq!(before.params.settings.refine_secs, Some(0.0));
        // Joints were compared by rotation before they could be compared otherwise.
        assert_eq!(
            before.params.settings.compare_joints(),
            crate::analysis::features::JointCompare::Rotations
        );
    }

    #[test]
    fn schema_2_round_trips_and_other_schemas_are_refused() {
        let old = Classification::parse(&v1("{}", "generations"), "old.json").unwrap();
        let text = serde_json::to_string_pretty(&old).unwrap();
        assert!(text.contains(SCHEMA));
        let again = Classification::parse(&text, "new.json").unwrap();
        assert_eq!(again, old);
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(value["stop_reason"], "generations");
        assert!(value["params"]["ks_run"].is_array());

        let future = text.replace(SCHEMA, "repertoire.classification/9");
        let e = Classification::parse(&future, "future.json").unwrap_err();
        assert!(matches!(e, ReportError::Schema { .. }), "{e}");
        assert!(serde_json::from_str::<Classification>(&future).is_err());
        // A wrong field in a schema 2 file names its line.
        let bad = text.replace(
            "\"stop_reason\": \"generations\"",
            "\"stop_reason\": \"later\"",
        );
        match Classification::parse(&bad, "bad.json") {
            Err(ReportError::Json(e)) => assert!(e.line > 1, "line {}", e.line),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn non_finite_scores_are_named_and_long_or_control_text_is_quoted_safely() {
        let mut c = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        assert_eq!(c.check_finite(), Ok(()));
        c.fitness = f64::NAN;
        let e = c.check_finite().unwrap_err();
        assert!(e.contains("the fitness F") && e.contains("NaN"), "{e}");
        c.fitness = 1.0;
        c.reconstruction_error = f64::INFINITY;
        assert!(
            c.check_finite()
                .unwrap_err()
                .contains("reconstruction error")
        );
        let text = serde_json::to_string_pretty(
            &Classification::parse(&v1("{}", "generations"), "c.json").unwrap(),
        )
        .unwrap();
        let hostile = text.replace(
            "\"stop_reason\": \"generations\"",
            &format!("\"stop_reason\": \"\\u001b]0;{}\"", "x".repeat(100_000)),
        );
        let e = Classification::parse(&hostile, "h.json")
            .unwrap_err()
            .to_string();
        assert!(e.len() < 400, "{} bytes", e.len());
        assert!(!e.contains('\u{1b}'), "{e:?}");
    }

    /// `one` (a schema 1 classification read) as a classification of two captures: the same
    /// segments twice, once in each.
    fn two_captures(one: &Classification, dir: &Path) -> Classification {
        let mut c = one.clone();
        let second = CaptureInfo {
            path: dir.join("sub/b.bvh").display().to_string(),
            ..one.captures[0].clone()
        };
        c.captures[0].path = dir.join("a.bvh").display().to_string();
        c.captures.push(second);
        let n = c.segments.len();
        let more: Vec<SegmentOut> = c
            .segments
            .iter()
            .map(|s| SegmentOut { capture: 1, ..*s })
            .collect();
        c.segments.extend(more);
        for class in &mut c.classes {
            let extra: Vec<usize> = class.members.iter().map(|m| m + n).collect();
            class.members.extend(extra);
        }
        c
    }

    #[test]
    fn several_captures_round_trip_with_paths_relative_to_the_file() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let one = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        let c = two_captures(&one, dir);
        assert_eq!(c.check_segments(), Ok(()));
        assert_eq!(c.check_classes(), Ok(()));
        assert_eq!(c.segments_of(1), 2..4);
        assert_eq!(c.capture_frame_classes(1), vec![0, 0, 1, 1]);
        assert_eq!(c.frame_classes().len(), 8);
        let out = dir.join("r.json");
        c.save(&out).unwrap();
        let raw: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(raw["captures"][0]["path"], "a.bvh");
        assert_eq!(raw["captures"][1]["path"], "sub/b.bvh");
        assert_eq!(raw["segments"][2]["capture"], 1);
        assert!(raw.get("capture").is_none());
        // Read back from the file's folder, the paths lead to the captures again.
        let back = Classification::load(&out).unwrap();
        assert_eq!(back, c);
        // A capture outside the file's folder is written absolute.
        let elsewhere = tempfile::tempdir().unwrap();
        let far = elsewhere.path().join("r.json");
        c.save(&far).unwrap();
        let raw: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&far).unwrap()).unwrap();
        assert!(Path::new(raw["captures"][0]["path"].as_str().unwrap()).is_absolute());
        // Segments listed out of capture order, or a capture left untiled, are refused.
        let mut bad = c.clone();
        bad.segments.swap(1, 2);
        assert!(bad.check_segments().is_err());
        let mut short = c.clone();
        short.segments.pop();
        assert_eq!(short.check_segments(), Err(3));
    }

    #[test]
    fn a_schema_2_file_of_one_capture_from_before_the_list_reads() {
        // What classify --json wrote before captures were listed.
        let one = Classification::parse(&v1("{}", "stalled"), "c.json").unwrap();
        let mut value = serde_json::to_value(&one).unwrap();
        let obj = value.as_object_mut().unwrap();
        let capture = obj.remove("captures").unwrap()[0].clone();
        obj.insert("capture".into(), capture);
        obj.remove("search");
        for s in obj["segments"].as_array_mut().unwrap() {
            s.as_object_mut().unwrap().remove("capture");
        }
        let text = serde_json::to_string_pretty(&value).unwrap();
        assert!(text.contains("\"capture\": {"));
        let c = Classification::parse(&text, "old2.json").unwrap();
        assert_eq!(c, one);
        assert_eq!(c.search.path, SearchPath::Direct);
    }

    #[test]
    fn a_running_hierarchical_result_may_lack_chunks_and_a_finished_one_may_not() {
        let tmp = tempfile::tempdir().unwrap();
        let one = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        let mut c = two_captures(&one, tmp.path());
        let chunk = |capture, index, start_frame, end_frame| ChunkOut {
            capture,
            index,
            of: 1,
            start_frame,
            end_frame,
            k: 2,
            seed: 1,
            d_max: 1.0,
        };
        c.search.path = SearchPath::Hierarchical;
        c.search.chunks = vec![chunk(0, 0, 0, 4), chunk(1, 0, 0, 4)];
        assert_eq!(c.check_segments(), Ok(()));
        assert!(c.is_complete());
        // Only the first capture's chunk searched: its segments alone.
        c.search.chunks.pop();
        c.segments.truncate(2);
        for class in &mut c.classes {
            class.members.retain(|&m| m < 2);
        }
        assert!(!c.is_complete());
        assert_eq!(c.check_segments(), Err(2));
        c.stop_reason = StopReason::Running;
        assert_eq!(c.check_segments(), Ok(()));
        c.stop_reason = StopReason::Stopped;
        assert_eq!(c.check_segments(), Ok(()));
    }

    #[test]
    fn a_result_claiming_a_huge_capture_is_refused_before_it_is_expanded() {
        let c = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        let text = serde_json::to_string(&c).unwrap();
        let frames = format!("\"frames\":{}", c.captures[0].frames);
        assert!(text.contains(&frames));
        let huge = text.replacen(&frames, "\"frames\":1000000000000", 1);
        let e = Classification::parse(&huge, "h.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("the limit"), "{e}");
        let zero = text.replacen(
            &format!("\"frame_time_secs\":{}", c.captures[0].frame_time_secs),
            "\"frame_time_secs\":0.0",
            1,
        );
        assert_ne!(zero, text);
        let e = Classification::parse(&zero, "z.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame time"), "{e}");
    }
    #[test]
    fn a_frame_time_out_of_bounds_a_member_listed_twice_or_missing_and_too_many_classes_are_refused()
     {
        let c = Classification::parse(&v1("{}", "generations"), "c.json").unwrap();
        let refused = |c: &Classification| {
            let text = serde_json::to_string(c).unwrap();
            Classification::parse(&text, "x.json")
                .unwrap_err()
                .to_string()
        };
        let mut tiny = c.clone();
        tiny.captures[0].frame_time_secs = 1e-300;
        let e = refused(&tiny);
        assert!(e.contains("is not a number of seconds from"), "{e}");
        let mut twice = c.clone();
        let first = twice.classes[0].members[0];
        twice.classes[0].members.push(first);
        let e = refused(&twice);
        assert!(
            e.contains(&format!("segment {first} is listed twice")),
            "{e}"
        );
        // Both segments in class 0, which lists only the first.
        let mut missing = c.clone();
        missing.segments[1].class = 0;
        missing.classes.truncate(1);
        assert_eq!(missing.classes[0].members, [0]);
        let e = refused(&missing);
        assert!(
            e.contains("segment 1 names class 0 but is not among"),
            "{e}"
        );
        missing.classes[0].members.push(1);
        let text = serde_json::to_string(&missing).unwrap();
        assert!(Classification::parse(&text, "x.json").is_ok());
        let mut many = c.clone();
        let (_, most) = RunSettings::count_bounds("--k");
        let template = many.classes[0].clone();
        many.classes = (0..=most)
            .map(|id| ClassOut {
                id,
                ..template.clone()
            })
            .collect();
        let e = refused(&many);
        assert!(
            e.contains(&format!("more than the {most} a run may have")),
            "{e}"
        );
    }
}
