//! Analysis: from a motion to its movement classes.
//!
//! The pipeline of sections 3 to 6 of the paper, left to right:
//! [`features`] (per-frame pose features) → [`distance`] (the pose-distance table) →
//! [`segments`] (candidate cuts, genomes, Eq. 1) → [`kmedoids`] (Eq. 2) → [`fitness`] (Eqs. 3-5) →
//! [`ga`] (section 5) → [`sweep`] (the choice of K, section 6). [`prepare`] runs the first steps
//! for a motion. Scoring against ground-truth labels is apart, in [`crate::eval`].

pub mod chunks;
pub mod distance;
pub mod fasterpam;
pub mod features;
pub mod fitness;
pub mod ga;
pub mod kmedoids;
pub mod merge;
pub mod segments;
pub mod sweep;

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::motion::Motion;
use distance::DistanceTable;
use features::{FeatureError, FeatureParams, PoseFeatures};
use fitness::{Engine, Problem, SegmentMetric};
use segments::{CandidateCuts, CellMins, CutsError};

/// How a motion is prepared for the search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AnalysisParams {
    /// The analysis rate in frames per second; the capture is analysed at `min(source, this)`,
    /// taking every n-th frame for the integer n nearest to `source / this`. Default 30.
    pub analysis_fps: f64,
    /// Seconds between candidate cuts. Default 1.0 (the paper's choice).
    pub cut_every_secs: f64,
    /// Pose-distance features and weights.
    pub features: FeatureParams,
    /// Which engine evaluates: both give the same result.
    pub engine: Engine,
    /// How segments are compared. Default Eq. 1 (the paper's).
    pub segment_metric: SegmentMetric,
    /// Whether to drop the last candidate cut when it leaves a final segment shorter than half
    /// the spacing. Default false (the paper's).
    pub merge_short_tail: bool,
    /// Whether a segment also matches the mirror image of another (left and right swapped), with
    /// the set distance only. Default false (the paper's).
    pub mirror: bool,
    /// Half-width in seconds of the window of poses each frame is compared with (see
    /// [`DistanceTable::in_context`]); 0 compares single poses. Default 0 (the paper's).
    pub context_secs: f64,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            analysis_fps: 30.0,
            cut_every_secs: 1.0,
            features: FeatureParams::default(),
            engine: Engine::Fast,
            segment_metric: SegmentMetric::Utw,
            mirror: false,
            merge_short_tail: false,
            context_secs: 0.0,
        }
    }
}

/// Errors in preparing a motion.
#[derive(Debug, Error, PartialEq)]
pub enum AnalysisError {
    /// The analysis rate is not a positive finite number.
    #[error("analysis rate {0} fps must be a positive finite number")]
    BadRate(f64),
    /// The features could not be computed.
    #[error(transparent)]
    Features(#[from] FeatureError),
    /// The cuts could not be laid out.
    #[error(transparent)]
    Cuts(#[from] CutsError),
    /// Mirroring needs the set distance.
    #[error("mirroring works with the set (chamfer) segment distance only")]
    MirrorNeedsChamfer,
    /// The thread pool for the reference engine could not start.
    #[error("could not start a thread pool: {0}")]
    Threads(String),
    /// The caller stopped the run while the table was being built.
    #[error("stopped while the distance table was being built")]
    Stopped,
    /// The distance table would not fit in memory.
    #[error(
        "{frames} analysis frames need a {gib:.1} GiB distance table: lower --analysis-fps \
         or analyse a shorter capture"
    )]
    TooLong {
        /// The analysis frames.
        frames: usize,
        /// The table's size in GiB.
        gib: f64,
    },
}

/// The largest distance table allowed, in bytes.
const MAX_TABLE_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// A motion made ready for the GA: its features, the table and the candidate cuts.
pub struct Prepared {
    /// Source frames per analysis frame.
    pub stride: usize,
    /// Source frame count.
    pub source_frames: usize,
    /// Seconds between analysis frames.
    pub analysis_frame_time_secs: f64,
    /// The pose features.
    pub features: PoseFeatures,
    /// The shared data of every fitness evaluation.
    pub problem: Problem,
    /// Time spent on features.
    pub features_time: Duration,
    /// Time spent on the table.
    pub table_time: Duration,
}

impl Prepared {
    /// The source frame of analysis frame `a` (the end of the capture maps to the source end).
    pub fn source_frame(&self, a: usize) -> usize {
        if a >= self.problem.cuts.frames() {
            self.source_frames
        } else {
            (a * self.stride).min(self.source_frames)
        }
    }
}

/// The bytes of one distance table over `frames` analysis frames (single precision, full square).
pub fn table_bytes(frames: usize) -> f64 {
    (frames as f64).powi(2) * 4.0
}

