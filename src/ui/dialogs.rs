//! File dialogs: rfd's blocking dialog on a `file-dialog` thread, polled each frame, so the UI
//! never waits on it. A dialog that answers at once found no desktop to show it on (no portal,
//! no zenity); the app then uses its own, [`PathDialog`]: a path field prefilled beside the
//! capture and a listing of the folder. The native Open dialog takes several files; the app's own
//! takes one file, or a folder (its `.bvh` files).

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use eframe::egui;

use super::commands::{Action, Message};

/// Entries listed of a folder, at most.
const LISTED: usize = 400;

/// What a file dialog was opened for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogPurpose {
    /// Open captures: several files at once, or a folder's.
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

impl DialogPurpose {
    /// The action that uses the chosen file (the first, for all but Open).
    fn action(self, mut paths: Vec<PathBuf>) -> Option<Action> {
        if self == Self::Open {
            return (!paths.is_empty()).then_some(Action::Open(paths));
        }
        if paths.is_empty() {
            return None;
        }
        let path = paths.swap_remove(0);
        Some(match self {
            Self::Open => Action::Open(vec![path]),
            Self::Sheet => Action::ExportSheet(path),
            Self::Result => Action::SaveResult(path),
            Self::Bvh => Action::ExportBvh(path),
            Self::SaveProject => Action::SaveProject(path),
            Self::OpenProject => Action::OpenProject(path),
        })
    }

    /// The other way to do it, for when no dialog can be shown.
    fn other_way(self) -> &'static str {
        match self {
            Self::Open => {
                "drop .bvh files or a folder of them on the window, or give their paths on the \
                 command line"
            }
            Self::Sheet => "`repertoire sheet` writes the class sheet instead",
            Self::Result => "`repertoire classify --json` writes the result",
            Self::Bvh => "`repertoire author` writes a sequence of classes",
            Self::SaveProject | Self::OpenProject => "projects need a file dialog for now",
        }
    }

    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            Self::Open => "Open captures",
            Self::Sheet => "Export the class sheet",
            Self::Result => "Save the classification",
            Self::Bvh => "Export the authored BVH",
            Self::SaveProject => "Save the project",
            Self::OpenProject => "Open a project",
        }
    }

    /// The word on the button that takes the file.
    pub fn verb(self) -> &'static str {
        match self {
            Self::Open | Self::OpenProject => "Open",
            Self::Sheet | Self::Bvh => "Export",
            Self::Result | Self::SaveProject => "Save",
        }
    }

    /// Whether the file is written (else read).
    pub fn writes(self) -> bool {
        !matches!(self, Self::Open | Self::OpenProject)
    }

    /// The filter: its name and the extensions it lets through (lower case).
    fn filter(self) -> (&'static str, &'static [&'static str]) {
        match self {
            Self::Open => ("BVH capture", &["bvh"]),
            Self::Sheet => ("PNG image", &["png"]),
            Self::Result => ("JSON", &["json"]),
            Self::Bvh => ("BVH", &["bvh"]),
            Self::SaveProject | Self::OpenProject => ("Repertoire project", &["json"]),
        }
    }

    /// The file name suggested for a capture named `stem`, when one is written.
    fn suggested(self, stem: &str) -> Option<String> {
        match self {
            Self::Open | Self::OpenProject => None,
            Self::Sheet => Some(format!("{stem}-classes.png")),
            Self::Result => Some(format!("{stem}-classes.json")),
            Self::Bvh => Some(format!("{stem}-authored.bvh")),
            Self::SaveProject => Some(format!("{stem}.repertoire.json")),
        }
    }

    /// Shows the dialog (blocking); `stem` names the files it suggests. Open takes several
    /// files.
    fn show(self, stem: &str) -> Option<Vec<PathBuf>> {
        let (name, extensions) = self.filter();
        let mut d = rfd::FileDialog::new()
            .add_filter(name, extensions)
            .set_title(self.title());
        if let Some(file) = self.suggested(stem) {
            d = d.set_file_name(file);
        }
        if self.writes() {
            d.save_file().map(|p| vec![p])
        } else if self == Self::Open {
            d.pick_files().filter(|p| !p.is_empty())
        } else {
            d.pick_file().map(|p| vec![p])
        }
    }
}

/// A dialog open on its own thread.
pub struct Dialog {
    purpose: DialogPurpose,
    rx: Receiver<Option<Vec<PathBuf>>>,
    opened: Instant,
}

