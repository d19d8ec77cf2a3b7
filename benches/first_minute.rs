//! The first minute of the default sweep on the bundled sample, as the app runs it and shows it.
//!
//! The search runs on the app's own worker (`worker::Worker`, whose pool is one thread smaller
//! than the machine, so the UI keeps a core), and its events go to the app's own gallery logic
//! (`worker::gallery::BestSoFar`: the best answer so far under the mode's K rule). Every 10 s
//! this prints the K the gallery shows and its strict purity against `assets/sample.labels.csv`,
//! then the final answer's, and from when on the answer shown stays within 0.05 of the final.
//!
//! `cargo bench --bench first_minute` (add `-- SEED` for another seed; 1 by default).

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use repertoire::eval::labels::Labels;
use repertoire::eval::scores::score;
use repertoire::motion::bvh;
use repertoire::report::Classification;
use repertoire::run::RunSettings;
use repertoire::worker::gallery::BestSoFar;
use repertoire::worker::{Event, Job, Worker};

/// Strict purity of `c` against `labels`.
fn purity(c: &Classification, labels: &Labels, frame_time: f64) -> f64 {
    match score(&c.frame_classes(), labels, frame_time) {
        Ok(s) => s.strict.purity,
        Err(e) => panic!("cannot score: {e}"),
    }
}

fn main() {
    let seed: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(1);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = root.join("assets/sample.bvh");
    let motion = match bvh::load(&path) {
        Ok(loaded) => loaded.motion,
        Err(e) => panic!("{e}"),
    };
    let labels = match Labels::load(root.join("assets/sample.labels.csv")) {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    let frame_time = motion.frame_time_secs();
    let settings = RunSettings {
        seed,
        ..RunSettings::default()
    };
    let mut gallery = BestSoFar::new(settings.k_select());
    let job = Job::one(Arc::new(motion), path, settings);
    let worker = match Worker::start(job, Arc::new(|| {})) {
        Ok(w) => w,
        Err(e) => panic!("cannot start the worker: {e}"),
    };
    let started = Instant::now();
    // (seconds, K shown, strict purity) every 10 s while the search runs.
    let mut samples: Vec<(u64, usize, f64)> = Vec::new();
    let mut next = 10;
    let total = loop {
        let event = worker.recv_timeout(Duration::from_millis(50));
        while started.elapsed() >= Duration::from_secs(next) {
            if let Some(c) = gallery.best_unmatched() {
                samples.push((next, c.k, purity(c, &labels, frame_time)));
            }
            next += 10;
        }
        match event {
            Some(Event::Best(c)) => gallery.best(c),
            Some(Event::KFinished(point, c)) => gallery.k_finished(point, c),
            Some(Event::Finished {
                result: Some(r), ..
            }) => {
                gallery.finished(r);
                break started.elapsed().as_secs_f64();
            }
            Some(Event::Finished { result: None, .. }) => panic!("the sweep gave no result"),
            Some(Event::Failed(e)) => panic!("{e}"),
            Some(_) => {}
            None if worker.is_finished() => panic!("the worker ended without a result"),
            None => {}
        }
    };
    let Some(last) = gallery.best_unmatched() else {
        panic!("no final classification");
    };
    let final_purity = purity(last, &labels, frame_time);
    println!("seed {seed}: the default sweep on the sample took {total:.1} s");
    println!("| after | K shown | strict purity | final minus shown |");
    println!("|---|---|---|---|");
    for (t, k, p) in &samples {
        println!("| {t} s | {k} | {p:.3} | {:+.3} |", final_purity - p);
    }
    println!("| end ({total:.0} s) | {} | {final_purity:.3} | |", last.k);
    // The first sample from which on every sample is within 0.05 of the final purity.
    let settled = samples
        .iter()
        .enumerate()
        .find(|(i, _)| {
            samples[*i..]
                .iter()
                .all(|(_, _, p)| (final_purity - p).abs() <= 0.05)
        })
        .map(|(_, (t, _, _))| format!("{t} s"))
        .unwrap_or_else(|| format!("the end ({total:.0} s)"));
    println!("within 0.05 strict purity of the final answer from {settled} on");
}
