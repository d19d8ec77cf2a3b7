//! [`classify`]: prepare a capture, search it (or cluster a baseline), and build the result,
//! reporting through a callback that can also pause and stop the search.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use thiserror::Error;

use super::settings::{Baseline, RunSettings, SettingsError};
use crate::analysis::ga::{GaError, GenerationReport};
use crate::analysis::sweep::{self, RunResult, SweepPlan, SweepPoint, SweepResult, Sweeper};
use crate::analysis::{self, AnalysisError, Prepared};
use crate::motion::Motion;
use crate::report::{CaptureInfo, Classification, RunParams, SearchPath, StopReason};

/// A capture to classify.
#[derive(Clone, Debug)]
pub struct Capture {
    /// Where it came from, for the result's `capture.path` and for messages.
    pub path: PathBuf,
    /// The motion.
    pub motion: Arc<Motion>,
}

/// Which stage of a run is going on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stage {
    /// The one search of the direct path.
    #[default]
    Direct,
    /// The search of chunk `index` (from 0) of `of`, on the hierarchical path.
    Chunk {
        /// The chunk, from 0, counting over every capture.
        index: usize,
        /// Chunks in the whole run.
        of: usize,
    },
    /// Merging the chunks' classes into the final ones.
    Merge,
}

impl Stage {
    /// The share of the whole run done when this stage starts, and the share it spans.
    fn span(self) -> (f64, f64) {
        // The merge is a few seconds against minutes of chunk searches.
        const MERGE: f64 = 0.05;
        match self {
            Self::Direct => (0.0, 1.0),
            Self::Chunk { index, of } => {
                let per = (1.0 - MERGE) / of.max(1) as f64;
                (index as f64 * per, per)
            }
            Self::Merge => (1.0 - MERGE, MERGE),
        }
    }

    /// The fraction of the whole run done when `fraction` of this stage is done.
    pub fn overall(self, fraction: f64) -> f64 {
        let (start, span) = self.span();
        (start + span * fraction.clamp(0.0, 1.0)).clamp(0.0, 1.0)
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Direct => f.write_str("search"),
            Self::Chunk { index, of } => write!(f, "chunk {} of {of}", index + 1),
            Self::Merge => f.write_str("merging the chunks' classes"),
        }
    }
}

/// One generation of one run, with where it stands in the whole sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The stage the generation belongs to: the direct search or a chunk's.
    pub stage: Stage,
    /// The K of the run.
    pub k: usize,
    /// The run's index at this K.
    pub run: usize,
    /// The generation's report.
    pub report: GenerationReport,
    /// GA runs finished before this one.
    pub runs_done: usize,
    /// GA runs in the sweep.
    pub runs_total: usize,
    /// Generations per run, `G` (a run may stop earlier).
    pub generations: usize,
}

impl Progress {
    /// The fraction of the whole run done, counting every run as `G` generations (so it is a
    /// lower bound: runs that stall early jump ahead), and on the hierarchical path every chunk
    /// as an equal share.
    pub fn fraction(&self) -> f64 {
        let per_run = self.generations.max(1) as f64;
        let done = self.runs_done as f64 + (self.report.generation as f64 / per_run).min(1.0);
        self.stage
            .overall((done / self.runs_total.max(1) as f64).clamp(0.0, 1.0))
    }
}

/// What [`classify`] reports as it goes. On the direct path, in this order: `Preparing`
/// (several), `Prepared`, then `Generation`, `Best` and `KFinished` interleaved.
///
/// On the hierarchical path: `Prepared` once (the plan: the merge's K, every chunk's cuts and
/// frames), then for each chunk in turn `Stage(Chunk)`, its `Preparing` and `Generation` reports
/// (the chunk's own), and a `Best` when it finishes (but the last, and while quick merges would
/// take more than a sixth of the time): the chunks finished so far merged, marked running, with
/// only their segments (so it does not yet tile the captures). Chunks are searched side by side,
/// but only the first unfinished one reports, so a chunk already under way when its turn comes
/// reports from where it stands: after its `Stage`, the `Generation` reports of the GA run it is
/// in (or its latest `Preparing`, while it builds its table), from the run's first. Then
/// `Stage(Merge)`, a `KFinished` per K of the merge, `Stage(Merge)` again between the merge's
/// steps, and the end. A `Stop` answered to any of them ends the merge with the quick one (each
/// segment in its chunk class's class), within a step of the merge.
#[derive(Clone, Debug)]
pub enum Report {
    /// A stage starts (the hierarchical path only).
    Stage(Stage),
    /// Preparing the capture (features and the distance table): the fraction done, 0 to 1,
    /// increasing, at most every 50 ms. Sent from whichever thread is building the table; a
    /// `Stop` answer ends the build within a hundredth of it, with no classification.
    Preparing(f64),
    /// The capture is ready and the search starts.
    Prepared(Ready),
    /// A generation ran.
    Generation(Progress),
    /// A better classification at the K running now, marked [`StopReason::Running`].
    Best(Arc<Classification>),
    /// A K finished: its point of the score-against-K curve and its best classification.
    KFinished(SweepPoint, Arc<Classification>),
}

