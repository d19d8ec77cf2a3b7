//! Fixtures shared by the integration tests: scratch directories that remove themselves, and the
//! paths of the real captures and of the bundled sample.
//!
//! Every test binary compiles its own copy of this module with `mod common;` and uses only part
//! of it, hence the `dead_code` allowance.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use repertoire::motion::bvh;
use repertoire::motion::synth::{self, SynthParams};
use tempfile::TempDir;

/// Subject 86's walk, jump, punch and kick (CMU, 120 fps, labelled).
pub const CMU_86_01: &str = "cmu86/86_01.bvh";
/// A 20 s exercise capture (CMU subject 13, 120 fps, labelled).
pub const CMU_13_30: &str = "cmu_exercise/13_30.bvh";
/// A Bandai Namco capture with six channels on every joint.
pub const BANDAI_KICK: &str = "bandai/dataset-1_kick_normal_001.bvh";

/// The crate's root folder.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The folder of real captures and their labels (see its README). This is the one line that
/// says where the data lives.
pub fn shared_data_dir() -> PathBuf {
    root().join("../shared/data")
}

/// A file in the shared data folder, named relative to it: `shared_data(CMU_86_01)`.
pub fn shared_data(rel: &str) -> PathBuf {
    shared_data_dir().join(rel)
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
