//! A seeded mutation test of the loader and a short classify (issue 11, section 6).
//!
//! The header and the first frames of every CMU capture in `tests/data` and of the bundled
//! sample are mutated from a fixed seed ([`SEED`]; case `i` uses `SEED + i`): bytes flipped,
//! deleted, inserted (control bytes, invalid UTF-8, a BOM), lines deleted, duplicated, swapped
//! and spliced, numbers replaced by huge, tiny, NaN, infinite, negative or overlong ones,
//! keywords dropped or doubled, the file truncated, CRLF and tabs, a block moved. Each case goes
//! through `bvh::parse`, and when it loads, through a write and a read back and a short
//! `run::classify`.
//!
//! A case passes when it is a clean error (an `Err`, no panic) or a load whose write reads back
//! and whose classify ends with a result or a clean error, all within [`WATCHDOG`]. A panic or a
//! case over the watchdog fails the test naming its seed and mutations.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::sync::Arc;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use repertoire::motion::bvh;
use repertoire::run::{self, Capture, Control, RunSettings};

/// The seed of case 0; case `i` is made from `SEED + i`.
const SEED: u64 = 0x5EED_0011;
/// Mutated files, spread evenly over the bases (`REPERTOIRE_MUTATION_CASES` sets another count
/// for a longer hunt).
const CASES: usize = 4000;
/// The longest a case may take.
const WATCHDOG: Duration = Duration::from_secs(10);
/// Frames kept from each base capture.
const FRAMES: usize = 60;

/// The header and the first [`FRAMES`] rows of `text`, with `Frames:` saying so.
fn head(text: &str) -> String {
    let mut out = String::new();
    let mut rows = None;
    for line in text.lines() {
        if let Some(r) = rows.as_mut() {
            if *r == FRAMES {
                break;
            }
            *r += 1;
        } else if line.starts_with("Frame Time") {
            rows = Some(0);
        }
        if line.starts_with("Frames:") {
            out.push_str(&format!("Frames: {FRAMES}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// The base files: every CMU capture and the bundled sample, cut short.
fn bases() -> Vec<(String, Vec<u8>)> {
    let mut paths = vec![common::sample()];
    for rel in [
        "cmu86/86_01.bvh",
        "cmu_exercise/13_29.bvh",
        "cmu_exercise/13_30.bvh",
        "cmu_exercise/14_14.bvh",
        "unlabelled/cmu_01_01_cgspeed.bvh",
        "unlabelled/cmu_01_03_cgspeed.bvh",
    ] {
        paths.push(common::data(rel));
    }
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, head(&text).into_bytes())
        })
        .collect()
}

/// Replacements for a number: huge, tiny, non-finite, negative, overlong, malformed.
const NUMBERS: &[&str] = &[
    "1e39",
    "-1e39",
    "3.4e38",
    "1e308",
    "1e-300",
    "1e-62",
    "1e9",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0",
    "18446744073709551616",
    "4294967296",
    "99999999999",
    "0.00000000000000000000000000000000000000000000000000000000000000000000001",
    "123456789012345678901234567890123456789012345678901234567890123456789",
    ".",
    "1e",
    "+-1",
    "0x10",
    "1,5",
    "",
];

/// Keywords dropped or doubled.
const KEYWORDS: &[&str] = &[
    "HIERARCHY",
    "ROOT",
    "JOINT",
    "End",
    "Site",
    "{",
    "}",
    "OFFSET",
    "CHANNELS",
    "MOTION",
    "Frames:",
    "Frame",
    "Time:",
    "Xrotation",
    "Yposition",
];

/// Bytes inserted: controls, a bidi override, invalid UTF-8, a BOM, separators.
const INSERTS: &[&[u8]] = &[
    b"\x1b]0;title\x07",
    b"\x1b[2J",
    b"\0",
    b"\x7f",
    "\u{202e}".as_bytes(),
    "\u{85}".as_bytes(),
    "\u{a0}".as_bytes(),
    b"\xff",
    b"\xc3",
    "\u{feff}".as_bytes(),
    b"\r",
    b"\t",
    b":",
    b" ",
    b"\n",
    b"{",
    b"}",
];

/// The lines of `bytes`, each with its `\n`.
fn lines(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes
        .split_inclusive(|&b| b == b'\n')
        .map(<[u8]>::to_vec)
        .collect()
}

/// The spans (start, end) of the whitespace-separated words of `bytes`.
fn words(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &b) in bytes.iter().enumerate() {
        let space = b.is_ascii_whitespace();
        match (start, space) {
            (None, false) => start = Some(i),
            (Some(s), true) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, bytes.len()));
    }
    out
}

/// Applies one random mutation to `bytes`, returning its name.
fn mutate(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..4) {
        0 => mutate_bytes(bytes, rng),
        1 => mutate_lines(bytes, rng),
        _ => mutate_words(bytes, rng),
    }
}

