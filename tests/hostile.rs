//! Hostile numbers and files on the command line (issue 11, section 6): every one a clean error
//! that names the option, file or line, quickly, and nothing written that cannot be read back.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use common::{bin, run};

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `cmd`, which must fail; returns its stderr, checked to hold no raw control character.
fn fails(cmd: &mut Command) -> String {
    let out = run(cmd);
    assert!(!out.status.success(), "exited 0");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !err.chars()
            .any(|c| c != '\n' && repertoire::files::is_unprintable(c)),
        "raw control character in {err:?}"
    );
    err
}

/// Runs `cmd`, which must succeed (`run` shows its output when it does not); returns it.
fn succeeds(cmd: &mut Command) -> std::process::Output {
    let out = run(cmd);
    assert!(out.status.success(), "exited with {}", out.status);
    out
}

/// A small valid capture (two joints, 40 frames at 30 fps) with `frame_time` and `chest` as the
/// second joint's name.
fn small_bvh(frame_time: &str, chest: &str) -> String {
    let mut text = format!(
        "HIERARCHY\nROOT Hips\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Yrotation Xrotation\n\tJOINT {chest}\n\t{{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 \
         Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{{\n\t\t\tOFFSET 0 5 0\n\t\t}}\n\t}}\n}}\n\
         MOTION\nFrames: 40\nFrame Time: {frame_time}\n"
    );
    for f in 0..40 {
        text.push_str(&format!("{f} 0 0 {} 0 0 {} 0 0\n", f * 3, f * 2));
    }
    text
}

/// A classification of the bundled sample, made once per test that needs one.
fn sample_result(dir: &Path) -> PathBuf {
    let json = dir.join("r.json");
    let out = run(bin()
        .arg("classify")
        .arg(common::sample())
        .args([
            "--quiet",
            "--k",
            "4",
            "--generations",
            "3",
            "--population",
            "8",
            "--elites",
            "2",
        ])
        .arg("--json")
        .arg(&json));
    assert!(out.status.success());
    json
}

#[test]
fn hostile_options_are_refused_by_name() {
    let capture = common::sample();
    for (args, name) in [
        (&["--cut-every-secs", "1e-9"][..], "--cut-every-secs"),
        (&["--analysis-fps", "1e-300"], "--analysis-fps"),
        (&["--runs-per-k", "18446744073709551615"], "--runs-per-k"),
        (&["--min-medoid-secs", "1e308"], "--min-medoid-secs"),
        (&["--min-medoid-secs", "nan"], "--min-medoid-secs"),
        (&["--min-medoid-secs=-1"], "--min-medoid-secs"),
        (&["--joint-weight", "Hips=1e308"], "Hips=1e308"),
        (&["--height-weight", "inf"], "--height-weight"),
        (&["--generations", "0"], "--generations"),
        (&["--population", "1000000000"], "--population"),
        (&["--k", "100000"], "--k"),
    ] {
        let err = fails(
            bin()
                .arg("classify")
                .arg(&capture)
                .arg("--quiet")
                .args(args),
        );
        assert!(err.contains(name), "{args:?}: {err}");
    }
}

#[test]
fn hostile_frame_times_are_refused_by_line_and_names_are_escaped() {
    let tmp = common::scratch("hostile-bvh");
    let dir = tmp.path();
    for ft in ["1e9", "1e-62", "0"] {
        let path = dir.join("ft.bvh");
        std::fs::write(&path, small_bvh(ft, "Chest")).unwrap();
        let err = fails(bin().arg("classify").arg(&path).arg("--quiet"));
        assert!(err.contains("ft.bvh:18: Frame Time"), "{ft}: {err}");
    }
    for name in [
        "Ch\u{1b}]0;owned\u{7}est",
        "Ch\u{1b}[2Jest",
        "Che\u{202e}st",
        "C\0x",
    ] {
        let path = dir.join("name.bvh");
        std::fs::write(&path, small_bvh("0.0333333", name)).unwrap();
        let err = fails(bin().arg("classify").arg(&path).arg("--quiet"));
        assert!(err.contains("name.bvh:6:"), "{err}");
        assert!(err.contains("\\u{"), "{err}");
    }
}

