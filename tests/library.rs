//! Several captures in, one repertoire out: the hierarchical path, its chunks and its merge, as a
//! user runs them from the command line.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::{Path, PathBuf};

use common::{bin, run};
use repertoire::eval::{self, Labels};
use repertoire::motion::{bvh, synth};
use repertoire::report::{Classification, SearchPath};

/// Writes synthetic capture `seed` (`secs` long, 30 fps) and its labels into `dir`.
fn synthetic(dir: &Path, name: &str, seed: u64, secs: f64) -> (PathBuf, PathBuf) {
    let capture = synth::generate(&synth::SynthParams {
        seed,
        fps: 30.0,
        duration_secs: secs,
    })
    .unwrap();
    let bvh_path = dir.join(format!("{name}.bvh"));
    let labels = dir.join(format!("{name}.labels.csv"));
    bvh::save(&capture.motion, &bvh_path).unwrap();
    std::fs::write(&labels, capture.labels_csv()).unwrap();
    (bvh_path, labels)
}

fn classify(args: &[&std::ffi::OsStr], json: &Path) -> Classification {
    let out = run(bin()
        .arg("classify")
        .args(args)
        .args(["--quiet", "--json"])
        .arg(json));
    assert!(out.status.success());
    Classification::load(json).unwrap()
}

/// A segment as a comparable fact: its capture's file name, its frames and its class.
type Fact = (String, usize, usize, usize);

/// The classes as comparable facts: K, every segment, and the fitness's bits.
fn facts(c: &Classification) -> (usize, Vec<Fact>, u64) {
    let names: Vec<String> = c
        .captures
        .iter()
        .map(|x| {
            Path::new(&x.path)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let segments = c
        .segments
        .iter()
        .map(|s| {
            (
                names[s.capture].clone(),
                s.start_frame,
                s.end_frame,
                s.class,
            )
        })
        .collect();
    (c.k, segments, c.fitness.to_bits())
}

#[test]
fn two_captures_get_one_repertoire_whatever_their_order_and_the_labels_agree() {
    let tmp = common::scratch("library-two");
    // Two 90 s performances of the same six movements: three chunks each.
    let (a, la) = synthetic(tmp.path(), "a", 3, 90.0);
    let (b, lb) = synthetic(tmp.path(), "b", 4, 90.0);
    let json = tmp.path().join("ab.json");
    // At the one-capture pose context: the library's wider default, chosen on recorded takes,
    // does worse on this synthetic pair (strict purity 0.80 against 0.96 here; docs/quality.md,
    // "Several performers"), and this test is about the one repertoire, not the context. The
    // library default itself is held to the recorded captures in tests/quality.rs.
    let narrow = ["--context-secs", "0.5"].map(std::ffi::OsStr::new);
    let ab = classify(&[a.as_os_str(), b.as_os_str(), narrow[0], narrow[1]], &json);
    assert_eq!(ab.search.path, SearchPath::Hierarchical);
    assert_eq!(ab.captures.len(), 2);
    assert!(ab.is_complete());
    // The file records the captures relative to its folder, and reads back resolved.
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(raw["captures"][0]["path"], "a.bvh");
    assert_eq!(raw["schema"], "repertoire.classification/2");
    assert!(raw["segments"][0]["capture"].is_number());
    assert!(Path::new(&ab.captures[0].path).is_file());
    // Classes span both captures.
    let spanning = ab
        .classes
        .iter()
        .filter(|cl| {
            let of: std::collections::BTreeSet<usize> =
                cl.members.iter().map(|&m| ab.segments[m].capture).collect();
            of.len() == 2
        })
        .count();
    assert!(spanning >= 2, "{spanning} classes span both captures");
    // The same movements are the same classes: scored against both label files together.
    let labels = [Labels::load(&la).unwrap(), Labels::load(&lb).unwrap()];
    let predicted = [ab.capture_frame_classes(0), ab.capture_frame_classes(1)];
    let parts: Vec<eval::scores::Part<'_>> = (0..2)
        .map(|i| (predicted[i].as_slice(), &labels[i], 1.0 / 30.0))
        .collect();
    let scores = eval::scores::score_captures(&parts).unwrap();
    // (0.962 on 2026-12-22; each capture searched alone directly gets 0.959 and 0.964.)
    assert!(
        scores.strict.purity >= 0.85,
        "strict purity {:.3} over both captures",
        scores.strict.purity
    );
    // Given the other way round, the result is the same.
    let ba = classify(
        &[b.as_os_str(), a.as_os_str(), narrow[0], narrow[1]],
        &tmp.path().join("ba.json"),
    );
    assert_eq!(facts(&ab), facts(&ba));
    // And with one thread instead of the machine's.
    let out = run(bin()
        .env("RAYON_NUM_THREADS", "1")
        .arg("classify")
        .arg(&a)
        .arg(&b)
        .args(["--context-secs", "0.5", "--quiet", "--json"])
        .arg(tmp.path().join("one.json")));
    assert!(out.status.success());
    let one = Classification::load(&tmp.path().join("one.json")).unwrap();
    assert_eq!(facts(&ab), facts(&one));
    // eval takes one labels file per capture and refuses a wrong count or a wrong file.
    let out = run(bin().arg("eval").arg(&json).arg(&la).arg(&lb));
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("hungarian"), "{text}");
    let out = run(bin().arg("eval").arg(&json).arg(&la));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("one per capture"));
    // Labels of equal length given the wrong way round score, with a warning that says so.
    let out = run(bin().arg("eval").arg(&json).arg(&lb).arg(&la));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("b.labels.csv is paired with capture 0"),
        "{err}"
    );
    assert!(
        !String::from_utf8_lossy(&run(bin().arg("eval").arg(&json).arg(&la).arg(&lb)).stderr)
            .contains("warning")
    );
}

