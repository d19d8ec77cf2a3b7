//! Reading and writing the user's files: reads refuse directories and devices and stop at a size
//! cap (pipes such as `<(zcat take.bvh.gz)` are read under the same cap); writes never leave half a
//! file behind or clobber the old one; [`printable`] escapes text taken from a file before any
//! message shows it.
//!
//! # Error convention
//! Every error type of the crate that wraps another error puts the cause in its own message and
//! does not expose it as [`std::error::Error::source`] (the field is called `cause`, not
//! `source`): its `Display` is then complete on its own (the app shows errors with `to_string`),
//! and the command line's `{:#}`, which follows the source chain, prints each cause once.

use std::borrow::Cow;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why [`read_capped`] did not return a file's bytes. Each message names the path.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The path is a directory.
    #[error("{path}: is a directory, not a file")]
    Directory {
        /// The path as given.
        path: String,
    },
    /// The path is a device, socket or other special file (a pipe is accepted).
    #[error("{path}: is not a regular file (a device or socket), so it was not read")]
    NotAFile {
        /// The path as given.
        path: String,
    },
    /// The file, or what the pipe delivered, is larger than the cap.
    #[error("{path}: the file has {bytes} bytes, more than the limit of {limit}")]
    TooLarge {
        /// The path as given.
        path: String,
        /// The file's size, or a lower bound on it (a pipe is read to one byte past the cap).
        bytes: u64,
        /// The cap.
        limit: u64,
    },
    /// The operating system refused to open or read the file.
    #[error("{path}: {cause}")]
    Io {
        /// The path as given.
        path: String,
        /// The operating system's error.
        cause: std::io::Error,
    },
}

/// Reads the file at `path`, at most `limit` bytes, calling `progress` with the fraction read
/// (by the declared size; 0 for a pipe). Directories and devices are refused before any read; a
/// regular file larger than `limit` is refused by its size without being read; a pipe (a FIFO, as
/// `/dev/fd/N` from a shell's `<(…)`) is read to at most `limit + 1` bytes, so one that delivers
/// more is refused too.
pub fn read_capped(path: &Path, limit: u64, progress: &dyn Fn(f64)) -> Result<Vec<u8>, ReadError> {
    let shown = || path.display().to_string();
    let io = |cause| ReadError::Io {
        path: shown(),
        cause,
    };
    // `metadata` follows symlinks, as opening does; checking before opening keeps a device (whose
    // open may block or have effects) unopened.
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.is_dir() {
        return Err(ReadError::Directory { path: shown() });
    }
    let pipe = is_pipe(&meta);
    if !meta.is_file() && !pipe {
        return Err(ReadError::NotAFile { path: shown() });
    }
    let declared = if pipe { 0 } else { meta.len() };
    if declared > limit {
        return Err(ReadError::TooLarge {
            path: shown(),
            bytes: declared,
            limit,
        });
    }
    let handle = std::fs::File::open(path).map_err(io)?;
    // The metadata may lie (a growing file, a pipe), so the read itself is capped too.
    let mut bytes = Vec::with_capacity(usize::try_from(declared).unwrap_or(0));
    let mut reader = handle.take(limit.saturating_add(1));
    let mut chunk = vec![0u8; 1 << 20];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io(e)),
        };
        bytes.extend_from_slice(&chunk[..n]);
        if declared > 0 {
            progress((bytes.len() as f64 / declared as f64).min(1.0));
        }
    }
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            path: shown(),
            bytes: bytes.len() as u64,
            limit,
        });
    }
    Ok(bytes)
}

/// Where text that is not UTF-8 goes wrong: the first bad byte's 0-based offset, and its line
/// and column in bytes, both from 1 ([`utf8_text`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotUtf8 {
    /// The 0-based offset of the first bad byte.
    pub offset: usize,
    /// Its line, from 1.
    pub line: usize,
    /// Its column in bytes, from 1.
    pub column: usize,
}

