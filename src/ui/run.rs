//! The run view: the state a run's worker events build, with no egui and no worker in it, so
//! [`Run::apply`] is tested with plain events.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use crate::analysis::sweep::{KSelection, SweepPoint};
use crate::report::Classification;
use crate::worker::gallery::BestSoFar;
use crate::worker::{Event, Progress, Stage};

/// Where a run stands.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// Nothing running.
    Idle,
    /// Features and the distance table, with the fraction done.
    Preparing(f64),
    /// The GA is running.
    Running,
    /// The GA is paused.
    Paused,
    /// Finished by itself.
    Finished,
    /// Stopped by the user.
    Stopped,
    /// Failed, with the message.
    Failed(String),
}

/// A run and everything it has reported.
pub struct Run {
    status: RunStatus,
    /// The stage of a hierarchical search (a chunk, or the merge); `None` on the direct path.
    stage: Option<Stage>,
    search_started: Option<Instant>,
    ks: Vec<usize>,
    latest: Option<Progress>,
    /// `[generation, best, mean]` of the GA run in progress.
    history: Vec<[f64; 3]>,
    /// `[generation, R, E']` of each new best of the GA run in progress.
    quality: Vec<[f64; 3]>,
    generations_seen: usize,
    sweep: Vec<SweepPoint>,
    per_k: BTreeMap<usize, Arc<Classification>>,
    live: Option<Arc<Classification>>,
    result: Option<Arc<Classification>>,
    warning: Option<String>,
    search_secs: Option<f64>,
    select: KSelection,
    /// Whether the classification was loaded (a project), not searched for in this session.
    loaded: bool,
    /// What the gallery shows: the best so far under the K rule, ids kept steady.
    gallery: BestSoFar,
    /// `(seconds since the search started, fraction done)` at each batch of generations, the
    /// last few, for the time-left estimate.
    pace: Vec<(f64, f64)>,
}

/// Estimates of the time left that must agree before one is shown.
pub const ETA_SAMPLES: usize = 6;
/// How far apart (as a fraction of the latest) those estimates may be.
pub const ETA_SPREAD: f64 = 0.25;
/// Seconds of search before any estimate is shown: start-up dominates the first ones.
pub const ETA_AFTER_SECS: f64 = 3.0;