/// A prepared capture, as the search starts on it.
#[derive(Clone, Debug, PartialEq)]
pub struct Ready {
    /// The K the sweep will run.
    pub ks: Vec<usize>,
    /// Candidate cuts.
    pub cuts: usize,
    /// Analysis frames.
    pub analysis_frames: usize,
    /// Seconds spent preparing.
    pub secs: f64,
    /// Set when the K range was clipped to the capture.
    pub warning: Option<String>,
}

/// What the caller's callback tells the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Carry on.
    Continue,
    /// End the search at the next generation, keeping the best so far. Said while preparing,
    /// it ends the table build and the run, with no classification.
    Stop,
}

/// Time spent in each phase.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Pose features.
    pub features: Duration,
    /// The distance table (and the set-distance cells).
    pub table: Duration,
    /// The search (or the baseline).
    pub search: Duration,
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The chosen classification, with the whole sweep curve; `None` when stopped before any
    /// generation ran.
    pub classification: Option<Classification>,
    /// Whether the callback stopped it.
    pub stopped: bool,
    /// Time per phase.
    pub timings: Timings,
    /// Strings the chosen run actually evaluated.
    pub distinct_evaluations: usize,
}

/// Why a run could not be made.
#[derive(Debug, Error)]
pub enum RunError {
    /// No capture was given.
    #[error("no capture to classify")]
    NoCapture,
    /// More than one capture was given to the direct search.
    #[error(
        "{0} captures given: the direct search (--hierarchical off) takes one capture; several \
         are classified together by the hierarchical path (--hierarchical auto or on)"
    )]
    Several(usize),
    /// A capture's joint hierarchy differs from the first one's.
    #[error("{path}: its joints differ from those of {first}: {difference}")]
    Hierarchy {
        /// The capture.
        path: String,
        /// The first capture.
        first: String,
        /// The first difference.
        difference: String,
    },
    /// The chunks found fewer classes than K asks for.
    #[error(
        "the chunks' searches found {} in all, fewer than K = {k}: give a smaller --k, or \
         shorter chunks (--chunk-secs), so that more chunks bring classes of their own",
        crate::text::count(*.found, "class")
    )]
    TooFewClasses {
        /// K asked for.
        k: usize,
        /// Classes found.
        found: usize,
    },
    /// The chunks found fewer classes than the K range starts at.
    #[error(
        "the chunks' searches found {} in all, fewer than the K range's start of {from}: give \
         a --k-range that starts at {found} or below, or shorter chunks (--chunk-secs), so that \
         more chunks bring classes of their own",
        crate::text::count(*.found, "class")
    )]
    TooFewForRange {
        /// The least K of the range.
        from: usize,
        /// Classes found.
        found: usize,
    },
    /// Chunk results given to `merge` do not fit together or with the captures.
    #[error("{0}")]
    Chunks(String),
    /// The settings cannot run on this capture.
    #[error("{path}: {cause}")]
    Settings {
        /// The capture.
        path: String,
        /// What is wrong.
        cause: SettingsError,
    },
    /// The capture could not be prepared.
    #[error("{path}: {cause}")]
    Analysis {
        /// The capture.
        path: String,
        /// What is wrong.
        cause: AnalysisError,
    },
    /// The search ended with a score that is not a finite number.
    #[error("{path}: {what}")]
    NotFinite {
        /// The capture.
        path: String,
        /// Which score, at which K, and why there is no result.
        what: String,
    },
    /// The search could not start or failed.
    #[error("{path}: {cause}")]
    Search {
        /// The capture.
        path: String,
        /// What is wrong.
        cause: GaError,
    },
}

/// The callback [`classify`] reports to. It may be called from another thread while the table
/// is built, and from the chunks' threads on the hierarchical path (never two calls at once),
/// hence `Send`.
pub type Callback<'a> = dyn FnMut(Report) -> Control + Send + 'a;

