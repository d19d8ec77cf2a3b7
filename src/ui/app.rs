//! The app's state and its frame loop: drain the worker's events, draw the panels, apply the
//! actions they asked for after the pass (rerun's `SystemCommand` pattern).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use eframe::egui;

use super::panels;
use super::pictures::Pictures;
use super::settings::{self, Persisted};
use crate::analysis::sweep::{KSelection, SweepPoint};
use crate::motion::{Motion, bvh};
use crate::render::geometry;
use crate::report::Classification;
use crate::worker::{Command, Event, Job, Progress, Worker};

/// A capture open in the app.
pub struct Capture {
    /// Where it was read from.
    pub path: PathBuf,
    /// The motion.
    pub motion: Arc<Motion>,
    /// Loader warnings.
    pub warnings: Vec<String>,
    /// The lowest any joint goes: the floor for the grid.
    pub floor: f32,
    /// The figure's height in world units.
    pub figure_height: f32,
}

impl Capture {
    /// Wraps a loaded motion.
    pub fn new(path: PathBuf, motion: Motion, warnings: Vec<String>) -> Self {
        let floor = geometry::floor_height(&motion, 4) as f32;
        let figure_height = motion
            .poses()
            .first()
            .map(|p| geometry::figure_height(motion.skeleton(), p))
            .unwrap_or(1.0) as f32;
        Self {
            path,
            motion: Arc::new(motion),
            warnings,
            floor,
            figure_height: figure_height.max(1e-3),
        }
    }
}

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
    /// The worker, while it runs.
    pub worker: Option<Worker>,
    /// Status.
    pub status: RunStatus,
    /// When the run started.
    pub started: Instant,
    /// When the GA started (after preparing).
    pub search_started: Option<Instant>,
    /// The K the sweep runs.
    pub ks: Vec<usize>,
    /// The latest generation report.
    pub latest: Option<Progress>,
    /// Best and mean fitness per generation of the run in progress: `[generation, best, mean]`.
    pub history: Vec<[f64; 3]>,
    /// `[generation, R, E']` of each new best of the run in progress.
    pub quality: Vec<[f64; 3]>,
    /// Generation reports received in all.
    pub generations_seen: usize,
    /// Finished K, in order: their curve points.
    pub sweep: Vec<SweepPoint>,
    /// The best classification of every finished K.
    pub per_k: BTreeMap<usize, Arc<Classification>>,
    /// The latest best of the K running now.
    pub live: Option<Arc<Classification>>,
    /// The final result, once finished or stopped.
    pub result: Option<Arc<Classification>>,
    /// A warning the worker sent (the K range was clipped).
    pub warning: Option<String>,
    /// Seconds the search took, once finished.
    pub search_secs: Option<f64>,
    /// How the sweep chooses K, which decides what the third plot shows.
    pub select: KSelection,
}

/// The file name of a path, for messages.
fn file_name_of(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// Whether two paths name the same file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

impl Run {
    /// A finished run showing a saved classification (an opened project).
    pub fn finished(c: Arc<Classification>) -> Self {
        // A classification that does not say how K was chosen gets the plot that claims nothing.
        let select = c.k_select().unwrap_or_default();
        let mut run = Self::new(None, select);
        run.status = RunStatus::Finished;
        run.ks = c.sweep.iter().map(|p| p.k).collect();
        run.sweep = c.sweep.clone();
        run.per_k.insert(c.k, c.clone());
        run.search_secs = Some(0.0);
        run.result = Some(c);
        run
    }

    fn new(worker: Option<Worker>, select: KSelection) -> Self {
        Self {
            worker,
            status: RunStatus::Preparing(0.0),
            started: Instant::now(),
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
        }
    }

    /// Whether the worker is still going.
    pub fn is_active(&self) -> bool {
        matches!(
            self.status,
            RunStatus::Preparing(_) | RunStatus::Running | RunStatus::Paused
        )
    }

    /// Seconds left, estimated from the time per generation so far; an upper bound, since runs
    /// may stop early.
    pub fn eta_secs(&self) -> Option<f64> {
        let p = self.latest?;
        let started = self.search_started?;
        let f = p.fraction();
        if f <= 0.0 {
            return None;
        }
        let elapsed = started.elapsed().as_secs_f64();
        Some(elapsed * (1.0 - f) / f)
    }

    /// Applies one worker event; returns the message of a failure, to show.
    pub fn apply(&mut self, event: Event) -> Option<String> {
        match event {
            Event::Preparing(f) => self.status = RunStatus::Preparing(f),
            Event::Prepared { ks, warning, .. } => {
                self.ks = ks;
                self.warning = warning;
                self.status = RunStatus::Running;
                self.search_started = Some(Instant::now());
            }
            Event::Generations(batch) => {
                for p in batch {
                    let new_run = self.latest.is_none_or(|l| (l.k, l.run) != (p.k, p.run));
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
            }
            Event::Best(c) => {
                let g = self.latest.map_or(0.0, |p| p.report.generation as f64);
                self.quality
                    .push([g, c.compression, c.reconstruction_error]);
                self.live = Some(c);
            }
            Event::KFinished(point, c) => {
                self.sweep.push(point);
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
                self.result = result;
                self.search_secs = Some(secs);
                self.status = if stopped {
                    RunStatus::Stopped
                } else {
                    RunStatus::Finished
                };
                self.worker = None;
            }
            Event::Failed(message) => {
                self.status = RunStatus::Failed(message.clone());
                self.worker = None;
                return Some(message);
            }
        }
        None
    }

    /// The classification to show: the final result, else the latest best.
    pub fn shown(&self, k: Option<usize>) -> Option<&Arc<Classification>> {
        if let Some(k) = k
            && let Some(c) = self.per_k.get(&k)
        {
            if self.result.as_ref().is_some_and(|r| r.k == k) {
                return self.result.as_ref();
            }
            return Some(c);
        }
        self.result.as_ref().or(self.live.as_ref())
    }
}

/// What is playing in the viewport: a list of frame ranges played one after another, looping.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    /// The ranges, `start..end` in frames, each non-empty.
    pub ranges: Vec<(usize, usize)>,
    /// The range playing.
    pub index: usize,
    /// The current frame within the capture, fractional.
    pub position: f64,
    /// Whether time runs.
    pub playing: bool,
    /// What it is, for the viewport's title.
    pub label: String,
    /// Which motion the frames belong to.
    pub source: PlaySource,
    /// Whether it starts again at the end (else it stops on the last frame).
    pub looping: bool,
}

/// Which motion a playback plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaySource {
    /// The open capture.
    Capture,
    /// The motion authored on the timeline.
    Timeline,
}