#[test]
fn merging_chunk_results_gives_the_one_process_classes() {
    let tmp = common::scratch("library-merge");
    let dir = tmp.path();
    let (a, _) = synthetic(dir, "a", 5, 50.0);
    let (b, _) = synthetic(dir, "b", 6, 30.0);
    let settings = ["--chunk-secs", "20", "--generations", "120", "--seed", "7"];
    let mut args: Vec<&std::ffi::OsStr> = vec![a.as_os_str(), b.as_os_str()];
    args.extend(settings.iter().map(std::ffi::OsStr::new));
    let whole = classify(&args, &dir.join("whole.json"));
    assert_eq!(whole.search.chunks.len(), 3 + 2);
    // Two captures together take the library's pose context.
    assert_eq!(whole.params.settings.context_secs, Some(1.0));
    // The first stage, one job per capture as a batch engine would run it. A job sees one
    // capture, so it is told the context of the run it belongs to, as the README's line does.
    let chunks = dir.join("chunks");
    for capture in [&b, &a] {
        let out = run(bin()
            .arg("classify")
            .arg(capture)
            .args(settings)
            .args(["--context-secs", "1", "--quiet", "--chunks-only", "--out"])
            .arg(&chunks));
        assert!(out.status.success());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&chunks)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 5, "{files:?}");
    // Each records its capture and frame range.
    let first = Classification::load(&files[0]).unwrap();
    let chunk = first.search.chunk.unwrap();
    assert!(chunk.end_frame > chunk.start_frame);
    // `merge` sorts its inputs itself: give them backwards.
    files.reverse();
    let merged = dir.join("merged.json");
    let out = run(bin()
        .arg("merge")
        .args(&files)
        .args(["--quiet", "--json"])
        .arg(&merged));
    assert!(out.status.success());
    assert!(
        !String::from_utf8_lossy(&out.stderr).contains("warning"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged = Classification::load(&merged).unwrap();
    assert_eq!(facts(&merged), facts(&whole));
    assert_eq!(merged.params.settings, whole.params.settings);
    assert_eq!(merged.sweep, whole.sweep);
    assert_eq!(merged.search.chunks, whole.search.chunks);
    // A missing chunk is named.
    let out = run(bin()
        .arg("merge")
        .args(&files[1..])
        .args(["--quiet", "--json"])
        .arg(dir.join("partial.json")));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("do not cover it once each"), "{err}");
    // A chunk file with a number out of its bounds is refused, naming the file.
    let text = std::fs::read_to_string(&files[0]).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["search"]["chunk"]["d_max"] = serde_json::json!(-1.0);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, serde_json::to_string(&value).unwrap()).unwrap();
    let out = run(bin()
        .arg("merge")
        .arg(&bad)
        .args(&files[1..])
        .args(["--quiet", "--json"])
        .arg(dir.join("bad-out.json")));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.json") && err.contains("largest distance"),
        "{err}"
    );
    // K can be changed at the merge without repeating the run's settings.
    let out = run(bin()
        .arg("merge")
        .args(&files)
        .args(["--quiet", "--k", "3", "--json"])
        .arg(dir.join("k3.json")));
    assert!(out.status.success());
    let k3 = Classification::load(&dir.join("k3.json")).unwrap();
    assert_eq!(k3.k, 3);
    // A chunk does not depend on --k: the one-process run at --k 3 is the same merge.
    let mut args3 = args.clone();
    args3.extend(["--k", "3"].iter().map(std::ffi::OsStr::new));
    let whole3 = classify(&args3, &dir.join("whole3.json"));
    assert_eq!(facts(&k3), facts(&whole3));
    // More classes than the chunks found is refused with what to do.
    let out = run(bin()
        .arg("merge")
        .args(&files)
        .args(["--quiet", "--k", "200", "--json"])
        .arg(dir.join("k200.json")));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("fewer than K = 200"));
    // Chunks searched with the one-capture context merge with a warning that says what to do.
    let narrow = dir.join("narrow");
    std::fs::create_dir_all(&narrow).unwrap();
    let mut narrow_files = Vec::new();
    for f in &files {
        let mut value: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
        assert_eq!(value["params"]["context_secs"], serde_json::json!(1.0));
        value["params"]["context_secs"] = serde_json::json!(0.5);
        let to = narrow.join(f.file_name().unwrap());
        std::fs::write(&to, serde_json::to_string(&value).unwrap()).unwrap();
        narrow_files.push(to);
    }
    let out = run(bin()
        .arg("merge")
        .args(&narrow_files)
        .args(["--quiet", "--k", "3", "--json"])
        .arg(dir.join("narrow.json")));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("--context-secs 1"),
        "{err}"
    );
}