#[test]
fn result_and_label_files_are_capped_and_quoted_briefly() {
    let tmp = common::scratch("hostile-files");
    let dir = tmp.path();
    let result = sample_result(dir);
    // A 3 GiB result (sparse: no disk is used) is refused by its size, not read.
    let huge = dir.join("huge.json");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let labels = common::root().join("assets/sample.labels.csv");
    let err = fails(bin().arg("eval").arg(&huge).arg(&labels));
    assert!(
        err.contains("huge.json") && err.contains("more than the limit"),
        "{err}"
    );
    // A 1 MB header line is quoted cut short.
    let long = dir.join("long.csv");
    std::fs::write(&long, "x".repeat(1 << 20) + "\n0,10,a\n").unwrap();
    let err = fails(bin().arg("eval").arg(&result).arg(&long));
    assert!(
        err.contains("long.csv, line 1") && err.contains("..."),
        "{err}"
    );
    assert!(err.len() < 1000, "{} bytes of error", err.len());
    // A directory given as labels says so, and says its cause once.
    let err = fails(bin().arg("eval").arg(&result).arg(dir));
    assert!(err.contains("is a directory"), "{err}");
    assert!(!err.contains("os error"), "{err}");
}

#[test]
fn author_refuses_long_sequences_and_overwriting_its_inputs() {
    let tmp = common::scratch("hostile-author");
    let dir = tmp.path();
    let result = sample_result(dir);
    let capture = dir.join("c.bvh");
    std::fs::copy(common::sample(), &capture).unwrap();
    let before = std::fs::read(&capture).unwrap();
    let long = vec!["0"; 20_000].join(",");
    let err = fails(
        bin()
            .arg("author")
            .arg(&capture)
            .arg("--result")
            .arg(&result)
            .args(["--sequence", &long, "--out"])
            .arg(dir.join("out.bvh")),
    );
    assert!(
        err.contains("20000 class ids, more than the limit"),
        "{err}"
    );
    // The capture named as --out, directly, through `..` or through a symlink.
    let mut outs = vec![capture.clone(), dir.join(".").join("c.bvh"), result.clone()];
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&capture, dir.join("link.bvh")).unwrap();
        outs.push(dir.join("link.bvh"));
    }
    for out in outs {
        let err = fails(
            bin()
                .arg("author")
                .arg(&capture)
                .arg("--result")
                .arg(&result)
                .args(["--sequence", "0,1", "--out"])
                .arg(&out),
        );
        assert!(err.contains("refusing to overwrite an input"), "{err}");
    }
    // `classify --json` over its own capture is refused the same way.
    let err = fails(
        bin()
            .arg("classify")
            .arg(&capture)
            .args(["--quiet", "--json"])
            .arg(dir.join(".").join("c.bvh")),
    );
    assert!(err.contains("refusing to overwrite an input"), "{err}");
    assert_eq!(std::fs::read(&capture).unwrap(), before);
    let err = fails(
        bin()
            .arg("author")
            .arg(&capture)
            .arg("--result")
            .arg(&result)
            .args(["--sequence", "9", "--out"])
            .arg(dir.join("o.bvh")),
    );
    assert!(err.contains("has 4 classes, 0 to 3"), "{err}");
}

/// Quick search options for a test that only needs a result.
const QUICK: [&str; 9] = [
    "--quiet",
    "--k",
    "2",
    "--generations",
    "3",
    "--population",
    "8",
    "--elites",
    "2",
];

