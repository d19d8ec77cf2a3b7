//! The loader against damaged files: small cuts of real captures mutated thousands of times with a
//! seeded RNG, plus targeted cases with the exact error expected.
//!
//! `parse` must never panic (each call runs under `catch_unwind`, and a panic fails the test with
//! its seed and iteration), and every error must name the file. Beyond that, bvh_anim itself must
//! never have panicked: a `LibraryPanic` means the validator let through something it should not.

// Test-only code: helpers outside `#[test]` functions may unwrap too.
#![allow(clippy::unwrap_used)]

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use repertoire::motion::bvh::{self, BvhError};

/// The header of a real capture (`rel` in the shared data) and its first `frames` rows, with
/// `Frames:` set to match.
fn cut(rel: &str, frames: usize) -> String {
    cut_file(&common::data(rel), frames)
}

/// [`cut`] of any file.
fn cut_file(path: &std::path::Path, frames: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let motion = lines.iter().position(|l| l.trim() == "MOTION").unwrap();
    let mut out: Vec<String> = lines[..=motion].iter().map(|l| (*l).to_owned()).collect();
    out.push(format!("Frames: {frames}"));
    out.push(lines[motion + 2].to_owned());
    out.extend(
        lines[motion + 3..motion + 3 + frames]
            .iter()
            .map(|l| (*l).to_owned()),
    );
    out.join("\n") + "\n"
}

const TOKENS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e999",
    "1e39",
    "-0.0.1",
    "4000000000",
    "18446744073709551616",
    "-1",
    "0",
    "-0",
    ".5",
    "1.2e-05",
    "",
    "{",
    "}",
    ":",
    "::",
    "ROOT",
    "JOINT",
    "End",
    "Site",
    "HIERARCHY",
    "MOTION",
    "CHANNELS",
    "OFFSET",
    "Frames:",
    "Frame",
    "Time:",
    "Xrotation",
    "Wrotation",
    "\u{a0}",
    "\u{feff}",
];