#[test]
fn a_capture_with_other_joints_is_skipped_with_a_warning_naming_both() {
    let tmp = common::scratch("library-skeleton");
    let dir = tmp.path();
    let (a, _) = synthetic(dir, "a", 8, 30.0);
    let (b, _) = synthetic(dir, "b", 9, 30.0);
    // The same capture with a joint renamed.
    let text = std::fs::read_to_string(&b).unwrap();
    let odd = dir.join("c.bvh");
    std::fs::write(&odd, text.replacen("LeftArm", "LeftArmX", 1)).unwrap();
    let json = dir.join("r.json");
    let out = run(bin()
        .arg("classify")
        .arg(dir)
        .args(["--quiet", "--generations", "60", "--json"])
        .arg(&json));
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("c.bvh is skipped") && err.contains("a.bvh") && err.contains("LeftArmX"),
        "{err}"
    );
    let c = Classification::load(&json).unwrap();
    let names: Vec<&str> = c
        .captures
        .iter()
        .map(|x| Path::new(&x.path).file_name().unwrap().to_str().unwrap())
        .collect();
    assert_eq!(names, ["a.bvh", "b.bvh"]);
    // The direct search takes one capture only.
    let out = run(bin()
        .arg("classify")
        .arg(&a)
        .arg(&b)
        .args(["--quiet", "--hierarchical", "off"]));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--hierarchical off"));
}

