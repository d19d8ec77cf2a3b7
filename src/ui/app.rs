//! The app: it owns the rooms (the captures, the run view and its worker, playback, dialogs, the
//! timeline, the screenshot) and runs the frame loop: drain the worker's, loader's and dialog's
//! results, draw the panels from a read-only view, then apply the actions they asked for after
//! the pass (rerun's `SystemCommand` pattern).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use eframe::egui;

use super::commands::{self, Loading, Opened, file_name};
use super::dialogs::{Answer, Dialog, DialogPurpose, PathAnswer, PathDialog};
use super::panels::{self, View};
use super::pictures::Pictures;
use super::screenshot::{self, Screenshot};
use super::settings::{self, Persisted};
use crate::authoring::build::BuildError;
use crate::authoring::project::Project;
use crate::authoring::timeline::{Edit, History, Timeline};
use crate::motion::Motion;
use crate::render::geometry::Orbit;
use crate::report::Classification;
use crate::run::RunSettings;
use crate::worker::{Command, Event, Job, Worker};

pub use super::commands::{Action, Capture, Message};
pub use super::playback::{PlaySource, Playback};
pub use super::run::{Run, RunStatus};
pub use super::screenshot::FrameTimes;

/// How the app was started.
#[derive(Clone, Debug, Default)]
pub struct Startup {
    /// The captures to open, files or folders (none: the bundled sample); one `.json` file is a
    /// project.
    pub captures: Vec<PathBuf>,
    /// Write a screenshot here and exit.
    pub screenshot: Option<PathBuf>,
    /// ... once this many generation reports have arrived (or the run has ended).
    pub after_generations: usize,
    /// Start a run as soon as a capture is open. Default true in the app.
    pub autorun: bool,
    /// Where settings live; `None` keeps nothing (tests).
    pub config_dir: Option<PathBuf>,
}

/// How long a stopped search may take to end before the app ends it itself (see
/// [`Run::stop_now`]): a stage that cannot stop midway (a hierarchical merge of long captures)
/// must not hold the window's Stop.
pub const STOP_GRACE: Duration = Duration::from_millis(700);

/// The widest a tooltip grows before it wraps, in points.
pub const TOOLTIP_WIDTH: f32 = 340.0;

/// The bundled sample capture.
pub const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.bvh");

/// The timeline, its undo history, its view and the motion it builds (rebuilt when it changes).
pub struct Authoring {
    history: History,
    /// Pixels per frame on the timeline.
    zoom: f32,
    looping: bool,
    selected: Option<usize>,
    /// The timeline the cache below was built from.
    built_from: Option<Timeline>,
    /// The authored motion, or why it could not be built (`None` for an empty timeline).
    built: Option<Result<Arc<Motion>, String>>,
    /// The junction blends the builder used, in frames, one per play.
    blends: Vec<usize>,
    /// The field whose drag made the newest undo step, while the drag goes on.
    dragging: Option<egui::Id>,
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
            dragging: None,
        }
    }
}

impl Authoring {
    /// An empty timeline for a capture at `fps`: a second spans 150 pixels.
    fn for_fps(fps: f64) -> Self {
        Self {
            zoom: (150.0 / fps).clamp(0.2, 20.0) as f32,
            ..Self::default()
        }
    }

    /// Rebuilds the authored motion from the open captures if the timeline changed since the
    /// last build (a build error names the files of the clips it is about).
    pub fn refresh(&mut self, captures: &[Capture]) {
        let current = &self.history.current;
        if self.built_from.as_ref() == Some(current) {
            return;
        }
        let sources: Vec<&Motion> = captures.iter().map(|c| &*c.motion).collect();
        // A timeline too long to build is said before its junctions are searched, which is
        // where the time would go.
        let too_long = current
            .clips
            .first()
            .and_then(|c| sources.get(c.capture))
            .and_then(|m| crate::authoring::build::check_size(m, current).err());
        let joins = match too_long {
            Some(_) => Vec::new(),
            None => crate::authoring::build::junctions_from(&sources, current),
        };
        self.blends = joins.iter().map(|j| j.frames).collect();
        self.built = if current.clips.is_empty() {
            None
        } else if let Some(e) = too_long {
            Some(Err(describe_build_error(&e, captures)))
        } else {
            Some(
                crate::authoring::build::build_with_from(&sources, current, &joins)
                    .map(Arc::new)
                    .map_err(|e| describe_build_error(&e, captures)),
            )
        };
        self.built_from = Some(current.clone());
    }

    /// The capture whose skeleton and frame rate the authored motion takes: the first clip's
    /// (the first capture while the timeline is empty), if open.
    pub fn target<'c>(&self, captures: &'c [Capture]) -> Option<&'c Capture> {
        let first = self.timeline().clips.first().map_or(0, |c| c.capture);
        captures.get(first).or(captures.first())
    }

    /// The authored motion, if it built.
    pub fn motion(&self) -> Option<&Arc<Motion>> {
        self.built.as_ref().and_then(|b| b.as_ref().ok())
    }

    /// The authored motion or why it could not be built; `None` for an empty timeline.
    pub fn built(&self) -> Option<&Result<Arc<Motion>, String>> {
        self.built.as_ref()
    }

    /// The timeline with undo and redo.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The timeline as it is now.
    pub fn timeline(&self) -> &Timeline {
        &self.history.current
    }

    /// The junction blends of the last build, in frames, one per play.
    pub fn blends(&self) -> &[usize] {
        &self.blends
    }

    /// Pixels per frame on the timeline.
    pub fn zoom(&self) -> f32 {
        self.zoom
    }

    /// Whether timeline playback loops.
    pub fn looping(&self) -> bool {
        self.looping
    }

    /// The selected clip.
    pub fn selected(&self) -> Option<usize> {
        self.selected
    }

    /// Applies an edit as one undo step; the selection is dropped if its clip is gone.
    fn edit(&mut self, edit: &Edit) -> Result<(), String> {
        self.dragging = None;
        self.apply_edit(edit)
    }

    /// An edit from dragging `field`: while the same drag continues, it replaces the drag's
    /// last edit, so the whole drag is one undo step.
    pub fn drag_edit(
        &mut self,
        edit: &Edit,
        field: egui::Id,
        continues: bool,
    ) -> Result<(), String> {
        let merge = continues && self.dragging == Some(field) && self.history.can_undo();
        if merge {
            self.history.undo();
        }
        let outcome = self.apply_edit(edit);
        if outcome.is_err() && merge {
            self.history.redo();
        }
        self.dragging = Some(field);
        outcome
    }

    fn apply_edit(&mut self, edit: &Edit) -> Result<(), String> {
        let outcome = self.history.apply(edit).map_err(|e| e.to_string());
        let len = self.history.current.clips.len();
        self.selected = self.selected.filter(|&i| i < len);
        outcome
    }

    fn undo(&mut self) {
        self.dragging = None;
        self.history.undo();
        self.selected = None;
    }

    fn redo(&mut self) {
        self.dragging = None;
        self.history.redo();
        self.selected = None;
    }
}