/// One random mutation of `bytes`.
fn mutate(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    let lines =
        |b: &[u8]| -> Vec<Vec<u8>> { b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect() };
    let join = |l: Vec<Vec<u8>>| -> Vec<u8> { l.join(&b'\n') };
    match rng.random_range(0..14) {
        0 => {
            let at = rng.random_range(0..=bytes.len());
            bytes.truncate(at);
        }
        1 => {
            let mut l = lines(bytes);
            let i = rng.random_range(0..l.len());
            l.remove(i);
            *bytes = join(l);
        }
        2 => {
            let mut l = lines(bytes);
            let i = rng.random_range(0..l.len());
            let copy = l[i].clone();
            let times = if rng.random_bool(0.9) {
                1
            } else {
                rng.random_range(2..50)
            };
            for _ in 0..times {
                l.insert(i, copy.clone());
            }
            *bytes = join(l);
        }
        3 => {
            let mut l = lines(bytes);
            let (i, j) = (rng.random_range(0..l.len()), rng.random_range(0..l.len()));
            l.swap(i, j);
            *bytes = join(l);
        }
        4 | 5 => {
            // Replace one whitespace-separated token.
            let starts: Vec<usize> = (0..bytes.len())
                .filter(|&i| {
                    !bytes[i].is_ascii_whitespace()
                        && (i == 0 || bytes[i - 1].is_ascii_whitespace())
                })
                .collect();
            if let Some(&start) = starts.get(rng.random_range(0..starts.len().max(1))) {
                let end = (start..bytes.len())
                    .find(|&i| bytes[i].is_ascii_whitespace())
                    .unwrap_or(bytes.len());
                let token = TOKENS[rng.random_range(0..TOKENS.len())];
                bytes.splice(start..end, token.bytes());
            }
        }
        6 => {
            let at = rng.random_range(0..=bytes.len());
            let bad: &[u8] = [
                &[0xFFu8][..],
                &[0xC3],
                &[0xE2, 0x82],
                &[0x80],
                &[0xF4, 0x90, 0x80, 0x80],
                &[0],
            ][rng.random_range(0..6)];
            bytes.splice(at..at, bad.iter().copied());
        }
        7 => {
            let mut l = lines(bytes);
            let i = rng.random_range(0..l.len());
            let n = rng.random_range(0..8);
            let names = [
                "Xrotation",
                "Yrotation",
                "Zrotation",
                "Xposition",
                "Yposition",
                "Zposition",
            ];
            let mut line = format!(
                "CHANNELS {}",
                [0usize, 1, 2, 3, 6, 7, 4000000000][rng.random_range(0..7)]
            );
            for _ in 0..n {
                line.push(' ');
                line.push_str(names[rng.random_range(0..names.len())]);
            }
            l[i] = line.into_bytes();
            *bytes = join(l);
        }
        8 => {
            let mut l = lines(bytes);
            let i = rng.random_range(0..l.len());
            let depth = if rng.random_bool(0.5) {
                rng.random_range(1..300)
            } else {
                rng.random_range(300..5000)
            };
            let close = rng.random_bool(0.5);
            let mut block = Vec::new();
            for d in 0..depth {
                block.push(format!("JOINT deep{d}").into_bytes());
                block.push(b"{".to_vec());
                block.push(b"OFFSET 0 1 0".to_vec());
                block.push(b"CHANNELS 3 Zrotation Xrotation Yrotation".to_vec());
            }
            if close {
                block.push(b"End Site".to_vec());
                block.push(b"{".to_vec());
                block.push(b"OFFSET 0 1 0".to_vec());
                block.push(b"}".to_vec());
                for _ in 0..depth {
                    block.push(b"}".to_vec());
                }
            }
            l.splice(i..i, block);
            *bytes = join(l);
        }
        9 => {
            let mut l = lines(bytes);
            if let Some(i) = l.iter().position(|x| x.starts_with(b"Frames")) {
                let count = [
                    "4000000000",
                    "18446744073709551615",
                    "18446744073709551616",
                    "0",
                    "-5",
                    "1",
                    "99999",
                ][rng.random_range(0..7)];
                let sep = if rng.random_bool(0.5) { ":\t" } else { ": " };
                l[i] = format!("Frames{sep}{count}").into_bytes();
            }
            *bytes = join(l);
        }
        10 => {
            let mut l = lines(bytes);
            if let Some(i) = l.iter().position(|x| x.starts_with(b"Frame Time")) {
                let t = [
                    "0", "-1", "nan", "inf", "1e999", ".0083333", "1e-300", "1e300", "5", "",
                ][rng.random_range(0..10)];
                l[i] = format!("Frame Time: {t}").into_bytes();
            }
            *bytes = join(l);
        }
        11 => {
            let at = rng.random_range(0..=bytes.len());
            let b: u8 = rng.random_range(0..=255);
            bytes.insert(at, b);
        }
        12 => {
            // CRLF line endings, or stray carriage returns.
            if rng.random_bool(0.5) {
                *bytes = join(
                    lines(bytes)
                        .into_iter()
                        .map(|mut x| {
                            x.push(b'\r');
                            x
                        })
                        .collect(),
                );
            } else {
                let at = rng.random_range(0..=bytes.len());
                bytes.insert(at, b'\r');
            }
        }
        _ => {
            // Drop a whole random span of lines (a header cut short, a hole in the motion).
            let mut l = lines(bytes);
            let i = rng.random_range(0..l.len());
            let j = rng.random_range(i..=l.len().min(i + 20));
            l.drain(i..j);
            *bytes = join(l);
        }
    }
}

#[derive(Default, Debug)]
struct Tally {
    ok: usize,
    ok_with_warnings: usize,
    errors: std::collections::BTreeMap<&'static str, usize>,
}

fn kind(e: &BvhError) -> &'static str {
    match e {
        BvhError::Io { .. } => "Io",
        BvhError::NotAFile { .. } => "NotAFile",
        BvhError::TooLarge { .. } => "TooLarge",
        BvhError::TooManyFrames { .. } => "TooManyFrames",
        BvhError::NotUtf8 { .. } => "NotUtf8",
        BvhError::Syntax { .. } => "Syntax",
        BvhError::ChannelCount { .. } => "ChannelCount",
        BvhError::BadChannels { .. } => "BadChannels",
        BvhError::TooDeep { .. } => "TooDeep",
        BvhError::TooManyJoints { .. } => "TooManyJoints",
        BvhError::BadFrameTime { .. } => "BadFrameTime",
        BvhError::BadValue { .. } => "BadValue",
        BvhError::RowLength { .. } => "RowLength",
        BvhError::Library { .. } => "Library",
        BvhError::LibraryPanic { .. } => "LibraryPanic",
        BvhError::Mismatch { .. } => "Mismatch",
        BvhError::Motion { .. } => "Motion",
    }
}

