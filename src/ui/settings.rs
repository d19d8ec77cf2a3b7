//! What the app remembers between runs: recent files and the last run settings, as JSON in the
//! user's config folder ([`config_dir`]). Kept apart from runtime state; unknown or missing fields
//! take their defaults, and an unreadable file is set aside rather than lost.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::run::RunSettings;

/// Recent files kept.
pub const RECENT_MAX: usize = 10;

/// The largest settings file read, in bytes (1 MiB, a thousand times what the app writes); a
/// larger one is set aside unread, as an unparseable one is.
pub const MAX_SETTINGS_BYTES: u64 = 1024 * 1024;

/// The persisted state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Persisted {
    /// Most recent first, no repeats, at most [`RECENT_MAX`].
    pub recent: Vec<PathBuf>,
    /// The settings of the last run.
    pub run: RunSettings,
}

impl Persisted {
    /// Puts `path` first in the recent list.
    pub fn touch(&mut self, path: &Path) {
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(RECENT_MAX);
    }
}

/// The config folder: `$REPERTOIRE_CONFIG_DIR` when set, else the platform's own per-user folder,
/// `$XDG_CONFIG_HOME/repertoire` or `~/.config/repertoire` on Linux,
/// `~/Library/Application Support/Repertoire` on macOS and `%APPDATA%\Repertoire\config` on
/// Windows. `None` when the platform names no home folder.
pub fn config_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("REPERTOIRE_CONFIG_DIR") {
        return Some(PathBuf::from(dir));
    }
    // No qualifier or organisation: on Linux the folder is the lowercased application name alone,
    // the folder earlier versions used, so existing settings are found again.
    directories::ProjectDirs::from("", "", "Repertoire").map(|d| d.config_dir().to_path_buf())
}

/// The settings file in `dir`.
pub fn settings_path(dir: &Path) -> PathBuf {
    dir.join("settings.json")
}

/// Where a settings file that cannot be used is kept: `settings.json.bad`, or when an earlier
/// one is there, the first free of `settings.json.bad.2` to `.bad.99` (then `.bad.99` again).
fn aside(path: &Path) -> PathBuf {
    let first = path.with_extension("json.bad");
    (2..=99)
        .map(|n| path.with_extension(format!("json.bad.{n}")))
        .fold(first, |free, next| if free.exists() { next } else { free })
}

/// Reads the settings. A missing file gives the defaults. One that cannot be read or parsed is
/// moved aside (to `settings.json.bad`, or `.bad.2` and on when that is taken, so that nothing
/// is lost and the next save overwrites nothing) and gives the defaults, with a message saying
/// so. Run settings that fail [`RunSettings::check`] are set back to their defaults, the recent
/// files kept, with the file copied aside and a message naming the setting.
pub fn load(dir: &Path) -> (Persisted, Option<String>) {
    let path = settings_path(dir);
    let moved = |why: String| {
        let bad = aside(&path);
        let kept = match std::fs::rename(&path, &bad) {
            Ok(()) => format!("the file was moved to {}", bad.display()),
            Err(e) => format!("it could not be moved aside ({e})"),
        };
        (
            Persisted::default(),
            Some(format!(
                "{}: {why}; {kept} and defaults are used",
                path.display()
            )),
        )
    };
    if std::fs::symlink_metadata(&path).is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound) {
        return (Persisted::default(), None);
    }
    let text = match crate::files::read_capped(&path, MAX_SETTINGS_BYTES, &|_| {}) {
        Ok(bytes) => match crate::files::utf8_text(bytes) {
            Ok(t) => t,
            Err(bad) => return moved(format!("not UTF-8 text (byte {})", bad.offset)),
        },
        // The message names the file already; `moved` names it once.
        Err(e) => {
            let text = e.to_string();
            let prefix = format!("{}: ", path.display());
            return moved(text.strip_prefix(&prefix).unwrap_or(&text).to_string());
        }
    };
    let parsed = serde_json::from_str::<Persisted>(&text).map(|mut p| {
        // An edited list is held to what the app keeps: no repeats, the newest ten.
        let mut seen = std::collections::HashSet::new();
        p.recent.retain(|r| seen.insert(r.clone()));
        p.recent.truncate(RECENT_MAX);
        p
    });
    match parsed {
        // Settings out of bounds (an edited file) are not clamped unseen: the run settings go
        // back to the defaults, the recent files stay, and the file is kept aside as it was.
        Ok(p) => match p.run.check() {
            Ok(()) => (p, None),
            Err(e) => {
                let bad = aside(&path);
                let kept = match std::fs::copy(&path, &bad) {
                    Ok(_) => format!("the file was copied to {}", bad.display()),
                    Err(c) => format!("it could not be copied aside ({c})"),
                };
                (
                    Persisted {
                        run: RunSettings::default(),
                        ..p
                    },
                    Some(format!(
                        "{}: {e}; the run settings are back to their defaults ({kept})",
                        path.display()
                    )),
                )
            }
        },
        Err(e) => moved(e.to_string()),
    }
}

