//! The command line as a user runs it: classify, eval, synth, and the errors bad input gets.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use common::{bin, run};

use std::path::Path;
use std::process::Command;

use repertoire::analysis::fitness::{Engine, Objective, SegmentMetric};
use repertoire::analysis::kmedoids::KMedoidsMethod;
use repertoire::analysis::sweep::KSelection;
use repertoire::report::{Classification, StopReason};
use repertoire::run::Mode;

fn classify(capture: &Path, extra: &[&str], json: &Path) -> Classification {
    let out = run(bin()
        .arg("classify")
        .arg(capture)
        .args(["--quiet", "--json"])
        .arg(json)
        .args(extra));
    assert!(out.status.success());
    Classification::load(json).unwrap()
}

#[test]
fn classify_writes_the_documented_json() {
    let tmp = common::scratch("cli-json");
    let dir = tmp.path().to_path_buf();
    let json = dir.join("r.json");
    let capture = common::sample();
    let c = classify(&capture, &["--k", "6", "--generations", "60"], &json);
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in [
        "schema",
        "captures",
        "search",
        "params",
        "fitness",
        "compression",
        "reconstruction_error",
        "segments",
        "classes",
        "sweep",
        "history",
    ] {
        assert!(raw.get(key).is_some(), "missing {key}");
    }
    for key in [
        "mode",
        "engine",
        "baseline",
        "omega",
        "seed",
        "population",
        "generations",
        "elites",
    ] {
        assert!(raw["params"].get(key).is_some(), "params misses {key}");
    }
    assert_eq!(c.schema, "repertoire.classification/2");
    assert_eq!(raw["stop_reason"], "generations");
    assert_eq!(raw["params"]["k_select"], "log-knee");
    assert_eq!(raw["params"]["ks_run"], serde_json::json!([6]));
    assert_eq!(c.captures[0].frames, 2700);
    assert_eq!(c.k, 6);
    assert_eq!(c.classes.len(), 6);
    // Segments tile the capture (checked by load) and ids number classes by first appearance.
    let mut seen = Vec::new();
    for s in &c.segments {
        if !seen.contains(&s.class) {
            seen.push(s.class);
        }
    }
    assert_eq!(seen, (0..6).collect::<Vec<_>>());
    for class in &c.classes {
        assert!(class.members.contains(&class.medoid_segment));
        for &m in &class.members {
            assert_eq!(c.segments[m].class, class.id);
        }
    }
    let members: usize = c.classes.iter().map(|c| c.members.len()).sum();
    assert_eq!(members, c.segments.len());
    // History: generation 0 and one entry per generation run, best never falling.
    assert_eq!(c.history[0].generation, 0);
    assert!(
        c.history
            .windows(2)
            .all(|w| w[1].best_fitness >= w[0].best_fitness)
    );
    // The result's F is the search's best with its cuts then moved to frame resolution, which
    // only lowers E': never below the last generation's best, and above it when a cut moved.
    assert!(c.fitness >= c.history.last().unwrap().best_fitness);
}

#[test]
fn same_seed_same_json_and_eval_scores_it() {
    let tmp = common::scratch("cli-seed");
    let dir = tmp.path().to_path_buf();
    let capture = common::data(common::CMU_86_01);
    let args = ["--k", "4", "--generations", "80", "--seed", "7"];
    classify(&capture, &args, &dir.join("a.json"));
    classify(&capture, &args, &dir.join("b.json"));
    let a = std::fs::read(dir.join("a.json")).unwrap();
    assert_eq!(a, std::fs::read(dir.join("b.json")).unwrap());

    let labels = common::data("cmu86/86_01.labels.csv");
    let out = run(bin()
        .arg("eval")
        .arg(dir.join("a.json"))
        .arg(&labels)
        .arg("--json"));
    assert!(out.status.success());
    let scores: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for mode in ["strict", "tolerant"] {
        for metric in ["purity", "hungarian", "nmi"] {
            let v = scores[mode][metric].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{mode} {metric} = {v}");
        }
    }
    // Four walk/jump/punch/kick classes found by the paper's method are far better than chance.
    assert!(scores["strict"]["purity"].as_f64().unwrap() > 0.5);
    let table = run(bin().arg("eval").arg(dir.join("a.json")).arg(&labels));
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("strict") && text.contains("tolerant") && text.contains("hungarian"));
}

