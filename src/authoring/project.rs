//! A saved session (`repertoire.project/1`): the captures' paths, the run settings, the
//! classification and the timeline. Opening one restores the gallery and the timeline without
//! rerunning the search. A capture path is written relative to the project file's folder when
//! the capture lies under it (else absolute), and a relative one is read relative to that folder,
//! so a project moved with its captures still opens. Projects from before several captures, with
//! one `capture`, still read.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::build::MAX_PLAYS;
use super::timeline::{MAX_BLEND_SECS, Timeline};
use crate::report::{Classification, JsonError};
use crate::run::RunSettings;

/// The most times a clip may repeat in a row (the timeline's Repeat box allows as many).
pub const MAX_REPEAT: usize = 100;

/// The largest project file [`Project::load`] reads, in bytes (256 MiB, as a classification
/// file, which a project holds): a larger one is refused by its size, unread.
pub const MAX_PROJECT_BYTES: u64 = 256 * 1024 * 1024;

/// The schema tag of this version.
pub const PROJECT_SCHEMA: &str = "repertoire.project/1";

/// A saved session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ProjectFile")]
pub struct Project {
    /// Always [`PROJECT_SCHEMA`].
    pub schema: String,
    /// The capture files, in the order the classification and the clips number them.
    pub captures: Vec<PathBuf>,
    /// The settings of the run.
    pub settings: RunSettings,
    /// The classification, if a run had produced one.
    pub classification: Option<Classification>,
    /// The timeline.
    pub timeline: Timeline,
}

/// A project as a file holds it: `captures`, or one `capture` in projects from before several.
#[derive(Deserialize)]
struct ProjectFile {
    schema: String,
    #[serde(default)]
    captures: Vec<PathBuf>,
    #[serde(default)]
    capture: Option<PathBuf>,
    settings: RunSettings,
    classification: Option<Classification>,
    timeline: Timeline,
}

impl TryFrom<ProjectFile> for Project {
    type Error = String;

    fn try_from(f: ProjectFile) -> Result<Self, String> {
        let captures = match (f.captures, f.capture) {
            (captures, None) if !captures.is_empty() => captures,
            (captures, Some(one)) if captures.is_empty() => vec![one],
            (_, None) => return Err("the project lists no capture".into()),
            (_, Some(_)) => return Err("the project has both `captures` and `capture`".into()),
        };
        Ok(Self {
            schema: f.schema,
            captures,
            settings: f.settings,
            classification: f.classification,
            timeline: f.timeline,
        })
    }
}

/// Problems opening a project.
#[derive(Debug, Error)]
pub enum ProjectError {
    /// The file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The project file.
        path: String,
        /// The cause (in the message, not a `source`: see [`crate::files`]).
        cause: std::io::Error,
    },
    /// The project file could not be read: a directory, a device, larger than
    /// [`MAX_PROJECT_BYTES`], or an operating-system error.
    #[error(transparent)]
    Read(#[from] crate::files::ReadError),
    /// Not JSON, or not a project.
    #[error(transparent)]
    Json(#[from] JsonError),
    /// A schema this version does not read.
    #[error(
        "{path}: this is a {found:?} file; this version of Repertoire opens {PROJECT_SCHEMA:?} \
         projects"
    )]
    Version {
        /// The project file.
        path: String,
        /// The tag found.
        found: String,
    },
    /// The classification or the timeline contradicts itself.
    #[error("{path}: {message}")]
    Invalid {
        /// The project file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The capture the project refers to is gone.
    #[error(
        "{path}: its capture {capture} cannot be found: move it back or open the capture itself"
    )]
    MissingCapture {
        /// The project file.
        path: String,
        /// The capture as resolved.
        capture: String,
    },
}

impl Project {
    /// A project of the current version.
    pub fn new(
        captures: Vec<PathBuf>,
        settings: RunSettings,
        classification: Option<Classification>,
        timeline: Timeline,
    ) -> Self {
        Self {
            schema: PROJECT_SCHEMA.to_string(),
            captures,
            settings,
            classification,
            timeline,
        }
    }

