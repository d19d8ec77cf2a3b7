//! Benchmarks of the engine's hot paths on a real capture (CMU 86_01): the pose-distance table,
//! one fitness evaluation and one GA generation, each with the fast and the reference engine, and
//! a whole run at K = 8 through `run::classify`.
//! Run with `cargo bench`; criterion prints the figures.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use repertoire::analysis::distance::DistanceTable;
use repertoire::analysis::features::{FeatureParams, PoseFeatures};
use repertoire::analysis::fitness::{Engine, FitnessParams};
use repertoire::analysis::ga::{Ga, GaParams, repair};
use repertoire::analysis::prepare;
use repertoire::analysis::segments::Genome;
use repertoire::motion::{Motion, bvh};
use repertoire::run::{Capture, Control, Mode, RunSettings, classify};

fn capture() -> Motion {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cmu86/86_01.bvh");
    match bvh::load(&path) {
        Ok(loaded) => loaded.motion,
        Err(e) => panic!("the benchmarks read CMU 86_01 from tests/data: {e}"),
    }
}

/// Every engine in both modes.
const MODES: [(Engine, Mode); 4] = [
    (Engine::Fast, Mode::Faithful),
    (Engine::Reference, Mode::Faithful),
    (Engine::Fast, Mode::Default),
    (Engine::Reference, Mode::Default),
];

/// A mode's settings, on `engine`.
fn settings(engine: Engine, mode: Mode) -> RunSettings {
    RunSettings {
        engine,
        ..RunSettings::for_mode(mode)
    }
}

/// A mode's fitness at `k`.
fn fitness_for(k: usize, mode: Mode) -> FitnessParams {
    FitnessParams {
        k,
        ..RunSettings::for_mode(mode).fitness_template()
    }
}

fn table(c: &mut Criterion) {
    let motion = capture();
    let mut group = c.benchmark_group("distance_table");
    group.sample_size(10);
    for (fps, stride) in [(30, 4), (120, 1)] {
        let features = PoseFeatures::extract(&motion, stride, &FeatureParams::default())
            .unwrap_or_else(|e| panic!("{e}"));
        group.bench_function(format!("parallel_{fps}fps"), |b| {
            b.iter(|| black_box(DistanceTable::build_parallel(&features)))
        });
        if fps == 30 {
            group.bench_function(format!("reference_{fps}fps"), |b| {
                b.iter(|| black_box(DistanceTable::build_reference(&features)))
            });
        }
    }
    group.finish();
}

fn evaluation(c: &mut Criterion) {
    let motion = capture();
    let mut group = c.benchmark_group("fitness_evaluation");
    for (engine, mode) in MODES {
        let params = settings(engine, mode).analysis_params();
        let prepared = prepare(&motion, &params).unwrap_or_else(|e| panic!("{e}"));
        let fitness = |k| fitness_for(k, mode);
        let mode = mode.name();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let genomes: Vec<Genome> = (0..64)
            .map(|_| {
                let mut g = Genome {
                    bits: (0..prepared.problem.cuts.bits())
                        .map(|_| rng.random_bool(0.5))
                        .collect(),
                };
                repair(&mut g, 8, &mut rng);
                g
            })
            .collect();
        // Warm the fast engine's segment cache, as a running GA has it.
        for g in &genomes {
            black_box(prepared.problem.evaluate(g, &fitness(8)));
        }
        let mut i = 0;
        group.bench_function(format!("{mode}_{engine:?}_k8_30fps").to_lowercase(), |b| {
            b.iter(|| {
                i = (i + 1) % genomes.len();
                black_box(prepared.problem.evaluate(&genomes[i], &fitness(8)))
            })
        });
    }
    group.finish();
}

fn generation(c: &mut Criterion) {
    let motion = capture();
    let mut group = c.benchmark_group("ga_generation");
    group.sample_size(10);
    for (engine, mode) in MODES {
        let params = settings(engine, mode).analysis_params();
        let prepared = prepare(&motion, &params).unwrap_or_else(|e| panic!("{e}"));
        let fitness = |k| fitness_for(k, mode);
        let mode = mode.name();
        let ga_params = GaParams {
            generations: 500,
            patience: None,
            ..GaParams::default()
        };
        // Early generations: the population is still diverse, the costliest part of a run.
        group.bench_function(format!("{mode}_{engine:?}_k8_30fps").to_lowercase(), |b| {
            b.iter_batched(
                || {
                    Ga::new(&prepared.problem, fitness(8), ga_params.clone(), 1)
                        .unwrap_or_else(|e| panic!("{e}"))
                },
                |mut ga| {
                    black_box(ga.step());
                    ga
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// A whole run through the one entry point the command line and the app use: prepare, search
/// at K = 8 and build the result, on 86_01 at the default 30 fps.
fn whole_run(c: &mut Criterion) {
    let captures = [Capture {
        path: "86_01.bvh".into(),
        motion: Arc::new(capture()),
    }];
    let mut group = c.benchmark_group("classify");
    group.sample_size(10);
    for mode in [Mode::Default, Mode::Faithful] {
        let settings = RunSettings {
            k: Some(8),
            ..RunSettings::for_mode(mode)
        };
        group.bench_function(format!("{}_k8_30fps", mode.name()), |b| {
            b.iter(|| {
                black_box(
                    classify(&captures, &settings, &mut |_| Control::Continue)
                        .unwrap_or_else(|e| panic!("{e}")),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, table, evaluation, generation, whole_run);
criterion_main!(benches);