#[test]
fn no_output_replaces_a_file_the_command_reads_or_writes() {
    let tmp = common::scratch("hostile-outputs");
    let dir = tmp.path();
    let takes = dir.join("takes");
    std::fs::create_dir(&takes).unwrap();
    let a = common::synthetic_capture(takes.join("a.bvh"), 3);
    let before = std::fs::read(&a).unwrap();
    // A folder given as the captures: its files are inputs, not only the folder.
    let err = fails(
        bin()
            .arg("classify")
            .arg(&takes)
            .args(QUICK)
            .arg("--json")
            .arg(&a),
    );
    assert!(err.contains("refusing to overwrite an input"), "{err}");
    assert_eq!(std::fs::read(&a).unwrap(), before);
    // `merge --json` onto a capture its chunk files name.
    let chunks = dir.join("chunks");
    succeeds(
        bin()
            .arg("classify")
            .arg(&a)
            .args(QUICK)
            .args([
                "--hierarchical",
                "on",
                "--chunk-secs",
                "15",
                "--chunks-only",
                "--out",
            ])
            .arg(&chunks),
    );
    let mut files: Vec<PathBuf> = std::fs::read_dir(&chunks)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 2, "{files:?}");
    let err = fails(bin().arg("merge").args(&files).arg("--json").arg(&a));
    assert!(err.contains("refusing to overwrite an input"), "{err}");
    assert_eq!(std::fs::read(&a).unwrap(), before);
    // `synth` told to write its labels over its capture writes neither.
    let x = dir.join("x.bvh");
    let err = fails(bin().arg("synth").arg(&x).arg("--labels").arg(&x));
    assert!(err.contains("is the capture"), "{err}");
    assert!(!x.exists());
    // Two captures whose chunk files would share names are refused before any search, so no
    // chunk file is written.
    let other = dir.join("other");
    std::fs::create_dir(&other).unwrap();
    common::synthetic_capture(other.join("a.bvh"), 4);
    let clash = dir.join("clash");
    let err = fails(
        bin()
            .arg("classify")
            .arg(&a)
            .arg(other.join("a.bvh"))
            .args(QUICK)
            .args(["--chunks-only", "--out"])
            .arg(&clash),
    );
    assert!(err.contains("have the same file name"), "{err}");
    assert_eq!(std::fs::read_dir(&clash).unwrap().count(), 0);
}

#[test]
fn an_output_named_as_a_folder_is_refused_before_the_search() {
    let tmp = common::scratch("hostile-slash");
    let dir = tmp.path();
    let a = common::synthetic_capture(dir.join("a.bvh"), 3);
    for name in ["out.json/", "out.json/."] {
        let out = run(bin()
            .arg("classify")
            .arg(&a)
            .args(QUICK)
            .arg("--json")
            .arg(format!("{}/{name}", dir.display())));
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("names a folder, not a file"), "{err}");
        // Refused before the search: no summary of a finished one.
        assert!(
            out.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    assert_eq!(std::fs::read_dir(dir).unwrap().count(), 1);
}

#[test]
fn a_capture_path_reaches_standard_output_escaped() {
    let tmp = common::scratch("hostile-escape");
    let dir = tmp.path();
    let a = common::synthetic_capture(dir.join("a\u{1b}[2Jb.bvh"), 3);
    let b = common::synthetic_capture(dir.join("b.bvh"), 4);
    let labels = |p: &Path| {
        let l = p.with_extension("labels.csv");
        std::fs::write(&l, "start_frame,end_frame,label\n0,900,walk\u{200b}\n").unwrap();
        l
    };
    let (la, lb) = (labels(&a), labels(&b));
    let joint = dir.join("j.json");
    let out = succeeds(
        bin()
            .arg("classify")
            .arg(&a)
            .arg(&b)
            .args(QUICK)
            .arg("--json")
            .arg(&joint),
    );
    let eval = succeeds(bin().arg("eval").arg(&joint).arg(&la).arg(&lb));
    for text in [&out.stdout, &eval.stdout] {
        let text = String::from_utf8_lossy(text);
        assert!(text.contains(r"a\u{1b}[2Jb.bvh"), "{text}");
        assert!(!text.contains('\u{1b}'), "{text:?}");
    }
    // JSON on standard output escapes the same characters the JSON way, so it still parses,
    // to the same text: here a label with a zero-width space.
    let json = succeeds(
        bin()
            .arg("eval")
            .arg(&joint)
            .arg(&la)
            .arg(&lb)
            .arg("--json"),
    );
    let text = String::from_utf8(json.stdout).unwrap();
    assert!(!text.contains('\u{200b}'), "{text:?}");
    assert!(text.contains(r"walk\u200b"), "{text}");
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let labels: Vec<&str> = value["consistency"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["label"].as_str())
        .collect();
    assert!(labels.contains(&"walk\u{200b}"), "{labels:?}");
}