impl Playback {
    /// Plays `start..end` from its start.
    pub fn new(start: usize, end: usize, label: impl Into<String>) -> Self {
        Self::list(vec![(start, end)], label)
    }

    /// Plays the ranges in order; empty ranges are dropped.
    pub fn list(ranges: Vec<(usize, usize)>, label: impl Into<String>) -> Self {
        let mut ranges: Vec<(usize, usize)> = ranges.into_iter().filter(|(a, b)| b > a).collect();
        if ranges.is_empty() {
            ranges.push((0, 1));
        }
        Self {
            position: ranges[0].0 as f64,
            ranges,
            index: 0,
            playing: true,
            label: label.into(),
            source: PlaySource::Capture,
            looping: true,
        }
    }

    /// Plays the authored motion of `frames` frames from `from`.
    pub fn timeline(frames: usize, from: usize, looping: bool) -> Self {
        let mut p = Self::new(0, frames.max(1), "timeline");
        p.position = from.min(frames.saturating_sub(1)) as f64;
        p.source = PlaySource::Timeline;
        p.looping = looping;
        p
    }

    /// The range playing now.
    pub fn range(&self) -> (usize, usize) {
        self.ranges[self.index.min(self.ranges.len() - 1)]
    }

    /// The frame to draw.
    pub fn frame(&self) -> usize {
        let (start, end) = self.range();
        (self.position.floor().max(0.0) as usize).clamp(start, end - 1)
    }

    /// Moves time on by `dt` seconds at `fps`, on to the next range at the end of one, looping.
    pub fn advance(&mut self, dt: f64, fps: f64) {
        if !self.playing {
            return;
        }
        self.position += dt * fps;
        // Several short ranges may pass in one long frame.
        for _ in 0..self.ranges.len() + 1 {
            let (_, end) = self.range();
            if self.position < end as f64 {
                break;
            }
            if !self.looping && self.index + 1 == self.ranges.len() {
                self.position = end as f64 - 1.0;
                self.playing = false;
                break;
            }
            let over = self.position - end as f64;
            self.index = (self.index + 1) % self.ranges.len();
            let (start, end) = self.range();
            self.position = start as f64 + over.min((end - start) as f64 - 1e-9);
        }
    }
}

