//! Authoring on real captures: a capture exported as one untouched clip gives back its channel
//! values; medoid sequences join without a pop (no joint turns faster across a junction than
//! inside the clips); `repertoire author` writes the same motion, refuses bad input without
//! leaving a file; authored files read back in a second, independent BVH reader.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use repertoire::authoring::build::{self, max_angular_speed};
use repertoire::authoring::timeline::{Clip, Edit, Timeline};
use repertoire::authoring::{medoid_sequence, timeline};
use repertoire::motion::rotation::rotation_angle_between;
use repertoire::motion::{Motion, bvh};
use repertoire::report::Classification;
use repertoire::run::{self, Capture, Control, RunSettings};

/// A quick classification of a capture at K = `k` (few generations: the test is about joining,
/// not about the classes).
fn classify(motion: &Motion, path: &Path, k: usize) -> Classification {
    let settings = RunSettings {
        k: Some(k),
        generations: 40,
        population: 40,
        elites: 4,
        seed: 3,
        ..Default::default()
    };
    let captures = [Capture {
        path: path.to_path_buf(),
        motion: Arc::new(motion.clone()),
    }];
    run::classify(&captures, &settings, &mut |_| Control::Continue)
        .unwrap()
        .classification
        .unwrap()
}

/// A timeline of the whole capture as one clip, untouched.
fn untouched_clip(source: &Motion) -> Timeline {
    let mut t = Timeline::default();
    t.apply(&Edit::Insert {
        at: 0,
        clip: Clip::of_segment(0, 0, 0, source.len_frames()),
    })
    .unwrap();
    t
}

fn max_rotation_error_deg(a: &Motion, b: &Motion) -> f64 {
    assert_eq!(a.len_frames(), b.len_frames());
    let mut worst: f64 = 0.0;
    for (pa, pb) in a.poses().iter().zip(b.poses()) {
        for (qa, qb) in pa.rotations.iter().zip(&pb.rotations) {
            worst = worst.max(rotation_angle_between(*qa, *qb).to_degrees());
        }
        for (ta, tb) in pa.translations.iter().zip(&pb.translations) {
            assert!((*ta - *tb).abs().max_element() < 1e-4);
        }
    }
    worst
}

#[test]
fn a_capture_exported_as_one_untouched_clip_gives_back_its_channels() {
    let path = common::data(common::CMU_86_01);
    let source = bvh::load(&path).unwrap().motion;
    let t = untouched_clip(&source);
    let built = build::build(&source, &t).unwrap();
    let tmp = common::scratch("authoring-untouched");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("86_01-authored.bvh");
    bvh::save(&built, &out).unwrap();
    let back = bvh::load(&out).unwrap().motion;
    // Same hierarchy, channel order and frame time.
    assert_eq!(back.skeleton(), source.skeleton());
    assert_eq!(back.frame_time_secs(), source.frame_time_secs());
    let error = max_rotation_error_deg(&source, &back);
    assert!(error < 1e-4, "{error} degrees");
    tmp.close().unwrap();
}

/// The largest angular speed across each junction (from the frame before its blend window to the
/// frame after it)
/// against the largest inside the two plays it joins: a pop is a junction faster than both.
/// Every junction the builder calls within its limit must be; returns how many it does not.
fn check_junctions(source: &Motion, c: &Classification, ids: &[usize], blend_secs: f64) -> usize {
    let t = medoid_sequence(c, ids, blend_secs).unwrap();
    let joins = build::junctions(source, &t);
    let built = build::build(source, &t).unwrap();
    let blends = build::junction_blends(source, &t);
    assert_eq!(built.len_frames(), t.len_frames_with(&blends));
    let inside: Vec<f64> = t
        .plays()
        .iter()
        .map(|p| max_angular_speed(source, p.start_frame..p.end_frame))
        .collect();
    let mut at = 0;
    let mut over = 0;
    for (i, play) in t.plays().iter().enumerate() {
        let start = at - blends[i];
        if i > 0 {
            // Frame to frame from the one before the window to the one after it.
            let across = max_angular_speed(&built, start..at + 1);
            let joined = inside[i - 1].max(inside[i]);
            let what = format!(
                "junction {i} (classes {} to {}, blend {blend_secs} s): {across:.2} rad/s \
                 across, {joined:.2} rad/s at most inside the two clips it joins",
                ids[i - 1],
                ids[i]
            );
            // The builder's own verdict agrees with the motion it built.
            assert_eq!(joins[i].within_limit, across <= joined + 1e-9, "{what}");
            if !joins[i].within_limit {
                eprintln!("{what}: no window keeps it within, marked");
                over += 1;
            }
        }
        at = start + play.len_frames();
    }
    over
}

