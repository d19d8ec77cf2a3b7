//! What the panels ask for ([`Action`], applied after the pass) and the file operations behind
//! it: loading captures on a `bvh-loader` thread (several files, or a folder's), saving and opening projects, exporting the
//! class sheet, the classification and the authored motion. Each operation returns the banner
//! [`Message`] that reports it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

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
    /// Open these captures: files, or folders (their `.bvh` files, by name). A capture whose
    /// joint hierarchy differs from the first's is left out, and the banner says so.
    Open(Vec<PathBuf>),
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
    /// Whether it is a warning: something was left out, the rest went on.
    pub warning: bool,
    /// The text.
    pub text: String,
}

impl Message {
    /// An error.
    pub fn error(text: impl Into<String>) -> Self {
        Self {
            error: true,
            warning: false,
            text: text.into(),
        }
    }

    /// Information.
    pub fn info(text: impl Into<String>) -> Self {
        Self {
            error: false,
            warning: false,
            text: text.into(),
        }
    }

    /// A warning.
    pub fn warning(text: impl Into<String>) -> Self {
        Self {
            error: false,
            warning: true,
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

    /// The file's name, for labels.
    pub fn name(&self) -> String {
        file_name(&self.path)
    }
}

/// The file name of a path (the whole path if it has none), for labels and messages.
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// Captures opened together.
pub struct Opened {
    /// The paths asked for (files or folders), for the recent files: all but a folder left
    /// out for holding no capture.
    pub asked: Vec<PathBuf>,
    /// The captures, in order: every file that loaded with the first one's joint hierarchy.
    pub captures: Vec<Capture>,
    /// What was left out and why, one line each.
    pub skipped: Vec<String>,
    /// Paths of the list that were not captures to open: a file given twice, a sub-folder or a
    /// broken link in a folder (`files::CaptureFiles::notes`).
    pub notes: Vec<String>,
}

pub use crate::files::capture_files;

/// Puts the loaded captures in the order a run lists them (by file name, then path:
/// `run::canonical_order`, so that a result's capture indices are the app's), then keeps those
/// whose joint hierarchy is the first one's; each left out gets a line in `skipped` naming both
/// files and the difference.
pub fn same_hierarchy(loaded: Vec<Capture>, skipped: &mut Vec<String>) -> Vec<Capture> {
    let paths: Vec<&std::path::Path> = loaded.iter().map(|c| c.path.as_path()).collect();
    let order = crate::run::canonical_order(&paths);
    let mut slots: Vec<Option<Capture>> = loaded.into_iter().map(Some).collect();
    let loaded: Vec<Capture> = order.into_iter().filter_map(|i| slots[i].take()).collect();
    let mut kept: Vec<Capture> = Vec::with_capacity(loaded.len());
    for c in loaded {
        let difference = kept.first().and_then(|first| {
            let names = [first.name(), c.name()];
            first
                .motion
                .skeleton()
                .hierarchy_difference_named(
                    c.motion.skeleton(),
                    [names[0].as_str(), names[1].as_str()],
                )
                .map(|d| (first.name(), d))
        });
        match difference {
            None => kept.push(c),
            Some((first, d)) => skipped.push(format!(
                "{} was left out: its joint hierarchy differs from {first}'s: {d}",
                c.name()
            )),
        }
    }
    kept
}

/// Captures loading on the `bvh-loader` thread, one after the other.
pub struct Loading {
    asked: Vec<PathBuf>,
    rx: Receiver<Result<Opened, String>>,
    fraction: Arc<AtomicU32>,
    /// The file being read now.
    current: Arc<Mutex<String>>,
}

impl Loading {
    /// Starts loading `paths` (files, or folders of `.bvh` files) on a `bvh-loader` thread,
    /// which asks for a repaint as it goes. A file that fails to load, or whose joint hierarchy
    /// differs from the first capture's, is left out and named in [`Opened::skipped`]; the
    /// outcome is an error only when none is left (a single file's error as the loader says it).
    pub fn start(paths: Vec<PathBuf>, ctx: &egui::Context) -> Result<Self, Message> {
        let (tx, rx) = mpsc::channel();
        let ctx = ctx.clone();
        let asked = paths.clone();
        let fraction = Arc::new(AtomicU32::new(0));
        let shared = fraction.clone();
        let current = Arc::new(Mutex::new(
            paths.first().map(|p| file_name(p)).unwrap_or_default(),
        ));
        let now = current.clone();
        let spawned = std::thread::Builder::new()
            .name("bvh-loader".into())
            .spawn(move || {
                let result = load_all(paths, &shared, &now, &ctx);
                let _ = tx.send(result);
                ctx.request_repaint();
            });
        match spawned {
            Ok(_) => Ok(Self {
                asked,
                rx,
                fraction,
                current,
            }),
            Err(e) => Err(Message::error(format!(
                "could not start loading {}: {e}",
                asked
                    .first()
                    .map_or_else(String::new, |p| p.display().to_string())
            ))),
        }
    }

    /// The first file or folder asked for.
    pub fn path(&self) -> &Path {
        self.asked.first().map_or(Path::new(""), PathBuf::as_path)
    }

    /// What is being read now: a file name, and which of how many when there are several.
    pub fn label(&self) -> String {
        self.current.lock().map(|c| c.clone()).unwrap_or_default()
    }

    /// The fraction loaded, 0 to 1.
    pub fn fraction(&self) -> f32 {
        self.fraction.load(Ordering::Relaxed) as f32 / 1000.0
    }

    /// The captures or the loader's error once it is done; `None` while it loads. Never blocks.
    pub fn poll(&self) -> Option<Result<Opened, String>> {
        match self.rx.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(format!(
                "{}: the loader stopped unexpectedly",
                self.path().display()
            ))),
        }
    }
}

