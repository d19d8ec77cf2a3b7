//! The hierarchical path (the paper's section 7): several captures, or one long one, cut into
//! chunks; a direct search on each chunk with a generous K of its own; then the chunks' classes
//! merged into the final ones ([`crate::analysis::merge`]).
//!
//! The first stage is independent per chunk: [`classify_chunks`] runs it alone and returns one
//! result per chunk, which `classify --chunks-only` writes, so that a batch engine can run the
//! chunks anywhere; [`merge()`] does the rest from those results and the captures. The one-process
//! run goes through the very same merge, so both give the same classes for the same seed.
//!
//! Order does not matter: captures are put in order of file name (then path) first, every chunk's
//! seed derives from the run's seed, its capture's file name and its index, and every parallel
//! part computes the same numbers whatever the thread count.

use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError, mpsc};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::classify::{
    Callback, Capture, Control, Outcome, Ready, Report, RunError, Stage, Timings, direct,
};
use super::settings::{Hierarchical, RunSettings};
use crate::analysis::fitness::Objective;
use crate::analysis::merge::{self, Assigned, Piece, Pool, Scoring, Source};
use crate::analysis::{self, analysis_stride, chunks, sweep};
use crate::motion::Motion;
use crate::report::{
    CaptureInfo, ChunkOut, ClassOut, Classification, RunParams, SCHEMA, SearchInfo, SearchPath,
    SegmentOut, StopReason,
};

/// Which path a run takes, and why, in words for the result and the terminal.
pub(crate) fn choose_path(
    captures: &[Capture],
    settings: &RunSettings,
) -> Result<(SearchPath, String), RunError> {
    let first = captures.first().ok_or(RunError::NoCapture)?;
    match settings.hierarchical {
        Hierarchical::On => Ok((SearchPath::Hierarchical, "--hierarchical on".into())),
        Hierarchical::Off if captures.len() > 1 => Err(RunError::Several(captures.len())),
        Hierarchical::Off => Ok((SearchPath::Direct, "--hierarchical off".into())),
        Hierarchical::Auto if captures.len() > 1 => Ok((
            SearchPath::Hierarchical,
            format!(
                "auto: {} captures are classified together hierarchically",
                captures.len()
            ),
        )),
        Hierarchical::Auto => {
            let stride = analysis_stride(first.motion.fps(), settings.analysis_fps);
            let frames = first.motion.len_frames().div_ceil(stride);
            let frame_time = first.motion.frame_time_secs() * stride as f64;
            let cuts = candidate_cuts(frames, frame_time, settings.cut_every_secs());
            let limit = settings.direct_limit_frames();
            let limit_cuts = settings.direct_limit_cuts();
            let rule = format!(
                "the direct limit of {limit} analysis frames and {limit_cuts} candidate cuts \
                 (3 chunks of {} s at {} fps)",
                settings.chunk_secs, settings.analysis_fps
            );
            let size = format!("{frames} analysis frames and {cuts} candidate cuts");
            if frames > limit || cuts > limit_cuts {
                Ok((
                    SearchPath::Hierarchical,
                    format!("auto: {size}, more than {rule}"),
                ))
            } else {
                Ok((SearchPath::Direct, format!("auto: {size}, within {rule}")))
            }
        }
    }
}

/// How many candidate cuts `frames` analysis frames `frame_time_secs` apart get at a spacing of
/// `every_secs` (0 where the spacing is unusable: the search itself then says why).
pub(crate) fn candidate_cuts(frames: usize, frame_time_secs: f64, every_secs: f64) -> usize {
    analysis::segments::CandidateCuts::regular(frames, frame_time_secs, every_secs)
        .map_or(0, |c| c.bits())
}

/// The order the captures are classified in: by file name, then by the whole path, so that the
/// order they are given in changes nothing.
pub fn canonical_order(paths: &[&Path]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..paths.len()).collect();
    let key = |p: &Path| {
        (
            p.file_name().map(|n| n.to_string_lossy().into_owned()),
            p.display().to_string(),
        )
    };
    order.sort_by_key(|&i| key(paths[i]));
    order
}

/// The seed of chunk `index` of the capture named `name`, under the run's `seed`.
pub fn chunk_seed(seed: u64, name: &str, index: usize) -> u64 {
    // FNV-1a of the file name: stable across platforms and versions.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    sweep::run_seed(seed ^ h, index + 1, 0xC4C)
}

/// The captures in canonical order, checked to share the first one's joint hierarchy.
fn ordered(captures: &[Capture]) -> Result<Vec<&Capture>, RunError> {
    let paths: Vec<&Path> = captures.iter().map(|c| c.path.as_path()).collect();
    let caps: Vec<&Capture> = canonical_order(&paths)
        .into_iter()
        .map(|i| &captures[i])
        .collect();
    let first = caps.first().ok_or(RunError::NoCapture)?;
    for c in &caps[1..] {
        let names = [
            first.path.display().to_string(),
            c.path.display().to_string(),
        ];
        if let Some(difference) = first
            .motion
            .skeleton()
            .hierarchy_difference_named(c.motion.skeleton(), [&names[0], &names[1]])
        {
            return Err(RunError::Hierarchy {
                path: c.path.display().to_string(),
                first: first.path.display().to_string(),
                difference,
            });
        }
    }
    Ok(caps)
}

/// A chunk to search: its capture (in canonical order), its index there and its source frames.
#[derive(Clone, Debug)]
struct PlannedChunk {
    capture: usize,
    index: usize,
    of: usize,
    frames: Range<usize>,
}

