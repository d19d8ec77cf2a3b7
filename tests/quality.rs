//! The default mode's quality on real captures, against their ground-truth labels, with the
//! settings a user gets when giving no options (seed 1), run through `run::classify` as the app
//! and the command line run it. These are the quality issue's targets, so a change that makes the
//! default mode find worse classes fails here, not only in `benches/quality.sh`.
//!
//! Each test runs whole searches on real captures, together about 20 s on two cores, the slowest
//! binary of the suite: they are ignored by a plain `cargo test` and run by `.ci/test`
//! (`--include-ignored`).

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::sync::Arc;

use repertoire::analysis::sweep::KSelection;
use repertoire::eval::{self, Labels, Scores};
use repertoire::motion::bvh;
use repertoire::report::Classification;
use repertoire::run::{self, Capture, Control, Mode, RunSettings};

/// Classifies `{rel}.bvh` of the shared data with `settings` through the one entry point the
/// app's worker and the command line use, and scores the result against its labels.
fn classify_and_score(rel: &str, settings: &RunSettings) -> (Classification, Scores) {
    let path = common::data(&format!("{rel}.bvh"));
    let motion = Arc::new(bvh::load(&path).unwrap().motion);
    let captures = [Capture {
        path,
        motion: motion.clone(),
    }];
    let outcome = run::classify(&captures, settings, &mut |_| Control::Continue).unwrap();
    assert!(!outcome.stopped);
    let c = outcome.classification.unwrap();
    let labels = Labels::load(common::data(&format!("{rel}.labels.csv"))).unwrap();
    let scores = eval::score(&c.frame_classes(), &labels, motion.frame_time_secs()).unwrap();
    (c, scores)
}

#[test]
#[ignore = "slow"]
fn the_default_sweep_finds_the_exercises_of_14_14() {
    // The capture the linear knee of E' got wrong: it chose K = 5, which puts the 3.8 s of
    // jumping jacks in the arm circles' class (strict purity 0.877, tolerant 0.908).
    let settings = RunSettings::default();
    assert_eq!(settings.k_select(), KSelection::LogKnee);
    let (c, s) = classify_and_score("cmu_exercise/14_14", &settings);
    assert!(c.k >= 6, "K = {} merges labelled movements", c.k);
    assert!(
        s.strict.purity >= 0.90 && s.tolerant.purity >= 0.97,
        "K = {}: strict purity {:.3}, tolerant {:.3}",
        c.k,
        s.strict.purity,
        s.tolerant.purity
    );
}

#[test]
#[ignore = "slow"]
fn at_k_labels_the_default_mode_beats_the_paper_on_86_01() {
    // Subject 86's walk, jump, punch and kick, with transitions between them.
    let default = RunSettings {
        k: Some(4),
        ..RunSettings::default()
    };
    let faithful = RunSettings {
        k: Some(4),
        ..RunSettings::for_mode(Mode::Faithful)
    };
    let (_, ours) = classify_and_score("cmu86/86_01", &default);
    let (_, paper) = classify_and_score("cmu86/86_01", &faithful);
    assert!(
        ours.strict.hungarian >= 0.80,
        "strict Hungarian {:.3}",
        ours.strict.hungarian
    );
    assert!(
        ours.strict.hungarian > paper.strict.hungarian + 0.1,
        "default {:.3} against faithful {:.3}",
        ours.strict.hungarian,
        paper.strict.hungarian
    );
}

#[test]
#[ignore = "slow"]
fn the_four_cmu_captures_together_get_one_repertoire_at_the_automatic_k() {
    // The Scale issue's library target at automatic K: 86_01, 13_29, 13_30 and 14_14 classified
    // together, scored over all their frames with the labels unified by name (11 in all).
    let rels = [
        "cmu86/86_01",
        "cmu_exercise/13_29",
        "cmu_exercise/13_30",
        "cmu_exercise/14_14",
    ];
    let captures: Vec<Capture> = rels
        .iter()
        .map(|rel| {
            let path = common::data(&format!("{rel}.bvh"));
            let motion = Arc::new(bvh::load(&path).unwrap().motion);
            Capture { path, motion }
        })
        .collect();
    let settings = RunSettings::default();
    let outcome = run::classify(&captures, &settings, &mut |_| Control::Continue).unwrap();
    let c = outcome.classification.unwrap();
    // Several captures take the library's pose context, and the result says so.
    assert_eq!(c.params.settings.context_secs, Some(1.0));
    let labels: Vec<Labels> = rels
        .iter()
        .map(|rel| Labels::load(common::data(&format!("{rel}.labels.csv"))).unwrap())
        .collect();
    // The result lists the captures in its own order (by file name): score each with its labels.
    let predicted: Vec<Vec<usize>> = (0..captures.len())
        .map(|i| c.capture_frame_classes(i))
        .collect();
    let parts: Vec<eval::scores::Part<'_>> = c
        .captures
        .iter()
        .enumerate()
        .map(|(i, info)| {
            let at = rels
                .iter()
                .position(|rel| info.path.ends_with(&format!("{rel}.bvh")))
                .unwrap();
            (
                predicted[i].as_slice(),
                &labels[at],
                captures[at].motion.frame_time_secs(),
            )
        })
        .collect();
    let s = eval::scores::score_captures(&parts).unwrap();
    // (K = 14 and 0.945 at seed 1; at the one-capture context the K rule picks 6, 0.58.)
    assert!(
        (8..=14).contains(&c.k) && s.strict.purity >= 0.90,
        "K = {}: strict purity {:.3}",
        c.k,
        s.strict.purity
    );
}