/// Classifies `captures` under `settings`: prepares the capture, runs the sweep (or the
/// baseline) and builds the chosen classification. `progress` hears every step and can stop
/// the run ([`Control::Stop`]) or hold it (by not returning). The same settings and capture give
/// the same classification, whatever the thread count and whoever calls.
pub fn classify(
    captures: &[Capture],
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<Outcome, RunError> {
    let settings = &settings.for_captures(captures.len());
    let (path, why) = super::library::choose_path(captures, settings)?;
    match path {
        SearchPath::Direct => {
            let mut direct = direct(&captures[0], settings, progress)?;
            if let Some(c) = &mut direct.outcome.classification {
                c.search.why = why;
            }
            Ok(direct.outcome)
        }
        SearchPath::Hierarchical => super::library::hierarchical(captures, settings, why, progress),
    }
}

/// A direct search's outcome and what the hierarchical path needs besides.
pub(crate) struct Direct {
    /// The outcome.
    pub outcome: Outcome,
    /// The largest pose distance of the capture.
    pub d_max: f64,
}

/// The direct search: one table over `capture`, the sweep (or K), the classification the K rule
/// chooses.
pub(crate) fn direct(
    capture: &Capture,
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<Direct, RunError> {
    let path = capture.path.display().to_string();
    settings.check().map_err(|cause| RunError::Settings {
        path: path.clone(),
        cause,
    })?;
    let started = Instant::now();
    let (prepared, stop) = match prepare(&capture.motion, settings, progress) {
        Ok(p) => p,
        Err(AnalysisError::Stopped) => {
            return Ok(Direct {
                outcome: Outcome {
                    classification: None,
                    stopped: true,
                    timings: Timings::default(),
                    distinct_evaluations: 0,
                },
                d_max: 0.0,
            });
        }
        Err(cause) => {
            return Err(RunError::Analysis {
                path: path.clone(),
                cause,
            });
        }
    };
    let settings_err = |cause| RunError::Settings {
        path: path.clone(),
        cause,
    };
    settings
        .check_length(
            prepared.problem.cuts.frames(),
            prepared.analysis_frame_time_secs,
        )
        .map_err(settings_err)?;
    let (plan, warning) = settings
        .plan(prepared.problem.cuts.max_segments())
        .map_err(settings_err)?;
    let mut stopped = stop == Control::Stop;
    let search = Search {
        capture: CaptureInfo::of(&capture.path, &capture.motion),
        prepared: &prepared,
        params: RunParams {
            settings: settings.resolved(),
            analysis_stride: prepared.stride,
            effective_analysis_fps: capture.motion.fps() / prepared.stride as f64,
            ks_run: plan.ks.clone(),
        },
    };
    let prepared_report = Report::Prepared(Ready {
        ks: plan.ks.clone(),
        cuts: prepared.problem.cuts.bits(),
        analysis_frames: prepared.problem.cuts.frames(),
        secs: started.elapsed().as_secs_f64(),
        warning,
    });
    let mut timings = Timings {
        features: prepared.features_time,
        table: prepared.table_time,
        search: Duration::ZERO,
    };
    let searching = Instant::now();
    let result = search
        .sweep(settings, &plan, prepared_report, &mut stopped, progress)
        .map_err(|cause| RunError::Search {
            path: path.clone(),
            cause,
        })?;
    timings.search = searching.elapsed();
    let classification = result.map(|r| {
        let chosen = r.chosen();
        let mut c = search.classification(chosen, r.curve());
        if stopped {
            c.stop_reason = StopReason::Stopped;
        }
        (c, chosen.distinct_evaluations)
    });
    if let Some(Err(what)) = classification.as_ref().map(|(c, _)| c.check_finite()) {
        return Err(RunError::NotFinite { path, what });
    }
    let distinct_evaluations = classification.as_ref().map_or(0, |(_, d)| *d);
    Ok(Direct {
        outcome: Outcome {
            classification: classification.map(|(c, _)| c),
            stopped,
            timings,
            distinct_evaluations,
        },
        d_max: prepared.problem.table.d_max(),
    })
}

/// Prepares the motion, forwarding the table's progress to the callback from whichever thread
/// fills it, one call at a time and at most every 50 ms. Also says whether the callback asked to
/// stop meanwhile.
fn prepare(
    motion: &Motion,
    settings: &RunSettings,
    progress: &mut Callback<'_>,
) -> Result<(Prepared, Control), AnalysisError> {
    struct Forward<'p, 'a> {
        progress: &'p mut Callback<'a>,
        sent: f64,
        at: Option<Instant>,
        control: Control,
    }
    let forward = Mutex::new(Forward {
        progress,
        sent: -1.0,
        at: None,
        control: Control::Continue,
    });
    let prepared = analysis::prepare_reporting(motion, &settings.analysis_params(), &|f| {
        let Ok(mut fw) = forward.lock() else {
            return true;
        };
        let due = fw
            .at
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(50));
        if f > fw.sent && (due || f >= 1.0) {
            fw.sent = f;
            fw.at = Some(Instant::now());
            if (fw.progress)(Report::Preparing(f)) == Control::Stop {
                fw.control = Control::Stop;
            }
        }
        // A stop ends the table build at once: nothing of it is worth keeping.
        fw.control != Control::Stop
    })?;
    let control = forward.lock().map_or(Control::Continue, |fw| fw.control);
    Ok((prepared, control))
}

/// What every classification of one search shares.
struct Search<'p> {
    capture: CaptureInfo,
    prepared: &'p Prepared,
    params: RunParams,
}