/// What a panel asks for; applied after the pass.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Ask for a file with the Open dialog.
    OpenDialog,
    /// Open this capture.
    Open(PathBuf),
    /// Start a run with the panel's settings.
    Run,
    /// Pause the run.
    Pause,
    /// Resume the run.
    Resume,
    /// Stop the run.
    Stop,
    /// Play frames in the viewport.
    Play(Playback),
    /// Show the classification of this K (a sweep point was clicked).
    ShowK(Option<usize>),
    /// Export the class sheet: ask where.
    ExportSheetDialog,
    /// Export the class sheet to this file.
    ExportSheet(PathBuf),
    /// Save the classification JSON: ask where.
    SaveResultDialog,
    /// Save the classification JSON to this file.
    SaveResult(PathBuf),
    /// Dismiss the message banner.
    DismissMessage,
    /// Edit the timeline (one undo step).
    Edit(crate::authoring::timeline::Edit),
    /// Undo the last timeline edit.
    Undo,
    /// Redo the last undone timeline edit.
    Redo,
    /// Play the authored motion in the viewport from this frame.
    PlayTimeline(usize),
    /// Export the authored motion as BVH: ask where.
    ExportBvhDialog,
    /// Export the authored motion as BVH to this file.
    ExportBvh(PathBuf),
    /// Save the project: ask where.
    SaveProjectDialog,
    /// Save the project to this file.
    SaveProject(PathBuf),
    /// Open a project: ask which.
    OpenProjectDialog,
    /// Open this project.
    OpenProject(PathBuf),
}

/// A message in the banner.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// Whether it is an error (else information).
    pub error: bool,
    /// The text.
    pub text: String,
}

/// How the app was started.
#[derive(Clone, Debug, Default)]
pub struct Startup {
    /// The capture to open (else the bundled sample).
    pub capture: Option<PathBuf>,
    /// Write a screenshot here and exit.
    pub screenshot: Option<PathBuf>,
    /// ... once this many generation reports have arrived (or the run has ended).
    pub after_generations: usize,
    /// Start a run as soon as a capture is open. Default true in the app.
    pub autorun: bool,
    /// Where settings live; `None` keeps nothing (tests).
    pub config_dir: Option<PathBuf>,
}

/// Frame-time bookkeeping, to report how responsive the UI stays during a run.
#[derive(Default)]
pub struct FrameTimes {
    /// CPU time of each `ui` call while a run was active, in milliseconds (the last 2,000).
    pub busy_ms: Vec<f64>,
}

impl FrameTimes {
    fn push(&mut self, ms: f64) {
        if self.busy_ms.len() >= 2000 {
            self.busy_ms.remove(0);
        }
        self.busy_ms.push(ms);
    }

    /// The median and 95th percentile, in milliseconds.
    pub fn summary(&self) -> Option<(f64, f64, f64)> {
        if self.busy_ms.is_empty() {
            return None;
        }
        let mut v = self.busy_ms.clone();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Some((at(0.5), at(0.95), v[v.len() - 1]))
    }
}

/// The app.
pub struct ReApp {
    /// The open capture.
    pub capture: Option<Capture>,
    /// A capture being loaded in the background.
    pub loading: Option<Loading>,
    /// Files chosen in a dialog (which runs on its own thread).
    pub dialog: Option<(DialogPurpose, Receiver<Option<PathBuf>>, Instant)>,
    /// The run.
    pub run: Option<Run>,
    /// The persisted state (the parameters panel edits `persisted.run`).
    pub persisted: Persisted,
    /// The banner.
    pub message: Option<Message>,
    /// The viewport's playback.
    pub playback: Option<Playback>,
    /// The viewport's camera.
    pub orbit: crate::render::geometry::Orbit,
    /// The K shown in the gallery (`None`: the run's current best or result).
    pub show_k: Option<usize>,
    /// GPU pictures, when the app has a wgpu device.
    pub pictures: Option<Pictures>,
    /// How the app started.
    pub startup: Startup,
    /// UI frame times during runs.
    pub frame_times: FrameTimes,
    last_frame: Option<Instant>,
    screenshot_requested: bool,
    shot_frames_waited: usize,
    screenshot_done: Option<Receiver<Result<(), String>>>,
    /// Actions queued from outside a pass (tests, start-up).
    pub pending: Vec<Action>,
    /// The timeline and its authored motion.
    pub authoring: Authoring,
    /// A project waiting for its capture to load.
    pending_project: Option<crate::authoring::project::Project>,
}

/// The timeline, its undo history and the motion it builds (rebuilt when it changes).
pub struct Authoring {
    /// The timeline with undo and redo.
    pub history: crate::authoring::timeline::History,
    /// Pixels per frame on the timeline.
    pub zoom: f32,
    /// Whether timeline playback loops.
    pub looping: bool,
    /// The selected clip.
    pub selected: Option<usize>,
    /// The timeline the cache below was built from.
    built_from: Option<crate::authoring::timeline::Timeline>,
    /// The authored motion, or why it could not be built (`None` for an empty timeline).
    pub built: Option<Result<Arc<Motion>, String>>,
    /// The junction blends the builder used, in frames, one per play.
    pub blends: Vec<usize>,
}

impl Default for Authoring {
    fn default() -> Self {
        Self {
            history: Default::default(),
            zoom: 2.0,
            looping: true,
            selected: None,
            built_from: None,
            built: None,
            blends: Vec::new(),
        }
    }
}