#[test]
fn uniform_baseline_takes_every_cut() {
    let tmp = common::scratch("cli-baseline");
    let dir = tmp.path().to_path_buf();
    let capture = common::data(common::CMU_13_30);
    let args = ["--faithful", "--baseline", "uniform", "--k-range", "5..7"];
    let c = classify(&capture, &args, &dir.join("u.json"));
    // 2465 frames at 120 fps: 20.5 s, cuts every second, so 21 segments.
    assert_eq!(c.segments.len(), 21);
    assert_eq!(
        c.sweep.iter().map(|p| p.k).collect::<Vec<_>>(),
        vec![5, 6, 7]
    );
    assert_eq!(c.stop_reason, StopReason::Baseline);
    // The default mode cuts every half second; asked to, it folds the 2-frame tail into the last
    // segment: 40 segments of 0.5 s and one slightly longer.
    let args = [
        "--baseline",
        "uniform",
        "--k",
        "5",
        "--merge-short-tail",
        "true",
    ];
    let c = classify(&capture, &args, &dir.join("d.json"));
    assert_eq!(c.segments.len(), 41);
    assert!(
        c.segments[..40]
            .iter()
            .all(|s| s.end_frame - s.start_frame == 60)
    );
    assert_eq!(c.segments[40].end_frame - c.segments[40].start_frame, 65);
}

#[test]
fn modes_echo_their_settings() {
    let tmp = common::scratch("cli-modes");
    let dir = tmp.path().to_path_buf();
    let capture = common::data(common::CMU_13_30);
    let short = ["--generations", "20", "--k-range", "5..6"];
    let default = classify(&capture, &short, &dir.join("d.json"));
    let p = &default.params.settings;
    assert_eq!(p.mode, Mode::Default);
    assert_eq!(p.segment_distance, Some(SegmentMetric::Chamfer));
    assert_eq!(p.mirror, Some(true));
    assert_eq!(p.kmedoids, Some(KMedoidsMethod::FasterPam));
    assert_eq!(p.objective, Some(Objective::FlooredCompression));
    assert_eq!(p.k_select, Some(KSelection::LogKnee));
    assert_eq!(p.cut_every_secs, Some(0.5));
    assert_eq!(p.velocity_weight, Some(0.0));
    assert_eq!(p.merge_short_tail, Some(false));
    let mut args = short.to_vec();
    args.push("--faithful");
    let faithful = classify(&capture, &args, &dir.join("f.json"));
    let p = &faithful.params.settings;
    assert_eq!(p.mode, Mode::Faithful);
    assert_eq!(p.segment_distance, Some(SegmentMetric::Utw));
    assert_eq!(p.mirror, Some(false));
    assert_eq!(p.kmedoids, Some(KMedoidsMethod::Paper));
    assert_eq!(p.objective, Some(Objective::Paper));
    assert_eq!(p.k_select, Some(KSelection::Fitness));
    assert_eq!(p.cut_every_secs, Some(1.0));
    assert_eq!(p.velocity_weight, Some(0.01));
    // Without a range the faithful mode sweeps the paper's 5..20.
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .args(["--faithful", "--generations", "3", "--quiet", "--json"])
        .arg(dir.join("r.json")));
    assert!(out.status.success());
    let r = Classification::load(&dir.join("r.json")).unwrap();
    assert_eq!(r.params.settings.k_range, Some((5, 20)));
    assert_eq!(r.sweep.first().unwrap().k, 5);
}

#[test]
fn reference_engine_gives_the_same_json() {
    let tmp = common::scratch("cli-engines");
    let dir = tmp.path().to_path_buf();
    let capture = common::data(common::CMU_13_30);
    let args = ["--k", "5", "--generations", "40", "--analysis-fps", "15"];
    let fast = classify(&capture, &args, &dir.join("fast.json"));
    let mut with_ref: Vec<&str> = args.to_vec();
    with_ref.extend(["--engine", "reference"]);
    let reference = classify(&capture, &with_ref, &dir.join("ref.json"));
    assert_eq!(fast.segments, reference.segments);
    assert_eq!(fast.classes, reference.classes);
    assert_eq!(fast.fitness.to_bits(), reference.fitness.to_bits());
    assert_eq!(fast.history, reference.history);
    assert_eq!(reference.params.settings.engine, Engine::Reference);
}