#[test]
fn a_long_capture_takes_the_hierarchical_path_on_auto_and_a_short_one_does_not() {
    let tmp = common::scratch("library-auto");
    let (long, labels) = synthetic(tmp.path(), "long", 10, 100.0);
    // 100 s is more than three 30 s chunks: hierarchical, in four chunks.
    let json = tmp.path().join("long.json");
    let c = classify(
        &[
            long.as_os_str(),
            "--chunk-secs".as_ref(),
            "30".as_ref(),
            "--generations".as_ref(),
            "150".as_ref(),
        ],
        &json,
    );
    assert_eq!(c.search.path, SearchPath::Hierarchical);
    assert!(
        c.search.why.contains("more than the direct limit"),
        "{}",
        c.search.why
    );
    assert_eq!(c.search.chunks.len(), 4);
    // The chunks tile the capture; the segments tile it too (checked by load).
    let ends: Vec<(usize, usize)> = c
        .search
        .chunks
        .iter()
        .map(|k| (k.start_frame, k.end_frame))
        .collect();
    assert_eq!(ends[0].0, 0);
    assert_eq!(ends[3].1, c.captures[0].frames);
    let scores = eval::score(
        &c.frame_classes(),
        &Labels::load(&labels).unwrap(),
        1.0 / 30.0,
    )
    .unwrap();
    assert!(
        scores.strict.purity >= 0.8,
        "purity {:.3}",
        scores.strict.purity
    );
    let short = classify(
        &[
            common::sample().as_os_str(),
            "--k".as_ref(),
            "4".as_ref(),
            "--generations".as_ref(),
            "40".as_ref(),
        ],
        &tmp.path().join("short.json"),
    );
    assert_eq!(short.search.path, SearchPath::Direct);
    assert!(short.search.chunks.is_empty());
}