/// What a dialog came back with.
pub enum Answer {
    /// Still open.
    Waiting,
    /// Closed: the action to take, if a file was chosen.
    Chosen(Option<Action>),
    /// No dialog could be shown: the message that says so.
    Unavailable(Message),
}

impl Dialog {
    /// Opens a dialog for `purpose` on a `file-dialog` thread; `None` if the thread could not
    /// start.
    pub fn open(purpose: DialogPurpose, stem: String) -> Option<Self> {
        let (tx, rx) = mpsc::channel();
        std::thread::Builder::new()
            .name("file-dialog".into())
            .spawn(move || {
                let _ = tx.send(purpose.show(&stem));
            })
            .ok()?;
        Some(Self {
            purpose,
            rx,
            opened: Instant::now(),
        })
    }

    /// What it is for.
    pub fn purpose(&self) -> DialogPurpose {
        self.purpose
    }

    /// What the dialog has answered so far. Never blocks.
    pub fn poll(&self) -> Answer {
        let Ok(choice) = self.rx.try_recv() else {
            return Answer::Waiting;
        };
        // No person cancels a dialog within a fifth of a second: rfd found no dialog to show
        // (no desktop portal, no zenity). Say so, and name the other ways in.
        if choice.is_none() && self.opened.elapsed() < Duration::from_millis(200) {
            return Answer::Unavailable(Message::error(format!(
                "no file dialog is available on this desktop (install xdg-desktop-portal or \
                 zenity): {}",
                self.purpose.other_way()
            )));
        }
        Answer::Chosen(choice.and_then(|paths| self.purpose.action(paths)))
    }
}

/// What the app's own dialog came back with.
#[derive(Debug)]
pub enum PathAnswer {
    /// A file was chosen: the action that uses it.
    Chosen(Action),
    /// Closed without a file.
    Cancelled,
}

/// One entry of a folder's listing.
#[derive(Clone, Debug)]
struct Entry {
    name: String,
    dir: bool,
}

/// The app's own file dialog, for desktops where rfd can show none: a path field, prefilled
/// beside the capture, and a listing of the path's folder (folders and the files that fit).
pub struct PathDialog {
    purpose: DialogPurpose,
    path: String,
    listing: Option<(PathBuf, Vec<Entry>)>,
    problem: Option<String>,
    /// A file to write that exists and that the user was asked about: confirming it again
    /// replaces it, as a native save dialog asks first.
    asked_replace: Option<PathBuf>,
}

impl PathDialog {
    /// A dialog for `purpose`, in `folder` (the capture's), suggesting a file named after
    /// `stem` when it writes one.
    pub fn new(purpose: DialogPurpose, folder: &Path, stem: &str) -> Self {
        let path = match purpose.suggested(stem) {
            Some(file) => folder.join(file).display().to_string(),
            None => format!("{}{}", folder.display(), std::path::MAIN_SEPARATOR),
        };
        Self {
            purpose,
            path,
            listing: None,
            problem: None,
            asked_replace: None,
        }
    }

    /// What it is for.
    pub fn purpose(&self) -> DialogPurpose {
        self.purpose
    }