#[test]
fn bad_input_gets_a_clear_error() {
    let tmp = common::scratch("cli-bad");
    let dir = tmp.path().to_path_buf();
    // A file whose CHANNELS line lies about its count.
    let bad = dir.join("broken.bvh");
    std::fs::write(
        &bad,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0\n",
    )
    .unwrap();
    let out = run(bin().arg("classify").arg(&bad).arg("--quiet"));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.bvh:5"), "{err}");

    let missing = run(bin()
        .arg("classify")
        .arg(dir.join("nope.bvh"))
        .arg("--quiet"));
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.bvh"));

    // K larger than a 20 s capture can hold (one segment per half second in the default mode).
    let capture = common::data(common::CMU_13_30);
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .args(["--k", "43", "--quiet"]));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("K = 43") && err.contains("at most 42"),
        "{err}"
    );

    // Nothing half-written: a JSON target in a missing folder fails and leaves nothing.
    let target = dir.join("no/such/dir/out.json");
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .args(["--k", "5", "--generations", "5", "--quiet", "--json"])
        .arg(&target));
    assert!(!out.status.success());
    assert!(!target.exists());
}

#[test]
fn synth_writes_a_capture_that_loads_with_its_labels() {
    let tmp = common::scratch("cli-synth");
    let dir = tmp.path().to_path_buf();
    let out = run(bin()
        .arg("synth")
        .arg(dir.join("s.bvh"))
        .args(["--seed", "3"]));
    assert!(out.status.success());
    let loaded = repertoire::motion::bvh::load(&dir.join("s.bvh")).unwrap();
    assert!(loaded.warnings.is_empty());
    let labels = repertoire::eval::Labels::load(dir.join("s.labels.csv")).unwrap();
    assert_eq!(labels.frames(), loaded.motion.len_frames());
    assert!(labels.num_labels() >= 5);
    assert!(std::fs::metadata(dir.join("s.bvh")).unwrap().len() < 3_000_000);
}

#[test]
fn bundled_sample_is_what_synth_makes() {
    let tmp = common::scratch("cli-sample");
    let dir = tmp.path().to_path_buf();
    let out = run(bin().arg("synth").arg(dir.join("sample.bvh")));
    assert!(out.status.success());
    let made = std::fs::read(dir.join("sample.bvh")).unwrap();
    let shipped = std::fs::read(common::sample()).unwrap();
    assert!(
        made == shipped,
        "assets/sample.bvh is stale: rerun `repertoire synth assets/sample.bvh`"
    );
    let made = std::fs::read(dir.join("sample.labels.csv")).unwrap();
    assert_eq!(
        made,
        std::fs::read(common::root().join("assets/sample.labels.csv")).unwrap()
    );
}

#[test]
fn a_mistyped_subcommand_is_an_unknown_command() {
    let tmp = common::scratch("cli-typo");
    for args in [&["clasify", "x.bvh"][..], &["clasify"], &["evl"]] {
        // With no display, the app would fail with a windowing error instead.
        let out = run(bin()
            .args(args)
            .current_dir(tmp.path())
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY"));
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("unknown command"), "{err}");
        assert!(err.contains("similar subcommand"), "{err}");
    }
    // The real subcommands and options still parse.
    let out = run(bin().args(["classify", "--help"]));
    assert!(out.status.success());
    let out = run(bin().arg("--help"));
    assert!(out.status.success());
}

