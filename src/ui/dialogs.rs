//! File dialogs: rfd's blocking dialog on a `file-dialog` thread, polled each frame, so the UI
//! never waits on it. A dialog that answers at once found no desktop to show it on, and says so.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use super::commands::{Action, Message};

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

impl DialogPurpose {
    /// The action that uses the chosen file.
    fn action(self, path: PathBuf) -> Action {
        match self {
            Self::Open => Action::Open(path),
            Self::Sheet => Action::ExportSheet(path),
            Self::Result => Action::SaveResult(path),
            Self::Bvh => Action::ExportBvh(path),
            Self::SaveProject => Action::SaveProject(path),
            Self::OpenProject => Action::OpenProject(path),
        }
    }

    /// The other way to do it, for when no dialog can be shown.
    fn other_way(self) -> &'static str {
        match self {
            Self::Open => "drop a .bvh file on the window, or give its path on the command line",
            Self::Sheet => "`repertoire sheet` writes the class sheet instead",
            Self::Result => "`repertoire classify --json` writes the result",
            Self::Bvh => "`repertoire author` writes a sequence of classes",
            Self::SaveProject | Self::OpenProject => "projects need a file dialog for now",
        }
    }

    /// Shows the dialog (blocking); `stem` names the files it suggests.
    fn show(self, stem: &str) -> Option<PathBuf> {
        let d = rfd::FileDialog::new();
        match self {
            Self::Open => d
                .add_filter("BVH capture", &["bvh", "BVH"])
                .set_title("Open a capture")
                .pick_file(),
            Self::Sheet => d
                .add_filter("PNG image", &["png"])
                .set_file_name(format!("{stem}-classes.png"))
                .save_file(),
            Self::Result => d
                .add_filter("JSON", &["json"])
                .set_file_name(format!("{stem}-classes.json"))
                .save_file(),
            Self::Bvh => d
                .add_filter("BVH", &["bvh"])
                .set_file_name(format!("{stem}-authored.bvh"))
                .save_file(),
            Self::SaveProject => d
                .add_filter("Repertoire project", &["json"])
                .set_file_name(format!("{stem}.repertoire.json"))
                .save_file(),
            Self::OpenProject => d
                .add_filter("Repertoire project", &["json"])
                .set_title("Open a project")
                .pick_file(),
        }
    }
}

/// A dialog open on its own thread.
pub struct Dialog {
    purpose: DialogPurpose,
    rx: Receiver<Option<PathBuf>>,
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
        Answer::Chosen(choice.map(|path| self.purpose.action(path)))
    }
}