impl Authoring {
    /// Rebuilds the authored motion if the timeline changed since the last build.
    pub fn refresh(&mut self, source: &Motion) {
        let current = &self.history.current;
        if self.built_from.as_ref() == Some(current) {
            return;
        }
        let joins = crate::authoring::build::junctions(source, current);
        self.blends = joins.iter().map(|j| j.frames).collect();
        self.built = if current.clips.is_empty() {
            None
        } else {
            Some(
                crate::authoring::build::build_with(source, current, &joins)
                    .map(Arc::new)
                    .map_err(|e| e.to_string()),
            )
        };
        self.built_from = Some(current.clone());
    }

    /// The authored motion, if it built.
    pub fn motion(&self) -> Option<&Arc<Motion>> {
        self.built.as_ref().and_then(|b| b.as_ref().ok())
    }
}

/// A capture loading on the `bvh-loader` thread.
pub struct Loading {
    /// The file.
    pub path: PathBuf,
    rx: Receiver<Result<Capture, String>>,
    fraction: Arc<std::sync::atomic::AtomicU32>,
}

impl Loading {
    /// The fraction loaded, 0 to 1.
    pub fn fraction(&self) -> f32 {
        self.fraction.load(std::sync::atomic::Ordering::Relaxed) as f32 / 1000.0
    }
}

/// What a file dialog was opened for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogPurpose {
    /// Open a capture.
    Open,
    /// Export the class sheet PNG.
    Sheet,
    /// Save the classification JSON.
    Result,
    /// Export the authored BVH.
    Bvh,
    /// Save a project.
    SaveProject,
    /// Open a project.
    OpenProject,
}

/// The bundled sample capture.
pub const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.bvh");