/// The loader thread's work: every file of `paths` in turn, `fraction` (in thousandths) and
/// `current` kept up to date.
fn load_all(
    paths: Vec<PathBuf>,
    fraction: &AtomicU32,
    current: &Mutex<String>,
    ctx: &egui::Context,
) -> Result<Opened, String> {
    let crate::files::CaptureFiles {
        files,
        notes,
        empty,
    } = capture_files(&paths)?;
    let n = files.len();
    let mut loaded = Vec::with_capacity(n);
    let mut skipped = Vec::new();
    let mut errors = Vec::new();
    for (i, file) in files.iter().enumerate() {
        if let Ok(mut c) = current.lock() {
            *c = if n > 1 {
                format!("{} ({} of {n})", file_name(file), i + 1)
            } else {
                file_name(file)
            };
        }
        let outcome = bvh::load_reporting(file, &|f| {
            let whole = (i as f64 + f) / n.max(1) as f64;
            fraction.store((whole * 1000.0) as u32, Ordering::Relaxed);
            ctx.request_repaint();
        });
        match outcome {
            Ok(l) => {
                // Here on the loader thread, not on the UI's when a project is checked against
                // it (a tenth of a second for half an hour at 120 fps); the motion keeps it.
                l.motion.fingerprint();
                loaded.push(Capture::new(file.clone(), l.motion, l.warnings));
            }
            Err(e) => {
                skipped.push(format!("{} was left out: {e}", file_name(file)));
                errors.push(e.to_string());
            }
        }
    }
    let captures = same_hierarchy(loaded, &mut skipped);
    if captures.is_empty() {
        return Err(match errors.as_slice() {
            [one] if n == 1 => one.clone(),
            _ => format!("no capture could be opened: {}", skipped.join("; ")),
        });
    }
    // A folder left out for holding no capture is not one to open again.
    let asked = paths.into_iter().filter(|p| !empty.contains(p)).collect();
    Ok(Opened {
        asked,
        captures,
        skipped,
        notes,
    })
}

/// Writes the authored motion as BVH.
pub fn export_bvh(built: Option<&Result<Arc<Motion>, String>>, path: &Path) -> Message {
    let outcome = match built {
        None => Err("the timeline is empty: drag a class onto it first".to_string()),
        Some(Err(e)) => Err(e.clone()),
        Some(Ok(m)) => bvh::save(m, path).map_err(|e| e.to_string()).map(|()| {
            format!(
                "wrote {} ({}, {:.1} s)",
                path.display(),
                crate::text::count(m.len_frames(), "frame"),
                m.duration_secs()
            )
        }),
    };
    Message::of_write(path, outcome)
}