/// The app.
pub struct ReApp {
    /// The open captures, in the order a run lists them (empty: none open).
    captures: Vec<Capture>,
    /// Captures being loaded in the background.
    loading: Option<Loading>,
    /// The file dialog open on its own thread.
    dialog: Option<Dialog>,
    /// The app's own file dialog, where no native one can be shown.
    path_dialog: Option<PathDialog>,
    /// Whether native dialogs are tried (false once one could not be shown).
    native_dialogs: bool,
    run: Option<Run>,
    /// The run's worker, while it runs.
    worker: Option<Worker>,
    /// When Stop was pressed, while the worker has not ended.
    stop_asked: Option<Instant>,
    /// The persisted state (the parameters panel edits `persisted.run`).
    persisted: Persisted,
    message: Option<Message>,
    /// What went wrong reading the settings at start-up, kept until the first captures open, so
    /// that their own banner (or its absence) does not hide it.
    startup_note: Option<String>,
    playback: Option<Playback>,
    orbit: Orbit,
    /// The K shown in the gallery (`None`: the run's current best or result).
    show_k: Option<usize>,
    pictures: Option<Pictures>,
    startup: Startup,
    screenshot: Option<Screenshot>,
    frame_times: FrameTimes,
    last_frame: Option<Instant>,
    /// Actions queued from outside a pass (dialogs, start-up, tests).
    pending: Vec<Action>,
    authoring: Authoring,
    /// A project waiting for its captures to load.
    pending_project: Option<Project>,
    /// What the app waits for the user to answer before it goes on, and what would be lost.
    question: Option<(Question, String)>,
    /// The timeline as last saved in, or restored from, a project (empty for new captures).
    saved_timeline: Timeline,
    /// Whether the classes shown have been saved (in a result or a project) or were restored
    /// from one; a run that ends makes new ones.
    classes_saved: bool,
    /// The user chose to quit without saving: the next close is not questioned.
    quit_confirmed: bool,
}

/// What the app asks before it drops work that is not saved.
pub enum Question {
    /// The window was asked to close.
    Quit,
    /// Captures have loaded and would replace the open ones; with the project they are of,
    /// when a project is being opened.
    Open(Opened, Option<Box<Project>>),
}