/// Writes the settings atomically, creating the folder.
pub fn save(dir: &Path, p: &Persisted) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let text = serde_json::to_string_pretty(p).map_err(std::io::Error::other)?;
    crate::files::write_atomic(&settings_path(dir), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn on_linux_the_config_folder_is_the_xdg_one() {
        // Only reads the environment: setting variables would race the other tests.
        let expected = if let Some(dir) = std::env::var_os("REPERTOIRE_CONFIG_DIR") {
            PathBuf::from(dir)
        } else {
            std::env::var_os("XDG_CONFIG_HOME")
                .map(PathBuf::from)
                .filter(|d| d.is_absolute())
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))
                .unwrap()
                .join("repertoire")
        };
        assert_eq!(config_dir(), Some(expected));
    }

    #[test]
    fn recent_files_survive_a_restart_most_recent_first() {
        let dir = std::env::temp_dir().join(format!("repertoire-settings-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (mut p, message) = load(&dir);
        assert_eq!((p.clone(), message), (Persisted::default(), None));
        for name in ["a.bvh", "b.bvh", "a.bvh"] {
            p.touch(Path::new(name));
        }
        p.run.seed = 42;
        save(&dir, &p).unwrap();
        let (again, message) = load(&dir);
        assert!(message.is_none());
        assert_eq!(again.run.seed, 42);
        let names: Vec<_> = again
            .recent
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.bvh", "b.bvh"]);

        std::fs::write(settings_path(&dir), "{ not json").unwrap();
        let (fallback, message) = load(&dir);
        assert_eq!(fallback, Persisted::default());
        assert!(message.unwrap().contains("settings.json"));
        assert!(dir.join("settings.json.bad").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn run_settings_out_of_bounds_are_said_and_reset_and_the_file_is_kept() {
        let dir = std::env::temp_dir().join(format!("repertoire-bounds-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut p = Persisted::default();
        p.touch(Path::new("a.bvh"));
        p.run.population = 0;
        p.run.seed = 7;
        save(&dir, &p).unwrap();
        let written = std::fs::read_to_string(settings_path(&dir)).unwrap();

        let (loaded, message) = load(&dir);
        let message = message.unwrap();
        assert!(
            message.contains("settings.json") && message.contains("--population"),
            "{message}"
        );
        // The run settings are the defaults (the seed too), not the file's with one clamped.
        assert_eq!(loaded.run, RunSettings::default());
        assert_eq!(loaded.recent, p.recent);
        // Nothing is lost: the file as it was is kept aside, and the original is not removed.
        assert_eq!(
            std::fs::read_to_string(dir.join("settings.json.bad")).unwrap(),
            written
        );
        assert!(settings_path(&dir).exists());

        // A file that is no text is moved aside too, beside the first, which it does not replace.
        std::fs::write(settings_path(&dir), [0xff, 0xfe, 0x00]).unwrap();
        let (loaded, message) = load(&dir);
        assert_eq!(loaded, Persisted::default());
        let message = message.unwrap();
        assert!(message.contains("settings.json.bad.2"), "{message}");
        assert_eq!(
            std::fs::read(dir.join("settings.json.bad.2")).unwrap(),
            [0xff, 0xfe, 0x00]
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("settings.json.bad")).unwrap(),
            written
        );
        assert!(!settings_path(&dir).exists());

        // Settings inside the bounds load as they are.
        p.run.population = 100_000;
        save(&dir, &p).unwrap();
        let (loaded, message) = load(&dir);
        assert_eq!((loaded.run.population, message), (100_000, None));
        std::fs::remove_dir_all(&dir).unwrap();
    }
    #[test]
    fn an_edited_recent_list_is_held_to_ten_without_repeats_and_a_huge_file_is_set_aside() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let mut recent: Vec<PathBuf> = (0..15).map(|i| PathBuf::from(format!("{i}.bvh"))).collect();
        recent.insert(1, PathBuf::from("0.bvh"));
        let p = Persisted {
            recent,
            run: RunSettings::default(),
        };
        save(dir, &p).unwrap();
        let (loaded, message) = load(dir);
        assert_eq!(message, None);
        let want: Vec<PathBuf> = (0..RECENT_MAX)
            .map(|i| PathBuf::from(format!("{i}.bvh")))
            .collect();
        assert_eq!(loaded.recent, want);
        // Past the cap, the file is not read: it is set aside whole.
        let big = vec![b' '; MAX_SETTINGS_BYTES as usize + 1];
        std::fs::write(settings_path(dir), &big).unwrap();
        let (loaded, message) = load(dir);
        assert_eq!(loaded, Persisted::default());
        let message = message.unwrap();
        assert!(message.contains("more than the limit"), "{message}");
        assert_eq!(message.matches("settings.json:").count(), 1, "{message}");
        assert_eq!(
            std::fs::metadata(dir.join("settings.json.bad"))
                .unwrap()
                .len(),
            big.len() as u64
        );
    }
}