#[test]
fn ctrl_c_ends_a_run_at_once_and_writes_no_result() {
    let tmp = common::scratch("library-ctrl-c");
    let (long, _) = synthetic(tmp.path(), "long", 11, 240.0);
    let json = tmp.path().join("never.json");
    let mut child = bin()
        .arg("classify")
        .arg(&long)
        .args(["--quiet", "--json"])
        .arg(&json)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let sent = std::time::Instant::now();
    let mut ended = None;
    while sent.elapsed() < std::time::Duration::from_secs(10) {
        if let Some(s) = child.try_wait().unwrap() {
            ended = Some((s, sent.elapsed()));
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // (How soon is measured by benches/scale.sh, not asserted here.)
    let Some((status, _after)) = ended else {
        let _ = child.kill();
        let _ = child.wait();
        panic!("the run went on for 10 s after Ctrl+C");
    };
    assert!(!status.success());
    assert!(!json.exists());
    // Nothing half-written either: only the capture and its labels are there.
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

/// A 30 s synthetic capture in memory, named `sSEED.bvh`.
fn synthetic_capture(seed: u64) -> repertoire::run::Capture {
    repertoire::run::Capture {
        path: PathBuf::from(format!("s{seed}.bvh")),
        motion: std::sync::Arc::new(
            synth::generate(&synth::SynthParams {
                seed,
                fps: 30.0,
                duration_secs: 30.0,
            })
            .unwrap()
            .motion,
        ),
    }
}

#[test]
fn a_stop_in_the_first_chunk_keeps_the_classes_so_far_even_with_a_large_k() {
    use repertoire::run::{self, Control, Report, RunSettings, Stage};
    let captures = [synthetic_capture(12), synthetic_capture(13)];
    let settings = RunSettings {
        k: Some(9),
        generations: 200,
        ..RunSettings::default()
    };
    // Stop at the first chunk's tenth generation: its search keeps the K it got to.
    let mut generations = 0;
    let mut merge_said = false;
    let outcome = run::classify(&captures, &settings, &mut |r: Report| match r {
        Report::Generation(_) => {
            generations += 1;
            if generations >= 10 {
                Control::Stop
            } else {
                Control::Continue
            }
        }
        Report::Stage(Stage::Merge) => {
            merge_said = true;
            Control::Continue
        }
        _ => Control::Continue,
    })
    .unwrap();
    assert!(outcome.stopped);
    let c = outcome.classification.unwrap();
    assert_eq!(c.stop_reason, repertoire::report::StopReason::Stopped);
    assert!(c.k < 9, "K = {}", c.k);
    // The first chunk's classes are kept. The second chunk, searched beside it when the machine
    // has the threads, keeps what it had found by then, if anything; without it, the second
    // capture has no classes.
    assert!(c.segments.iter().any(|s| s.capture == 0));
    assert_eq!(
        c.is_complete(),
        c.segments.iter().any(|s| s.capture == 1),
        "{:?}",
        c.search
    );
    assert_eq!(c.check_segments(), Ok(()));
    assert!(merge_said);
}

/// Chunks searched side by side (two threads, so two chunks at once) report as if one ran after
/// another, every generation under its own chunk's stage, and give the classes the one-thread
/// run gives, where they run one at a time.
#[test]
fn chunks_searched_side_by_side_report_in_order_and_give_the_one_at_a_time_classes() {
    use repertoire::run::{self, Control, Report, RunSettings, Stage};
    let captures = [
        synthetic_capture(21),
        synthetic_capture(22),
        synthetic_capture(23),
    ];
    let settings = RunSettings {
        k_range: Some((2, 4)),
        population: 20,
        elites: 2,
        generations: 30,
        ..RunSettings::default()
    };
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut stages = Vec::new();
        let mut misplaced = Vec::new();
        let mut bests = 0;
        // The generations reported of each GA run, by chunk, K and run.
        let mut curves = std::collections::BTreeMap::<_, Vec<usize>>::new();
        let outcome = pool
            .install(|| {
                run::classify(&captures, &settings, &mut |r: Report| {
                    match r {
                        Report::Stage(s) => stages.push(s),
                        Report::Generation(p) if Some(&p.stage) != stages.last() => {
                            misplaced.push((p.stage, stages.last().copied()))
                        }
                        Report::Generation(p) => {
                            let key = (format!("{:?}", p.stage), p.k, p.run);
                            curves.entry(key).or_default().push(p.report.generation);
                        }
                        Report::Best(_) => bests += 1,
                        _ => {}
                    }
                    Control::Continue
                })
            })
            .unwrap();
        assert!(misplaced.is_empty(), "{threads} threads: {misplaced:?}");
        stages.dedup();
        let chunks: Vec<Stage> = (0..3).map(|index| Stage::Chunk { index, of: 3 }).collect();
        assert_eq!(stages[..3], chunks[..], "{threads} threads");
        assert_eq!(stages[3..], [Stage::Merge], "{threads} threads");
        assert!(bests >= 1, "{threads} threads: no best between the chunks");
        assert!(!outcome.stopped);
        let c = outcome.classification.unwrap();
        assert_eq!(c.check_segments(), Ok(()));
        assert!(c.is_complete());
        (facts(&c), curves)
    };
    let (alone, every_run) = in_pool(1);
    let (beside, curves) = in_pool(2);
    assert_eq!(beside, alone);
    // A chunk that searched beside the lead reports, when its turn comes, the whole of the GA
    // run it is in (earlier runs of its sweep are not passed on): each run reported is reported
    // from its first generation, as one chunk at a time reports it.
    for (run, generations) in &curves {
        assert_eq!(Some(generations), every_run.get(run), "{run:?}");
    }
}