    /// The path in the field.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Draws the dialog over the window; `Some` once it is closed.
    pub fn show(&mut self, ctx: &egui::Context) -> Option<PathAnswer> {
        let mut answer = None;
        let modal = egui::Modal::new(egui::Id::unique("repertoire path dialog")).show(ctx, |ui| {
            ui.set_width(620.0);
            ui.heading(self.purpose.title());
            ui.label(
                "No file dialog is available on this desktop (it needs xdg-desktop-portal or \
                 zenity): type a path, or pick one below.",
            );
            if self.purpose == DialogPurpose::Open {
                ui.label(
                    "To open several captures together, open their folder: every .bvh file in \
                     it opens, by name.",
                );
            }
            ui.horizontal(|ui| {
                let label = ui.label("Path");
                let edit = ui
                    .add(egui::TextEdit::singleline(&mut self.path).desired_width(560.0))
                    .labelled_by(label.id);
                if edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    answer = self.confirm();
                }
            });
            if let Some(p) = &self.problem {
                ui.colored_label(egui::Color32::from_rgb(230, 90, 80), p);
            }
            if let Some(a) = self.listing_ui(ui) {
                answer = Some(a);
            }
            ui.horizontal(|ui| {
                if ui.button(self.purpose.verb()).clicked() {
                    answer = self.confirm();
                }
                if ui.button("Cancel").clicked() {
                    answer = Some(PathAnswer::Cancelled);
                }
            });
        });
        if answer.is_none() && modal.should_close() {
            answer = Some(PathAnswer::Cancelled);
        }
        answer
    }

    /// The chosen file, if it can be used; else the problem is shown and the dialog stays.
    /// Open takes a folder too: its `.bvh` files.
    fn confirm(&mut self) -> Option<PathAnswer> {
        let path = PathBuf::from(self.path.trim());
        match self.check(&path) {
            Ok(())
                if self.purpose.writes()
                    && path.is_file()
                    && self.asked_replace.as_ref() != Some(&path) =>
            {
                self.problem = Some(format!(
                    "{} exists: {} again to replace it",
                    path.display(),
                    self.purpose.verb()
                ));
                self.asked_replace = Some(path);
                None
            }
            Ok(()) => self.purpose.action(vec![path]).map(PathAnswer::Chosen),
            Err(problem) => {
                self.problem = Some(problem);
                None
            }
        }
    }

    fn check(&self, path: &Path) -> Result<(), String> {
        if self.purpose == DialogPurpose::Open && path.is_dir() {
            // The listing's own words, which name the sub-folders that hold captures.
            return crate::files::capture_files(&[path.to_path_buf()]).map(|_| ());
        }
        if path.as_os_str().is_empty() || path.is_dir() {
            return Err(format!("{} is a folder: add a file name", path.display()));
        }
        if !self.purpose.writes() {
            return if path.is_file() {
                Ok(())
            } else {
                Err(format!("there is no file {}", path.display()))
            };
        }
        match path.parent() {
            Some(p) if p.as_os_str().is_empty() || p.is_dir() => Ok(()),
            Some(p) => Err(format!("there is no folder {}", p.display())),
            None => Err(format!("{} is not a file path", path.display())),
        }
    }

    /// The folder the path is in (the path itself when it names a folder).
    fn folder(&self) -> PathBuf {
        let path = PathBuf::from(self.path.trim());
        if self.path.ends_with(std::path::MAIN_SEPARATOR) || path.is_dir() {
            path
        } else {
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        }
    }

    /// The folder's listing: click a folder to go in, a file to take its name, double-click a
    /// file to take it.
    fn listing_ui(&mut self, ui: &mut egui::Ui) -> Option<PathAnswer> {
        let folder = self.folder();
        if self.listing.as_ref().is_none_or(|(f, _)| *f != folder) {
            let entries = list(&folder, self.purpose.filter().1);
            self.listing = Some((folder.clone(), entries));
        }
        let entries = self
            .listing
            .as_ref()
            .map(|(_, e)| e.clone())
            .unwrap_or_default();
        let mut answer = None;
        ui.label(format!("In {}:", folder.display()));
        // A fixed height, so the dialog keeps its place as folders change.
        egui::ScrollArea::vertical()
            .max_height(220.0)
            .min_scrolled_height(220.0)
            .auto_shrink([false, false])
            .show(ui, |ui| {
                if let Some(parent) = folder.parent()
                    && ui.selectable_label(false, "../").clicked()
                {
                    self.go_to(parent);
                }
                for e in &entries {
                    let text = if e.dir {
                        format!("{}/", e.name)
                    } else {
                        e.name.clone()
                    };
                    let chosen = !e.dir && Path::new(self.path.trim()).ends_with(&e.name);
                    let response = ui.selectable_label(chosen, text);
                    if e.dir && response.clicked() {
                        self.go_to(&folder.join(&e.name));
                    } else if !e.dir && response.double_clicked() {
                        self.path = folder.join(&e.name).display().to_string();
                        answer = self.confirm();
                    } else if !e.dir && response.clicked() {
                        self.path = folder.join(&e.name).display().to_string();
                    }
                }
            });
        answer
    }

    /// Moves the path into `folder`, keeping the file name of a file to write.
    fn go_to(&mut self, folder: &Path) {
        let path = PathBuf::from(self.path.trim());
        let keep = self.purpose.writes() && !self.path.ends_with(std::path::MAIN_SEPARATOR);
        self.path = match path.file_name().filter(|_| keep) {
            Some(name) => folder.join(name).display().to_string(),
            None => format!("{}{}", folder.display(), std::path::MAIN_SEPARATOR),
        };
        self.problem = None;
    }
}