/// Byte-level damage: a flipped bit, deleted or inserted bytes, a cut, CRLF, tabs.
fn mutate_bytes(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    let len = bytes.len().max(1);
    match rng.random_range(0..6) {
        0 => {
            let at = rng.random_range(0..len).min(bytes.len().saturating_sub(1));
            if let Some(b) = bytes.get_mut(at) {
                *b ^= 1 << rng.random_range(0..8);
            }
            format!("flip a bit of byte {at}")
        }
        1 => {
            let at = rng.random_range(0..len).min(bytes.len());
            let n = rng.random_range(1..=16).min(bytes.len() - at);
            bytes.drain(at..at + n);
            format!("delete {n} bytes at {at}")
        }
        2 => {
            let at = rng.random_range(0..=bytes.len());
            let ins = INSERTS[rng.random_range(0..INSERTS.len())];
            bytes.splice(at..at, ins.iter().copied());
            format!("insert {ins:?} at {at}")
        }
        3 => {
            let at = rng.random_range(0..=bytes.len());
            bytes.truncate(at);
            format!("truncate at {at}")
        }
        4 => {
            let crlf: Vec<u8> = bytes
                .iter()
                .flat_map(|&b| {
                    if b == b'\n' {
                        vec![b'\r', b'\n']
                    } else {
                        vec![b]
                    }
                })
                .collect();
            *bytes = crlf;
            "CRLF".into()
        }
        _ => {
            for b in bytes.iter_mut() {
                if *b == b' ' && rng.random_bool(0.5) {
                    *b = b'\t';
                }
            }
            "tabs for spaces".into()
        }
    }
}

/// Line-level damage: a line deleted, duplicated or swapped, a block moved.
fn mutate_lines(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..4) {
        0 => {
            let mut ls = lines(bytes);
            if ls.is_empty() {
                return "no line".into();
            }
            let i = rng.random_range(0..ls.len());
            ls.remove(i);
            *bytes = ls.concat();
            format!("delete line {}", i + 1)
        }
        1 => {
            let mut ls = lines(bytes);
            if ls.is_empty() {
                return "no line".into();
            }
            let i = rng.random_range(0..ls.len());
            let times = if rng.random_bool(0.2) { 50 } else { 1 };
            for _ in 0..times {
                ls.insert(i, ls[i].clone());
            }
            *bytes = ls.concat();
            format!("duplicate line {} x{times}", i + 1)
        }
        2 => {
            let mut ls = lines(bytes);
            if ls.len() < 2 {
                return "no lines".into();
            }
            let (a, b) = (rng.random_range(0..ls.len()), rng.random_range(0..ls.len()));
            ls.swap(a, b);
            *bytes = ls.concat();
            format!("swap lines {} and {}", a + 1, b + 1)
        }
        _ => {
            // Splice: a run of lines moved elsewhere (a block out of place).
            let mut ls = lines(bytes);
            if ls.len() < 4 {
                return "no lines".into();
            }
            let from = rng.random_range(0..ls.len() - 1);
            let n = rng.random_range(1..=8).min(ls.len() - from);
            let run: Vec<_> = ls.drain(from..from + n).collect();
            let to = rng.random_range(0..=ls.len());
            ls.splice(to..to, run);
            *bytes = ls.concat();
            format!("move lines {}..{} to {}", from + 1, from + n, to + 1)
        }
    }
}

/// Word-level damage: numbers, keywords, joint names, the MOTION header.
fn mutate_words(bytes: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..4) {
        0 => {
            let ws = words(bytes);
            let numeric: Vec<_> = ws
                .into_iter()
                .filter(|&(s, e)| {
                    bytes[s..e]
                        .iter()
                        .all(|b| b.is_ascii_digit() || b"+-.eE".contains(b))
                })
                .collect();
            if numeric.is_empty() {
                return "no number to replace".into();
            }
            let (s, e) = numeric[rng.random_range(0..numeric.len())];
            let with = NUMBERS[rng.random_range(0..NUMBERS.len())];
            bytes.splice(s..e, with.bytes());
            format!("number at {s} -> {with:?}")
        }
        1 => {
            let ws = words(bytes);
            let kw = KEYWORDS[rng.random_range(0..KEYWORDS.len())];
            let hits: Vec<_> = ws
                .into_iter()
                .filter(|&(s, e)| &bytes[s..e] == kw.as_bytes())
                .collect();
            if hits.is_empty() {
                return format!("no {kw}");
            }
            let (s, e) = hits[rng.random_range(0..hits.len())];
            if rng.random_bool(0.5) {
                bytes.drain(s..e);
                format!("drop {kw} at {s}")
            } else {
                let doubled = format!("{kw} {kw}");
                bytes.splice(s..e, doubled.bytes());
                format!("double {kw} at {s}")
            }
        }
        2 => {
            // A control or formatting character inside a joint name.
            let text = String::from_utf8_lossy(bytes).into_owned();
            let Some(at) = text.find("JOINT ") else {
                return "no JOINT".into();
            };
            let ins = INSERTS[rng.random_range(0..5)];
            let at = at + 7;
            bytes.splice(at..at, ins.iter().copied());
            format!("insert {ins:?} into a joint name at {at}")
        }
        _ => {
            // Frames or Frame Time replaced with a hostile value.
            let text = String::from_utf8_lossy(bytes).into_owned();
            let key = if rng.random_bool(0.5) {
                "Frames: "
            } else {
                "Frame Time: "
            };
            let Some(at) = text.find(key) else {
                return format!("no {key}");
            };
            let start = at + key.len();
            let end = text[start..].find('\n').map_or(text.len(), |e| start + e);
            let with = NUMBERS[rng.random_range(0..NUMBERS.len())];
            bytes.splice(start..end, with.bytes());
            format!("{key}-> {with:?}")
        }
    }
}