    /// Checks the run settings (their bounds), the classification (one capture for each of the
    /// project's, its captures' numbers, segments tile its captures, classes point at them) and
    /// every clip (one of the project's captures, a non-empty range inside its segment, at most
    /// [`MAX_REPEAT`] repeats, a finite blend of at least 0).
    pub fn check(&self) -> Result<(), String> {
        self.settings
            .check()
            .map_err(|e| format!("the run settings: {e}"))?;
        if self.captures.is_empty() {
            return Err("the project lists no capture".into());
        }
        if let Some(c) = &self.classification {
            if c.captures.len() != self.captures.len() {
                return Err(format!(
                    "the classification covers {} captures, the project lists {}",
                    c.captures.len(),
                    self.captures.len()
                ));
            }
            c.check_capture()?;
            c.check_segments().map_err(|index| {
                format!(
                    "segment {index} does not continue the previous one or the capture's frames"
                )
            })?;
            c.check_classes()?;
        }
        for (i, clip) in self.timeline.clips.iter().enumerate() {
            if clip.capture >= self.captures.len() {
                return Err(format!(
                    "timeline clip {i} plays capture {}, but the project lists {}",
                    clip.capture,
                    self.captures.len()
                ));
            }
            let (lo, hi) = clip.segment_range;
            if !(lo <= clip.start_frame
                && clip.start_frame < clip.end_frame
                && clip.end_frame <= hi)
            {
                return Err(format!(
                    "timeline clip {i} plays frames {}..{} outside its segment {lo}..{hi}",
                    clip.start_frame, clip.end_frame
                ));
            }
            if !(1..=MAX_REPEAT).contains(&clip.repeat) {
                return Err(format!(
                    "timeline clip {i} repeats {} times (1 to {MAX_REPEAT})",
                    clip.repeat
                ));
            }
            if !(clip.blend_secs.is_finite() && (0.0..=MAX_BLEND_SECS).contains(&clip.blend_secs)) {
                return Err(format!(
                    "timeline clip {i} blends over {} s (0 to {MAX_BLEND_SECS})",
                    clip.blend_secs
                ));
            }
        }
        // Bounded here, before anything unrolls the repeats or searches the junctions.
        let plays = self
            .timeline
            .clips
            .iter()
            .fold(0usize, |n, c| n.saturating_add(c.repeat));
        if plays > MAX_PLAYS {
            return Err(format!(
                "the timeline plays {plays} clips, repeats counted, more than {MAX_PLAYS}"
            ));
        }
        Ok(())
    }