impl ReApp {
    /// The app, given eframe's creation context (for the wgpu device) and how it started.
    pub fn new(cc: &eframe::CreationContext<'_>, startup: Startup) -> Self {
        let mut app = Self::headless(startup);
        // Long hints wrap rather than reach past the window's edge from a strip near it.
        cc.egui_ctx
            .all_styles_mut(|s| s.spacing.tooltip_width = TOOLTIP_WIDTH);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            match Pictures::new(rs) {
                Ok(p) => {
                    if app.screenshot.is_some() {
                        println!("graphics: {}", p.graphics());
                    }
                    app.pictures = Some(p);
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    app.message = Some(Message::error(format!("{e}; figures are not drawn")));
                }
            }
        }
        app
    }

    /// The app without a GPU (pictures become placeholders): for UI tests.
    pub fn headless(startup: Startup) -> Self {
        let (persisted, warning) = match &startup.config_dir {
            Some(dir) => settings::load(dir),
            None => (Persisted::default(), None),
        };
        let captures = if startup.captures.is_empty() {
            vec![PathBuf::from(SAMPLE)]
        } else {
            startup.captures.clone()
        };
        let screenshot = startup
            .screenshot
            .clone()
            .map(|out| Screenshot::new(out, startup.after_generations));
        // A project given on the command line opens with its captures, classes and timeline.
        let first = match captures.as_slice() {
            [one]
                if one
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("json")) =>
            {
                Action::OpenProject(one.clone())
            }
            _ => Action::Open(captures),
        };
        Self {
            captures: Vec::new(),
            loading: None,
            dialog: None,
            path_dialog: None,
            native_dialogs: true,
            run: None,
            worker: None,
            stop_asked: None,
            persisted,
            message: warning.clone().map(Message::error),
            startup_note: warning,
            playback: None,
            orbit: Orbit {
                target: glam::Vec3::ZERO,
                yaw: 0.6,
                pitch: 0.25,
                distance: 1.0,
            },
            show_k: None,
            pictures: None,
            startup,
            screenshot,
            frame_times: FrameTimes::default(),
            last_frame: None,
            pending: vec![first],
            authoring: Authoring::default(),
            pending_project: None,
            question: None,
            saved_timeline: Timeline::default(),
            classes_saved: true,
            quit_confirmed: false,
        }
    }

    /// What closing the captures now would lose, said as a phrase, if anything: a timeline not
    /// saved in a project, a search running, or the classes of a run that are not saved.
    pub fn unsaved(&self) -> Option<String> {
        let (keep, running) = self.losses();
        let mut lost = keep;
        if running {
            lost.push("the search that is running".to_string());
        }
        (!lost.is_empty()).then(|| lost.join(" and "))
    }

    /// What a project could keep and would be lost (the timeline, the classes), and whether a
    /// search is running. Classes that cover only some chunks (a search stopped before its
    /// merge) are left out: no file can keep them.
    fn losses(&self) -> (Vec<String>, bool) {
        let mut keep = Vec::new();
        let timeline = self.authoring.timeline();
        if !timeline.clips.is_empty() && *timeline != self.saved_timeline {
            keep.push(format!(
                "the timeline ({})",
                crate::text::count(timeline.clips.len(), "clip")
            ));
        }
        let running = self.worker.is_some();
        let whole = self
            .run
            .as_ref()
            .and_then(|r| r.shown(None))
            .is_some_and(|c| c.check_segments().is_ok());
        if !running && !self.classes_saved && whole {
            keep.push("the classes of the last run".to_string());
        }
        (keep, running)
    }

    /// The question's text: what would be lost, and how to keep it.
    fn loss_text(&self) -> String {
        let (keep, running) = self.losses();
        let mut text = String::new();
        if !keep.is_empty() {
            let plural = keep.len() > 1 || keep[0].starts_with("the classes");
            text = format!(
                "{} {} not saved, and would be lost. To keep {}, cancel and use File > Save \
                 project… (a project keeps the captures, the classes and the timeline).",
                upper_first(&keep.join(" and ")),
                if plural { "are" } else { "is" },
                if plural { "them" } else { "it" },
            );
        }
        if running {
            if !text.is_empty() {
                text.push(' ');
            }
            text.push_str(
                "The search that is running would end, and its classes would be lost: cancel \
                 to let it go on.",
            );
        }
        text
    }

    /// The question the app is waiting on, with its text, if any.
    pub fn question(&self) -> Option<(&Question, &str)> {
        self.question.as_ref().map(|(q, text)| (q, text.as_str()))
    }

    /// The classification the gallery and band show.
    pub fn shown(&self) -> Option<&Arc<Classification>> {
        self.run.as_ref().and_then(|r| r.shown(self.show_k))
    }

    /// The first open capture.
    pub fn capture(&self) -> Option<&Capture> {
        self.captures.first()
    }

    /// The open captures, in the order a run lists them.
    pub fn captures(&self) -> &[Capture] {
        &self.captures
    }

    /// Whether a capture is loading in the background.
    pub fn is_loading(&self) -> bool {
        self.loading.is_some()
    }

    /// The run, once one started (or a project brought its classification).
    pub fn run(&self) -> Option<&Run> {
        self.run.as_ref()
    }

    /// Whether a worker is running the search.
    pub fn has_worker(&self) -> bool {
        self.worker.is_some()
    }

    /// The message in the banner.
    pub fn message(&self) -> Option<&Message> {
        self.message.as_ref()
    }

    /// The persisted state: recent files and the last run's settings.
    pub fn persisted(&self) -> &Persisted {
        &self.persisted
    }

    /// The settings the next run uses, to change before it starts.
    pub fn settings_mut(&mut self) -> &mut RunSettings {
        &mut self.persisted.run
    }

    /// The viewport's playback.
    pub fn playback(&self) -> Option<&Playback> {
        self.playback.as_ref()
    }

    /// The timeline and its authored motion.
    pub fn authoring(&self) -> &Authoring {
        &self.authoring
    }

    /// GPU pictures, when the app has a wgpu device.
    pub fn pictures(&self) -> Option<&Pictures> {
        self.pictures.as_ref()
    }

    /// With `--screenshot`: where a failure to write the picture lands.
    pub fn report_screenshot_failure_to(&mut self, sink: Arc<std::sync::Mutex<Option<String>>>) {
        if let Some(s) = &mut self.screenshot {
            s.report_failure_to(sink);
        }
    }

    /// Queues an action for the next frame, as if a panel had asked for it.
    pub fn queue(&mut self, action: Action) {
        self.pending.push(action);
    }

    fn save_settings(&mut self) {
        if let Some(dir) = &self.startup.config_dir
            && let Err(e) = settings::save(dir, &self.persisted)
        {
            self.message = Some(Message::error(format!(
                "could not save settings in {}: {e}",
                dir.display()
            )));
        }
    }

    /// Reads the worker's events and the loader's and dialogs' results. Never blocks.
    fn poll(&mut self) {
        self.poll_worker();
        self.poll_loading();
        self.poll_dialog();
    }

    fn poll_worker(&mut self) {
        let Some(run) = &mut self.run else {
            return;
        };
        // A bounded number per frame keeps a frame short even after a long stall.
        for _ in 0..256 {
            let Some(event) = self.worker.as_ref().and_then(|w| w.try_recv()) else {
                break;
            };
            // A search that fails after the user stopped it (its best so far could not be put
            // together) has stopped: keep what the run has, and say why there is no more.
            if self.stop_asked.is_some()
                && let Event::Failed(text) = &event
            {
                self.message = Some(Message::warning(format!(
                    "stopped; the search could not keep a classification: {text}"
                )));
                run.stop_now();
                self.worker = None;
                break;
            }
            if let Some(text) = run.apply(event) {
                self.message = Some(Message::error(text));
            }
            self.classes_saved = false;
            // Finished or failed: the worker is done.
            if !run.is_active() {
                self.worker = None;
            }
        }
        // A stop the search has not answered in time: the app ends the run itself, with the best
        // so far, and leaves the worker to notice its cancel flag.
        if run.is_active() && self.stop_asked.is_some_and(|t| t.elapsed() >= STOP_GRACE) {
            run.stop_now();
            self.worker = None;
        }
        if !run.is_active() {
            self.stop_asked = None;
        }
        // A worker that ended without saying so (it should not happen) ends the run.
        if run.is_active()
            && let Some(w) = &self.worker
            && w.is_finished()
            && w.try_recv().is_none()
        {
            let text = "the search ended without a result".to_string();
            run.apply(Event::Failed(text.clone()));
            self.worker = None;
            self.message = Some(Message::error(text));
        }
    }

    fn poll_loading(&mut self) {
        // A load that ends while a question is open waits for its answer.
        if self.question.is_some() {
            return;
        }
        let Some(outcome) = self.loading.as_ref().and_then(Loading::poll) else {
            return;
        };
        self.loading = None;
        match outcome {
            Ok(opened) if !self.captures.is_empty() && self.screenshot.is_none() => {
                if self.unsaved().is_some() {
                    let project = self.pending_project.take().map(Box::new);
                    self.question = Some((Question::Open(opened, project), self.loss_text()));
                } else {
                    self.install(opened);
                }
            }
            Ok(opened) => self.install(opened),
            Err(text) => {
                self.pending_project = None;
                self.message = Some(Message::error(text));
            }
        }
    }

    fn poll_dialog(&mut self) {
        let Some(dialog) = &self.dialog else {
            return;
        };
        match dialog.poll() {
            Answer::Waiting => {}
            Answer::Chosen(action) => {
                self.dialog = None;
                self.pending.extend(action);
            }
            Answer::Unavailable(message) => {
                // No native dialog on this desktop: the app's own from now on.
                let purpose = dialog.purpose();
                self.dialog = None;
                self.native_dialogs = false;
                eprintln!("{}; using the app's own file dialog", message.text);
                self.open_path_dialog(purpose);
            }
        }
    }

    /// Uses the app's own file dialog from now on, as when no native one can be shown.
    pub fn use_app_dialogs(&mut self) {
        self.native_dialogs = false;
    }

    /// The app's own file dialog, while it is open.
    pub fn path_dialog(&self) -> Option<&PathDialog> {
        self.path_dialog.as_ref()
    }

    fn open_path_dialog(&mut self, purpose: DialogPurpose) {
        let folder = self
            .captures
            .first()
            .and_then(|c| c.path.parent().map(Path::to_path_buf))
            .filter(|p| !p.as_os_str().is_empty())
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        self.path_dialog = Some(PathDialog::new(purpose, &folder, &self.stem()));
    }

    /// The app's own file dialog's step for this frame.
    fn show_path_dialog(&mut self, ctx: &egui::Context) {
        let Some(d) = &mut self.path_dialog else {
            return;
        };
        match d.show(ctx) {
            None => {}
            Some(PathAnswer::Cancelled) => self.path_dialog = None,
            Some(PathAnswer::Chosen(action)) => {
                self.path_dialog = None;
                self.pending.push(action);
                ctx.request_repaint();
            }
        }
    }

    fn install(&mut self, opened: Opened) {
        let Opened {
            asked,
            captures,
            skipped,
            notes,
        } = opened;
        let Some(first) = captures.first() else {
            return;
        };
        // New captures end the old run: its classes belong to the old files.
        self.run = None;
        self.worker = None;
        self.show_k = None;
        let whole = if captures.len() > 1 {
            format!("whole {}", first.name())
        } else {
            "whole capture".to_string()
        };
        self.playback = Some(Playback::new(0, first.motion.len_frames(), whole));
        if let Some(p) = &mut self.pictures {
            p.clear();
        }
        self.orbit.distance = 3.2 * first.figure_height;
        let warnings: Vec<String> = captures
            .iter()
            .filter(|c| !c.warnings.is_empty())
            // Each warning names its file and line already.
            .map(|c| c.warnings.join("; "))
            .collect();
        self.message = if !skipped.is_empty() {
            let opened = captures.len();
            Some(Message::warning(format!(
                "opened {opened} of {} captures: {}",
                opened + skipped.len(),
                skipped
                    .iter()
                    .chain(&notes)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("; ")
            )))
        } else if !notes.is_empty() {
            Some(Message::warning(notes.join("; ")))
        } else if !warnings.is_empty() {
            Some(Message::info(warnings.join("; ")))
        } else {
            None
        };
        if let Some(note) = self.startup_note.take() {
            self.message = Some(match self.message.take() {
                Some(m) => Message::error(format!("{note}; {}", m.text)),
                None => Message::error(note),
            });
        }
        for path in asked.iter().rev() {
            self.persisted.touch(path);
        }
        self.save_settings();
        // The timeline's clips are frames of the old captures.
        let dropped_clips = self.authoring.timeline().clips.len();
        if dropped_clips > 0
            && let Some(old) = self.captures.first()
            && self.pending_project.is_none()
        {
            self.message = Some(Message::info(format!(
                "the timeline of {} ({}) was cleared: save a project to keep a timeline",
                file_name_of(&old.path),
                crate::text::count(dropped_clips, "clip")
            )));
        }
        self.authoring = Authoring::for_fps(first.motion.fps());
        self.saved_timeline = Timeline::default();
        self.classes_saved = true;
        let project = match self.pending_project.take() {
            Some(p)
                if p.captures.len() == captures.len()
                    && p.captures
                        .iter()
                        .zip(&captures)
                        .all(|(a, c)| crate::files::same_file(a, &c.path)) =>
            {
                self.still_fits(p, &captures)
            }
            Some(p) => {
                // A capture was left out (the banner says why): the clips and classes number
                // captures that are not all open.
                let opened = captures.len();
                self.message = Some(Message::error(format!(
                    "{} of the project's {} opened, so its classes and timeline were not \
                     restored{}",
                    opened,
                    crate::text::count(p.captures.len(), "capture"),
                    self.message
                        .as_ref()
                        .map_or_else(String::new, |m| format!(": {}", m.text))
                )));
                None
            }
            None => None,
        };
        self.captures = captures;
        match project {
            Some(p) => {
                self.persisted.run = p.settings;
                self.saved_timeline = p.timeline.clone();
                self.authoring.history = History::new(p.timeline);
                self.run = p.classification.map(|c| Run::finished(Arc::new(c)));
            }
            None if self.startup.autorun => self.pending.push(Action::Run),
            None => {}
        }
    }

    /// The project, if its captures are still the ones it was saved from; a project whose
    /// captures have changed cannot be restored, and the banner says so.
    fn still_fits(&mut self, p: Project, captures: &[Capture]) -> Option<Project> {
        let frames = |i: usize| captures.get(i).map_or(0, |c| c.motion.len_frames());
        let changed = p.classification.as_ref().and_then(|c| {
            c.captures
                .iter()
                .enumerate()
                .find(|(i, info)| {
                    captures.get(*i).is_none_or(|c| {
                        info.mismatch(&c.motion, &c.path.display().to_string())
                            .is_some()
                    })
                })
                .map(|(i, _)| i)
        });
        let clip = p
            .timeline
            .clips
            .iter()
            .find(|clip| clip.end_frame > frames(clip.capture))
            .map(|clip| clip.capture);
        let Some(i) = changed.or(clip) else {
            return Some(p);
        };
        self.message = Some(Message::error(format!(
            "{}: the capture has changed since the project was saved (its frame count or \
             contents differ), so its classes and timeline were not restored",
            p.captures
                .get(i)
                .map_or_else(String::new, |c| c.display().to_string())
        )));
        None
    }

    /// Starts loading `paths` on a `bvh-loader` thread; the current captures stay until they
    /// load.
    fn open(&mut self, paths: Vec<PathBuf>, ctx: &egui::Context) {
        match Loading::start(paths, ctx) {
            Ok(loading) => self.loading = Some(loading),
            Err(message) => self.message = Some(message),
        }
    }

    fn start_run(&mut self, ctx: &egui::Context) {
        if self.captures.is_empty() {
            return;
        }
        if let Err(e) = self.persisted.run.check() {
            self.message = Some(Message::error(e.to_string()));
            return;
        }
        let job = Job {
            captures: self
                .captures
                .iter()
                .map(|c| crate::run::Capture {
                    path: c.path.clone(),
                    motion: c.motion.clone(),
                })
                .collect(),
            settings: self.persisted.run.clone(),
        };
        let ctx = ctx.clone();
        match Worker::start(job, Arc::new(move || ctx.request_repaint())) {
            Ok(worker) => {
                self.run = Some(Run::new(self.persisted.run.k_select()));
                self.worker = Some(worker);
                self.stop_asked = None;
                self.show_k = None;
                self.save_settings();
            }
            Err(e) => {
                self.message = Some(Message::error(format!(
                    "could not start the GA worker: {e}"
                )))
            }
        }
    }

    fn command(&self, c: Command) {
        if let Some(w) = &self.worker {
            w.send(c);
        }
    }

    /// Opens a file dialog, unless one is open already.
    fn ask(&mut self, purpose: DialogPurpose) {
        if self.dialog.is_some() || self.path_dialog.is_some() {
            return;
        }
        if self.native_dialogs {
            self.dialog = Dialog::open(purpose, self.stem());
        }
        if self.dialog.is_none() {
            self.open_path_dialog(purpose);
        }
    }

    /// The name files written for the captures are named after: the first one's.
    fn stem(&self) -> String {
        self.captures
            .first()
            .and_then(Capture::stem)
            .unwrap_or_else(|| "capture".into())
    }

    /// Applies an action.
    pub fn apply(&mut self, action: Action, ctx: &egui::Context) {
        match action {
            Action::OpenDialog => self.ask(DialogPurpose::Open),
            // Captures opened on their own are no project's.
            Action::Open(path) => {
                self.pending_project = None;
                self.open(path, ctx);
            }
            Action::Run => self.start_run(ctx),
            Action::Pause => {
                self.command(Command::Pause);
                if let Some(r) = &mut self.run {
                    r.pause();
                }
            }
            Action::Resume => {
                self.command(Command::Resume);
                if let Some(r) = &mut self.run {
                    r.resume();
                }
            }
            // A paused worker is waiting for a command, so it sees the stop at once.
            Action::Stop => {
                self.command(Command::Stop);
                if self.worker.is_some() && self.stop_asked.is_none() {
                    self.stop_asked = Some(Instant::now());
                    // The grace ends with no event to wake the window: come back for it.
                    ctx.request_repaint_after(STOP_GRACE);
                }
            }
            Action::Play(p) => self.playback = Some(p),
            Action::Orbit(orbit) => self.orbit = orbit,
            Action::ShowK(k) => self.show_k = k,
            Action::ExportSheetDialog => self.ask(DialogPurpose::Sheet),
            Action::ExportSheet(path)
            | Action::SaveResult(path)
            | Action::ExportBvh(path)
            | Action::SaveProject(path)
                if self.refuses_writing_over_a_capture(&path) => {}
            Action::ExportSheet(path) => self.export_sheet(&path),
            Action::SaveResultDialog => self.ask(DialogPurpose::Result),
            Action::SaveResult(path) => self.save_result(&path),
            Action::DismissMessage => self.message = None,
            Action::Edit(_)
            | Action::DragEdit { .. }
            | Action::Undo
            | Action::Redo
            | Action::TimelineView { .. }
            | Action::PlayTimeline(_) => self.apply_to_timeline(action),
            Action::ExportBvhDialog => self.ask(DialogPurpose::Bvh),
            Action::ExportBvh(path) => self.export_bvh(&path),
            Action::SaveProjectDialog => self.ask(DialogPurpose::SaveProject),
            Action::SaveProject(path) => self.save_project(&path),
            Action::OpenProjectDialog => self.ask(DialogPurpose::OpenProject),
            Action::OpenProject(path) => self.open_project(&path, ctx),
        }
    }

    /// The actions on the timeline: edits, undo and redo, its view, playing it.
    fn apply_to_timeline(&mut self, action: Action) {
        match action {
            Action::Edit(edit) => {
                if let Err(text) = self.authoring.edit(&edit) {
                    self.message = Some(Message::error(text));
                }
            }
            Action::DragEdit {
                edit,
                field,
                continues,
            } => {
                if let Err(text) = self.authoring.drag_edit(&edit, field, continues) {
                    self.message = Some(Message::error(text));
                }
            }
            Action::Undo => self.authoring.undo(),
            Action::Redo => self.authoring.redo(),
            Action::TimelineView {
                selected,
                looping,
                zoom,
            } => {
                if looping != self.authoring.looping
                    && let Some(p) = &mut self.playback
                    && p.source() == PlaySource::Timeline
                {
                    p.set_looping(looping);
                }
                self.authoring.selected = selected;
                self.authoring.looping = looping;
                self.authoring.zoom = zoom;
            }
            Action::PlayTimeline(from) => {
                self.authoring.refresh(&self.captures);
                if let Some(m) = self.authoring.motion() {
                    self.playback = Some(Playback::timeline(
                        m.len_frames(),
                        from,
                        self.authoring.looping,
                    ));
                }
            }
            _ => {}
        }
    }

    /// Whether `path`, where the user asked to write, is one of the open captures; if so it is
    /// not written, and the message says why. A save dialog asks before it replaces a file, but
    /// a capture written over is lost, as `author --out` refuses on the command line too.
    fn refuses_writing_over_a_capture(&mut self, path: &Path) -> bool {
        let Some(capture) = self
            .captures
            .iter()
            .find(|c| crate::files::same_file(path, &c.path))
        else {
            return false;
        };
        self.message = Some(Message::error(format!(
            "{}: not written: it is the open capture {}, which would be lost; choose another name",
            path.display(),
            capture.path.display()
        )));
        true
    }

    fn export_bvh(&mut self, path: &Path) {
        if self.captures.is_empty() {
            return;
        }
        self.authoring.refresh(&self.captures);
        self.message = Some(commands::export_bvh(self.authoring.built(), path));
    }

    fn save_project(&mut self, path: &Path) {
        if self.captures.is_empty() {
            return;
        }
        let message = commands::save_project(
            &self.captures,
            &self.persisted.run,
            self.shown().map(|c| &**c),
            self.authoring.timeline(),
            path,
        );
        // Saved, with the classes unless the message warns that they were left out.
        if !message.error {
            self.saved_timeline = self.authoring.timeline().clone();
            if !message.warning && self.worker.is_none() {
                self.classes_saved = true;
            }
        }
        self.message = Some(message);
    }

    fn open_project(&mut self, path: &Path, ctx: &egui::Context) {
        match commands::load_project(path) {
            Ok(p) => {
                let captures = p.captures.clone();
                self.pending_project = Some(p);
                self.open(captures, ctx);
            }
            Err(message) => self.message = Some(message),
        }
    }

    fn export_sheet(&mut self, path: &Path) {
        let Some(c) = self.shown() else {
            return;
        };
        let message = commands::export_sheet(self.pictures.as_ref(), &self.captures, c, path);
        self.message = Some(message);
    }

    fn save_result(&mut self, path: &Path) {
        let Some(c) = self.shown() else {
            return;
        };
        // A hierarchical search stopped before its merge has classified some chunks only: no
        // reader takes a file that leaves frames out.
        if c.check_segments().is_err() {
            self.message = Some(Message::error(format!(
                "{}: not saved: the search stopped before it had classified every frame of \
                 every capture (run it to the end to save its classes)",
                path.display()
            )));
            return;
        }
        // Numbered as the search and `classify --json` number classes, not as the gallery keeps
        // them steady.
        let message = commands::save_result(&c.by_first_appearance(), path);
        if !message.error && self.worker.is_none() {
            self.classes_saved = true;
        }
        self.message = Some(message);
    }

    /// One frame: events in, panels drawn, actions applied.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let begun = Instant::now();
        let ctx = ui.ctx().clone();
        self.poll();
        // A drag that has ended ends its undo step: the next drag of the same field is another.
        if self
            .authoring
            .dragging
            .is_some_and(|id| !ctx.is_being_dragged(id))
        {
            self.authoring.dragging = None;
        }
        self.question_close(&ctx);
        let mut actions = std::mem::take(&mut self.pending);
        // While a question is open, the window takes no other file and no key.
        if self.question.is_none() {
            actions.extend(dropped_files(&ctx));
            actions.extend(self.key_actions(&ctx));
        }
        self.advance(&ctx);

        let view = View {
            captures: &self.captures,
            loading: self.loading.as_ref(),
            run: self.run.as_ref(),
            shown: self.run.as_ref().and_then(|r| r.shown(self.show_k)),
            show_k: self.show_k,
            playback: self.playback.as_ref(),
            authoring: &self.authoring,
            orbit: self.orbit,
            recent: &self.persisted.recent,
            message: self.message.as_ref(),
            frame_times: &self.frame_times,
        };
        panels::show(
            &view,
            &mut self.persisted.run,
            self.pictures.as_mut(),
            ui,
            &mut actions,
        );
        for a in actions {
            self.apply(a, &ctx);
        }
        if let Some(e) = self.pictures.as_ref().and_then(Pictures::take_error) {
            self.message = Some(Message::error(e));
        }
        self.show_path_dialog(&ctx);
        self.show_question(&ctx);

        if self.run.as_ref().is_some_and(Run::is_active) {
            self.frame_times
                .push(begun, begun.elapsed().as_secs_f64() * 1e3);
        } else {
            self.frame_times.pause();
        }
        if self.loading.is_some() || self.dialog.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        self.screenshot(&ctx);
    }

    /// A close of the window while work is not saved waits for the user's answer. The
    /// `--screenshot` mode closes the window itself, and is never asked.
    fn question_close(&mut self, ctx: &egui::Context) {
        if self.quit_confirmed
            || self.screenshot.is_some()
            || !ctx.input(|i| i.viewport().close_requested())
        {
            return;
        }
        // A question already open is answered first: it holds what it is about.
        if self.question.is_some() {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
        } else if self.unsaved().is_some() {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.question = Some((Question::Quit, self.loss_text()));
        }
    }

    /// The question, while one is open: go on and lose the work, or keep it.
    fn show_question(&mut self, ctx: &egui::Context) {
        let Some((question, text)) = &self.question else {
            return;
        };
        let (title, go) = match question {
            Question::Quit => ("Quit Repertoire?".to_string(), "Quit without saving"),
            Question::Open(o, _) => (
                format!(
                    "Open {}?",
                    o.captures.first().map_or_else(String::new, |c| {
                        if o.captures.len() > 1 {
                            format!("{} + {} more", c.name(), o.captures.len() - 1)
                        } else {
                            c.name()
                        }
                    })
                ),
                "Open without saving",
            ),
        };
        let text = text.clone();
        let mut answer = None;
        let modal = egui::Modal::new(egui::Id::unique("repertoire unsaved work")).show(ctx, |ui| {
            ui.set_width(480.0);
            ui.heading(&title);
            ui.label(&text);
            ui.horizontal(|ui| {
                if ui.button(go).clicked() {
                    answer = Some(true);
                }
                if ui.button("Cancel").clicked() {
                    answer = Some(false);
                }
            });
        });
        if answer.is_none() && modal.should_close() {
            answer = Some(false);
        }
        let Some(go_on) = answer else {
            return;
        };
        let Some((question, _)) = self.question.take() else {
            return;
        };
        match (question, go_on) {
            (Question::Quit, true) => {
                self.quit_confirmed = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            (Question::Open(opened, project), true) => {
                self.pending_project = project.map(|p| *p);
                self.install(opened);
            }
            (Question::Open(..) | Question::Quit, false) => {}
        }
        ctx.request_repaint();
    }

    /// Undo and redo as Blender and Unity have them, and Delete for the selected clip, unless a
    /// text field has the keys.
    fn key_actions(&self, ctx: &egui::Context) -> Vec<Action> {
        let mut actions = Vec::new();
        if ctx.memory(|m| m.focused().is_some()) {
            return actions;
        }
        let (undo, redo, delete) = ctx.input(|i| {
            let z = i.key_pressed(egui::Key::Z) && i.modifiers.command;
            (
                z && !i.modifiers.shift,
                (z && i.modifiers.shift) || (i.key_pressed(egui::Key::Y) && i.modifiers.command),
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
            actions.push(Action::Edit(Edit::Remove(i)));
        }
        actions
    }

    /// Moves playback on by the time since the last frame.
    fn advance(&mut self, ctx: &egui::Context) {
        let dt = self
            .last_frame
            .map_or(0.0, |t| t.elapsed().as_secs_f64().min(0.1));
        self.last_frame = Some(Instant::now());
        self.authoring.refresh(&self.captures);
        // Timeline playback follows edits: its range is the authored motion as it is now.
        if let Some(p) = &mut self.playback
            && p.source() == PlaySource::Timeline
        {
            match self.authoring.motion() {
                Some(m) => p.follow(m.len_frames()),
                None => self.playback = None,
            }
        }
        let fps = match &self.playback {
            Some(p) if p.source() == PlaySource::Timeline => {
                self.authoring.motion().map(|m| m.fps())
            }
            Some(p) => self.captures.get(p.capture()).map(|c| c.motion.fps()),
            None => None,
        };
        if let (Some(p), Some(fps)) = (&mut self.playback, fps) {
            p.advance(dt, fps);
            if p.playing() {
                ctx.request_repaint();
            }
        }
    }

    /// The `--screenshot` mode's step for this frame.
    fn screenshot(&mut self, ctx: &egui::Context) {
        let Some(shot) = &mut self.screenshot else {
            return;
        };
        let scene = screenshot::Scene {
            run: self.run.as_ref(),
            error_shown: self.message.as_ref().is_some_and(|m| m.error),
            loading: self.loading.is_some(),
            pictures_idle: self.pictures.as_ref().is_none_or(|p| p.idle()),
        };
        if shot.step(ctx, scene, &self.frame_times) {
            self.apply(Action::Pause, ctx);
        }
    }
}

impl eframe::App for ReApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}

/// Files dropped on the window, to open: a project (one `.repertoire.json` file), or captures
/// (files and folders of them, together).
fn dropped_files(ctx: &egui::Context) -> Option<Action> {
    let paths: Vec<PathBuf> = ctx.input(|i| {
        i.raw
            .dropped_files
            .iter()
            .map(|f| f.path().to_path_buf())
            .filter(|p| !p.as_os_str().is_empty())
            .collect()
    });
    let project = paths
        .iter()
        .find(|p| p.to_string_lossy().ends_with(".repertoire.json"));
    match project {
        Some(p) => Some(Action::OpenProject(p.clone())),
        None if paths.is_empty() => None,
        None => Some(Action::Open(paths)),
    }
}

/// `text` with its first letter in upper case.
fn upper_first(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| {
        c.to_uppercase().chain(chars).collect::<String>()
    })
}