/// What one case came to.
enum Outcome {
    /// The loader refused it.
    Refused,
    /// It loaded and classified, or loaded and the run refused it cleanly.
    Loaded { classified: bool },
}

/// Tiny settings: one K, a small population, a few generations.
fn tiny() -> RunSettings {
    RunSettings {
        k: Some(2),
        population: 6,
        elites: 1,
        generations: 3,
        patience: 0,
        cut_every_secs: Some(0.05),
        ..RunSettings::default()
    }
}

/// One case: parse, and when it loads, write and read back, then classify.
fn run_case(bytes: &[u8]) -> Result<Outcome, String> {
    let loaded = match bvh::parse(bytes, "m.bvh") {
        Err(e) => {
            let shown = e.to_string();
            if shown.chars().any(repertoire::files::is_unprintable) {
                return Err(format!("the error prints a control character: {shown:?}"));
            }
            return Ok(Outcome::Refused);
        }
        Ok(l) => l,
    };
    let motion = loaded.motion;
    let mut out = Vec::new();
    match bvh::write(&motion, &mut out) {
        Ok(()) => {
            let back = bvh::parse(&out, "back.bvh")
                .map_err(|e| format!("loaded, but its export does not read back: {e}"))?;
            if back.motion.len_frames() != motion.len_frames()
                || back.motion.skeleton().len() != motion.skeleton().len()
            {
                return Err("the export reads back with other frames or joints".into());
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => {}
        Err(e) => return Err(format!("the export failed: {e}")),
    }
    let captures = [Capture {
        path: "m.bvh".into(),
        motion: Arc::new(motion),
    }];
    let classified = match run::classify(&captures, &tiny(), &mut |_| Control::Continue) {
        Ok(o) => {
            if let Some(c) = &o.classification {
                c.check_finite()?;
                let json = serde_json::to_string(c).map_err(|e| e.to_string())?;
                repertoire::report::Classification::parse(&json, "r.json")
                    .map_err(|e| format!("the result does not read back: {e}"))?;
            }
            true
        }
        Err(_) => false,
    };
    Ok(Outcome::Loaded { classified })
}

#[test]
fn mutated_captures_load_or_fail_cleanly() {
    let started = Instant::now();
    let cases = std::env::var("REPERTOIRE_MUTATION_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(CASES);
    let bases = bases();
    let (mut refused, mut loaded, mut classified) = (0usize, 0usize, 0usize);
    let mut slowest = (Duration::ZERO, 0u64, String::new());
    let mut failures = Vec::new();
    for i in 0..cases {
        let seed = SEED + i as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (name, base) = &bases[i % bases.len()];
        let mut bytes = base.clone();
        let n = rng.random_range(1..=3);
        let applied: Vec<String> = (0..n).map(|_| mutate(&mut bytes, &mut rng)).collect();
        let what = format!("case {i} (seed {seed:#x}, {name}): {}", applied.join("; "));
        let (tx, rx) = mpsc::channel();
        let case_started = Instant::now();
        std::thread::Builder::new()
            .name(format!("mutation-{i}"))
            .spawn(move || {
                let outcome = std::panic::catch_unwind(|| run_case(&bytes));
                let _ = tx.send(outcome);
            })
            .unwrap();
        let outcome = match rx.recv_timeout(WATCHDOG) {
            Ok(o) => o,
            Err(_) => panic!("{what}: no outcome within {WATCHDOG:?}"),
        };
        let took = case_started.elapsed();
        if took > slowest.0 {
            slowest = (took, seed, what.clone());
        }
        match outcome {
            Ok(Ok(Outcome::Refused)) => refused += 1,
            Ok(Ok(Outcome::Loaded { classified: c })) => {
                loaded += 1;
                classified += usize::from(c);
            }
            Ok(Err(problem)) => failures.push(format!("{what}: {problem}")),
            Err(_) => failures.push(format!("{what}: panicked")),
        }
    }
    eprintln!(
        "mutation: {cases} cases in {:.1} s: {refused} refused with an error, {loaded} loaded \
         ({classified} classified); slowest {:.3} s: {}",
        started.elapsed().as_secs_f64(),
        slowest.0.as_secs_f64(),
        slowest.2
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The mutator must exercise both sides, or the test checks less than it says.
    assert!(
        refused > cases / 20 && loaded > cases / 20,
        "{refused} refused, {loaded} loaded"
    );
}