fn fuzz(base: &str, name: &str, seed: u64, iterations: usize) -> Tally {
    let mut tally = Tally::default();
    for iteration in 0..iterations {
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003).wrapping_add(iteration as u64));
        let mut bytes = base.as_bytes().to_vec();
        for _ in 0..rng.random_range(1..4) {
            mutate(&mut bytes, &mut rng);
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| bvh::parse(&bytes, name)));
        match outcome {
            Err(_) => panic!("parse panicked: {name}, seed {seed}, iteration {iteration}"),
            Ok(Ok(loaded)) => {
                if loaded.warnings.is_empty() {
                    tally.ok += 1;
                } else {
                    tally.ok_with_warnings += 1;
                    for w in &loaded.warnings {
                        assert!(w.contains(name), "seed {seed} iteration {iteration}: {w}");
                    }
                }
            }
            Ok(Err(e)) => {
                let message = e.to_string();
                assert!(
                    message.contains(name),
                    "seed {seed} iteration {iteration}: {message}"
                );
                assert!(
                    !matches!(e, BvhError::LibraryPanic { .. }),
                    "the validator let bvh_anim panic: seed {seed} iteration {iteration}: {message}\n{}",
                    String::from_utf8_lossy(&bytes)
                );
                if matches!(e, BvhError::Mismatch { .. }) {
                    eprintln!("mismatch: seed {seed} iteration {iteration}: {message}");
                }
                *tally.errors.entry(kind(&e)).or_default() += 1;
            }
        }
    }
    tally
}

/// Damages `base` (named `name`) 4,000 ways from `seed`; each must load or be an error naming
/// the file, and both must happen often.
fn damage(base: &str, name: &str, seed: u64) {
    assert_eq!(
        bvh::parse(base.as_bytes(), name)
            .unwrap()
            .motion
            .len_frames(),
        40
    );
    let tally = fuzz(base, name, seed, 4000);
    eprintln!("{name}: {tally:?}");
    assert!(tally.ok + tally.ok_with_warnings > 100, "{tally:?}");
    assert!(tally.errors.values().sum::<usize>() > 100, "{tally:?}");
}

#[test]
fn random_damage_never_panics_and_every_error_names_the_file() {
    damage(&cut(common::CMU_86_01, 40), "86_01_cut.bvh", 1);
}

#[test]
fn random_damage_to_six_channel_joints_never_panics() {
    let test = "random_damage_to_six_channel_joints_never_panics";
    if let Some(kick) = common::bandai(common::BANDAI_KICK, test) {
        damage(&cut_file(&kick, 40), "kick_cut.bvh", 2);
    }
}

fn small() -> String {
    cut(common::CMU_86_01, 3)
}

/// The 1-based number of the first line starting with `prefix`.
fn line_starting(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(prefix))
        .unwrap()
        + 1
}

fn replace_line(text: &str, n: usize, new: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[n - 1] = new;
    lines.join("\n") + "\n"
}

fn expect_err(bytes: &[u8]) -> BvhError {
    let e = bvh::parse(bytes, "case.bvh").expect_err("expected an error");
    assert!(e.to_string().starts_with("case.bvh"), "{e}");
    e
}

#[test]
fn empty_file_is_an_error() {
    let e = expect_err(b"");
    assert_eq!(e.line(), Some(1), "{e}");
}

#[test]
fn truncated_header_is_an_error() {
    let text = small();
    let at = text.find("JOINT Spine").unwrap();
    let e = expect_err(&text.as_bytes()[..at + 5]);
    assert!(e.line().is_some(), "{e}");
}

#[test]
fn a_huge_frames_count_with_three_rows_loads_with_a_warning() {
    let text = small();
    let n = line_starting(&text, "Frames");
    let started = std::time::Instant::now();
    let loaded = bvh::parse(
        replace_line(&text, n, "Frames: 4000000000").as_bytes(),
        "case.bvh",
    )
    .unwrap();
    assert_eq!(loaded.motion.len_frames(), 3);
    assert_eq!(loaded.warnings.len(), 1);
    assert!(
        loaded.warnings[0].starts_with(&format!("case.bvh:{n}: ")),
        "{:?}",
        loaded.warnings
    );
    // Not a timing assertion on the loader: only a guard against reserving 4e9 rows.
    assert!(started.elapsed().as_secs() < 10);
}

#[test]
fn zero_and_negative_frame_times_are_errors() {
    let text = small();
    let n = line_starting(&text, "Frame Time");
    for t in ["0", "-1", "-0.0333333", "0.0"] {
        let e = expect_err(replace_line(&text, n, &format!("Frame Time: {t}")).as_bytes());
        assert!(
            matches!(e, BvhError::BadFrameTime { line, .. } if line == n),
            "{t}: {e}"
        );
    }
}