    /// Writes the project atomically, each capture path (the project's and its classification's)
    /// relative to the project's folder when the capture lies under it, else absolute. A project
    /// [`Project::check`] refuses is not written: it could not be opened again.
    pub fn save(&self, path: &Path) -> Result<(), ProjectError> {
        let io = |cause| ProjectError::Io {
            path: path.display().to_string(),
            cause,
        };
        // Nothing is written that `load` would refuse.
        self.check().map_err(|message| ProjectError::Invalid {
            path: path.display().to_string(),
            message,
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let mut file = self.clone();
        for capture in &mut file.captures {
            *capture = crate::files::path_for(capture, dir);
        }
        if let Some(c) = &mut file.classification {
            for capture in &mut c.captures {
                capture.path = crate::files::path_for(Path::new(&capture.path), dir)
                    .display()
                    .to_string();
            }
        }
        let text = serde_json::to_string_pretty(&file).map_err(|e| io(std::io::Error::other(e)))?;
        crate::files::write_atomic(path, text.as_bytes()).map_err(io)
    }

    /// Reads a project and checks its version and that its captures exist; the returned
    /// project's `captures` (and its classification's) are the resolved paths.
    pub fn load(path: &Path) -> Result<Self, ProjectError> {
        let shown = path.display().to_string();
        let bytes = crate::files::read_capped(path, MAX_PROJECT_BYTES, &|_| {})?;
        let text = crate::files::utf8_text(bytes).map_err(|bad| ProjectError::Io {
            path: shown.clone(),
            cause: std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "not UTF-8 text at line {}, column {} (byte {})",
                    bad.line, bad.column, bad.offset
                ),
            ),
        })?;
        let json_err = |e: serde_json::Error| JsonError::new(&shown, &e);
        // The version first, so a future file says so rather than failing on a field.
        let value: serde_json::Value = serde_json::from_str(&text).map_err(json_err)?;
        let found = value
            .get("schema")
            .and_then(|s| s.as_str())
            .unwrap_or("(no schema)");
        if found != PROJECT_SCHEMA {
            return Err(ProjectError::Version {
                path: shown,
                found: crate::files::excerpt(found, 80),
            });
        }
        let mut project: Project = serde_json::from_value(value).map_err(json_err)?;
        project.check().map_err(|message| ProjectError::Invalid {
            path: shown.clone(),
            message,
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        for capture in &mut project.captures {
            if capture.is_relative() && !dir.as_os_str().is_empty() {
                *capture = dir.join(&*capture);
            }
        }
        if let Some(c) = &mut project.classification {
            c.resolve_paths(dir);
        }
        if let Some(missing) = project.captures.iter().find(|c| !c.is_file()) {
            return Err(ProjectError::MissingCapture {
                path: shown,
                capture: crate::files::excerpt(&missing.display().to_string(), 200),
            });
        }
        Ok(project)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::authoring::timeline::{Clip, Edit};

    #[test]
    fn a_project_round_trips_and_names_what_is_wrong() {
        let dir = std::env::temp_dir().join(format!("repertoire-project-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("c.bvh"), "not read here").unwrap();
        let mut timeline = Timeline::default();
        timeline
            .apply(&Edit::Insert {
                at: 0,
                clip: Clip::of_segment(1, 3, 10, 40),
            })
            .unwrap();
        let p = Project::new(
            vec![dir.join("c.bvh")],
            RunSettings::default(),
            None,
            timeline,
        );
        let path = dir.join("p.json");
        p.save(&path).unwrap();
        // The capture beside the project is written relative to it.
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"c.bvh\""), "{text}");
        let back = Project::load(&path).unwrap();
        assert_eq!(back.timeline, p.timeline);
        assert_eq!(back.captures, [dir.join("c.bvh")]);

        std::fs::remove_file(dir.join("c.bvh")).unwrap();
        let missing = Project::load(&path).unwrap_err().to_string();
        assert!(
            missing.contains("c.bvh") && missing.contains("cannot be found"),
            "{missing}"
        );

        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace(PROJECT_SCHEMA, "repertoire.project/9");
        std::fs::write(&path, text).unwrap();
        let version = Project::load(&path).unwrap_err().to_string();
        assert!(version.contains("repertoire.project/9"), "{version}");

        // A project that contradicts itself is not written, and one edited so is not read.
        let mut bad = p.clone();
        bad.timeline.clips[0].start_frame = 50;
        let unsaved = bad.save(&dir.join("bad.json")).unwrap_err().to_string();
        assert!(unsaved.contains("clip 0 plays frames 50..40"), "{unsaved}");
        assert!(!dir.join("bad.json").exists());
        p.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"start_frame\": 10,"), "{text}");
        std::fs::write(
            &path,
            text.replacen("\"start_frame\": 10,", "\"start_frame\": 50,", 1),
        )
        .unwrap();
        std::fs::write(dir.join("c.bvh"), "not read here").unwrap();
        let invalid = Project::load(&path).unwrap_err().to_string();
        assert!(invalid.contains("clip 0 plays frames 50..40"), "{invalid}");

        std::fs::write(&path, "{\n  \"schema\": ").unwrap();
        let json = Project::load(&path).unwrap_err().to_string();
        assert!(json.contains("p.json:2:"), "{json}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_project_with_too_many_plays_or_too_long_a_blend_is_refused() {
        let clip = Clip {
            repeat: MAX_REPEAT,
            ..Clip::of_segment(0, 0, 0, 10)
        };
        let fits = MAX_PLAYS / MAX_REPEAT;
        let mut p = Project::new(
            vec![PathBuf::from("c.bvh")],
            RunSettings::default(),
            None,
            Timeline {
                clips: vec![clip.clone(); fits],
            },
        );
        assert_eq!(p.check(), Ok(()));
        p.timeline.clips.push(Clip {
            repeat: 1,
            ..clip.clone()
        });
        let e = p.check().unwrap_err();
        assert!(e.contains(&format!("plays {} clips", MAX_PLAYS + 1)), "{e}");
        p.timeline.clips.truncate(2);
        p.timeline.clips[1].blend_secs = MAX_BLEND_SECS;
        assert_eq!(p.check(), Ok(()));
        p.timeline.clips[1].blend_secs = MAX_BLEND_SECS + 1.0;
        let e = p.check().unwrap_err();
        assert!(e.contains("clip 1 blends over 61 s"), "{e}");
        // Edits are held to the same bounds.
        let mut full = Timeline {
            clips: vec![clip.clone(); fits],
        };
        let more = Edit::Insert {
            at: 0,
            clip: Clip::of_segment(0, 0, 0, 10),
        };
        let e = full.apply(&more).unwrap_err().to_string();
        assert!(e.contains(&format!("play {} clips", MAX_PLAYS + 1)), "{e}");
        assert!(full.apply(&Edit::Duplicate(0)).is_err());
        full.clips[0].repeat = 1;
        let back = Edit::Repeat {
            index: 0,
            times: MAX_REPEAT,
        };
        assert_eq!(full.apply(&back), Ok(()));
        assert_eq!(full.clips.len(), fits);
        let mut t = p.timeline.clone();
        let long = Edit::Blend {
            index: 1,
            secs: MAX_BLEND_SECS + 1.0,
        };
        assert!(
            t.apply(&long)
                .unwrap_err()
                .to_string()
                .contains("from 0 to 60")
        );
    }

    /// Two captures, one beside the project and one elsewhere, and a clip of each; a project of
    /// one `capture`, as written before several, still reads.
    #[test]
    fn a_project_keeps_every_capture_and_old_projects_read() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.bvh"), elsewhere.path().join("b.bvh"));
        for c in [&a, &b] {
            std::fs::write(c, "not read here").unwrap();
        }
        let mut timeline = Timeline::default();
        for (at, capture) in [0, 1].into_iter().enumerate() {
            let clip = Clip::of_segment(0, 0, 10, 40).in_capture(capture);
            timeline.apply(&Edit::Insert { at, clip }).unwrap();
        }
        let p = Project::new(
            vec![a.clone(), b.clone()],
            RunSettings::default(),
            None,
            timeline,
        );
        let path = dir.path().join("p.json");
        p.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let b_written = b.canonicalize().unwrap().display().to_string();
        assert!(text.contains("\"a.bvh\""), "{text}");
        assert!(text.contains(&b_written), "{text}");
        let back = Project::load(&path).unwrap();
        assert_eq!(back.captures[0], a);
        assert_eq!(
            back.captures[1].canonicalize().unwrap(),
            b.canonicalize().unwrap()
        );
        assert_eq!(back.timeline.clips[1].capture, 1);

        // A clip of a capture the project does not list.
        let mut bad = p.clone();
        bad.captures.pop();
        let e = bad.save(&path).unwrap_err().to_string();
        assert!(e.contains("clip 1 plays capture 1"), "{e}");

        // A classification of another number of captures.
        let mut bad = p.clone();
        bad.classification = Some(crate::report::Classification {
            schema: crate::report::SCHEMA.into(),
            captures: Vec::new(),
            search: Default::default(),
            params: Default::default(),
            k: 0,
            fitness: 0.0,
            compression: 0.0,
            reconstruction_error: 0.0,
            stop_reason: crate::report::StopReason::Stopped,
            segments: Vec::new(),
            classes: Vec::new(),
            sweep: Vec::new(),
            history: Vec::new(),
        });
        let e = bad.save(&path).unwrap_err().to_string();
        assert!(
            e.contains("the classification covers 0 captures, the project lists 2"),
            "{e}"
        );

        // The old form: one `capture`, clips without `capture`.
        let old = text
            .replace(
                &format!("\"captures\": [\n    \"a.bvh\",\n    \"{b_written}\"\n  ]"),
                "\"capture\": \"a.bvh\"",
            )
            .replace("\"capture\": 1,", "")
            .replace("\"capture\": 0,", "");
        assert!(!old.contains("captures"), "{old}");
        std::fs::write(&path, old).unwrap();
        let back = Project::load(&path).unwrap();
        assert_eq!(back.captures, [a]);
        assert!(back.timeline.clips.iter().all(|c| c.capture == 0));

        // Neither form, or both: refused, saying so.
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(
            &path,
            text.replace("\"capture\": \"a.bvh\"", "\"captures\": []"),
        )
        .unwrap();
        let e = Project::load(&path).unwrap_err().to_string();
        assert!(e.contains("the project lists no capture"), "{e}");
        let both = "\"capture\": \"a.bvh\", \"captures\": [\"a.bvh\"]";
        std::fs::write(&path, text.replace("\"capture\": \"a.bvh\"", both)).unwrap();
        let e = Project::load(&path).unwrap_err().to_string();
        assert!(e.contains("both `captures` and `capture`"), "{e}");
    }
}