/// `bytes` as text, or where they stop being UTF-8, for a message that points at the bad byte.
pub fn utf8_text(bytes: Vec<u8>) -> Result<String, NotUtf8> {
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let (line, column) = line_and_column(e.as_bytes(), offset);
        NotUtf8 {
            offset,
            line,
            column,
        }
    })
}

/// Where byte `offset` of `bytes` lies: its line and its column in bytes, both from 1.
fn line_and_column(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    (line, before.len() - start + 1)
}

/// Whether `a` and `b` name the same file: the same inode when both exist (through symlinks, `..`
/// or hard links), else the same canonical path (the folder canonicalised, the name compared),
/// so that a file about to be written can be checked against the files it is made from.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        use std::os::unix::fs::MetadataExt as _;
        return (ma.dev(), ma.ino()) == (mb.dev(), mb.ino());
    }
    match (canonical(a), canonical(b)) {
        (Some(ca), Some(cb)) => ca == cb,
        _ => false,
    }
}

/// `path` made absolute without symlinks or `..`: the whole path when it exists, else its folder
/// and then its file name.
fn canonical(path: &Path) -> Option<std::path::PathBuf> {
    if let Ok(c) = std::fs::canonicalize(path) {
        return Some(c);
    }
    let name = path.file_name()?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Some(std::fs::canonicalize(dir).ok()?.join(name))
}

/// Whether the metadata is a FIFO's (a named pipe, or the `/dev/fd/N` of a shell's `<(…)`).
#[cfg(unix)]
fn is_pipe(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt as _;
    meta.file_type().is_fifo()
}

/// Whether the metadata is a FIFO's: never, off Unix.
#[cfg(not(unix))]
fn is_pipe(_meta: &std::fs::Metadata) -> bool {
    false
}

/// Whether `c` would act on a terminal rather than show: a control character (C0, DEL, C1) or a
/// Unicode format control that reorders or hides text (the bidi embeddings, overrides and
/// isolates, the marks, zero-width characters, the BOM, the soft hyphen).
pub fn is_unprintable(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{00AD}'
                | '\u{061C}'
                | '\u{180E}'
                | '\u{200B}'..='\u{200F}'
                | '\u{2028}'..='\u{202E}'
                | '\u{2060}'..='\u{2069}'
                | '\u{FEFF}'
                | '\u{FFF9}'..='\u{FFFB}'
        )
}

/// `text` as it can be shown in a message: every [`is_unprintable`] character written as its
/// escape (`\u{1b}`), and a backslash doubled only when something was escaped, so that ordinary
/// text (Windows paths included) comes back unchanged. Every name or other text taken from a file
/// goes through this before an error, warning or status line prints it.
pub fn printable(text: &str) -> Cow<'_, str> {
    if !text.chars().any(is_unprintable) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 16);
    for c in text.chars() {
        if is_unprintable(c) {
            out.extend(c.escape_unicode());
        } else if c == '\\' {
            out.push_str("\\\\");
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// At most `max` characters of `text` for a message, made [`printable`], with `...` when cut.
pub fn excerpt(text: &str, max: usize) -> String {
    let mut chars = text.char_indices();
    let cut = match chars.nth(max) {
        Some((at, _)) => &text[..at],
        None => text,
    };
    let shown = printable(cut);
    if cut.len() < text.len() {
        format!("{shown}...")
    } else {
        shown.into_owned()
    }
}

/// Writes `bytes` to a temporary file beside `path`, syncs it to disk, then renames it over
/// `path`. On any error the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = temporary_beside(path)?;
    tmp.write_all(bytes)?;
    // On disk before the rename: a crash just after it must not leave the name on an empty file.
    tmp.as_file().sync_all()?;
    // A failed persist hands the temporary back inside the error; dropping it removes the file.
    tmp.persist(path).map(drop).map_err(|e| e.error)
}

/// Checks now that [`write_atomic`] could write `path`: that nothing but a regular file is there
/// and that its folder takes a new file (one is made and removed). A command whose search takes
/// minutes checks its outputs first, so that a mistyped folder does not throw the search away.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    temporary_beside(path).map(drop)
}