#[test]
fn medoid_sequences_join_without_a_pop_or_say_so() {
    let (mut junctions, mut over) = (0, 0);
    for (path, k) in [(common::sample(), 6), (common::data(common::CMU_86_01), 5)] {
        let source = bvh::load(&path).unwrap().motion;
        let c = classify(&source, &path, k);
        let all: Vec<usize> = (0..c.classes.len()).collect();
        let mut back_and_forth = all.clone();
        back_and_forth.extend(all.iter().rev());
        for blend in [timeline::DEFAULT_BLEND_SECS, 0.5] {
            over += check_junctions(&source, &c, &back_and_forth, blend);
            junctions += back_and_forth.len() - 1;
        }
    }
    // Each class to the next, back, and each to itself once: nearly all find a smooth window.
    eprintln!("{over} of {junctions} junctions marked as faster than their clips");
    assert!(over * 10 <= junctions, "{over} of {junctions}");
}

#[test]
fn the_author_command_writes_the_sequence_and_refuses_bad_input() {
    let tmp = common::scratch("authoring-cli");
    let dir = tmp.path().to_path_buf();
    let capture = common::sample();
    let source = bvh::load(&capture).unwrap().motion;
    let c = classify(&source, &capture, 4);
    let result = dir.join("result.json");
    std::fs::write(&result, serde_json::to_string(&c).unwrap()).unwrap();
    let out = dir.join("out.bvh");
    let bin = env!("CARGO_BIN_EXE_repertoire");
    let run = |sequence: &str, out: &Path| {
        Command::new(bin)
            .arg("author")
            .arg(&capture)
            .arg("--result")
            .arg(&result)
            .args(["--sequence", sequence, "--blend-secs", "0.25", "--out"])
            .arg(out)
            .output()
            .unwrap()
    };
    let ok = run("2,0,0,1", &out);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let written = bvh::load(&out).unwrap().motion;
    let expected =
        build::build(&source, &medoid_sequence(&c, &[2, 0, 0, 1], 0.25).unwrap()).unwrap();
    assert_eq!(written.len_frames(), expected.len_frames());
    assert!(max_rotation_error_deg(&expected, &written) < 1e-4);

    // An unknown class: a message naming it, and no file.
    let bad = dir.join("bad.bvh");
    let refused = run("1,9", &bad);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("class 9") && stderr.contains("result.json"),
        "{stderr}"
    );
    assert!(!bad.exists());
    // An existing file is not clobbered by a failed export.
    std::fs::write(&bad, "keep me").unwrap();
    assert!(!run("7", &bad).status.success());
    assert_eq!(std::fs::read_to_string(&bad).unwrap(), "keep me");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    tmp.close().unwrap();
}