#[test]
fn a_nan_value_is_an_error_naming_its_line() {
    let text = small();
    let n = line_starting(&text, "Frame Time") + 2;
    let mut values: Vec<&str> = text
        .lines()
        .nth(n - 1)
        .unwrap()
        .split_whitespace()
        .collect();
    values[0] = "nan";
    let row = values.join(" ");
    let e = expect_err(replace_line(&text, n, &row).as_bytes());
    assert!(
        matches!(e, BvhError::BadValue { line, index: 1, .. } if line == n),
        "{e}"
    );
    assert!(e.to_string().starts_with(&format!("case.bvh:{n}: ")), "{e}");
}

#[test]
fn a_wrong_channel_count_is_an_error_naming_its_line() {
    let text = small();
    let n = line_starting(&text, "CHANNELS");
    let e = expect_err(
        replace_line(
            &text,
            n,
            "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation",
        )
        .as_bytes(),
    );
    assert_eq!(
        e.to_string(),
        format!("case.bvh:{n}: CHANNELS says 6 but lists 5 names")
    );
}

#[test]
fn nesting_five_thousand_deep_is_an_error() {
    let text = small();
    let n = line_starting(&text, "JOINT");
    let mut deep = String::new();
    for d in 0..5000 {
        deep.push_str(&format!(
            "JOINT deep{d}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    deep.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    deep.push_str(&"}\n".repeat(5000));
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(n - 1, deep.trim_end());
    let e = expect_err((lines.join("\n") + "\n").as_bytes());
    assert!(matches!(e, BvhError::TooDeep { .. }), "{e}");
}

#[test]
fn non_utf8_is_an_error_naming_its_line() {
    let text = small();
    let n = line_starting(&text, "JOINT Spine");
    let offset: usize = text.lines().take(n - 1).map(|l| l.len() + 1).sum();
    let mut bytes = text.into_bytes();
    bytes.insert(offset + 4, 0xFE);
    let e = expect_err(&bytes);
    assert!(
        matches!(e, BvhError::NotUtf8 { line, column: 5, byte: 0xFE, .. } if line == n),
        "{e}"
    );
}

#[test]
fn a_capture_without_frames_is_an_error_naming_its_line() {
    let text = cut(common::CMU_86_01, 0);
    let n = line_starting(&text, "Frame Time");
    let e = expect_err(text.as_bytes());
    assert_eq!(e.line(), Some(n + 1), "{e}");
    assert!(e.to_string().contains("no complete frame"), "{e}");
    assert!(e.to_string().contains("has a skeleton"), "{e}");
    assert!(e.to_string().contains("but no motion"), "{e}");
}

#[test]
fn shapes_other_tools_write_load_and_classify_or_fail_cleanly() {
    use repertoire::run::{self, Capture, Control, RunSettings};
    let rows: String = (0..90)
        .map(|f| format!("0 {} 0 {} {} 0\n", f % 7, f * 2, f % 11))
        .collect();
    let lone = format!(
        "HIERARCHY\nROOT Prop\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\n\tEnd Site\n\t{{\n\t\tOFFSET 0 0 10\n\t}}\n}}\nMOTION\n\
         Frames: 90\nFrame Time: 0.0333333\n{rows}"
    );
    let motion = bvh::parse(lone.as_bytes(), "prop.bvh").unwrap().motion;
    assert_eq!(motion.skeleton().len(), 1);
    let captures = [Capture {
        path: "prop.bvh".into(),
        motion: std::sync::Arc::new(motion),
    }];
    let settings = RunSettings {
        k: Some(2),
        population: 6,
        elites: 1,
        generations: 3,
        ..RunSettings::default()
    };
    // A prop alone has no legs to measure: a clean error or a result, never a panic.
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        run::classify(&captures, &settings, &mut |_| Control::Continue).map(|_| ())
    }));
    assert!(outcome.is_ok(), "classify panicked on a one-joint skeleton");
}

#[test]
fn a_one_frame_capture_is_too_short_to_classify() {
    use repertoire::run::{self, Capture, Control, RunSettings};
    let text = cut(common::CMU_86_01, 1);
    let motion = bvh::parse(text.as_bytes(), "one.bvh").unwrap().motion;
    assert_eq!(motion.len_frames(), 1);
    let captures = [Capture {
        path: "one.bvh".into(),
        motion: std::sync::Arc::new(motion),
    }];
    for settings in [
        RunSettings::default(),
        RunSettings {
            k: Some(3),
            ..RunSettings::default()
        },
    ] {
        let e = run::classify(&captures, &settings, &mut |_| Control::Continue).unwrap_err();
        let shown = e.to_string();
        assert!(shown.contains("too short to classify"), "{shown}");
        assert!(shown.contains("1 analysis frame(s)"), "{shown}");
        assert!(!shown.contains("closer cuts"), "{shown}");
    }
}