/// A new temporary file in `path`'s folder, named after it, which is removed when dropped.
fn temporary_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // A device or pipe at the target would be replaced by the rename (as root, `/dev/null`
    // itself): only a regular file, or nothing, may be there.
    let existing = std::fs::metadata(path).ok();
    if let Some(meta) = &existing
        && (!meta.is_file() || meta.permissions().readonly())
    {
        let what = if meta.is_dir() {
            "is a directory"
        } else if meta.is_file() {
            // The rename would replace it all the same; a file its owner made read-only is
            // one they meant to keep.
            "is read-only"
        } else {
            "is not a regular file"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}, so it is not replaced"),
        ));
    }
    let Some(name) = path.file_name() else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: the path has no file name", path.display()),
        ));
    };
    // `out.json/` and `out.json/.` name a folder, though `file_name` reads them as `out.json`:
    // the temporary file would be made, and only the rename at the end would fail.
    let text = path.as_os_str().to_string_lossy();
    if text.ends_with(std::path::is_separator) || text.ends_with("/.") {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "ends in `/` or `/.`, so it names a folder, not a file",
        ));
    }
    // Beside the target, so the rename stays on one file system. tempfile picks a name no other
    // file has and removes the file when it is dropped, so every early return leaves nothing; the
    // `.name.….tmp` pattern says what a file left by a crash was for.
    let prefix = format!(".{}.", name.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // tempfile makes files only their owner may read; these are the user's own documents, so they
    // get what `File::create` gives (0o666 less the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    // tempfile's own message names the temporary file, which the user never asked for: say
    // what is wrong with the folder instead.
    let tmp = builder.tempfile_in(dir).map_err(|e| {
        let why = if dir.is_dir() {
            format!(
                "the folder {} takes no new file ({})",
                dir.display(),
                e.kind()
            )
        } else {
            format!("the folder {} does not exist", dir.display())
        };
        std::io::Error::new(e.kind(), why)
    })?;
    // A file written over keeps its permissions (never read-only, which is refused above).
    if let Some(meta) = existing {
        tmp.as_file().set_permissions(meta.permissions())?;
    }
    Ok(tmp)
}

/// The path a file in `dir` (a result, a project) records for the capture at `capture`:
/// relative to `dir` when the capture lies under it, else absolute (both made canonical when they
/// exist). Readers resolve a relative path from the file's own folder.
pub fn path_for(capture: &Path, dir: &Path) -> PathBuf {
    let absolute = |p: &Path| {
        p.canonicalize().unwrap_or_else(|_| {
            std::env::current_dir()
                .map(|d| d.join(p))
                .unwrap_or_else(|_| p.to_path_buf())
        })
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let (capture, dir) = (absolute(capture), absolute(dir));
    match capture.strip_prefix(&dir) {
        Ok(rel) if !rel.as_os_str().is_empty() => rel.to_path_buf(),
        _ => capture,
    }
}

/// The capture files a list of paths names, and what was left out of it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaptureFiles {
    /// The files, in order.
    pub files: Vec<PathBuf>,
    /// One sentence for each path left out: a file given twice, an entry of a folder that ends
    /// in `.bvh` but is no file to read (a sub-folder, a device, a link to nothing), or a folder
    /// with no `.bvh` file; and one for a folder whose sub-folders hold `.bvh` files, which are
    /// not read.
    pub notes: Vec<String>,
    /// The folders given that hold no `.bvh` file, left out (each also has its note).
    pub empty: Vec<PathBuf>,
}

/// Whether `path`'s name ends in `.bvh`, in any case.
fn is_bvh_name(path: &Path) -> bool {
    path.extension()
        .is_some_and(|x| x.to_string_lossy().eq_ignore_ascii_case("bvh"))
}