#[test]
#[ignore = "needs the PyPI `bvh` package: run with `bash .ci/test`"]
fn authored_files_read_back_in_python_bvh() {
    let python = PathBuf::from(
        std::env::var_os("REPERTOIRE_PYTHON").expect("REPERTOIRE_PYTHON: run with bash .ci/test"),
    );
    let tmp = common::scratch("authoring-python");
    let dir = tmp.path().to_path_buf();
    let script = common::root().join("tests/support/compare_bvh.py");
    // The untouched clip against its source, channel by channel.
    let path = common::data(common::CMU_86_01);
    let source = bvh::load(&path).unwrap().motion;
    let t = untouched_clip(&source);
    let untouched = dir.join("untouched.bvh");
    bvh::save(&build::build(&source, &t).unwrap(), &untouched).unwrap();
    let compared = Command::new(&python)
        .arg(&script)
        .arg(&path)
        .arg(&untouched)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&compared.stdout);
    assert!(compared.status.success(), "{stdout}");

    // A blended sequence: the second reader sees its hierarchy, frames and frame time.
    let c = classify(&source, &path, 5);
    let t = medoid_sequence(&c, &[0, 1, 2, 1, 0], 0.25).unwrap();
    let authored = build::build(&source, &t).unwrap();
    let seq = dir.join("sequence.bvh");
    bvh::save(&authored, &seq).unwrap();
    let probe = Command::new(&python)
        .arg("-c")
        .arg(
            "import sys; from bvh import Bvh; b = Bvh(open(sys.argv[1]).read()); \
             print(b.nframes, len(b.get_joints_names()), b.frame_time)",
        )
        .arg(&seq)
        .output()
        .unwrap();
    let line = String::from_utf8_lossy(&probe.stdout);
    assert!(
        probe.status.success(),
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let fields: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(fields[0].parse::<usize>().unwrap(), authored.len_frames());
    assert_eq!(
        fields[1].parse::<usize>().unwrap(),
        authored.skeleton().len()
    );
    assert!((fields[2].parse::<f64>().unwrap() - authored.frame_time_secs()).abs() < 1e-9);
    tmp.close().unwrap();
}

/// Clips of two performers (CMU subjects 86 and 14: one joint hierarchy, other bone lengths) join
/// on the first one's skeleton, the second one's root travel and height scaled by the ratio of
/// their leg lengths; the export reads back with that skeleton.
#[test]
fn clips_of_two_performers_join_at_the_first_ones_scale() {
    use repertoire::analysis::features::leg_length;
    let first = bvh::load(&common::data(common::CMU_86_01)).unwrap().motion;
    let second = bvh::load(&common::data("cmu_exercise/14_14.bvh"))
        .unwrap()
        .motion;
    assert_eq!(
        first.skeleton().hierarchy_difference(second.skeleton()),
        None
    );
    let leg = |m: &Motion| leg_length(m.skeleton(), &m.poses()[0]);
    let ratio = leg(&first) / leg(&second);
    assert!((ratio - 1.0).abs() > 0.02, "the two legs are {ratio} apart");
    let mut t = Timeline::default();
    for (at, capture) in [0, 1].into_iter().enumerate() {
        let clip = Clip::of_segment(0, 0, 600, 1200).in_capture(capture);
        t.apply(&Edit::Insert { at, clip }).unwrap();
    }
    let built = build::build_from(&[&first, &second], &t).unwrap();
    assert_eq!(built.skeleton(), first.skeleton());
    let blend = build::junctions_from(&[&first, &second], &t)[1].frames;
    assert!(blend > 0);
    // After the junction's window, the second clip's frames as built.
    let at = 600 - blend;
    let ground = |v: glam::DVec3| glam::DVec2::new(v.x, v.z).length();
    for k in blend + 1..600 {
        let built_step =
            built.poses()[at + k].translations[0] - built.poses()[at + k - 1].translations[0];
        let source_step =
            second.poses()[600 + k].translations[0] - second.poses()[600 + k - 1].translations[0];
        assert!(
            (ground(built_step) - ratio * ground(source_step)).abs() < 1e-6,
            "frame {k}: a step of {} for {} in the source",
            ground(built_step),
            ground(source_step)
        );
        let height = built.poses()[at + k].translations[0].y;
        assert!((height - ratio * second.poses()[600 + k].translations[0].y).abs() < 1e-6);
    }
    let tmp = common::scratch("authoring-two-performers");
    let out = tmp.path().join("two.bvh");
    bvh::save(&built, &out).unwrap();
    let back = bvh::load(&out).unwrap().motion;
    assert_eq!(back.skeleton(), first.skeleton());
    assert_eq!(back.len_frames(), built.len_frames());
    tmp.close().unwrap();
}