/// A folder's sub-folders and the files with one of `extensions`, folders first, by name;
/// hidden entries left out; empty when the folder cannot be read.
fn list(folder: &Path, extensions: &[&str]) -> Vec<Entry> {
    let Ok(read) = std::fs::read_dir(folder) else {
        return Vec::new();
    };
    let mut entries: Vec<Entry> = read
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let dir = e.file_type().ok()?.is_dir() || e.path().is_dir();
            let fits = Path::new(&name)
                .extension()
                .is_some_and(|x| extensions.contains(&x.to_string_lossy().to_lowercase().as_str()));
            (!name.starts_with('.') && (dir || fits)).then_some(Entry { name, dir })
        })
        .take(LISTED)
        .collect();
    entries.sort_by(|a, b| b.dir.cmp(&a.dir).then_with(|| a.name.cmp(&b.name)));
    entries
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listing_holds_folders_and_the_files_that_fit_folders_first() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["b.bvh", "a.BVH", "c.json", ".hidden.bvh"] {
            std::fs::write(dir.path().join(f), "").unwrap();
        }
        std::fs::create_dir(dir.path().join("z")).unwrap();
        let names: Vec<_> = list(dir.path(), &["bvh"])
            .into_iter()
            .map(|e| e.name)
            .collect();
        assert_eq!(names, ["z", "a.BVH", "b.bvh"]);
    }

    #[test]
    fn a_save_is_prefilled_beside_the_capture_and_checks_its_folder() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = PathDialog::new(DialogPurpose::Result, dir.path(), "walk");
        assert_eq!(
            PathBuf::from(d.path()),
            dir.path().join("walk-classes.json")
        );
        assert!(matches!(
            d.confirm(),
            Some(PathAnswer::Chosen(Action::SaveResult(p))) if p == dir.path().join("walk-classes.json")
        ));
        d.path = dir
            .path()
            .join("missing")
            .join("x.json")
            .display()
            .to_string();
        assert!(d.confirm().is_none());
        assert!(
            d.problem
                .as_deref()
                .is_some_and(|p| p.contains("no folder"))
        );
        // Going into a sub-folder keeps the file name.
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        d.go_to(&dir.path().join("sub"));
        assert_eq!(
            PathBuf::from(d.path()),
            dir.path().join("sub").join("x.json")
        );
    }

    #[test]
    fn an_open_needs_an_existing_file_or_a_folder_of_them() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = PathDialog::new(DialogPurpose::Open, dir.path(), "walk");
        assert!(
            d.confirm().is_none(),
            "a folder without captures is not a capture"
        );
        assert!(
            d.problem
                .as_deref()
                .is_some_and(|p| p.contains("holds no .bvh file")),
            "{:?}",
            d.problem
        );
        d.path = dir.path().join("none.bvh").display().to_string();
        assert!(d.confirm().is_none());
        let take = dir.path().join("take.bvh");
        std::fs::write(&take, "").unwrap();
        d.path = take.display().to_string();
        assert!(matches!(
            d.confirm(),
            Some(PathAnswer::Chosen(Action::Open(p))) if p == [take]
        ));
        // The folder now holds a capture: Open takes the folder.
        d.path = format!("{}{}", dir.path().display(), std::path::MAIN_SEPARATOR);
        assert!(matches!(
            d.confirm(),
            Some(PathAnswer::Chosen(Action::Open(p))) if p.len() == 1 && p[0].is_dir()
        ));
    }
    #[test]
    fn a_save_over_an_existing_file_asks_once_before_it_replaces_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = PathDialog::new(DialogPurpose::SaveProject, dir.path(), "walk");
        let old = dir.path().join("old.repertoire.json");
        std::fs::write(&old, "{}").unwrap();
        d.path = old.display().to_string();
        assert!(d.confirm().is_none(), "replaced without asking");
        assert!(
            d.problem
                .as_deref()
                .is_some_and(|p| p.contains("exists: Save again to replace it")),
            "{:?}",
            d.problem
        );
        // Another existing file is asked about in its turn.
        let other = dir.path().join("other.repertoire.json");
        std::fs::write(&other, "{}").unwrap();
        d.path = other.display().to_string();
        assert!(d.confirm().is_none());
        assert!(matches!(
            d.confirm(),
            Some(PathAnswer::Chosen(Action::SaveProject(p))) if p == other
        ));
        // A new file is not asked about.
        let mut d = PathDialog::new(DialogPurpose::Bvh, dir.path(), "walk");
        let new = dir.path().join("new.bvh");
        d.path = new.display().to_string();
        assert!(matches!(
            d.confirm(),
            Some(PathAnswer::Chosen(Action::ExportBvh(p))) if p == new
        ));
    }
}
