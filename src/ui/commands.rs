//! What the panels ask for ([`Action`], applied after the pass) and the file operations behind
//! it: loading a capture on a `bvh-loader` thread, saving and opening projects, exporting the
//! class sheet, the classification and the authored motion. Each operation returns the banner
//! [`Message`] that reports it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{self, Receiver, TryRecvError};

use eframe::egui;

use super::pictures::Pictures;
use super::playback::Playback;
use crate::authoring::project::Project;
use crate::authoring::timeline::{Edit, Timeline};
use crate::motion::{Motion, bvh};
use crate::render::geometry::{self, Orbit};
use crate::report::Classification;
use crate::run::RunSettings;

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
    /// Move the viewport's camera.
    Orbit(Orbit),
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
    Edit(Edit),
    /// An edit from dragging a field: the edits of one drag, while `continues`, make one undo
    /// step (each replaces the last, from the timeline as it was before the drag).
    DragEdit {
        /// The edit, with the value the field has now.
        edit: Edit,
        /// The dragged field.
        field: eframe::egui::Id,
        /// Whether the drag was already under way (false for its first edit, a typed value or
        /// a key press).
        continues: bool,
    },
    /// Undo the last timeline edit.
    Undo,
    /// Redo the last undone timeline edit.
    Redo,
    /// The timeline panel's own view: the selected clip, whether playback loops, the zoom in
    /// pixels per frame.
    TimelineView {
        /// The selected clip.
        selected: Option<usize>,
        /// Whether timeline playback loops.
        looping: bool,
        /// Pixels per frame.
        zoom: f32,
    },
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

impl Message {
    /// An error.
    pub fn error(text: impl Into<String>) -> Self {
        Self {
            error: true,
            text: text.into(),
        }
    }

    /// Information.
    pub fn info(text: impl Into<String>) -> Self {
        Self {
            error: false,
            text: text.into(),
        }
    }

    /// The report of writing `path`: the success text, or the error after the file's name.
    fn of_write(path: &Path, outcome: Result<String, String>) -> Self {
        match outcome {
            Ok(text) => Self::info(text),
            Err(e) => Self::error(format!("{}: {e}", path.display())),
        }
    }
}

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

    /// The file's stem, to name the files saved from it.
    pub fn stem(&self) -> Option<String> {
        self.path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
    }
}

/// A capture loading on the `bvh-loader` thread.
pub struct Loading {
    path: PathBuf,
    rx: Receiver<Result<Capture, String>>,
    fraction: Arc<AtomicU32>,
}

impl Loading {
    /// Starts loading `path` on a `bvh-loader` thread, which asks for a repaint as it goes.
    pub fn start(path: PathBuf, ctx: &egui::Context) -> Result<Self, Message> {
        let (tx, rx) = mpsc::channel();
        let ctx = ctx.clone();
        let p = path.clone();
        let fraction = Arc::new(AtomicU32::new(0));
        let shared = fraction.clone();
        let spawned = std::thread::Builder::new()
            .name("bvh-loader".into())
            .spawn(move || {
                let result = bvh::load_reporting(&p, &|f| {
                    shared.store((f * 1000.0) as u32, Ordering::Relaxed);
                    ctx.request_repaint();
                })
                .map(|l| Capture::new(p.clone(), l.motion, l.warnings))
                .map_err(|e| e.to_string());
                let _ = tx.send(result);
                ctx.request_repaint();
            });
        match spawned {
            Ok(_) => Ok(Self { path, rx, fraction }),
            Err(e) => Err(Message::error(format!(
                "could not start loading {}: {e}",
                path.display()
            ))),
        }
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The fraction loaded, 0 to 1.
    pub fn fraction(&self) -> f32 {
        self.fraction.load(Ordering::Relaxed) as f32 / 1000.0
    }

    /// The capture or the loader's error once it is done; `None` while it loads. Never blocks.
    pub fn poll(&self) -> Option<Result<Capture, String>> {
        match self.rx.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(format!(
                "{}: the loader stopped unexpectedly",
                self.path.display()
            ))),
        }
    }
}

/// Writes the authored motion as BVH.
pub fn export_bvh(built: Option<&Result<Arc<Motion>, String>>, path: &Path) -> Message {
    let outcome = match built {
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
    Message::of_write(path, outcome)
}

/// Saves a project: the capture's path, the settings, the classification shown and the timeline.
pub fn save_project(
    capture: &Capture,
    settings: &RunSettings,
    shown: Option<&Classification>,
    timeline: &Timeline,
    path: &Path,
) -> Message {
    let project = Project::new(
        std::fs::canonicalize(&capture.path).unwrap_or_else(|_| capture.path.clone()),
        settings.clone(),
        shown.cloned(),
        timeline.clone(),
    );
    match project.save(path) {
        Ok(()) => Message::info(format!("saved {}", path.display())),
        Err(e) => Message::error(e.to_string()),
    }
}

/// Reads a project.
pub fn load_project(path: &Path) -> Result<Project, Message> {
    Project::load(path).map_err(|e| Message::error(e.to_string()))
}

/// Renders the class sheet of `c` to a PNG.
pub fn export_sheet(
    pictures: Option<&Pictures>,
    motion: &Motion,
    c: &Classification,
    path: &Path,
) -> Message {
    let outcome = match pictures {
        Some(p) => p.export_sheet(motion, c, path),
        None => Err("no graphics device to render with".to_string()),
    };
    Message::of_write(path, outcome.map(|()| format!("wrote {}", path.display())))
}

/// Writes the classification JSON.
pub fn save_result(c: &Classification, path: &Path) -> Message {
    let outcome = serde_json::to_string_pretty(c)
        .map_err(std::io::Error::other)
        .and_then(|t| crate::files::write_atomic(path, t.as_bytes()))
        .map(|()| format!("wrote {}", path.display()))
        .map_err(|e| e.to_string());
    Message::of_write(path, outcome)
}