/// Whether the folder `dir` holds a `.bvh` file (itself, not below).
fn holds_bvh(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .filter_map(Result::ok)
            .any(|e| is_bvh_name(&e.path()) && e.path().is_file())
    })
}

/// What is said of sub-folders `inside` that hold `.bvh` files: "2 sub-folders holding .bvh
/// files (a, b) are not read, since folders are not searched inside: give them".
fn unread(inside: &[PathBuf]) -> String {
    let (are, them) = if inside.len() == 1 {
        ("is", "it")
    } else {
        ("are", "them")
    };
    format!(
        "{} holding .bvh files ({}) {are} not read, since folders are not searched inside: give \
         {them}",
        crate::text::count(inside.len(), "sub-folder"),
        some_names(inside)
    )
}

/// The names of the first three of `paths`, and how many more: "a, b, c and 2 more".
fn some_names(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths
        .iter()
        .take(3)
        .map(|p| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        })
        .collect();
    match paths.len() {
        0..=3 => names.join(", "),
        n => format!("{} and {} more", names.join(", "), n - 3),
    }
}

/// The captures `paths` name: a file is itself, a folder its `.bvh` files (not its
/// sub-folders'), sorted by name; a file given twice is opened once. What is left out is said in
/// [`CaptureFiles::notes`], among it a folder with no `.bvh` file (naming its sub-folders that
/// hold some), which is an error only when no capture is left. Errors name the folder.
pub fn capture_files(paths: &[PathBuf]) -> Result<CaptureFiles, String> {
    let mut out: Vec<PathBuf> = Vec::new();
    let mut notes = Vec::new();
    let mut empty: Vec<PathBuf> = Vec::new();
    let mut reasons: Vec<String> = Vec::new();
    for p in paths {
        if p.is_dir() {
            let read = std::fs::read_dir(p)
                .map_err(|e| format!("{}: cannot list the folder: {e}", p.display()))?;
            let mut files: Vec<PathBuf> = Vec::new();
            let mut odd: Vec<PathBuf> = Vec::new();
            let mut inside: Vec<PathBuf> = Vec::new();
            for f in read.filter_map(Result::ok).map(|e| e.path()) {
                if !is_bvh_name(&f) {
                    // A sub-folder is not read, but one holding captures is worth a word.
                    if f.is_dir() && holds_bvh(&f) {
                        inside.push(f);
                    }
                    continue;
                }
                if f.is_file() {
                    files.push(f);
                } else {
                    odd.push(f);
                }
            }
            inside.sort();
            if files.is_empty() {
                let hint = if inside.is_empty() {
                    String::new()
                } else {
                    format!(", and its {} instead", unread(&inside))
                };
                // Left out like any other path that gives no capture; an error only when no
                // capture is left at all.
                let reason = format!("{}: the folder holds no .bvh file{hint}", p.display());
                notes.push(reason.clone());
                reasons.push(reason);
                empty.push(p.clone());
                continue;
            }
            if !inside.is_empty() {
                let theirs = if inside.len() == 1 { "its" } else { "their" };
                notes.push(format!(
                    "{}: {} as well to include {theirs} captures",
                    p.display(),
                    unread(&inside)
                ));
            }
            files.sort();
            odd.sort();
            for f in odd {
                let what = if f.is_dir() {
                    "a folder (folders inside a folder are not read)"
                } else if std::fs::symlink_metadata(&f).is_ok() && std::fs::metadata(&f).is_err() {
                    "a link to nothing"
                } else {
                    "not a regular file"
                };
                notes.push(format!("{} is left out: it is {what}", f.display()));
            }
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    let mut seen: std::collections::HashMap<PathBuf, PathBuf> = std::collections::HashMap::new();
    out.retain(|p| {
        let key = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        match seen.get(&key) {
            Some(first) => {
                notes.push(if first == p {
                    format!("{} is given twice; it is read once", p.display())
                } else {
                    format!(
                        "{} is the same file as {}; it is read once",
                        p.display(),
                        first.display()
                    )
                });
                false
            }
            None => {
                seen.insert(key, p.clone());
                true
            }
        }
    });
    if out.is_empty() && !reasons.is_empty() {
        return Err(reasons.join("; "));
    }
    Ok(CaptureFiles {
        files: out,
        notes,
        empty,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_place_that_cannot_be_written_is_found_before_anything_is_written() {
        let tmp = tempfile::tempdir().unwrap();
        let missing = tmp.path().join("no/such/folder/out.json");
        let e = check_writable(&missing).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(e.to_string().contains("no/such/folder"), "{e}");
        // A folder is not a file to replace.
        let e = check_writable(tmp.path()).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        // A place that can be written is left as it was: no file, no temporary.
        let fine = tmp.path().join("out.json");
        check_writable(&fine).unwrap();
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
        // The same message from the write itself, which also leaves nothing.
        let e = write_atomic(&missing, b"x").unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(!e.to_string().contains(".out.json."), "{e}");
    }

    #[test]
    fn printable_escapes_controls_and_bidi_and_keeps_plain_text() {
        assert_eq!(printable("Hips"), "Hips");
        assert_eq!(printable(r"C:\take.bvh"), r"C:\take.bvh");
        assert_eq!(printable("a\u{1b}[2Jb"), "a\\u{1b}[2Jb");
        assert_eq!(printable("x\0y"), "x\\u{0}y");
        assert_eq!(printable("ev\u{202e}il"), "ev\\u{202e}il");
        // Once something is escaped, a backslash in the text is doubled so the two cannot be
        // confused.
        assert_eq!(printable("\\u{1b}\u{1b}"), "\\\\u{1b}\\u{1b}");
        assert!(
            !printable("\u{7f}\u{85}\u{2066}\u{feff}")
                .chars()
                .any(is_unprintable)
        );
    }

    /// A FIFO at `path` fed `bytes` by a writer thread, read with `limit`.
    #[cfg(unix)]
    fn through_fifo(dir: &Path, bytes: Vec<u8>, limit: u64) -> Result<Vec<u8>, ReadError> {
        let fifo = dir.join("pipe");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let writer = {
            let fifo = fifo.clone();
            std::thread::Builder::new()
                .name("fifo-writer".into())
                .spawn(move || {
                    let mut f = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
                    // The reader stops at the cap, so the rest may meet a closed pipe.
                    let _ = f.write_all(&bytes);
                })
                .unwrap()
        };
        let got = read_capped(&fifo, limit, &|_| {});
        writer.join().unwrap();
        std::fs::remove_file(&fifo).unwrap();
        got
    }

    #[cfg(unix)]
    #[test]
    fn a_pipe_is_read_under_the_same_cap() {
        let scratch = tempfile::tempdir().unwrap();
        let data: Vec<u8> = (0..100u8).collect();
        assert_eq!(
            through_fifo(scratch.path(), data.clone(), 100).unwrap(),
            data
        );
        let e = through_fifo(scratch.path(), data, 10).unwrap_err();
        // One byte past the cap is enough to know, and no more is read.
        assert!(
            matches!(
                e,
                ReadError::TooLarge {
                    bytes: 11,
                    limit: 10,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn same_file_sees_through_symlinks_and_dots() {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path();
        let a = dir.join("a.bvh");
        std::fs::write(&a, b"x").unwrap();
        std::fs::create_dir(dir.join("sub")).unwrap();
        assert!(same_file(&a, &dir.join("sub/../a.bvh")));
        assert!(!same_file(&a, &dir.join("b.bvh")));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&a, dir.join("link.bvh")).unwrap();
            assert!(same_file(&dir.join("link.bvh"), &a));
        }
        // A file that does not exist yet is compared by its canonical place.
        assert!(same_file(&dir.join("new.bvh"), &dir.join("sub/../new.bvh")));
    }

    #[test]
    fn excerpt_cuts_long_text_with_an_ellipsis() {
        let long = "x".repeat(1_000_000);
        let e = excerpt(&long, 80);
        assert_eq!(e, format!("{}...", "x".repeat(80)));
        assert_eq!(excerpt("short", 80), "short");
        assert_eq!(excerpt("é\u{1b}", 1), "é...");
    }

    #[test]
    fn read_capped_refuses_directories_devices_and_oversized_files() {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path();
        let e = read_capped(dir, 100, &|_| {}).unwrap_err();
        assert!(matches!(e, ReadError::Directory { .. }), "{e}");
        assert!(e.to_string().ends_with("is a directory, not a file"), "{e}");
        let file = dir.join("f.txt");
        std::fs::write(&file, b"0123456789").unwrap();
        assert_eq!(read_capped(&file, 10, &|_| {}).unwrap(), b"0123456789");
        let e = read_capped(&file, 9, &|_| {}).unwrap_err();
        assert!(
            matches!(
                e,
                ReadError::TooLarge {
                    bytes: 10,
                    limit: 9,
                    ..
                }
            ),
            "{e}"
        );
        #[cfg(unix)]
        {
            let e = read_capped(Path::new("/dev/null"), 9, &|_| {}).unwrap_err();
            assert!(matches!(e, ReadError::NotAFile { .. }), "{e}");
        }
        let e = read_capped(&dir.join("missing"), 9, &|_| {}).unwrap_err();
        // The cause is said once.
        let shown = e.to_string();
        assert!(matches!(e, ReadError::Io { .. }), "{shown}");
        assert!(std::error::Error::source(&e).is_none());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path();
        let path = dir.join("out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        // A directory where the file should go makes the rename fail.
        let blocked = dir.join("blocked");
        std::fs::create_dir_all(blocked.join("inner")).unwrap();
        let e = write_atomic(&blocked, b"x").unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        #[cfg(unix)]
        {
            let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
        assert!(blocked.join("inner").is_dir());
        let leftovers: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        scratch.close().unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn the_file_gets_the_permissions_a_plain_write_gives() {
        use std::os::unix::fs::PermissionsExt as _;
        let scratch = tempfile::tempdir().unwrap();
        let plain = scratch.path().join("plain.txt");
        std::fs::write(&plain, b"x").unwrap();
        let atomic = scratch.path().join("atomic.txt");
        write_atomic(&atomic, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
        // A file written over keeps its own.
        for kept in [0o600, 0o640, 0o604] {
            std::fs::set_permissions(&atomic, std::fs::Permissions::from_mode(kept)).unwrap();
            write_atomic(&atomic, b"y").unwrap();
            assert_eq!(mode(&atomic), kept);
            assert_eq!(std::fs::read(&atomic).unwrap(), b"y");
        }
        // A read-only one is not replaced, and the check says so first.
        std::fs::set_permissions(&atomic, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = check_writable(&atomic).unwrap_err();
        assert!(e.to_string().contains("is read-only"), "{e}");
        assert!(write_atomic(&atomic, b"z").is_err());
        assert_eq!(std::fs::read(&atomic).unwrap(), b"y");
        assert_eq!(std::fs::read_dir(scratch.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_path_ending_in_a_separator_names_a_folder_and_is_refused_first() {
        let tmp = tempfile::tempdir().unwrap();
        for name in ["out.json/", "out.json/."] {
            let path = PathBuf::from(format!("{}/{name}", tmp.path().display()));
            let e = check_writable(&path).unwrap_err();
            assert!(e.to_string().contains("names a folder"), "{e}");
            assert!(write_atomic(&path, b"x").is_err());
        }
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
    }

    #[test]
    fn line_and_column_count_from_one() {
        let text = b"ab\ncd\xffe\n";
        assert_eq!(line_and_column(text, 0), (1, 1));
        assert_eq!(line_and_column(text, 1), (1, 2));
        assert_eq!(line_and_column(text, 3), (2, 1));
        assert_eq!(line_and_column(text, 5), (2, 3));
        assert_eq!(line_and_column(text, 99), (3, 1));
    }
}