impl ReApp {
    /// The app, given eframe's creation context (for the wgpu device) and how it started.
    pub fn new(cc: &eframe::CreationContext<'_>, startup: Startup) -> Self {
        let mut app = Self::headless(startup);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            app.pictures = Some(Pictures::new(rs));
        }
        app
    }

    /// The app without a GPU (pictures become placeholders): for UI tests.
    pub fn headless(startup: Startup) -> Self {
        let (persisted, warning) = match &startup.config_dir {
            Some(dir) => settings::load(dir),
            None => (Persisted::default(), None),
        };
        let capture = startup
            .capture
            .clone()
            .unwrap_or_else(|| PathBuf::from(SAMPLE));
        let mut app = Self {
            capture: None,
            loading: None,
            dialog: None,
            run: None,
            persisted,
            message: warning.map(|text| Message { error: true, text }),
            playback: None,
            orbit: crate::render::geometry::Orbit {
                target: glam::Vec3::ZERO,
                yaw: 0.6,
                pitch: 0.25,
                distance: 1.0,
            },
            show_k: None,
            pictures: None,
            startup,
            frame_times: FrameTimes::default(),
            last_frame: None,
            screenshot_requested: false,
            shot_frames_waited: 0,
            screenshot_done: None,
            pending: Vec::new(),
            authoring: Authoring::default(),
            pending_project: None,
        };
        // A project given on the command line opens with its capture, classes and timeline.
        let is_project = capture
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        app.pending.push(if is_project {
            Action::OpenProject(capture)
        } else {
            Action::Open(capture)
        });
        app
    }

    /// The classification the gallery and band show.
    pub fn shown(&self) -> Option<&Arc<Classification>> {
        self.run.as_ref().and_then(|r| r.shown(self.show_k))
    }

    fn save_settings(&mut self) {
        if let Some(dir) = &self.startup.config_dir
            && let Err(e) = settings::save(dir, &self.persisted)
        {
            self.message = Some(Message {
                error: true,
                text: format!("could not save settings in {}: {e}", dir.display()),
            });
        }
    }

    /// Reads the worker's events and the loader's and dialogs' results. Never blocks.
    pub fn poll(&mut self) {
        if let Some(run) = &mut self.run {
            // A bounded number per frame keeps a frame short even after a long stall.
            for _ in 0..256 {
                let Some(event) = run.worker.as_ref().and_then(|w| w.try_recv()) else {
                    break;
                };
                if let Some(text) = run.apply(event) {
                    self.message = Some(Message { error: true, text });
                }
            }
            // A worker that ended without saying so (it should not happen) ends the run.
            if run.is_active()
                && run.worker.as_ref().is_some_and(|w| w.is_finished())
                && let Some(w) = &run.worker
                && w.try_recv().is_none()
            {
                let text = "the search ended without a result".to_string();
                run.status = RunStatus::Failed(text.clone());
                run.worker = None;
                self.message = Some(Message { error: true, text });
            }
        }
        if let Some(Loading { path, rx, .. }) = &self.loading {
            match rx.try_recv() {
                Ok(Ok(capture)) => {
                    self.loading = None;
                    self.install(capture);
                }
                Ok(Err(message)) => {
                    self.loading = None;
                    self.pending_project = None;
                    self.message = Some(Message {
                        error: true,
                        text: message,
                    });
                }
                Err(mpsc::TryRecvError::Empty) => {}
                Err(mpsc::TryRecvError::Disconnected) => {
                    self.pending_project = None;
                    self.message = Some(Message {
                        error: true,
                        text: format!("{}: the loader stopped unexpectedly", path.display()),
                    });
                    self.loading = None;
                }
            }
        }
        if let Some((purpose, rx, opened)) = &self.dialog
            && let Ok(choice) = rx.try_recv()
        {
            let (purpose, opened) = (*purpose, *opened);
            self.dialog = None;
            // No person cancels a dialog within a fifth of a second: rfd found no dialog to
            // show (no desktop portal, no zenity). Say so, and name the other ways in.
            if choice.is_none() && opened.elapsed() < Duration::from_millis(200) {
                let other_way = match purpose {
                    DialogPurpose::Open => {
                        "drop a .bvh file on the window, or give its path on the command line"
                    }
                    DialogPurpose::Sheet => "`repertoire sheet` writes the class sheet instead",
                    DialogPurpose::Result => "`repertoire classify --json` writes the result",
                    DialogPurpose::Bvh => "`repertoire author` writes a sequence of classes",
                    DialogPurpose::SaveProject | DialogPurpose::OpenProject => {
                        "projects need a file dialog for now"
                    }
                };
                self.message = Some(Message {
                    error: true,
                    text: format!(
                        "no file dialog is available on this desktop (install \
                         xdg-desktop-portal or zenity): {other_way}"
                    ),
                });
            }
            if let Some(path) = choice {
                self.pending.push(match purpose {
                    DialogPurpose::Open => Action::Open(path),
                    DialogPurpose::Sheet => Action::ExportSheet(path),
                    DialogPurpose::Result => Action::SaveResult(path),
                    DialogPurpose::Bvh => Action::ExportBvh(path),
                    DialogPurpose::SaveProject => Action::SaveProject(path),
                    DialogPurpose::OpenProject => Action::OpenProject(path),
                });
            }
        }
    }

    fn install(&mut self, capture: Capture) {
        // A new capture ends the old run: its classes belong to the old file.
        self.run = None;
        self.show_k = None;
        self.playback = Some(Playback::new(
            0,
            capture.motion.len_frames(),
            "whole capture",
        ));
        if let Some(p) = &mut self.pictures {
            p.clear();
        }
        self.orbit.distance = 3.2 * capture.figure_height;
        if !capture.warnings.is_empty() {
            self.message = Some(Message {
                error: false,
                text: format!(
                    "{}: {}",
                    capture.path.display(),
                    capture.warnings.join("; ")
                ),
            });
        }
        self.persisted.touch(&capture.path);
        self.save_settings();
        // The timeline's clips are frames of the old capture. A second spans 150 pixels.
        let dropped_clips = self.authoring.history.current.clips.len();
        if dropped_clips > 0
            && let Some(old) = &self.capture
            && self.pending_project.is_none()
        {
            self.message = Some(Message {
                error: false,
                text: format!(
                    "the timeline of {} ({dropped_clips} clips) was cleared: save a project to \
                     keep a timeline",
                    file_name_of(&old.path)
                ),
            });
        }
        self.authoring = Authoring {
            zoom: (150.0 / capture.motion.fps()).clamp(0.2, 20.0) as f32,
            ..Authoring::default()
        };
        let project = self
            .pending_project
            .take()
            .filter(|p| same_file(&p.capture, &capture.path));
        self.capture = Some(capture);
        // A project whose capture has changed since it was saved cannot be restored.
        let project = match project {
            Some(p)
                if p.classification.as_ref().is_some_and(|c| {
                    c.capture.frames != self.capture.as_ref().map_or(0, |c| c.motion.len_frames())
                }) || p.timeline.clips.iter().any(|clip| {
                    clip.end_frame > self.capture.as_ref().map_or(0, |c| c.motion.len_frames())
                }) =>
            {
                self.message = Some(Message {
                    error: true,
                    text: format!(
                        "{}: the capture has changed since the project was saved (its frame \
                         count differs), so its classes and timeline were not restored",
                        p.capture.display()
                    ),
                });
                None
            }
            other => other,
        };
        match project {
            Some(p) => {
                self.persisted.run = p.settings;
                self.authoring.history = crate::authoring::timeline::History::new(p.timeline);
                self.run = p.classification.map(|c| Run::finished(Arc::new(c)));
            }
            None if self.startup.autorun => self.pending.push(Action::Run),
            None => {}
        }
    }

    /// Starts loading `path` on a `bvh-loader` thread; the current capture stays until it loads.
    fn open(&mut self, path: PathBuf, ctx: &egui::Context) {
        let (tx, rx) = mpsc::channel();
        let ctx = ctx.clone();
        let p = path.clone();
        let fraction = Arc::new(std::sync::atomic::AtomicU32::new(0));
        let shared = fraction.clone();
        let spawned = std::thread::Builder::new()
            .name("bvh-loader".into())
            .spawn(move || {
                let result = bvh::load_reporting(&p, &|f| {
                    shared.store((f * 1000.0) as u32, std::sync::atomic::Ordering::Relaxed);
                    ctx.request_repaint();
                })
                .map(|l| Capture::new(p.clone(), l.motion, l.warnings))
                .map_err(|e| e.to_string());
                let _ = tx.send(result);
                ctx.request_repaint();
            });
        match spawned {
            Ok(_) => self.loading = Some(Loading { path, rx, fraction }),
            Err(e) => {
                self.message = Some(Message {
                    error: true,
                    text: format!("could not start loading {}: {e}", path.display()),
                })
            }
        }
    }

    fn start_run(&mut self, ctx: &egui::Context) {
        let Some(capture) = &self.capture else {
            return;
        };
        if let Err(e) = self.persisted.run.check() {
            self.message = Some(Message {
                error: true,
                text: e.to_string(),
            });
            return;
        }
        let job = Job {
            motion: capture.motion.clone(),
            path: capture.path.clone(),
            settings: self.persisted.run.clone(),
        };
        let ctx = ctx.clone();
        match Worker::start(job, Arc::new(move || ctx.request_repaint())) {
            Ok(worker) => {
                self.run = Some(Run::new(Some(worker), self.persisted.run.k_select()));
                self.show_k = None;
                self.save_settings();
            }
            Err(e) => {
                self.message = Some(Message {
                    error: true,
                    text: format!("could not start the GA worker: {e}"),
                })
            }
        }
    }

    fn dialog(&mut self, purpose: DialogPurpose) {
        if self.dialog.is_some() {
            return;
        }
        let (tx, rx) = mpsc::channel();
        let stem = self
            .capture
            .as_ref()
            .and_then(|c| c.path.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "capture".into());
        let spawned = std::thread::Builder::new()
            .name("file-dialog".into())
            .spawn(move || {
                let d = rfd::FileDialog::new();
                let choice = match purpose {
                    DialogPurpose::Open => d
                        .add_filter("BVH capture", &["bvh", "BVH"])
                        .set_title("Open a capture")
                        .pick_file(),
                    DialogPurpose::Sheet => d
                        .add_filter("PNG image", &["png"])
                        .set_file_name(format!("{stem}-classes.png"))
                        .save_file(),
                    DialogPurpose::Result => d
                        .add_filter("JSON", &["json"])
                        .set_file_name(format!("{stem}-classes.json"))
                        .save_file(),
                    DialogPurpose::Bvh => d
                        .add_filter("BVH", &["bvh"])
                        .set_file_name(format!("{stem}-authored.bvh"))
                        .save_file(),
                    DialogPurpose::SaveProject => d
                        .add_filter("Repertoire project", &["json"])
                        .set_file_name(format!("{stem}.repertoire.json"))
                        .save_file(),
                    DialogPurpose::OpenProject => d
                        .add_filter("Repertoire project", &["json"])
                        .set_title("Open a project")
                        .pick_file(),
                };
                let _ = tx.send(choice);
            });
        if spawned.is_ok() {
            self.dialog = Some((purpose, rx, Instant::now()));
        }
    }

    /// Applies an action.
    pub fn apply(&mut self, action: Action, ctx: &egui::Context) {
        let command = |app: &mut Self, c: Command| {
            if let Some(w) = app.run.as_ref().and_then(|r| r.worker.as_ref()) {
                w.send(c);
            }
        };
        match action {
            Action::OpenDialog => self.dialog(DialogPurpose::Open),
            Action::Open(path) => self.open(path, ctx),
            Action::Run => self.start_run(ctx),
            Action::Pause => {
                command(self, Command::Pause);
                if let Some(r) = &mut self.run
                    && r.status == RunStatus::Running
                {
                    r.status = RunStatus::Paused;
                }
            }
            Action::Resume => {
                command(self, Command::Resume);
                if let Some(r) = &mut self.run
                    && r.status == RunStatus::Paused
                {
                    r.status = RunStatus::Running;
                }
            }
            // A paused worker is waiting for a command, so it sees the stop at once.
            Action::Stop => command(self, Command::Stop),
            Action::Play(p) => self.playback = Some(p),
            Action::ShowK(k) => self.show_k = k,
            Action::ExportSheetDialog => self.dialog(DialogPurpose::Sheet),
            Action::ExportSheet(path) => self.export_sheet(&path),
            Action::SaveResultDialog => self.dialog(DialogPurpose::Result),
            Action::SaveResult(path) => self.save_result(&path),
            Action::DismissMessage => self.message = None,
            Action::Edit(edit) => {
                if let Err(e) = self.authoring.history.apply(&edit) {
                    self.message = Some(Message {
                        error: true,
                        text: e.to_string(),
                    });
                }
                let len = self.authoring.history.current.clips.len();
                self.authoring.selected = self.authoring.selected.filter(|&i| i < len);
            }
            Action::Undo => {
                self.authoring.history.undo();
                self.authoring.selected = None;
            }
            Action::Redo => {
                self.authoring.history.redo();
                self.authoring.selected = None;
            }
            Action::PlayTimeline(from) => {
                if let Some(c) = &self.capture {
                    self.authoring.refresh(&c.motion);
                }
                if let Some(m) = self.authoring.motion() {
                    self.playback = Some(Playback::timeline(
                        m.len_frames(),
                        from,
                        self.authoring.looping,
                    ));
                }
            }
            Action::ExportBvhDialog => self.dialog(DialogPurpose::Bvh),
            Action::ExportBvh(path) => self.export_bvh(&path),
            Action::SaveProjectDialog => self.dialog(DialogPurpose::SaveProject),
            Action::SaveProject(path) => self.save_project(&path),
            Action::OpenProjectDialog => self.dialog(DialogPurpose::OpenProject),
            Action::OpenProject(path) => self.open_project(&path, ctx),
        }
    }

    fn export_bvh(&mut self, path: &Path) {
        let Some(capture) = &self.capture else {
            return;
        };
        self.authoring.refresh(&capture.motion);
        let outcome = match &self.authoring.built {
            None => Err("the timeline is empty: drag a class onto it first".to_string()),
            Some(Err(e)) => Err(e.clone()),
            Some(Ok(m)) => bvh::save(m, path).map_err(|e| e.to_string()).map(|()| {
                format!(
                    "wrote {} ({} frames, {:.1} s)",
                    path.display(),
                    m.len_frames(),
                    m.duration_secs()
                )
            }),
        };
        self.message = Some(match outcome {
            Ok(text) => Message { error: false, text },
            Err(e) => Message {
                error: true,
                text: format!("{}: {e}", path.display()),
            },
        });
    }

    fn save_project(&mut self, path: &Path) {
        let Some(capture) = &self.capture else {
            return;
        };
        let project = crate::authoring::project::Project::new(
            std::fs::canonicalize(&capture.path).unwrap_or_else(|_| capture.path.clone()),
            self.persisted.run.clone(),
            self.shown().map(|c| (**c).clone()),
            self.authoring.history.current.clone(),
        );
        self.message = Some(match project.save(path) {
            Ok(()) => Message {
                error: false,
                text: format!("saved {}", path.display()),
            },
            Err(e) => Message {
                error: true,
                text: e.to_string(),
            },
        });
    }

    fn open_project(&mut self, path: &Path, ctx: &egui::Context) {
        match crate::authoring::project::Project::load(path) {
            Ok(p) => {
                let capture = p.capture.clone();
                self.pending_project = Some(p);
                self.open(capture, ctx);
            }
            Err(e) => {
                self.message = Some(Message {
                    error: true,
                    text: e.to_string(),
                })
            }
        }
    }

    fn export_sheet(&mut self, path: &Path) {
        let (Some(c), Some(capture)) = (self.shown().cloned(), &self.capture) else {
            return;
        };
        let outcome = match &self.pictures {
            Some(p) => p.export_sheet(&capture.motion, &c, path),
            None => Err("no graphics device to render with".to_string()),
        };
        self.message = Some(match outcome {
            Ok(()) => Message {
                error: false,
                text: format!("wrote {}", path.display()),
            },
            Err(e) => Message {
                error: true,
                text: format!("{}: {e}", path.display()),
            },
        });
    }

    fn save_result(&mut self, path: &Path) {
        let Some(c) = self.shown().cloned() else {
            return;
        };
        let outcome = serde_json::to_string_pretty(&*c)
            .map_err(std::io::Error::other)
            .and_then(|t| crate::files::write_atomic(path, t.as_bytes()));
        self.message = Some(match outcome {
            Ok(()) => Message {
                error: false,
                text: format!("wrote {}", path.display()),
            },
            Err(e) => Message {
                error: true,
                text: format!("{}: {e}", path.display()),
            },
        });
    }

    /// One frame: events in, panels drawn, actions applied.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let begun = Instant::now();
        let ctx = ui.ctx().clone();
        self.poll();
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        let mut actions = std::mem::take(&mut self.pending);
        actions.extend(dropped.into_iter().take(1).map(|p| {
            if p.to_string_lossy().ends_with(".repertoire.json") {
                Action::OpenProject(p)
            } else {
                Action::Open(p)
            }
        }));
        // Undo and redo as Blender and Unity have them, unless a text field has the keys.
        let typing = ctx.memory(|m| m.focused().is_some());
        if !typing {
            let (undo, redo, delete) = ctx.input(|i| {
                let z = i.key_pressed(egui::Key::Z) && i.modifiers.command;
                (
                    z && !i.modifiers.shift,
                    (z && i.modifiers.shift)
                        || (i.key_pressed(egui::Key::Y) && i.modifiers.command),
                    i.key_pressed(egui::Key::Delete),
                )
            });
            if undo {
                actions.push(Action::Undo);
            }
            if redo {
                actions.push(Action::Redo);
            }
            if delete && let Some(i) = self.authoring.selected {
                actions.push(Action::Edit(crate::authoring::timeline::Edit::Remove(i)));
            }
        }

        let dt = self
            .last_frame
            .map_or(0.0, |t| t.elapsed().as_secs_f64().min(0.1));
        self.last_frame = Some(Instant::now());
        if let Some(c) = &self.capture {
            self.authoring.refresh(&c.motion);
        }
        // Timeline playback follows edits: its range is the authored motion as it is now.
        if let Some(p) = &mut self.playback
            && p.source == PlaySource::Timeline
        {
            match self.authoring.motion() {
                Some(m) if p.ranges != [(0, m.len_frames())] => {
                    p.ranges = vec![(0, m.len_frames().max(1))];
                    p.index = 0;
                    p.position = p.position.min(m.len_frames().saturating_sub(1) as f64);
                }
                Some(_) => {}
                None => self.playback = None,
            }
        }
        if let (Some(p), Some(c)) = (&mut self.playback, &self.capture) {
            p.advance(dt, c.motion.fps());
            if p.playing {
                ctx.request_repaint();
            }
        }

        panels::show(self, ui, &mut actions);
        for a in actions {
            self.apply(a, &ctx);
        }

        let active = self.run.as_ref().is_some_and(Run::is_active);
        if active {
            self.frame_times.push(begun.elapsed().as_secs_f64() * 1e3);
        }
        if self.loading.is_some() || self.dialog.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        self.screenshot(&ctx);
    }

    /// The `--screenshot` mode: once enough generations have arrived (or the run ended) and the
    /// pictures are drawn, ask for a screenshot; once written, close.
    fn screenshot(&mut self, ctx: &egui::Context) {
        let Some(out) = self.startup.screenshot.clone() else {
            return;
        };
        if let Some(rx) = &self.screenshot_done {
            if let Ok(result) = rx.try_recv() {
                match result {
                    Ok(()) => println!("wrote {}", out.display()),
                    Err(e) => eprintln!("error: {}: {e}", out.display()),
                }
                if let Some((median, p95, max)) = self.frame_times.summary() {
                    println!(
                        "ui frame time during the run: median {median:.2} ms, p95 {p95:.2} ms, \
                         max {max:.2} ms over {} frames",
                        self.frame_times.busy_ms.len()
                    );
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            ctx.request_repaint_after(Duration::from_millis(50));
            return;
        }
        let ready = match &self.run {
            Some(r) => {
                r.generations_seen >= self.startup.after_generations && r.live.is_some()
                    || matches!(r.status, RunStatus::Finished | RunStatus::Stopped)
                    || matches!(r.status, RunStatus::Failed(_))
            }
            None => self.message.as_ref().is_some_and(|m| m.error) && self.loading.is_none(),
        };
        if !ready {
            ctx.request_repaint_after(Duration::from_millis(50));
            return;
        }
        if !self.screenshot_requested {
            // Hold the search so the picture settles: no new bests, every strip drawn.
            self.screenshot_requested = true;
            self.apply(Action::Pause, ctx);
            ctx.request_repaint();
            return;
        }
        let pictures_ready = self.pictures.as_ref().is_none_or(|p| p.idle());
        if !pictures_ready || self.shot_frames_waited < 2 {
            self.shot_frames_waited += usize::from(pictures_ready);
            ctx.request_repaint();
            return;
        }
        let (tx, rx) = mpsc::channel();
        let path = out.clone();
        ctx.request_screenshot(move |image| {
            let picture = crate::render::gpu::Picture {
                width: image.size[0] as u32,
                height: image.size[1] as u32,
                rgba: image.as_raw().to_vec(),
            };
            let _ =
                tx.send(crate::render::gpu::save_png(&picture, &path).map_err(|e| e.to_string()));
        });
        self.screenshot_done = Some(rx);
        ctx.request_repaint();
    }
}

impl eframe::App for ReApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
