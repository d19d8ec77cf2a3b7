//! The `ga-worker` protocol: every generation report arrives once and in order even when the
//! receiver falls behind (coalesced, never dropped), the latest best is the final result, pause
//! holds the search, stop ends it with the result so far, and a sweep reports each K.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use repertoire::analysis::sweep::{self, SweepPlan};
use repertoire::motion::synth::{self, SynthParams};
use repertoire::report::StopReason;
use repertoire::run::RunSettings;
use repertoire::worker::{self, Command, Event, Job, Progress, Stage, Worker};

fn job(k: Option<usize>, generations: usize, patience: usize) -> Job {
    let capture = synth::generate(&SynthParams {
        seed: 3,
        fps: 30.0,
        duration_secs: 30.0,
    })
    .unwrap();
    Job::one(
        Arc::new(capture.motion),
        PathBuf::from("synth-30s.bvh"),
        RunSettings {
            k,
            k_range: Some((2, 4)),
            population: 20,
            elites: 2,
            generations,
            patience,
            seed: 7,
            ..Default::default()
        },
    )
}

fn generations(events: &[Event]) -> Vec<Progress> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Generations(g) => Some(g.clone()),
            _ => None,
        })
        .flatten()
        .collect()
}

const LONG: Duration = Duration::from_secs(120);

#[test]
fn a_slow_reader_gets_every_generation_once_and_the_latest_best() {
    let wakes = Arc::new(AtomicUsize::new(0));
    let counter = wakes.clone();
    let w = Worker::start(
        job(Some(4), 300, 0),
        Arc::new(move || {
            counter.fetch_add(1, Ordering::Relaxed);
        }),
    )
    .unwrap();
    // Fall behind on purpose: let the channel fill before reading anything.
    std::thread::sleep(Duration::from_secs(3));
    let mut events = Vec::new();
    while let Some(e) = w.recv_timeout(LONG) {
        let last = matches!(e, Event::Finished { .. } | Event::Failed(_));
        events.push(e);
        if last {
            break;
        }
    }
    let gens = generations(&events);
    let numbers: Vec<usize> = gens.iter().map(|p| p.report.generation).collect();
    assert_eq!(numbers, (0..=300).collect::<Vec<_>>());
    // (Whether reports came batched depends on how far the reader fell behind on a loaded
    // machine; the batching itself is tested exactly in the worker module's own tests.)
    assert!(wakes.load(Ordering::Relaxed) > 0);

    let last_best = events
        .iter()
        .rev()
        .find_map(|e| match e {
            Event::Best(c) => Some(c.clone()),
            _ => None,
        })
        .unwrap();
    let Some(Event::Finished {
        result: Some(result),
        stopped: false,
        ..
    }) = events.last()
    else {
        panic!("no result: {:?}", events.last());
    };
    assert_eq!(result.k, 4);
    // The final result is the last best with its cuts moved to frame resolution (within
    // `--refine-secs` of where the search put them), which can only raise F.
    assert!(result.fitness >= last_best.fitness);
    assert_eq!(result.segments.len(), last_best.segments.len());
    let secs = result.params.settings.refine_secs();
    let frame_time = result.captures[0].frame_time_secs;
    for (a, b) in result.segments.iter().zip(&last_best.segments) {
        assert_eq!(a.class, b.class);
        let moved = a.start_frame.abs_diff(b.start_frame) as f64 * frame_time;
        assert!(moved <= secs + 1e-9, "{a:?} against {b:?}");
    }
    assert_eq!(last_best.stop_reason, StopReason::Running);
    assert_eq!(result.stop_reason, StopReason::Generations);
    // The best fitness reported never falls.
    assert!(
        gens.windows(2)
            .all(|w| w[1].report.best_fitness >= w[0].report.best_fitness)
    );
}