/// Every capture's chunks, capture by capture.
fn plan(caps: &[&Capture], pool: &Pool, settings: &RunSettings) -> Vec<PlannedChunk> {
    let mut out = Vec::new();
    for (ci, c) in caps.iter().enumerate() {
        let ranges = chunks::plan(&c.motion, settings.chunk_secs, pool.sources[ci].stride);
        let of = ranges.len();
        for (index, frames) in ranges.into_iter().enumerate() {
            out.push(PlannedChunk {
                capture: ci,
                index,
                of,
                frames,
            });
        }
    }
    out
}

/// Every capture's features for the merge.
fn pool(caps: &[&Capture], settings: &RunSettings) -> Result<Pool, RunError> {
    let params = settings.analysis_params();
    let sources = caps
        .par_iter()
        .map(|c| {
            Source::new(&c.motion, &params).map_err(|cause| RunError::Analysis {
                path: c.path.display().to_string(),
                cause,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Pool {
        sources,
        metric: settings.resolved().segment_distance.unwrap_or_default(),
    })
}

/// The file name a capture's chunk seeds derive from.
fn seed_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The largest K a chunk's own sweep goes to: a chunk of half a minute seldom holds more
/// movements, and every K costs a GA run.
pub const CHUNK_K_MAX: usize = 10;

/// Searches one chunk and returns its chunk result (or `None` when stopped before any
/// generation) and its timings. The chunk sweeps K over the run's
/// range up to [`CHUNK_K_MAX`] and keeps the K the run's K rule chooses; its cuts stay on the
/// candidate cuts (the merge moves them). The result records the run's own settings.
fn search_chunk(
    cap: &Capture,
    chunk: &PlannedChunk,
    stage: Stage,
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<ChunkRun, RunError> {
    let motion = &cap.motion;
    let poses = motion.poses()[chunk.frames.clone()].to_vec();
    let piece = Motion::new(motion.skeleton().clone(), motion.frame_time_secs(), poses)
        .map_err(|e| RunError::Chunks(format!("{}: {e}", cap.path.display())))?;
    let seed = chunk_seed(settings.seed, &seed_name(&cap.path), chunk.index);
    let mut own = settings.clone();
    own.seed = seed;
    own.k = None;
    let (a, b) = settings.k_range();
    // The chunk's own K rule decides, whatever `--k` the merge will take: a chunk's result
    // must not depend on the other chunks of the run, which a batch job does not see.
    own.k_range = Some((a, b.min(CHUNK_K_MAX).max(a)));
    own.hierarchical = Hierarchical::Off;
    // Cuts move to frame resolution once, at the end of the whole search: in the merge
    // (`merge::recut`), over the merged classes. Moved inside a chunk as well, they leave
    // slivers of a few frames that the merge then sends to the wrong class (30 s chunks at
    // K = labels, seeds 1-3: 13_29 0.920 against 0.946, 14_14 0.933 against 0.982).
    own.refine_secs = Some(0.0);
    let capture = Capture {
        path: cap.path.clone(),
        motion: Arc::new(piece),
    };
    let mut forward = |r: Report| match r {
        Report::Preparing(f) => progress(Report::Preparing(f)),
        Report::Generation(mut p) => {
            p.stage = stage;
            progress(Report::Generation(p))
        }
        Report::Stage(_) | Report::Prepared(_) | Report::Best(_) | Report::KFinished(..) => {
            Control::Continue
        }
    };
    let d = direct(&capture, &own, &mut forward)?;
    let result = d.outcome.classification.map(|mut c| {
        c.captures = vec![CaptureInfo::of(&cap.path, motion)];
        for s in &mut c.segments {
            s.capture = 0;
            s.start_frame += chunk.frames.start;
            s.end_frame += chunk.frames.start;
        }
        c.params.settings = settings.resolved();
        c.search = SearchInfo {
            path: SearchPath::Hierarchical,
            why: format!("chunk {} of {} of its capture", chunk.index + 1, chunk.of),
            chunks: Vec::new(),
            chunk: Some(ChunkOut {
                capture: 0,
                index: chunk.index,
                of: chunk.of,
                start_frame: chunk.frames.start,
                end_frame: chunk.frames.end,
                k: c.k,
                seed,
                d_max: d.d_max,
            }),
        };
        c
    });
    Ok(ChunkRun {
        result,
        timings: d.outcome.timings,
        distinct: d.outcome.distinct_evaluations,
    })
}

/// A chunk's search as [`search_chunk`] ended it.
struct ChunkRun {
    /// The chunk result; `None` when stopped before its first generation.
    result: Option<Classification>,
    timings: Timings,
    distinct: usize,
}

/// The most bytes the distance tables of the chunks searched at once may take together. With
/// the default 30 s chunks a table takes a few megabytes, so this only binds for chunks of
/// several minutes.
const IN_FLIGHT_TABLE_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;

/// How many chunks are searched at once: one per thread of the pool, as many as the largest
/// chunk's distance tables (`largest` analysis frames, two tables when `mirror`) allow within
/// [`IN_FLIGHT_TABLE_BYTES`], at least one and at most every chunk.
fn in_flight(largest: usize, mirror: bool, threads: usize, chunks: usize) -> usize {
    let tables = if mirror { 2.0 } else { 1.0 };
    let bytes = analysis::table_bytes(largest) * tables;
    let by_memory = (IN_FLIGHT_TABLE_BYTES / bytes.max(1.0)).floor() as usize;
    threads.min(by_memory).min(chunks).max(1)
}

/// The run's callback, shared by the chunks searched at once. Only the lead chunk (the first
/// not yet handed on, in canonical order) reports, so that the reports read as if the chunks
/// ran one after another. The others' reports are not passed on but kept, those of the chunk's
/// current GA run, to be passed on when the chunk's turn comes (so the bar starts where the
/// chunk stands and a plot of the run is whole); they wait while the callback holds (a pause),
/// and they end their search once the run is stopped. A `Stop` answered to any report stops
/// every chunk.
struct Relay<'p, 'a> {
    progress: Mutex<&'p mut Callback<'a>>,
    lead: AtomicUsize,
    stopped: AtomicBool,
    /// Each chunk's reports not passed on: its latest `Preparing`, or every `Generation` of its
    /// current GA run, so that the run's curve can be drawn whole once the chunk leads.
    kept: Mutex<Vec<Vec<Report>>>,
}

impl Relay<'_, '_> {
    /// Passes `report` on; `Stop` from then on once the callback says it.
    fn send(&self, report: Report) -> Control {
        let mut progress = self.progress.lock().unwrap_or_else(PoisonError::into_inner);
        self.forward(&mut **progress, report)
    }

    /// Passes `report` to `progress`, the callback already held; as [`Relay::send`].
    fn forward(&self, progress: &mut Callback<'_>, report: Report) -> Control {
        if progress(report) == Control::Stop {
            self.stop();
        }
        self.control()
    }

    /// Chunk `chunk` leads from now on: its `Stage`, then the reports kept for it, in order.
    ///
    /// The callback is held from before the chunk becomes the lead until its kept reports are
    /// passed on, and the lead changes only under the lock of the kept reports: so a report the
    /// chunk makes meanwhile is either kept in time to be passed on here, or passed on by the
    /// chunk itself after these.
    fn lead(&self, chunk: usize, of: usize) {
        let mut progress = self.progress.lock().unwrap_or_else(PoisonError::into_inner);
        let kept = {
            let mut kept = self.kept.lock().unwrap_or_else(PoisonError::into_inner);
            self.lead.store(chunk, Ordering::Release);
            kept.get_mut(chunk).map(std::mem::take).unwrap_or_default()
        };
        if self.control() == Control::Stop {
            return;
        }
        let stage = Report::Stage(Stage::Chunk { index: chunk, of });
        for report in std::iter::once(stage).chain(kept) {
            if self.forward(&mut **progress, report) == Control::Stop {
                return;
            }
        }
    }

    /// A report of chunk `chunk` (its index in the run): `Preparing` and `Generation` only.
    fn chunk_report(&self, chunk: usize, report: Report) -> Control {
        let mut kept = self.kept.lock().unwrap_or_else(PoisonError::into_inner);
        if self.lead.load(Ordering::Acquire) == chunk {
            drop(kept);
            return self.send(report);
        }
        if let Some(run) = kept.get_mut(chunk) {
            let same_run = match (run.last(), &report) {
                (Some(Report::Generation(a)), Report::Generation(b)) => {
                    (a.k, a.run) == (b.k, b.run)
                }
                _ => false,
            };
            if !same_run {
                run.clear();
            }
            run.push(report);
        }
        drop(kept);
        // Held here while the lead's report is (a pause holds it).
        drop(self.progress.lock().unwrap_or_else(PoisonError::into_inner));
        self.control()
    }

    fn stop(&self) {
        self.stopped.store(true, Ordering::Release);
    }

    fn control(&self) -> Control {
        if self.stopped.load(Ordering::Acquire) {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

/// Stops the run when dropped by a panic.
struct StopOnPanic<'r, 'p, 'a>(&'r Relay<'p, 'a>);

impl Drop for StopOnPanic<'_, '_, '_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.stop();
        }
    }
}

/// Searches the planned chunks, [`in_flight`] of them at once in a thread pool as large as the
/// calling one, and hands each chunk's run to `each` on the calling thread, in canonical order,
/// with the relay to report through. Reports `Stage(Chunk)` as each chunk becomes the lead. Once
/// the run is stopped no chunk starts, and the chunks searching end at their next generation;
/// the chunks started are always a prefix of the plan, and every one is handed on. Gives whether
/// the run was stopped, or the first error in canonical order.
///
/// Each chunk's result depends only on its frames, its seed and the settings, and the results
/// are handed on in one order, so how many run at once changes nothing but the time.
fn search_chunks(
    caps: &[&Capture],
    pool: &Pool,
    planned: &[PlannedChunk],
    settings: &RunSettings,
    progress: &mut Callback<'_>,
    mut each: impl FnMut(usize, ChunkRun, &Relay<'_, '_>),
) -> Result<bool, RunError> {
    let of = planned.len();
    if of == 0 {
        return Ok(false);
    }
    let threads = rayon::current_num_threads();
    let largest = planned
        .iter()
        .map(|c| {
            c.frames
                .len()
                .div_ceil(pool.sources[c.capture].stride.max(1))
        })
        .max()
        .unwrap_or(0);
    let width = in_flight(largest, settings.analysis_params().mirror, threads, of);
    // The chunks' own parallel work runs in a pool the size of the caller's (the app's is a
    // thread short of the machine). Without one, the chunks search on the global pool.
    let searching = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("chunk-{i}"))
        .build()
        .ok();
    let relay = Relay {
        progress: Mutex::new(progress),
        lead: AtomicUsize::new(0),
        stopped: AtomicBool::new(false),
        kept: Mutex::new(vec![Vec::new(); of]),
    };
    if relay.send(Report::Stage(Stage::Chunk { index: 0, of })) == Control::Stop {
        return Ok(true);
    }
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<Result<ChunkRun, RunError>>> = (0..of).map(|_| None).collect();
    let mut failure = None;
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        for _ in 0..width {
            let tx = tx.clone();
            let (relay, next, searching) = (&relay, &next, &searching);
            s.spawn(move || {
                // A panic here stops the other chunks too; the scope passes it on.
                let _stop_on_panic = StopOnPanic(relay);
                while relay.control() == Control::Continue {
                    let gi = next.fetch_add(1, Ordering::AcqRel);
                    let Some(chunk) = planned.get(gi) else {
                        break;
                    };
                    let stage = Stage::Chunk { index: gi, of };
                    let search = || {
                        let mut report = |r: Report| relay.chunk_report(gi, r);
                        search_chunk(caps[chunk.capture], chunk, stage, settings, &mut report)
                    };
                    let run = match searching {
                        Some(p) => p.install(search),
                        None => search(),
                    };
                    if run.is_err() {
                        relay.stop();
                    }
                    if tx.send((gi, run)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut lead = 0;
        for (gi, run) in rx {
            slots[gi] = Some(run);
            while let Some(run) = slots.get_mut(lead).and_then(Option::take) {
                match run {
                    Ok(run) if failure.is_none() => each(lead, run, &relay),
                    Ok(_) => {}
                    Err(e) => {
                        failure.get_or_insert(e);
                    }
                }
                lead += 1;
                if lead < of {
                    relay.lead(lead, of);
                }
            }
        }
    });
    match failure {
        Some(e) => Err(e),
        None => Ok(relay.control() == Control::Stop),
    }
}

/// The first stage alone: every chunk's result, in canonical order (what `classify
/// --chunks-only` writes). Stopping ends the chunks searching at their next generation and
/// starts no more; the results so far are returned.
pub fn classify_chunks(
    captures: &[Capture],
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<Vec<Classification>, RunError> {
    let settings = &settings.for_captures(captures.len());
    settings.check().map_err(|cause| RunError::Settings {
        path: captures
            .first()
            .map(|c| c.path.display().to_string())
            .unwrap_or_default(),
        cause,
    })?;
    let caps = ordered(captures)?;
    let pool = pool(&caps, settings)?;
    let planned = plan(&caps, &pool, settings);
    let mut out = Vec::with_capacity(planned.len());
    search_chunks(&caps, &pool, &planned, settings, progress, |_, run, _| {
        out.extend(run.result)
    })?;
    Ok(out)
}

/// Medoid pieces and their distances, grown chunk by chunk (only new pairs are computed).
#[derive(Default)]
struct Medoids {
    pieces: Vec<Piece>,
    d: Vec<f64>,
}

impl Medoids {
    fn extend(&mut self, pool: &Pool, new: &[Piece]) {
        let old = self.pieces.len();
        let mut all = self.pieces.clone();
        all.extend_from_slice(new);
        let n = all.len();
        let fresh: Vec<Vec<f64>> = (old..n)
            .into_par_iter()
            .map(|i| (0..i).map(|j| pool.distance(&all[i], &all[j])).collect())
            .collect();
        let mut d = vec![0.0; n * n];
        for i in 0..old {
            d[i * n..i * n + old].copy_from_slice(&self.d[i * old..(i + 1) * old]);
        }
        for (r, row) in fresh.iter().enumerate() {
            let i = old + r;
            for (j, &v) in row.iter().enumerate() {
                d[i * n + j] = v;
                d[j * n + i] = v;
            }
        }
        self.pieces = all;
        self.d = d;
    }
}

/// A chunk result placed in the run: its capture (in canonical order) and the result.
struct Placed<'a> {
    capture: usize,
    result: &'a Classification,
    chunk: ChunkOut,
}

/// The chunks' classes as merge items, chunk by chunk: the seconds each class covers and its
/// medoid's own seconds (the medoids themselves are [`medoid_pieces`]).
fn items(placed: &[Placed<'_>]) -> (Vec<f64>, Vec<f64>) {
    let mut weights = Vec::new();
    let mut lengths = Vec::new();
    for p in placed {
        let c = p.result;
        for class in &c.classes {
            weights.push(c.class_secs(class.id));
            lengths.push(c.segment_secs(&c.segments[class.medoid_segment]));
        }
    }
    (weights, lengths)
}

/// The medoid of each class of the chunk result `c` (of capture `capture`), as a piece: the
/// merge's items, in the order of [`items`].
fn medoid_pieces(pool: &Pool, capture: usize, c: &Classification) -> Vec<Piece> {
    c.classes
        .iter()
        .map(|class| piece(pool, capture, &c.segments[class.medoid_segment]))
        .collect()
}

fn piece(pool: &Pool, capture: usize, s: &SegmentOut) -> Piece {
    let r = pool.sources[capture].analysis_range(s.start_frame, s.end_frame);
    Piece {
        capture,
        start: r.start,
        end: r.end,
    }
}

/// The K the merge runs: `--k` (which the chunks must have found), else the range clipped to
/// the chunks' classes.
fn merge_ks(settings: &RunSettings, found: usize) -> Result<Vec<usize>, RunError> {
    if let Some(k) = settings.k {
        if k > found {
            return Err(RunError::TooFewClasses { k, found });
        }
        return Ok(vec![k]);
    }
    let (a, b) = settings.k_range();
    let ks: Vec<usize> = (a..=b.min(found)).collect();
    if ks.is_empty() {
        return Err(RunError::TooFewForRange { from: a, found });
    }
    Ok(ks)
}

/// The scoring constants of the merge of `placed`.
fn scoring(settings: &RunSettings, placed: &[Placed<'_>]) -> Scoring {
    let r = settings.resolved();
    let mut total_secs = 0.0;
    let mut within = 0.0;
    let mut d_max: f64 = 0.0;
    for p in placed {
        let secs: f64 = p
            .result
            .segments
            .iter()
            .map(|s| p.result.segment_secs(s))
            .sum();
        total_secs += secs;
        within += p.result.reconstruction_error * p.chunk.d_max * secs;
        d_max = d_max.max(p.chunk.d_max);
    }
    Scoring {
        omega: r.omega,
        floor_secs: match r.objective.unwrap_or_default() {
            Objective::Paper => 0.0,
            Objective::FlooredCompression => r.min_medoid_secs,
        },
        total_secs,
        d_max,
        within_secs_distance: within,
    }
}

/// The merged classification of `placed` at the medoid clustering `run`: with `full`, every
/// segment assigned to its nearest final medoid and refined; without, each segment takes the
/// final class of its chunk class (the quick form shown while chunks are still running).
#[allow(clippy::too_many_arguments)]
fn merged(
    pool: &Pool,
    caps: &[&Capture],
    placed: &[Placed<'_>],
    medoids: &Medoids,
    run: &merge::MedoidRun,
    scoring: &Scoring,
    params: RunParams,
    why: &str,
    full: bool,
    stop: &mut dyn FnMut() -> bool,
) -> Classification {
    // Every segment, chunk by chunk, with the item of its chunk class.
    let mut segments: Vec<Assigned> = Vec::new();
    let mut item_of_segment: Vec<usize> = Vec::new();
    let mut first_item = 0;
    for (gi, p) in placed.iter().enumerate() {
        let c = p.result;
        for s in &c.segments {
            segments.push(Assigned {
                piece: piece(pool, p.capture, s),
                frames: (s.start_frame, s.end_frame),
                chunk: gi,
                class: 0,
                distance: 0.0,
            });
            item_of_segment.push(first_item + s.class);
        }
        first_item += c.classes.len();
    }
    let mut finals: Vec<Piece> = run
        .clustering
        .medoids
        .iter()
        .map(|&m| medoids.pieces[m])
        .collect();
    // A stop between the steps keeps what the steps so far made.
    if full && !stop() {
        merge::assign_all(pool, &mut segments, &finals);
        for _ in 0..2 {
            if stop() || !merge::refine(pool, &mut segments, &mut finals, &medoids.pieces) {
                break;
            }
        }
        if !stop() {
            let strides: Vec<usize> = pool.sources.iter().map(|s| s.stride).collect();
            // The direct search's frame-resolution cuts, in the analysis frames of the captures
            // (which share one rate).
            let frame_time = pool
                .sources
                .first()
                .map_or(0.0, |s| s.analysis_frame_time_secs);
            let radius = crate::analysis::secs_to_frames(params.settings.refine_secs(), frame_time);
            merge::recut(pool, &mut segments, &finals, &strides, radius);
        }
    } else {
        for (s, &item) in segments.iter_mut().zip(&item_of_segment) {
            s.class = run.clustering.assignment[item];
            let m = run.clustering.medoids[s.class];
            s.distance = medoids.d[item * medoids.pieces.len() + m];
        }
    }
    // A medoid is its own class's member, whatever the ties.
    for s in &mut segments {
        if let Some(c) = finals.iter().position(|m| *m == s.piece) {
            s.class = c;
            s.distance = 0.0;
        }
    }
    // Segments of one class that meet at a chunk's edge become one (never a medoid).
    let mut joined: Vec<Assigned> = Vec::with_capacity(segments.len());
    for s in segments {
        if let Some(last) = joined.last_mut()
            && last.chunk != s.chunk
            && last.piece.capture == s.piece.capture
            && last.frames.1 == s.frames.0
            && last.class == s.class
            && !finals.contains(&last.piece)
            && !finals.contains(&s.piece)
        {
            let (la, sa) = (last.piece.len() as f64, s.piece.len() as f64);
            last.distance = (last.distance * la + s.distance * sa) / (la + sa).max(1.0);
            last.frames.1 = s.frames.1;
            last.piece.end = s.piece.end;
            last.chunk = s.chunk;
            continue;
        }
        joined.push(s);
    }
    build(caps, placed, &joined, &finals, run, scoring, params, why)
}

/// The classification of assigned segments: classes numbered by first appearance, scores as
/// Eq. 3 to 5.
#[allow(clippy::too_many_arguments)]
fn build(
    caps: &[&Capture],
    placed: &[Placed<'_>],
    segments: &[Assigned],
    finals: &[Piece],
    run: &merge::MedoidRun,
    scoring: &Scoring,
    params: RunParams,
    why: &str,
) -> Classification {
    let k = finals.len();
    let mut id_of = vec![usize::MAX; k];
    let mut next = 0;
    for s in segments {
        if id_of[s.class] == usize::MAX {
            id_of[s.class] = next;
            next += 1;
        }
    }
    let out: Vec<SegmentOut> = segments
        .iter()
        .map(|s| SegmentOut {
            capture: s.piece.capture,
            start_frame: s.frames.0,
            end_frame: s.frames.1,
            class: id_of[s.class],
        })
        .collect();
    let mut classes: Vec<ClassOut> = (0..k)
        .filter(|&c| id_of[c] != usize::MAX)
        .map(|c| ClassOut {
            id: id_of[c],
            medoid_segment: segments
                .iter()
                .position(|s| s.piece == finals[c])
                .unwrap_or(0),
            members: (0..segments.len())
                .filter(|&i| segments[i].class == c)
                .collect(),
        })
        .collect();
    classes.sort_by_key(|c| c.id);
    let secs = |s: &Assigned| {
        let c = caps[s.piece.capture];
        (s.frames.1 - s.frames.0) as f64 * c.motion.frame_time_secs()
    };
    let total = scoring.total_secs.max(f64::MIN_POSITIVE);
    let compression = classes
        .iter()
        .map(|c| secs(&segments[c.medoid_segment]).max(scoring.floor_secs))
        .sum::<f64>()
        / total;
    let error: f64 = segments.iter().map(|s| secs(s) * s.distance).sum::<f64>() / total;
    let reconstruction_error = if scoring.d_max > 0.0 {
        error / scoring.d_max
    } else {
        0.0
    };
    let fitness =
        1.0 / (scoring.omega * compression + (1.0 - scoring.omega) * reconstruction_error);
    let stalled = placed
        .iter()
        .all(|p| p.result.stop_reason == StopReason::Stalled);
    let baseline = placed
        .iter()
        .all(|p| p.result.stop_reason == StopReason::Baseline);
    Classification {
        schema: SCHEMA.to_string(),
        captures: caps
            .iter()
            .map(|c| CaptureInfo::of(&c.path, &c.motion))
            .collect(),
        search: SearchInfo {
            path: SearchPath::Hierarchical,
            why: why.to_string(),
            chunks: placed
                .iter()
                .map(|p| ChunkOut {
                    capture: p.capture,
                    ..p.chunk
                })
                .collect(),
            chunk: None,
        },
        params,
        k: classes.len(),
        fitness,
        compression,
        reconstruction_error,
        stop_reason: if baseline {
            StopReason::Baseline
        } else if stalled {
            StopReason::Stalled
        } else {
            StopReason::Generations
        },
        segments: out,
        classes,
        sweep: vec![run.point],
        history: Vec::new(),
    }
}

/// The merge of the chunk results `placed`: the medoid sweep, the K rule, then (with `full`)
/// the assignment of every segment and its refinement. With `progress`, reports a `KFinished`
/// per K and a `Stage(Merge)` between the steps, whose `Stop` ends the merge with what it has
/// (the chunks' classes merged at the chosen K, each segment in its chunk class's class); the
/// second value says whether it was stopped so. A run `stopped` before the merge takes `--k`
/// only as far as the classes found allow.
#[allow(clippy::too_many_arguments)]
fn merge_placed(
    pool: &Pool,
    caps: &[&Capture],
    placed: &[Placed<'_>],
    medoids: &Medoids,
    settings: &RunSettings,
    why: &str,
    full: bool,
    stopped: bool,
    mut progress: Option<&mut Callback<'_>>,
) -> Result<(Classification, bool), RunError> {
    let (weights, lengths) = items(placed);
    let n = medoids.pieces.len();
    let ks = if stopped {
        let mut clipped = settings.clone();
        clipped.k = settings.k.map(|k| k.min(n));
        merge_ks(&clipped, n)?
    } else {
        merge_ks(settings, n)?
    };
    let scoring = scoring(settings, placed);
    let runs = merge::medoid_sweep(n, &weights, &lengths, &medoids.d, &ks, &scoring);
    let points: Vec<sweep::SweepPoint> = runs.iter().map(|r| r.point).collect();
    let chosen = sweep::choose(&points, settings.k_select()).unwrap_or(0);
    let first = caps.first().map(|c| &c.motion);
    let stride = first.map_or(1, |m| analysis_stride(m.fps(), settings.analysis_fps));
    let params = RunParams {
        settings: settings.resolved(),
        analysis_stride: stride,
        effective_analysis_fps: first.map_or(0.0, |m| m.fps() / stride as f64),
        ks_run: ks.clone(),
    };
    let mut halted = false;
    if let Some(progress) = progress.as_deref_mut() {
        for run in &runs {
            let mut c = merged(
                pool,
                caps,
                placed,
                medoids,
                run,
                &scoring,
                params.clone(),
                why,
                false,
                &mut || false,
            );
            c.stop_reason = StopReason::Running;
            if progress(Report::KFinished(run.point, Arc::new(c))) == Control::Stop {
                halted = true;
            }
        }
    }
    let mut stop = || {
        halted = halted
            || progress
                .as_deref_mut()
                .is_some_and(|p| p(Report::Stage(Stage::Merge)) == Control::Stop);
        halted
    };
    let mut c = merged(
        pool,
        caps,
        placed,
        medoids,
        &runs[chosen],
        &scoring,
        params,
        why,
        full,
        &mut stop,
    );
    c.sweep = points;
    Ok((c, halted))
}

/// The hierarchical path in one process: the chunks searched side by side ([`search_chunks`]),
/// a quick merge shown as each finishes in canonical order, then the full merge.
pub(crate) fn hierarchical(
    captures: &[Capture],
    settings: &RunSettings,
    why: String,
    progress: &mut Callback<'_>,
) -> Result<Outcome, RunError> {
    let started = Instant::now();
    let first_path = captures
        .first()
        .map(|c| c.path.display().to_string())
        .unwrap_or_default();
    settings.check().map_err(|cause| RunError::Settings {
        path: first_path,
        cause,
    })?;
    let caps = ordered(captures)?;
    let pool = pool(&caps, settings)?;
    let planned = plan(&caps, &pool, settings);
    let of = planned.len();
    let total_frames: usize = pool.sources.iter().map(|s| s.frames).sum();
    let total_secs: f64 = caps.iter().map(|c| c.motion.duration_secs()).sum();
    let ks = match settings.k {
        Some(k) => vec![k],
        None => {
            let (a, b) = settings.k_range();
            (a..=b).collect()
        }
    };
    let ready = Ready {
        ks,
        cuts: (total_secs / settings.cut_every_secs()) as usize,
        analysis_frames: total_frames,
        secs: started.elapsed().as_secs_f64(),
        warning: None,
    };
    let mut stopped = progress(Report::Prepared(ready)) == Control::Stop;
    let mut done: Vec<(usize, Classification)> = Vec::new();
    let mut medoids = Medoids::default();
    let mut timings = Timings::default();
    let mut distinct = 0;
    let mut last_quick: Option<(Instant, Duration)> = None;
    let chunks_started = Instant::now();
    if !stopped {
        stopped = search_chunks(
            &caps,
            &pool,
            &planned,
            settings,
            progress,
            |gi, run, relay| {
                timings.features += run.timings.features;
                timings.table += run.timings.table;
                timings.search += run.timings.search;
                distinct += run.distinct;
                let Some(result) = run.result else {
                    return;
                };
                let capture = planned[gi].capture;
                medoids.extend(&pool, &medoid_pieces(&pool, capture, &result));
                done.push((capture, result));
                // A quick merge of the chunks so far, for the live view; skipped when the last one
                // took more than a fifth of the time since.
                let due = last_quick.is_none_or(|(at, took)| at.elapsed() >= took * 5);
                if gi + 1 < of && due && relay.control() == Control::Continue {
                    let quick_started = Instant::now();
                    let placed = place(&done);
                    if let Ok((mut c, _)) = merge_placed(
                        &pool, &caps, &placed, &medoids, settings, &why, false, false, None,
                    ) {
                        c.stop_reason = StopReason::Running;
                        relay.send(Report::Best(Arc::new(c)));
                    }
                    last_quick = Some((Instant::now(), quick_started.elapsed()));
                }
            },
        )?;
    }
    // Chunks searched side by side each count their own time: their phases are shared out
    // over the stage's wall time, so that they add up to it.
    let sum = timings.features + timings.table + timings.search;
    let wall = chunks_started.elapsed();
    if sum > wall {
        let share = wall.as_secs_f64() / sum.as_secs_f64();
        timings.features = timings.features.mul_f64(share);
        timings.table = timings.table.mul_f64(share);
        timings.search = timings.search.mul_f64(share);
    }
    if done.is_empty() {
        return Ok(Outcome {
            classification: None,
            stopped,
            timings,
            distinct_evaluations: distinct,
        });
    }
    if progress(Report::Stage(Stage::Merge)) == Control::Stop {
        stopped = true;
    }
    let merging = Instant::now();
    let placed = place(&done);
    // Stopped before the merge: the quick merge, which takes a moment, not the full one.
    let (c, halted) = merge_placed(
        &pool,
        &caps,
        &placed,
        &medoids,
        settings,
        &why,
        !stopped,
        stopped,
        Some(progress),
    )?;
    timings.search += merging.elapsed();
    finish(c, stopped || halted, &caps, timings, distinct)
}

/// The outcome of a merged classification: marked stopped when `stopped`, refused when a score
/// is not a finite number.
fn finish(
    mut c: Classification,
    stopped: bool,
    caps: &[&Capture],
    timings: Timings,
    distinct_evaluations: usize,
) -> Result<Outcome, RunError> {
    if stopped {
        c.stop_reason = StopReason::Stopped;
    }
    if let Err(what) = c.check_finite() {
        return Err(RunError::NotFinite {
            path: caps[0].path.display().to_string(),
            what,
        });
    }
    Ok(Outcome {
        classification: Some(c),
        stopped,
        timings,
        distinct_evaluations,
    })
}

fn place(done: &[(usize, Classification)]) -> Vec<Placed<'_>> {
    done.iter()
        .filter_map(|(capture, result)| {
            result.search.chunk.map(|chunk| Placed {
                capture: *capture,
                result,
                chunk,
            })
        })
        .collect()
}

/// The second stage from chunk results (as `classify --chunks-only` wrote them) and their
/// captures: the same merge as the one-process run, so the same classes for the same seed.
/// `settings` are the run's (the chunk files carry them; the K options may be changed). Every
/// chunk of every capture must be there exactly once.
pub fn merge(
    chunks: &[(String, Classification)],
    captures: &[Capture],
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<Outcome, RunError> {
    let started = Instant::now();
    let settings = &settings.for_captures(captures.len());
    let caps = ordered(captures)?;
    let pool = pool(&caps, settings)?;
    // Each chunk result to its capture, by the capture's file.
    let mut done: Vec<(usize, Classification)> = Vec::new();
    for (name, c) in chunks {
        if c.search.chunk.is_none() {
            return Err(RunError::Chunks(format!(
                "{name}: not a chunk result (classify --chunks-only writes them)"
            )));
        }
        let Some(info) = c.captures.first() else {
            return Err(RunError::Chunks(format!("{name}: lists no capture")));
        };
        let Some(ci) = caps
            .iter()
            .position(|cap| crate::files::same_file(&cap.path, Path::new(&info.path)))
        else {
            return Err(RunError::Chunks(format!(
                "{name}: its capture {} is not among the captures given",
                crate::files::printable(&info.path)
            )));
        };
        if let Some(why) = info.mismatch(&caps[ci].motion, &caps[ci].path.display().to_string()) {
            return Err(RunError::Chunks(format!("{name}: {why}")));
        }
        done.push((ci, c.clone()));
    }
    done.sort_by_key(|(ci, c)| (*ci, c.search.chunk.map_or(0, |k| k.index)));
    // Every chunk of every capture, once, tiling it.
    for (ci, cap) in caps.iter().enumerate() {
        let mine: Vec<ChunkOut> = done
            .iter()
            .filter(|(c, _)| *c == ci)
            .filter_map(|(_, r)| r.search.chunk)
            .collect();
        let of = mine.first().map_or(0, |c| c.of);
        let tiles = !mine.is_empty()
            && mine
                .iter()
                .enumerate()
                .all(|(i, c)| c.index == i && c.of == of)
            && mine.len() == of
            && mine.windows(2).all(|w| w[0].end_frame == w[1].start_frame)
            && mine[0].start_frame == 0
            && mine[of - 1].end_frame == cap.motion.len_frames();
        if !tiles {
            let have: Vec<String> = mine.iter().map(|c| (c.index + 1).to_string()).collect();
            return Err(RunError::Chunks(format!(
                "{}: its chunk results do not cover it once each: found chunk(s) [{}] of {}",
                cap.path.display(),
                have.join(", "),
                of
            )));
        }
    }
    let mut medoids = Medoids::default();
    let mut new = Vec::new();
    for (ci, c) in &done {
        new.extend(medoid_pieces(&pool, *ci, c));
    }
    medoids.extend(&pool, &new);
    let _ = progress(Report::Stage(Stage::Merge));
    // The reason the one-process run would give, so that both results say the same.
    let why = match choose_path(captures, settings) {
        Ok((SearchPath::Hierarchical, why)) => why,
        _ => "--chunks-only".to_string(),
    };
    let placed = place(&done);
    let (c, stopped) = merge_placed(
        &pool,
        &caps,
        &placed,
        &medoids,
        settings,
        &why,
        true,
        false,
        Some(progress),
    )?;
    let timings = Timings {
        search: started.elapsed(),
        ..Timings::default()
    };
    finish(c, stopped, &caps, timings, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_in_flight_are_one_per_thread_unless_their_tables_would_not_fit() {
        // 30 s chunks at 30 analysis frames a second: a few megabytes each.
        assert_eq!(in_flight(900, true, 2, 60), 2);
        assert_eq!(in_flight(900, true, 8, 3), 3);
        assert_eq!(in_flight(900, true, 1, 60), 1);
        // 10-minute chunks take 1.2 GiB a table, so one at a time; 400 s chunks 0.54 GiB.
        assert_eq!(in_flight(18_000, false, 2, 6), 1);
        assert_eq!(in_flight(12_000, false, 8, 6), 3);
        assert_eq!(in_flight(12_000, true, 8, 6), 1);
        // Never none, even for a table past the budget.
        assert_eq!(in_flight(40_000, true, 2, 2), 1);
        assert_eq!(in_flight(0, false, 2, 0), 1);
    }

    fn synthetic(fps: f64, duration_secs: f64) -> Capture {
        let made = crate::motion::synth::generate(&crate::motion::synth::SynthParams {
            seed: 1,
            fps,
            duration_secs,
        })
        .unwrap();
        Capture {
            path: "take.bvh".into(),
            motion: Arc::new(made.motion),
        }
    }

    #[test]
    fn auto_counts_candidate_cuts_as_well_as_frames() {
        let settings = RunSettings::default();
        assert_eq!(settings.direct_limit_frames(), 2700);
        assert_eq!(settings.direct_limit_cuts(), 179);
        let path = |c: &Capture| choose_path(std::slice::from_ref(c), &settings).unwrap();
        // A minute at 30 fps: 1800 frames and 119 cuts, within both limits.
        let (taken, why) = path(&synthetic(30.0, 60.0));
        assert_eq!(taken, SearchPath::Direct, "{why}");
        assert!(
            why.contains("1800 analysis frames and 119 candidate cuts"),
            "{why}"
        );
        // 200 s at 10 fps: fewer frames (2000) than the limit, but 399 cuts, as a long capture
        // has; its genome would be as long, so it takes the hierarchical path.
        let (taken, why) = path(&synthetic(10.0, 200.0));
        assert_eq!(taken, SearchPath::Hierarchical, "{why}");
        assert!(
            why.contains("2000 analysis frames and 399 candidate cuts"),
            "{why}"
        );
        // The limit follows the run's cut spacing: at one cut a second it is 89 cuts, and the
        // minute at 30 fps (59 cuts) stays direct.
        let sparse = RunSettings {
            cut_every_secs: Some(1.0),
            ..RunSettings::default()
        };
        assert_eq!(sparse.direct_limit_cuts(), 89);
        let (taken, why) = choose_path(&[synthetic(30.0, 60.0)], &sparse).unwrap();
        assert_eq!(taken, SearchPath::Direct, "{why}");
    }
}