#[test]
fn a_directory_or_device_is_refused_with_its_cause_said_once() {
    let tmp = common::scratch("cli-dir");
    // To classify, a folder means its captures: an empty one says it has none.
    let out = run(bin().arg("classify").arg(tmp.path()).arg("--quiet"));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("holds no .bvh file"), "{err}");
    // Where a file is wanted, a directory is refused by name.
    let out = run(bin().arg("eval").arg(tmp.path()).arg(tmp.path()));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is a directory"), "{err}");
    assert!(!err.contains("os error"), "{err}");
    #[cfg(unix)]
    {
        let out = run(bin().args(["classify", "/dev/zero", "--quiet"]));
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("is not a regular file"), "{err}");
    }
    // A missing file names its cause once.
    let out = run(bin()
        .arg("classify")
        .arg(tmp.path().join("none.bvh"))
        .arg("--quiet"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

/// `classify <(zcat take.bvh.gz)`: the capture arrives through a pipe, which is read like a file.
#[cfg(unix)]
#[test]
fn a_capture_from_a_pipe_loads() {
    let tmp = common::scratch("cli-fifo");
    let fifo = tmp.path().join("take.bvh");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let bytes = std::fs::read(common::sample()).unwrap();
    let writer = {
        let fifo = fifo.clone();
        std::thread::Builder::new()
            .name("fifo-writer".into())
            .spawn(move || {
                use std::io::Write as _;
                let mut f = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
                // The reader may stop early on an error; a broken pipe is not this test's failure.
                let _ = f.write_all(&bytes);
            })
            .unwrap()
    };
    let out = run(bin().arg("classify").arg(&fifo).args([
        "--quiet",
        "--k",
        "3",
        "--generations",
        "2",
        "--population",
        "6",
        "--elites",
        "1",
    ]));
    writer.join().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("2700 frames"), "{text}");
}

#[test]
fn what_can_be_checked_before_the_search_is_checked_first() {
    let tmp = common::scratch("cli-first");
    let dir = tmp.path();
    let capture = common::synthetic_capture(dir.join("take.bvh"), 1);
    // An output folder that does not exist fails before the search: no summary is printed.
    let target = dir.join("no/such/dir/out.json");
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .arg("--json")
        .arg(&target));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--json") && err.contains("does not exist"),
        "{err}"
    );
    assert!(!err.contains(".out.json."), "{err}");
    assert!(out.stdout.is_empty(), "the search ran first");
    // So does a bad option, named as the option (and a negative value is read as one).
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .args(["--chunk-secs", "-1"]));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--chunk-secs -1 must be a number from"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    // A synthetic capture's labels go to a missing folder: neither file is written.
    let made = dir.join("made.bvh");
    let out = run(bin()
        .arg("synth")
        .arg(&made)
        .arg("--labels")
        .arg(dir.join("missing/made.csv")));
    assert!(!out.status.success());
    assert!(!made.exists());
    // A thread count past the bound is ignored with a warning, and the run goes on.
    let out = run(bin()
        .env("RAYON_NUM_THREADS", "100000")
        .arg("classify")
        .arg(&capture)
        .args(["--k", "3", "--generations", "5", "--quiet"]));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("RAYON_NUM_THREADS=100000 is ignored"), "{err}");
}

#[test]
fn a_capture_changed_since_its_classification_is_refused() {
    let tmp = common::scratch("cli-changed");
    let dir = tmp.path();
    let capture = common::synthetic_capture(dir.join("take.bvh"), 1);
    let json = dir.join("take.json");
    classify(&capture, &["--k", "3", "--generations", "5"], &json);
    let author = |out: &str| {
        run(bin()
            .arg("author")
            .arg("--result")
            .arg(&json)
            .args(["--sequence", "0,1", "--out"])
            .arg(dir.join(out)))
    };
    assert!(author("first.bvh").status.success());
    // Another take of as many frames, saved under the same name.
    common::synthetic_capture(capture.clone(), 2);
    let out = author("second.bvh");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("take.bvh has changed since it was classified"),
        "{err}"
    );
    assert!(!dir.join("second.bvh").exists());

    // The same for `merge`, whose chunk files point at their captures.
    let chunks = dir.join("chunks");
    let out = run(bin()
        .arg("classify")
        .arg(&capture)
        .args([
            "--chunks-only",
            "--k",
            "2",
            "--generations",
            "5",
            "--quiet",
            "--out",
        ])
        .arg(&chunks));
    assert!(out.status.success());
    let chunk = chunks.join("take.chunk-001-of-001.json");
    assert!(chunk.exists());
    let merge = || run(bin().arg("merge").arg(&chunk).arg("--quiet"));
    assert!(merge().status.success());
    common::synthetic_capture(capture.clone(), 3);
    let out = merge();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("take.chunk-001-of-001.json") && err.contains("has changed since"),
        "{err}"
    );
    // A capture that is gone is named with the chunk file that points at it.
    std::fs::remove_file(&capture).unwrap();
    let out = merge();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("take.chunk-001-of-001.json: its capture") && err.contains("moved or deleted"),
        "{err}"
    );
}