/// Saves a project: the captures' paths, the settings, the classification shown and the
/// timeline. A classification that does not cover every capture yet (a hierarchical search
/// stopped before its merge) is left out, and the message says so.
pub fn save_project(
    captures: &[Capture],
    settings: &RunSettings,
    shown: Option<&Classification>,
    timeline: &Timeline,
    path: &Path,
) -> Message {
    let whole = shown.filter(|c| c.captures.len() == captures.len() && c.check_segments().is_ok());
    let project = Project::new(
        captures
            .iter()
            .map(|c| std::fs::canonicalize(&c.path).unwrap_or_else(|_| c.path.clone()))
            .collect(),
        settings.clone(),
        whole.cloned(),
        timeline.clone(),
    );
    match project.save(path) {
        Ok(()) if shown.is_some() && whole.is_none() => Message::warning(format!(
            "saved {} without its classes: the search stopped before it had classified every \
             frame of every capture",
            path.display()
        )),
        Ok(()) => Message::info(format!("saved {}", path.display())),
        Err(e) => Message::error(e.to_string()),
    }
}

/// Reads a project.
pub fn load_project(path: &Path) -> Result<Project, Message> {
    Project::load(path).map_err(|e| Message::error(e.to_string()))
}

/// Renders the class sheet of `c` to a PNG, each strip from its own capture.
pub fn export_sheet(
    pictures: Option<&Pictures>,
    captures: &[Capture],
    c: &Classification,
    path: &Path,
) -> Message {
    let motions: Vec<&Motion> = captures.iter().map(|c| &*c.motion).collect();
    let outcome = match pictures {
        _ if c.captures.len() != captures.len() => Err(format!(
            "the classification covers {} captures, but {} are open",
            c.captures.len(),
            captures.len()
        )),
        Some(p) => p.export_sheet(&motions, c, path),
        None => Err("no graphics device to render with".to_string()),
    };
    Message::of_write(path, outcome.map(|()| format!("wrote {}", path.display())))
}