/// The time left once it can be trusted, from `(elapsed seconds, fraction done)` samples in
/// order: after [`ETA_AFTER_SECS`], when the last [`ETA_SAMPLES`] estimates agree within
/// [`ETA_SPREAD`]; the latest estimate then. `None` before.
pub fn settled_eta(pace: &[(f64, f64)]) -> Option<f64> {
    let &(elapsed, _) = pace.last()?;
    if elapsed < ETA_AFTER_SECS || pace.len() < ETA_SAMPLES {
        return None;
    }
    let estimates: Vec<f64> = pace[pace.len() - ETA_SAMPLES..]
        .iter()
        .map(|&(e, f)| {
            if f > 0.0 {
                e * (1.0 - f) / f
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let latest = *estimates.last()?;
    let (lo, hi) = estimates
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    (latest.is_finite() && hi - lo <= ETA_SPREAD * latest.max(1.0)).then_some(latest)
}

impl Run {
    /// A run that is starting, whose sweep chooses K by `select`.
    pub fn new(select: KSelection) -> Self {
        Self {
            status: RunStatus::Preparing(0.0),
            stage: None,
            search_started: None,
            ks: Vec::new(),
            latest: None,
            history: Vec::new(),
            quality: Vec::new(),
            generations_seen: 0,
            sweep: Vec::new(),
            per_k: BTreeMap::new(),
            live: None,
            result: None,
            warning: None,
            search_secs: None,
            select,
            loaded: false,
            gallery: BestSoFar::new(select),
            pace: Vec::new(),
        }
    }

    /// A finished run showing a saved classification (an opened project).
    pub fn finished(c: Arc<Classification>) -> Self {
        // A classification that does not say how K was chosen gets the plot that claims nothing.
        let select = c.k_select().unwrap_or_default();
        let mut run = Self::new(select);
        run.status = RunStatus::Finished;
        run.ks = c.sweep.iter().map(|p| p.k).collect();
        run.sweep = c.sweep.clone();
        run.per_k.insert(c.k, c.clone());
        // The file does not say how long its search took.
        run.loaded = true;
        run.gallery.finished(c.clone());
        run.result = Some(c);
        run
    }

    /// Whether the worker is still going.
    pub fn is_active(&self) -> bool {
        matches!(
            self.status,
            RunStatus::Preparing(_) | RunStatus::Running | RunStatus::Paused
        )
    }

    /// Seconds left, estimated from the time per generation so far; an upper bound, since runs
    /// may stop early. `None` until the estimate has settled ([`settled_eta`]).
    pub fn eta_secs(&self) -> Option<f64> {
        let p = self.latest?;
        let started = self.search_started?;
        settled_eta(&self.pace)?;
        let f = p.fraction();
        let elapsed = started.elapsed().as_secs_f64();
        (f > 0.0).then(|| elapsed * (1.0 - f) / f)
    }

    /// Applies one worker event; returns the message of a failure, to show.
    pub fn apply(&mut self, event: Event) -> Option<String> {
        match event {
            Event::Stage(stage) => {
                self.stage = Some(stage);
                // A chunk starts with its own table; the merge has none.
                let next = match stage {
                    Stage::Chunk { .. } => RunStatus::Preparing(0.0),
                    Stage::Direct | Stage::Merge => RunStatus::Running,
                };
                if self.status != RunStatus::Paused {
                    self.status = next;
                }
            }
            Event::Preparing(f) => {
                if self.status != RunStatus::Paused {
                    self.status = RunStatus::Preparing(f);
                }
            }
            Event::Prepared(ready) => {
                self.ks = ready.ks;
                self.warning = ready.warning;
                self.status = RunStatus::Running;
                self.search_started = Some(Instant::now());
            }
            Event::Generations(batch) => self.generations(batch),
            Event::Best(c) => {
                let g = self.latest.map_or(0.0, |p| p.report.generation as f64);
                self.quality
                    .push([g, c.compression, c.reconstruction_error]);
                self.gallery.best(c.clone());
                self.live = Some(c);
            }
            Event::KFinished(point, c) => {
                self.sweep.push(point);
                self.gallery.k_finished(point, c.clone());
                self.per_k.insert(point.k, c);
            }
            Event::Finished {
                result,
                stopped,
                secs,
            } => {
                if let Some(r) = &result
                    && r.sweep.len() > 1
                {
                    self.sweep = r.sweep.clone();
                }
                if let Some(r) = &result {
                    self.gallery.finished(r.clone());
                }
                self.result = result;
                self.search_secs = Some(secs);
                self.status = if stopped {
                    RunStatus::Stopped
                } else {
                    RunStatus::Finished
                };
            }
            Event::Failed(message) => {
                self.status = RunStatus::Failed(message.clone());
                return Some(message);
            }
        }
        None
    }

    fn generations(&mut self, batch: Vec<Progress>) {
        // A chunk's search follows its table.
        if matches!(self.status, RunStatus::Preparing(_)) && !batch.is_empty() {
            self.status = RunStatus::Running;
        }
        for p in batch {
            let new_run = self
                .latest
                .is_none_or(|l| (l.stage, l.k, l.run) != (p.stage, p.k, p.run));
            if new_run {
                self.history.clear();
                self.quality.clear();
            }
            let g = p.report.generation as f64;
            self.history
                .push([g, p.report.best_fitness, p.report.mean_fitness]);
            self.latest = Some(p);
            self.generations_seen += 1;
        }
        if let (Some(p), Some(started)) = (self.latest, self.search_started) {
            if self.pace.len() >= 4 * ETA_SAMPLES {
                self.pace.remove(0);
            }
            self.pace
                .push((started.elapsed().as_secs_f64(), p.fraction()));
        }
    }

    /// Ends the run as stopped now, without waiting for the worker: the best so far (under the
    /// run's K rule, as the search numbered it) becomes the result, marked stopped. For a stop
    /// the search has not answered in time ([`super::app::STOP_GRACE`]).
    pub fn stop_now(&mut self) {
        if !self.is_active() {
            return;
        }
        let result = self
            .gallery
            .best_unmatched()
            .or(self.live.as_ref())
            .map(|c| {
                let mut c = (**c).clone();
                c.stop_reason = crate::report::StopReason::Stopped;
                Arc::new(c)
            });
        let secs = self
            .search_started
            .map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.apply(Event::Finished {
            result,
            stopped: true,
            secs,
        });
    }

    /// Marks a running search paused (the worker has been told).
    pub fn pause(&mut self) {
        if self.status == RunStatus::Running {
            self.status = RunStatus::Paused;
        }
    }

    /// Marks a paused search running again (the worker has been told).
    pub fn resume(&mut self) {
        if self.status == RunStatus::Paused {
            self.status = RunStatus::Running;
        }
    }

    /// The classification to show: the one of K `k` if given and finished; else the best so
    /// far under the run's K rule (the result once there is one), its class ids matched to the
    /// picture before so classes keep their colours and places.
    pub fn shown(&self, k: Option<usize>) -> Option<&Arc<Classification>> {
        if let Some(k) = k
            && let Some(c) = self.per_k.get(&k)
        {
            if self.result.as_ref().is_some_and(|r| r.k == k) {
                return self.gallery.shown().or(self.result.as_ref());
            }
            return Some(c);
        }
        self.gallery
            .shown()
            .or(self.result.as_ref())
            .or(self.live.as_ref())
    }

    /// Where the run stands.
    pub fn status(&self) -> &RunStatus {
        &self.status
    }

    /// The stage of a hierarchical search: the chunk searched, or the merge; `None` on the
    /// direct path.
    pub fn stage(&self) -> Option<Stage> {
        self.stage
    }

    /// The K the sweep runs.
    pub fn ks(&self) -> &[usize] {
        &self.ks
    }

    /// The latest generation report.
    pub fn latest(&self) -> Option<Progress> {
        self.latest
    }

    /// Best and mean fitness per generation of the GA run in progress: `[generation, best, mean]`.
    pub fn history(&self) -> &[[f64; 3]] {
        &self.history
    }

    /// `[generation, R, E']` of each new best of the GA run in progress.
    pub fn quality(&self) -> &[[f64; 3]] {
        &self.quality
    }

    /// Generation reports received in all.
    pub fn generations_seen(&self) -> usize {
        self.generations_seen
    }

    /// Finished K, in order: their curve points.
    pub fn sweep(&self) -> &[SweepPoint] {
        &self.sweep
    }

    /// Whether K `k` has finished (so its classification can be shown).
    pub fn has_k(&self, k: usize) -> bool {
        self.per_k.contains_key(&k)
    }

    /// The latest best of the K running now.
    pub fn live(&self) -> Option<&Arc<Classification>> {
        self.live.as_ref()
    }

    /// The final result, once finished or stopped.
    pub fn result(&self) -> Option<&Arc<Classification>> {
        self.result.as_ref()
    }

    /// A warning the worker sent (the K range was clipped).
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// Whether the classification was loaded from a file rather than searched for here.
    pub fn loaded(&self) -> bool {
        self.loaded
    }

    /// Seconds the search took, once finished (`None` for a loaded classification).
    pub fn search_secs(&self) -> Option<f64> {
        self.search_secs
    }

    /// How the sweep chooses K, which decides what the third plot shows.
    pub fn select(&self) -> KSelection {
        self.select
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::ga::GenerationReport;

    fn progress(k: usize, run: usize, generation: usize, best: f64) -> Progress {
        Progress {
            stage: crate::run::Stage::Direct,
            k,
            run,
            report: GenerationReport {
                generation,
                best_fitness: best,
                mean_fitness: best / 2.0,
                improved: true,
            },
            runs_done: 0,
            runs_total: 2,
            generations: 10,
        }
    }

    #[test]
    fn events_build_the_run() {
        let mut run = Run::new(KSelection::Fitness);
        assert_eq!(run.status(), &RunStatus::Preparing(0.0));
        assert_eq!(run.apply(Event::Preparing(0.5)), None);
        assert_eq!(run.status(), &RunStatus::Preparing(0.5));
        run.apply(Event::Prepared(crate::run::Ready {
            ks: vec![2, 3],
            cuts: 10,
            analysis_frames: 100,
            secs: 0.1,
            warning: Some("clipped".into()),
        }));
        assert_eq!(run.status(), &RunStatus::Running);
        assert_eq!(run.ks(), [2, 3]);
        assert_eq!(run.warning(), Some("clipped"));
        run.apply(Event::Generations(vec![
            progress(2, 0, 0, 1.0),
            progress(2, 0, 1, 2.0),
        ]));
        assert_eq!(run.history(), [[0.0, 1.0, 0.5], [1.0, 2.0, 1.0]]);
        // A new GA run starts its history afresh; the count goes on.
        run.apply(Event::Generations(vec![progress(3, 0, 0, 4.0)]));
        assert_eq!(run.history(), [[0.0, 4.0, 2.0]]);
        assert_eq!(run.generations_seen(), 3);
        run.pause();
        assert_eq!(run.status(), &RunStatus::Paused);
        run.resume();
        assert_eq!(run.status(), &RunStatus::Running);
        run.apply(Event::Finished {
            result: None,
            stopped: true,
            secs: 2.0,
        });
        assert_eq!(run.status(), &RunStatus::Stopped);
        assert!(!run.is_active());
        assert_eq!(run.search_secs(), Some(2.0));
        assert!(run.shown(None).is_none());
    }

    #[test]
    fn a_hierarchical_run_goes_chunk_by_chunk_then_merges() {
        let mut run = Run::new(KSelection::LogKnee);
        run.apply(Event::Prepared(crate::run::Ready {
            ks: vec![2, 3],
            cuts: 10,
            analysis_frames: 100,
            secs: 0.1,
            warning: None,
        }));
        for index in 0..2 {
            let stage = Stage::Chunk { index, of: 2 };
            run.apply(Event::Stage(stage));
            assert_eq!(run.stage(), Some(stage));
            assert_eq!(run.status(), &RunStatus::Preparing(0.0));
            run.apply(Event::Preparing(0.5));
            assert_eq!(run.status(), &RunStatus::Preparing(0.5));
            let mut p = progress(2, 0, 0, 1.0);
            p.stage = stage;
            run.apply(Event::Generations(vec![p]));
            assert_eq!(run.status(), &RunStatus::Running);
            // Each chunk's GA starts its own history, though its K and run are the last one's.
            assert_eq!(run.history().len(), 1);
        }
        run.pause();
        run.apply(Event::Stage(Stage::Merge));
        assert_eq!(
            run.status(),
            &RunStatus::Paused,
            "a pause outlasts a new stage"
        );
        run.resume();
        assert_eq!(run.stage(), Some(Stage::Merge));
        assert_eq!(run.status(), &RunStatus::Running);
    }

    #[test]
    fn the_time_left_shows_once_it_has_settled() {
        // A steady pace: 1 % a second. Too early at first, then 100 - t seconds.
        let steady: Vec<(f64, f64)> = (1..=10).map(|t| (t as f64, t as f64 / 100.0)).collect();
        assert_eq!(settled_eta(&steady[..2]), None, "too few samples");
        assert_eq!(settled_eta(&steady[..5]), None, "too few samples");
        assert_eq!(settled_eta(&steady[..6]), Some(94.0));
        // Start-up makes the first estimates wild: 30 s for 0.1 % says 8 hours.
        let mut wild = vec![(3.0, 0.001), (3.2, 0.002), (3.4, 0.02)];
        wild.extend((4..=6).map(|t| (t as f64, t as f64 / 100.0)));
        assert_eq!(settled_eta(&wild), None);
        wild.extend((7..=9).map(|t| (t as f64, t as f64 / 100.0)));
        assert_eq!(settled_eta(&wild), Some(91.0));
        // Nothing before the search has run a few seconds, however steady.
        let quick: Vec<(f64, f64)> = (1..=10)
            .map(|t| (t as f64 * 0.1, t as f64 * 0.001))
            .collect();
        assert_eq!(settled_eta(&quick), None);
    }

    #[test]
    fn a_stop_now_keeps_the_best_so_far_marked_stopped() {
        use crate::report::{CaptureInfo, Classification, SCHEMA, SegmentOut, StopReason};
        let mut run = Run::new(KSelection::LogKnee);
        let best = Classification {
            schema: SCHEMA.into(),
            captures: vec![CaptureInfo {
                path: "a.bvh".into(),
                frames: 10,
                frame_time_secs: 0.1,
                fingerprint: None,
            }],
            search: Default::default(),
            params: Default::default(),
            k: 1,
            fitness: 1.0,
            compression: 0.5,
            reconstruction_error: 0.5,
            stop_reason: StopReason::Running,
            segments: vec![SegmentOut {
                capture: 0,
                start_frame: 0,
                end_frame: 10,
                class: 0,
            }],
            classes: vec![crate::report::ClassOut {
                id: 0,
                medoid_segment: 0,
                members: vec![0],
            }],
            sweep: Vec::new(),
            history: Vec::new(),
        };
        run.apply(Event::Best(Arc::new(best.clone())));
        run.stop_now();
        assert_eq!(run.status(), &RunStatus::Stopped);
        let result = run.result().unwrap();
        assert_eq!(result.stop_reason, StopReason::Stopped);
        assert_eq!(result.segments, best.segments);
        assert_eq!(run.shown(None).unwrap().stop_reason, StopReason::Stopped);
        // A late Finished from the worker cannot come (it is dropped); a second stop changes
        // nothing.
        run.stop_now();
        assert_eq!(run.status(), &RunStatus::Stopped);
        // Stopped before any best: no result.
        let mut early = Run::new(KSelection::LogKnee);
        early.stop_now();
        assert_eq!(early.status(), &RunStatus::Stopped);
        assert!(early.result().is_none());
    }

    #[test]
    fn a_failure_is_returned_to_show() {
        let mut run = Run::new(KSelection::LogKnee);
        assert_eq!(run.apply(Event::Failed("no".into())), Some("no".into()));
        assert_eq!(run.status(), &RunStatus::Failed("no".into()));
        // Pausing a run that is not running changes nothing.
        run.pause();
        assert_eq!(run.status(), &RunStatus::Failed("no".into()));
    }
}
