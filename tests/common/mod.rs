//! Fixtures shared by the integration tests: scratch directories that remove themselves, and the
//! paths of the real captures and of the bundled sample.
//!
//! Every test binary compiles its own copy of this module with `mod common;` and uses only part
//! of it, hence the `dead_code` allowance.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use repertoire::motion::bvh;
use repertoire::motion::synth::{self, SynthParams};
use tempfile::TempDir;

/// Subject 86's walk, jump, punch and kick (CMU, 120 fps, labelled).
pub const CMU_86_01: &str = "cmu86/86_01.bvh";
/// A 20 s exercise capture (CMU subject 13, 120 fps, labelled).
pub const CMU_13_30: &str = "cmu_exercise/13_30.bvh";
/// A Bandai Namco capture with six channels on every joint: optional, see [`bandai`].
pub const BANDAI_KICK: &str = "dataset-1_kick_normal_001.bvh";

/// The crate's root folder.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The folder of real captures and their labels in the repository, `tests/data` (see its
/// README). This is the one line that says where the data lives.
pub fn data_dir() -> PathBuf {
    root().join("tests/data")
}

/// A capture or label file in `tests/data`, named relative to it: `data(CMU_86_01)`.
pub fn data(rel: &str) -> PathBuf {
    data_dir().join(rel)
}

/// The folder of the Bandai Namco clips, when this machine has it: `$REPERTOIRE_BANDAI`, or
/// `../shared/data/bandai` beside the clone. They are CC BY-NC, so the repository cannot ship
/// them.
pub fn bandai_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("REPERTOIRE_BANDAI") {
        Some(dir) => PathBuf::from(dir),
        None => root().join("../shared/data/bandai"),
    };
    dir.is_dir().then_some(dir)
}

/// The Bandai clip `file` (say [`BANDAI_KICK`]), or `None` after saying on stderr that `test`
/// skipped and why. A test that needs the clip returns early on `None`:
/// `let Some(path) = common::bandai(BANDAI_KICK, "my_test") else { return };`.
pub fn bandai(file: &str, test: &str) -> Option<PathBuf> {
    let path = bandai_dir().map(|dir| dir.join(file));
    match path {
        Some(path) if path.is_file() => Some(path),
        _ => {
            skipped(
                test,
                &format!(
                    "needs the Bandai Namco clip {file} (CC BY-NC, not in the repository): set \
                     REPERTOIRE_BANDAI to its folder, or put it in ../shared/data/bandai"
                ),
            );
            None
        }
    }
}

/// Says that `test` skipped, and why, on the process's real stderr: libtest captures `eprintln!`
/// of a passing test, so this writes around it. `.ci/test` counts these lines.
pub fn skipped(test: &str, why: &str) {
    use std::io::Write;
    let line = format!("SKIPPED {test}: {why}\n");
    // One write of the whole line, so tests running in parallel cannot interleave inside it.
    let _ = std::io::stderr().lock().write_all(line.as_bytes());
}

/// The `repertoire` binary of this build, as a command to give arguments to.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_repertoire"))
}

/// Runs `cmd` to its end and shows its output on the test's stderr (seen when the test fails).
pub fn run(cmd: &mut Command) -> Output {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    eprintln!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The bundled synthetic sample, `assets/sample.bvh`.
pub fn sample() -> PathBuf {
    root().join("assets/sample.bvh")
}

/// A fresh, empty scratch directory of this test's own, removed when the value is dropped (or
/// by `close`, which reports a failure to remove it). `name` only makes a directory left by a
/// killed test recognisable; tests running at the same time never share one.
pub fn scratch(name: &str) -> TempDir {
    tempfile::Builder::new()
        .prefix(&format!("repertoire-{name}-"))
        .tempdir()
        .unwrap_or_else(|e| panic!("cannot make a scratch directory for {name}: {e}"))
}

/// Writes a 30 s synthetic capture at 30 fps, made from `seed`, to `path` as BVH; returns `path`.
pub fn synthetic_capture(path: PathBuf, seed: u64) -> PathBuf {
    let capture = synth::generate(&SynthParams {
        seed,
        fps: 30.0,
        duration_secs: 30.0,
    })
    .unwrap();
    bvh::save(&capture.motion, &path).unwrap();
    path
}
