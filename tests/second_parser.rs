//! Exported BVH files read back by a second, independent parser: the PyPI package `bvh`, in the
//! venv that `.ci/test` makes (it exports `REPERTOIRE_PYTHON`). Ignored by a plain `cargo test`;
//! the README's test command runs it.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

use std::path::{Path, PathBuf};
use std::process::Command;

use repertoire::motion::bvh;

fn python() -> PathBuf {
    match std::env::var_os("REPERTOIRE_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => panic!("REPERTOIRE_PYTHON is not set: run the tests with `bash .ci/test`"),
    }
}

fn round_trip_through_python(rel: &str) {
    let original = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let loaded = bvh::load(&original).unwrap();
    let dir = std::env::temp_dir().join(format!("repertoire-second-parser-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exported = dir.join(original.file_name().unwrap());
    bvh::save(&loaded.motion, &exported).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/compare_bvh.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(&original)
        .arg(&exported)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{rel}: {stdout}{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        out.status.success(),
        "{rel}: the second parser disagrees:\n{stdout}"
    );
    assert!(stdout.starts_with("frames="), "{stdout}");
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn cmu_export_reads_back_in_python_bvh() {
    round_trip_through_python("../shared/data/cmu86/86_01.bvh");
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn bandai_export_reads_back_in_python_bvh() {
    round_trip_through_python("../shared/data/bandai/dataset-1_kick_normal_001.bvh");
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn bundled_sample_reads_back_in_python_bvh() {
    round_trip_through_python("assets/sample.bvh");
}