#[test]
fn pause_holds_the_search_and_stop_returns_the_result_so_far() {
    let w = Worker::start(job(Some(3), 100_000, 0), Arc::new(|| {})).unwrap();
    // Wait for the search to start.
    loop {
        match w.recv_timeout(LONG).unwrap() {
            Event::Generations(_) => break,
            Event::Failed(e) => panic!("{e}"),
            _ => {}
        }
    }
    w.send(Command::Pause);
    // Drain what was sent before the pause took effect (at most one more generation).
    let mut before = Vec::new();
    while let Some(e) = w.recv_timeout(Duration::from_millis(500)) {
        before.push(e);
    }
    let held = w.recv_timeout(Duration::from_millis(500));
    assert!(held.is_none(), "the paused worker sent {held:?}");
    w.send(Command::Resume);
    assert!(matches!(
        w.recv_timeout(LONG).unwrap(),
        Event::Generations(_) | Event::Best(_)
    ));
    w.send(Command::Stop);
    let mut last = None;
    while let Some(e) = w.recv_timeout(LONG) {
        if let Event::Finished {
            result, stopped, ..
        } = e
        {
            last = Some((result, stopped));
            break;
        }
    }
    let (result, stopped) = last.unwrap();
    assert!(stopped);
    let result = result.unwrap();
    assert_eq!(result.k, 3);
    // A stopped run says so (it used to be saved as a baseline), in the file too.
    assert_eq!(result.stop_reason, StopReason::Stopped);
    let json: serde_json::Value = serde_json::to_value(&*result).unwrap();
    assert_eq!(json["stop_reason"], "stopped");
    // The thread ends by itself.
    for _ in 0..100 {
        if w.is_finished() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(w.is_finished());
}

#[test]
fn a_sweep_reports_every_k_and_matches_the_engine_sweep() {
    let job = job(None, 40, 0);
    let events = worker::run_to_end(job.clone(), LONG);
    let ks: Vec<usize> = events
        .iter()
        .filter_map(|e| match e {
            Event::KFinished(p, _) => Some(p.k),
            _ => None,
        })
        .collect();
    assert_eq!(ks, vec![2, 3, 4]);
    // Preparing reports rise from 0 to 1, then one Prepared names the plan, before any
    // generation.
    let preparing: Vec<f64> = events
        .iter()
        .filter_map(|e| match e {
            Event::Preparing(f) => Some(*f),
            _ => None,
        })
        .collect();
    assert!(preparing.windows(2).all(|w| w[0] <= w[1]), "{preparing:?}");
    assert!(
        preparing.iter().all(|f| (0.0..=1.0).contains(f)),
        "{preparing:?}"
    );
    let prepared: Vec<usize> = (0..events.len())
        .filter(|&i| matches!(events[i], Event::Prepared(_)))
        .collect();
    assert_eq!(prepared.len(), 1, "one Prepared event");
    let Event::Prepared(ready) = &events[prepared[0]] else {
        unreachable!()
    };
    assert_eq!(ready.ks, vec![2, 3, 4]);
    assert!(ready.cuts > 0 && ready.analysis_frames > 0, "{ready:?}");
    let first_generation = events
        .iter()
        .position(|e| matches!(e, Event::Generations(_)))
        .unwrap();
    assert!(prepared[0] < first_generation);
    assert!(
        events[prepared[0]..]
            .iter()
            .all(|e| !matches!(e, Event::Preparing(_))),
        "Preparing after Prepared"
    );
    let Some(Event::Finished {
        result: Some(result),
        ..
    }) = events.last()
    else {
        panic!("{:?}", events.last());
    };
    assert_eq!(result.sweep.len(), 3);

    // The same search through the engine's own sweep gives the same classes.
    let s = &job.settings;
    let prepared =
        repertoire::analysis::prepare(&job.captures[0].motion, &s.analysis_params()).unwrap();
    let direct = sweep::sweep(
        &prepared.problem,
        s.fitness_template(),
        &s.ga_params(),
        &SweepPlan {
            ks: vec![2, 3, 4],
            runs_per_k: 1,
            seed: s.seed,
            select: s.k_select(),
            refine_secs: s.refine_secs(),
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(result.k, direct.chosen().k);
    assert_eq!(result.fitness, direct.chosen().best.fitness);
}

#[test]
fn a_k_too_large_fails_with_a_message() {
    let events = worker::run_to_end(job(Some(500), 10, 0), LONG);
    let Some(Event::Failed(message)) = events.last() else {
        panic!("{:?}", events.last());
    };
    assert!(message.contains("synth-30s.bvh"), "{message}");
    assert!(message.contains("K = 500"), "{message}");
}

/// Two captures through the worker: the stages arrive in order (each chunk, then the merge),
/// each chunk's generation reports carry its stage, the best between chunks holds the finished
/// chunks only, the merge's K arrive after it, and the result covers both captures.
#[test]
fn two_captures_go_chunk_by_chunk_then_merge() {
    let capture = |seed| {
        Arc::new(
            synth::generate(&SynthParams {
                seed,
                fps: 30.0,
                duration_secs: 30.0,
            })
            .unwrap()
            .motion,
        )
    };
    let one = job(None, 20, 0);
    let job = Job {
        captures: vec![
            repertoire::run::Capture {
                path: PathBuf::from("a.bvh"),
                motion: capture(3),
            },
            repertoire::run::Capture {
                path: PathBuf::from("b.bvh"),
                motion: capture(4),
            },
        ],
        settings: one.settings,
    };
    let events = worker::run_to_end(job, LONG);
    let mut stages = Vec::new();
    let (mut bests, mut ks) = (0, 0);
    let mut gallery =
        worker::gallery::BestSoFar::new(repertoire::analysis::sweep::KSelection::LogKnee);
    for e in &events {
        match e {
            Event::Stage(s) => stages.push(*s),
            Event::Generations(batch) => {
                for p in batch {
                    assert_eq!(Some(&p.stage), stages.last(), "a report of another stage");
                }
            }
            Event::Best(c) => {
                // Between chunks: the first chunk's capture only, still running.
                assert_eq!(stages.last(), Some(&Stage::Chunk { index: 0, of: 2 }));
                assert_eq!(c.stop_reason, StopReason::Running);
                assert!(c.segments.iter().all(|s| s.capture == 0));
                gallery.best(c.clone());
                bests += 1;
            }
            Event::KFinished(point, c) => {
                assert_eq!(stages.last(), Some(&Stage::Merge));
                gallery.k_finished(*point, c.clone());
                ks += 1;
            }
            _ => {}
        }
    }
    // The merge says its stage again between its steps (a stop may answer any of them).
    assert!(
        stages.iter().skip(2).all(|s| *s == Stage::Merge),
        "{stages:?}"
    );
    stages.dedup();
    assert_eq!(
        stages,
        [
            Stage::Chunk { index: 0, of: 2 },
            Stage::Chunk { index: 1, of: 2 },
            Stage::Merge
        ]
    );
    assert_eq!(bests, 1, "one best between the two chunks");
    assert_eq!(ks, 3, "a K finished for each K of the merge, 2 to 4");
    let Some(Event::Finished {
        result: Some(result),
        stopped: false,
        ..
    }) = events.last()
    else {
        panic!("{:?}", events.last());
    };
    assert_eq!(result.captures.len(), 2);
    assert_eq!(result.check_segments(), Ok(()));
    assert!(result.segments.iter().any(|s| s.capture == 1));
    gallery.finished(result.clone());
    let shown = gallery.shown().unwrap();
    assert_eq!(shown.check_classes(), Ok(()));
    assert_eq!(shown.segments.len(), result.segments.len());
}