/// Writes the classification JSON (its captures' paths relative to its folder where they can
/// be).
pub fn save_result(c: &Classification, path: &Path) -> Message {
    // Each capture's path relative to the file's folder when it lies under it, as `classify
    // --json` writes them.
    let outcome = c
        .save(path)
        .map(|()| format!("wrote {}", path.display()))
        .map_err(|e| e.to_string());
    Message::of_write(path, outcome)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::synth::{self, SynthParams};

    /// Writes a 24 s synthetic capture to `path`.
    fn capture(path: &Path) -> String {
        let c = synth::generate(&SynthParams {
            seed: 2,
            fps: 10.0,
            duration_secs: 24.0,
        })
        .unwrap();
        bvh::save(&c.motion, path).unwrap();
        std::fs::read_to_string(path).unwrap()
    }

    #[test]
    fn a_folder_means_its_bvh_files_by_name_and_a_file_given_twice_opens_once() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for f in ["b.bvh", "a.BVH", "notes.txt"] {
            std::fs::write(d.join(f), "").unwrap();
        }
        std::fs::create_dir(d.join("sub")).unwrap();
        std::fs::write(d.join("sub").join("c.bvh"), "").unwrap();
        std::fs::create_dir(d.join("folder.bvh")).unwrap();
        let listed = capture_files(&[d.to_path_buf(), d.join("b.bvh")]).unwrap();
        assert_eq!(listed.files, [d.join("a.BVH"), d.join("b.bvh")]);
        // What was left out is said, each by name: the sub-folder holding a capture, the
        // folder named like a capture, and the file given twice.
        assert_eq!(listed.notes.len(), 3, "{:?}", listed.notes);
        assert!(
            listed.notes[0].contains("1 sub-folder holding .bvh files (sub) is not read"),
            "{:?}",
            listed.notes
        );
        assert!(
            listed.notes[1].starts_with(&format!(
                "{} is left out: it is a folder",
                d.join("folder.bvh").display()
            )),
            "{:?}",
            listed.notes
        );
        assert!(
            listed.notes[2].contains("given twice"),
            "{:?}",
            listed.notes
        );
        let e = capture_files(&[d.join("sub"), d.join("empty")]).unwrap();
        assert_eq!(e.files, [d.join("sub").join("c.bvh"), d.join("empty")]);
        assert!(e.notes.is_empty());
        std::fs::create_dir(d.join("none")).unwrap();
        let e = capture_files(&[d.join("none")]).unwrap_err();
        assert!(e.contains("none") && e.contains("no .bvh file"), "{e}");
        assert!(!e.contains("sub-folder"), "{e}");
        // A folder of folders of captures (a library by subject) says where they are.
        for s in ["01", "02", "03", "04", "05"] {
            std::fs::create_dir_all(d.join("none").join(s)).unwrap();
            std::fs::write(d.join("none").join(s).join("x.bvh"), "").unwrap();
        }
        std::fs::create_dir(d.join("none").join("empty")).unwrap();
        // Beside a capture, such a folder is left out with the same words, and the capture opens.
        let listed = capture_files(&[d.join("none"), d.join("b.bvh")]).unwrap();
        assert_eq!(listed.files, [d.join("b.bvh")]);
        assert_eq!(listed.notes.len(), 1, "{:?}", listed.notes);
        assert!(
            listed.notes[0].contains("no .bvh file, and its 5 sub-folders"),
            "{:?}",
            listed.notes
        );
        let e = capture_files(&[d.join("none")]).unwrap_err();
        assert!(
            e.contains("no .bvh file, and its 5 sub-folders holding .bvh files (01, 02, 03 and 2 more) are not read"),
            "{e}"
        );
    }

    #[test]
    fn captures_that_do_not_load_or_fit_the_first_are_left_out_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let text = capture(&d.join("a.bvh"));
        std::fs::write(
            d.join("b.bvh"),
            text.replacen("JOINT LeftLeg", "JOINT LeftShin", 1),
        )
        .unwrap();
        std::fs::write(d.join("c.bvh"), "HIERARCHY\nnothing\n").unwrap();
        std::fs::write(d.join("d.bvh"), &text).unwrap();
        let ctx = egui::Context::default();
        let (fraction, current) = (AtomicU32::new(0), Mutex::new(String::new()));
        let opened = load_all(vec![d.to_path_buf()], &fraction, &current, &ctx).unwrap();
        let names: Vec<String> = opened.captures.iter().map(Capture::name).collect();
        assert_eq!(names, ["a.bvh", "d.bvh"]);
        assert_eq!(opened.asked, [d.to_path_buf()]);
        assert_eq!(opened.skipped.len(), 2, "{:?}", opened.skipped);
        let [unread, other] = [&opened.skipped[0], &opened.skipped[1]];
        assert!(unread.starts_with("c.bvh was left out: "), "{unread}");
        assert!(
            unread.contains(&format!("{}:2:", d.join("c.bvh").display())),
            "the reader's place in the file: {unread}"
        );
        assert!(other.starts_with("b.bvh was left out"), "{other}");
        for word in ["a.bvh's", "'LeftLeg'", "'LeftShin'"] {
            assert!(other.contains(word), "{word}: {other}");
        }
        assert_eq!(fraction.load(Ordering::Relaxed), 1000);
        assert_eq!(*current.lock().unwrap(), "d.bvh (4 of 4)");
        // A folder with no capture beside it is left out, and not asked to be opened again.
        let empty = tempfile::tempdir().unwrap();
        let with_empty = load_all(
            vec![empty.path().to_path_buf(), d.join("a.bvh")],
            &fraction,
            &current,
            &ctx,
        )
        .unwrap();
        assert_eq!(with_empty.asked, [d.join("a.bvh")]);
        assert_eq!(with_empty.notes.len(), 1, "{:?}", with_empty.notes);
        // One bad file alone is the reader's error; nothing left of several says why each went.
        let Err(one) = load_all(vec![d.join("c.bvh")], &fraction, &current, &ctx) else {
            panic!("a bad file opened");
        };
        assert!(
            one.starts_with(&format!("{}:2: ", d.join("c.bvh").display())),
            "{one}"
        );
        let none = d.join("none.bvh");
        let Err(e) = load_all(vec![d.join("c.bvh"), none], &fraction, &current, &ctx) else {
            panic!("bad files opened");
        };
        assert!(
            e.starts_with("no capture could be opened: c.bvh was left out")
                && e.contains("none.bvh was left out"),
            "{e}"
        );
    }
}