/// The integer frame step for analysing a `source_fps` capture at about `analysis_fps`, never
/// faster than the source.
pub fn analysis_stride(source_fps: f64, analysis_fps: f64) -> usize {
    (source_fps / analysis_fps).round().max(1.0) as usize
}

/// `secs` seconds in analysis frames `analysis_frame_time_secs` apart, rounded; 0 for none. The
/// half-width of the pose context ([`DistanceTable::in_context`]) and the radius of the
/// frame-resolution cuts are both given this way.
pub fn secs_to_frames(secs: f64, analysis_frame_time_secs: f64) -> usize {
    if secs > 0.0 && analysis_frame_time_secs > 0.0 {
        (secs / analysis_frame_time_secs).round() as usize
    } else {
        0
    }
}

/// Features, distance table and candidate cuts for a motion. The reference engine does all of it
/// on one thread.
pub fn prepare(motion: &Motion, params: &AnalysisParams) -> Result<Prepared, AnalysisError> {
    prepare_reporting(motion, params, &|_| true)
}

/// [`prepare`], calling `progress` with the fraction done (0 to 1) as the table fills, from any
/// thread. The fast engine only: the reference engine reports the start and the end. When
/// `progress` answers `false`, the table build stops within a hundredth of its work and this
/// gives [`AnalysisError::Stopped`].
pub fn prepare_reporting(
    motion: &Motion,
    params: &AnalysisParams,
    progress: &(dyn Fn(f64) -> bool + Sync),
) -> Result<Prepared, AnalysisError> {
    if !progress(0.0) {
        return Err(AnalysisError::Stopped);
    }
    let prepared = match params.engine {
        Engine::Fast => prepare_here(motion, params, progress),
        Engine::Reference => rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .thread_name(|i| format!("reference-{i}"))
            .build()
            .map_err(|e| AnalysisError::Threads(e.to_string()))?
            .install(|| prepare_here(motion, params, &|_| true)),
    }?;
    progress(1.0);
    Ok(prepared)
}

fn prepare_here(
    motion: &Motion,
    params: &AnalysisParams,
    progress: &(dyn Fn(f64) -> bool + Sync),
) -> Result<Prepared, AnalysisError> {
    if params.mirror && params.segment_metric != SegmentMetric::Chamfer {
        return Err(AnalysisError::MirrorNeedsChamfer);
    }
    if !(params.analysis_fps.is_finite() && params.analysis_fps > 0.0) {
        return Err(AnalysisError::BadRate(params.analysis_fps));
    }
    let stride = analysis_stride(motion.fps(), params.analysis_fps);
    let frames = motion.len_frames().div_ceil(stride);
    let bytes = table_bytes(frames);
    if bytes > MAX_TABLE_BYTES {
        return Err(AnalysisError::TooLong {
            frames,
            gib: bytes / 1024f64.powi(3),
        });
    }
    let started = Instant::now();
    let features = PoseFeatures::extract(motion, stride, &params.features)?;
    let features_time = started.elapsed();
    // The table (and its mirrored twin) is nearly all of the time: share the bar between them.
    let (table_share, base) = if params.mirror {
        (0.47, 0.05)
    } else {
        (0.93, 0.05)
    };
    progress(base);
    let started = Instant::now();
    let table = match params.engine {
        Engine::Fast => DistanceTable::build_between_reporting(&features, &features, &|f| {
            progress(base + table_share * f)
        })
        .ok_or(AnalysisError::Stopped)?,
        Engine::Reference => DistanceTable::build_reference(&features),
    };
    let analysis_frame_time_secs = motion.frame_time_secs() * stride as f64;
    let half = secs_to_frames(params.context_secs, analysis_frame_time_secs);
    let table = table.in_context(half);
    let mut table_time = started.elapsed();
    let cuts = CandidateCuts::regular(
        features.frames,
        analysis_frame_time_secs,
        params.cut_every_secs,
    )?;
    let cuts = if params.merge_short_tail {
        cuts.without_short_tail()
    } else {
        cuts
    };
    let mut problem = Problem::new(table, cuts, params.engine);
    if params.segment_metric == SegmentMetric::Chamfer {
        let started = Instant::now();
        let cells = if params.mirror {
            let mirror = features.mirrored(motion)?;
            let mirrored = DistanceTable::build_between_reporting(&features, &mirror, &|f| {
                progress(base + table_share * (1.0 + f))
            })
            .ok_or(AnalysisError::Stopped)?
            .in_context(half);
            let cells = CellMins::new(&problem.table, &problem.cuts, Some(&mirrored));
            (cells, Some(mirrored))
        } else {
            (CellMins::new(&problem.table, &problem.cuts, None), None)
        };
        problem = problem.with_chamfer(cells.0, cells.1);
        table_time += started.elapsed();
    }
    Ok(Prepared {
        stride,
        source_frames: motion.len_frames(),
        analysis_frame_time_secs,
        features,
        problem,
        features_time,
        table_time,
    })
}
