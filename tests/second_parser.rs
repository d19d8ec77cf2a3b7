//! Exported BVH files read back by a second, independent parser: the PyPI package `bvh`, in the
//! venv that `.ci/test` makes (it exports `REPERTOIRE_PYTHON`). Ignored by a plain `cargo test`;
//! the README's test command runs it.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use repertoire::motion::bvh;

fn python() -> PathBuf {
    match std::env::var_os("REPERTOIRE_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => panic!("REPERTOIRE_PYTHON is not set: run the tests with `bash .ci/test`"),
    }
}

/// Exports `original` to a scratch directory of this test's own and compares the two files in
/// the second parser.
fn round_trip_through_python(original: &Path) {
    let rel = original.display();
    let loaded = bvh::load(original).unwrap();
    let dir = common::scratch("second-parser");
    let exported = dir.path().join(original.file_name().unwrap());
    bvh::save(&loaded.motion, &exported).unwrap();
    let script = common::root().join("tests/support/compare_bvh.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(original)
        .arg(&exported)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{rel}: {stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success(),
        "{rel}: the second parser disagrees:\n{stdout}"
    );
    assert!(stdout.starts_with("frames="), "{stdout}");
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn cmu_export_reads_back_in_python_bvh() {
    round_trip_through_python(&common::data(common::CMU_86_01));
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn bandai_export_reads_back_in_python_bvh() {
    let test = "bandai_export_reads_back_in_python_bvh";
    if let Some(path) = common::bandai(common::BANDAI_KICK, test) {
        round_trip_through_python(&path);
    }
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn bundled_sample_reads_back_in_python_bvh() {
    round_trip_through_python(&common::sample());
}