impl Search<'_> {
    /// The classification of `run`, with the sweep curve `sweep`.
    fn classification(&self, run: &RunResult, sweep: Vec<SweepPoint>) -> Classification {
        Classification::new(
            self.capture.clone(),
            self.prepared,
            run,
            sweep,
            self.params.clone(),
        )
    }

    /// Runs the plan, the GA's sweep or the uniform baseline, telling the callback `prepared`
    /// first; `stopped` says whether the callback stopped it, before or during the search.
    fn sweep(
        &self,
        settings: &RunSettings,
        plan: &SweepPlan,
        prepared: Report,
        stopped: &mut bool,
        progress: &mut Callback<'_>,
    ) -> Result<Option<SweepResult>, GaError> {
        let problem = &self.prepared.problem;
        let template = settings.fitness_template();
        if settings.baseline == Baseline::Uniform {
            let result = sweep::uniform_baseline(problem, template, &plan.ks, plan.select)?;
            let _ = progress(prepared);
            return Ok(Some(result));
        }
        let mut sweeper = Sweeper::new(problem, template, &settings.ga_params(), plan)?;
        if progress(prepared) == Control::Stop {
            *stopped = true;
        }
        if !*stopped {
            *stopped = self.run(&mut sweeper, settings.generations, progress)?;
        }
        Ok(sweeper.finish())
    }

    /// Steps the sweep to its end, reporting each generation, each better classification at the
    /// K running and each finished K. Returns whether the callback stopped it.
    fn run(
        &self,
        sweeper: &mut Sweeper<'_>,
        generations: usize,
        progress: &mut Callback<'_>,
    ) -> Result<bool, GaError> {
        let mut finished_seen = 0;
        // The best fitness shown at the K running now: a later run's first strings may be worse.
        let mut shown_at_k: Option<(usize, f64)> = None;
        loop {
            let Some(step) = sweeper.step()? else {
                self.report_finished(sweeper, &mut finished_seen, progress);
                return Ok(false);
            };
            let mut control = self.report_finished(sweeper, &mut finished_seen, progress);
            let (runs_total, runs_done) = sweeper.runs();
            let report = Report::Generation(Progress {
                stage: Stage::Direct,
                k: step.k,
                run: step.run,
                report: step.report,
                runs_done,
                runs_total,
                generations,
            });
            if progress(report) == Control::Stop {
                control = Control::Stop;
            }
            let better =
                shown_at_k.is_none_or(|(k, f)| k != step.k || step.report.best_fitness > f);
            if step.report.improved
                && better
                && let Some(result) = sweeper.current_result()
            {
                shown_at_k = Some((result.k, step.report.best_fitness));
                let mut c = self.classification(&result, Vec::new());
                c.stop_reason = StopReason::Running;
                if progress(Report::Best(Arc::new(c))) == Control::Stop {
                    control = Control::Stop;
                }
            }
            if control == Control::Stop {
                return Ok(true);
            }
        }
    }

    /// Reports every K the sweeper finished since `seen`; says whether the callback asked to
    /// stop.
    fn report_finished(
        &self,
        sweeper: &Sweeper<'_>,
        seen: &mut usize,
        progress: &mut Callback<'_>,
    ) -> Control {
        let mut control = Control::Continue;
        while *seen < sweeper.finished().len() {
            let run = &sweeper.finished()[*seen];
            let point = SweepPoint::of(run);
            let c = Arc::new(self.classification(run, vec![point]));
            if progress(Report::KFinished(point, c)) == Control::Stop {
                control = Control::Stop;
            }
            *seen += 1;
        }
        control
    }
}