/// A build error as the timeline shows it: the captures by their file names.
fn describe_build_error(e: &BuildError, captures: &[Capture]) -> String {
    let name = |i: usize| {
        captures
            .get(i)
            .map_or_else(|| format!("capture {i}"), Capture::name)
    };
    match e {
        BuildError::OutOfRange {
            index,
            capture,
            start,
            end,
            frames,
        } => format!(
            "clip {index} plays frames {start}..{end}, but {} has {frames}",
            name(*capture)
        ),
        BuildError::Hierarchy {
            index,
            capture,
            first,
            difference,
        } => format!(
            "clip {index} plays {}, whose joint hierarchy differs from {}'s (clip 0): {difference}",
            name(*capture),
            name(*first)
        ),
        BuildError::FrameRate {
            index,
            capture,
            fps,
            first,
            first_fps,
        } => format!(
            "clip {index} plays {} at {fps:.3} fps, but {} (clip 0) runs at {first_fps:.3} fps: \
             clips of one timeline share a frame rate",
            name(*capture),
            name(*first)
        ),
        other => other.to_string(),
    }
}

/// The file name of a path, for messages.
fn file_name_of(p: &Path) -> String {
    file_name(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::authoring::timeline::Clip;

    fn one_clip() -> Authoring {
        let mut a = Authoring::default();
        a.edit(&Edit::Insert {
            at: 0,
            clip: Clip::of_segment(1, 0, 10, 40),
        })
        .unwrap();
        a
    }

    fn repeat(a: &Authoring) -> usize {
        a.timeline().clips[0].repeat
    }

    #[test]
    fn one_drag_of_a_field_is_one_undo_step() {
        let mut a = one_clip();
        let field = egui::Id::unique("repeat field");
        for (times, continues) in [(2, false), (3, true), (4, true)] {
            a.drag_edit(&Edit::Repeat { index: 0, times }, field, continues)
                .unwrap();
        }
        assert_eq!(repeat(&a), 4);
        a.undo();
        assert_eq!(repeat(&a), 1, "one undo takes the whole drag back");
        a.redo();
        assert_eq!(repeat(&a), 4);
        // A second drag of the same field is a step of its own; so is a typed value.
        a.drag_edit(&Edit::Repeat { index: 0, times: 6 }, field, false)
            .unwrap();
        a.drag_edit(&Edit::Repeat { index: 0, times: 7 }, field, true)
            .unwrap();
        a.drag_edit(&Edit::Repeat { index: 0, times: 9 }, field, false)
            .unwrap();
        a.undo();
        assert_eq!(repeat(&a), 7);
        a.undo();
        assert_eq!(repeat(&a), 4);
    }

    #[test]
    fn a_timeline_too_long_to_build_is_said_without_its_junctions() {
        let motion = crate::motion::synth::generate(&crate::motion::synth::SynthParams {
            seed: 1,
            fps: 10.0,
            duration_secs: 24.0,
        })
        .unwrap()
        .motion;
        let captures = [Capture::new("a.bvh".into(), motion, Vec::new())];
        let mut a = Authoring::default();
        let clip = Clip {
            repeat: 100,
            ..Clip::of_segment(0, 0, 0, 10)
        };
        a.history = History::new(Timeline {
            clips: vec![clip; 101],
        });
        a.refresh(&captures);
        let Some(Err(text)) = a.built() else {
            panic!("built: {:?}", a.built().map(|b| b.is_ok()));
        };
        assert!(text.contains("10100"), "{text}");
        assert!(a.blends().is_empty());
        // Within the bound it builds, with a junction found for every play.
        a.history = History::new(Timeline {
            clips: a.timeline().clips[..2].to_vec(),
        });
        a.refresh(&captures);
        assert!(matches!(a.built(), Some(Ok(_))));
        assert_eq!(a.blends().len(), 200);
    }

    #[test]
    fn build_errors_name_the_captures_files() {
        let motion = || {
            crate::motion::synth::generate(&crate::motion::synth::SynthParams {
                seed: 1,
                fps: 10.0,
                duration_secs: 24.0,
            })
            .unwrap()
            .motion
        };
        let captures = [
            Capture::new("takes/a.bvh".into(), motion(), Vec::new()),
            Capture::new("takes/b.bvh".into(), motion(), Vec::new()),
        ];
        let e = BuildError::Hierarchy {
            index: 2,
            capture: 1,
            first: 0,
            difference: "joint 3 is 'X' in one and 'Y' in the other".into(),
        };
        let text = describe_build_error(&e, &captures);
        assert!(
            text.starts_with("clip 2 plays b.bvh, whose joint hierarchy differs from a.bvh's"),
            "{text}"
        );
        let e = BuildError::OutOfRange {
            index: 1,
            capture: 1,
            start: 200,
            end: 300,
            frames: 240,
        };
        let text = describe_build_error(&e, &captures);
        assert_eq!(text, "clip 1 plays frames 200..300, but b.bvh has 240");
        // Through the timeline: a clip past its capture's end.
        let mut a = Authoring::default();
        a.edit(&Edit::Insert {
            at: 0,
            clip: Clip::of_segment(0, 0, 0, 20).in_capture(1),
        })
        .unwrap();
        a.edit(&Edit::Insert {
            at: 1,
            clip: Clip::of_segment(0, 0, 230, 250),
        })
        .unwrap();
        a.refresh(&captures);
        let Some(Err(text)) = a.built() else {
            panic!("the timeline built");
        };
        assert_eq!(text, "clip 1 plays frames 230..250, but a.bvh has 240");
    }

    #[test]
    fn a_refused_drag_edit_keeps_the_drag_so_far() {
        let mut a = one_clip();
        let field = egui::Id::unique("trim field");
        a.drag_edit(&Edit::Repeat { index: 0, times: 3 }, field, false)
            .unwrap();
        // An edit of a clip that is not there fails and leaves the timeline as it was.
        assert!(
            a.drag_edit(&Edit::Repeat { index: 5, times: 4 }, field, true)
                .is_err()
        );
        assert_eq!(repeat(&a), 3);
        a.undo();
        assert_eq!(repeat(&a), 1);
    }
}
