//! Benchmarks of the engine's hot paths on a real capture (CMU 86_01): the pose-distance table,
//! one fitness evaluation and one GA generation, each with the fast and the reference engine.
//! Run with `cargo bench`; criterion prints the figures.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use repertoire::analysis::distance::DistanceTable;
use repertoire::analysis::features::{FeatureParams, PoseFeatures};
use repertoire::analysis::fitness::{Engine, FitnessParams, Objective, SegmentMetric};
use repertoire::analysis::ga::{Ga, GaParams, repair};
use repertoire::analysis::kmedoids::KMedoidsMethod;
use repertoire::analysis::segments::Genome;
use repertoire::analysis::{AnalysisParams, prepare};
use repertoire::motion::{Motion, bvh};

fn capture() -> Motion {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/cmu86/86_01.bvh");
    match bvh::load(&path) {
        Ok(loaded) => loaded.motion,
        Err(e) => panic!("the benchmarks need the shared data: {e}"),
    }
}

fn fitness(k: usize) -> FitnessParams {
    FitnessParams {
        k,
        omega: 0.25,
        kmedoids: KMedoidsMethod::Paper,
        objective: Objective::Paper,
        min_medoid_secs: 1.0,
    }
}

/// Every engine in both modes (`true` for the default mode).
const MODES: [(Engine, bool); 4] = [
    (Engine::Fast, false),
    (Engine::Reference, false),
    (Engine::Fast, true),
    (Engine::Reference, true),
];

/// The analysis of a mode: the paper's (`faithful`) or the default mode's.
fn analysis(engine: Engine, default_mode: bool) -> AnalysisParams {
    let mut p = AnalysisParams {
        engine,
        ..Default::default()
    };
    if default_mode {
        p.cut_every_secs = 0.5;
        p.segment_metric = SegmentMetric::Chamfer;
        p.mirror = true;
        p.features.velocity_weight = 0.0;
    }
    p
}

fn fitness_for(k: usize, default_mode: bool) -> FitnessParams {
    if default_mode {
        FitnessParams {
            kmedoids: KMedoidsMethod::FasterPam,
            objective: Objective::FlooredCompression,
            ..fitness(k)
        }
    } else {
        fitness(k)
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
    for (engine, default_mode) in MODES {
        let mode = if default_mode { "default" } else { "faithful" };
        let params = analysis(engine, default_mode);
        let prepared = prepare(&motion, &params).unwrap_or_else(|e| panic!("{e}"));
        let fitness = |k| fitness_for(k, default_mode);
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
    for (engine, default_mode) in MODES {
        let mode = if default_mode { "default" } else { "faithful" };
        let params = analysis(engine, default_mode);
        let prepared = prepare(&motion, &params).unwrap_or_else(|e| panic!("{e}"));
        let fitness = |k| fitness_for(k, default_mode);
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

criterion_group!(benches, table, evaluation, generation);
criterion_main!(benches);
