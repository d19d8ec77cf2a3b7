//! The choice of K (section 6): run the GA for every K in a range, a few seeded runs each, and take
//! the K whose best run scores highest, keeping the whole score-against-K curve (Figure 3, right).
//! Also the two-phase baseline the paper argues against: every candidate cut taken, then the same
//! K-medoids.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::fitness::{Evaluation, FitnessParams, Problem};
use super::ga::{Ga, GaError, GaParams, GenerationReport, StopReason, check_fitness};
use super::segments::Genome;

/// The seed of run `run` at `k` under the user's `seed`: the same K and run always get the same
/// seed, whatever range is swept, so `--k 8` reproduces the K = 8 run of a sweep.
pub fn run_seed(seed: u64, k: usize, run: usize) -> u64 {
    splitmix64(seed ^ splitmix64(((k as u64) << 32) | run as u64))
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// One finished GA run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The number of classes.
    pub k: usize,
    /// The run's index at this K.
    pub run: usize,
    /// The seed the run used.
    pub seed: u64,
    /// The best string.
    pub genome: Genome,
    /// Its evaluation.
    pub best: Arc<Evaluation>,
    /// Best and mean fitness per generation.
    pub history: Vec<GenerationReport>,
    /// Why it stopped; `None` for the baseline, which does not search.
    pub stop_reason: Option<StopReason>,
    /// Strings actually evaluated.
    pub distinct_evaluations: usize,
}

/// A point of the score-against-K curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The number of classes.
    pub k: usize,
    /// The best fitness over the runs at this K.
    pub best_fitness: f64,
}

/// The outcome of a sweep: the best run of every K and the chosen one.
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// The best run at each K, in increasing K.
    pub best_per_k: Vec<RunResult>,
    /// Index into `best_per_k` of the chosen K (highest fitness, ties to the smaller K).
    pub chosen: usize,
}

impl SweepResult {
    /// The chosen run.
    pub fn chosen(&self) -> &RunResult {
        &self.best_per_k[self.chosen]
    }

    /// The curve of best fitness against K.
    pub fn curve(&self) -> Vec<SweepPoint> {
        self.best_per_k
            .iter()
            .map(|r| SweepPoint {
                k: r.k,
                best_fitness: r.best.fitness,
            })
            .collect()
    }

    fn from_runs(best_per_k: Vec<RunResult>) -> Self {
        let mut chosen = 0;
        for (i, r) in best_per_k.iter().enumerate() {
            if r.best.fitness > best_per_k[chosen].best.fitness {
                chosen = i;
            }
        }
        Self { best_per_k, chosen }
    }
}

/// Progress of a sweep, for progress bars and the UI.
#[derive(Clone, Copy, Debug)]
pub struct SweepProgress {
    /// The K being run.
    pub k: usize,
    /// The run at this K.
    pub run: usize,
    /// The generation just finished.
    pub report: GenerationReport,
}

/// What a sweep runs: which K, how many seeded runs each, under which seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    /// The K values, in the order they run.
    pub ks: Vec<usize>,
    /// Seeded GA runs per K; the best is kept. At least 1.
    pub runs_per_k: usize,
    /// The user's seed; each run's seed is [`run_seed`] of it.
    pub seed: u64,
}

/// Runs the GA `runs_per_k` times for every K of the plan and chooses K. `template` gives every
/// fitness parameter but K. Fails before running anything if some K does not fit the capture.
pub fn sweep(
    problem: &Problem,
    template: FitnessParams,
    ga: &GaParams,
    plan: &SweepPlan,
    mut progress: impl FnMut(SweepProgress),
) -> Result<SweepResult, GaError> {
    ga.check()?;
    let SweepPlan {
        ks,
        runs_per_k,
        seed,
    } = plan;
    let (runs_per_k, seed) = (*runs_per_k, *seed);
    for &k in ks {
        check_fitness(problem, &FitnessParams { k, ..template })?;
    }
    let mut best_per_k = Vec::with_capacity(ks.len());
    for &k in ks {
        let fitness = FitnessParams { k, ..template };
        let mut best: Option<RunResult> = None;
        for run in 0..runs_per_k.max(1) {
            let seed = run_seed(seed, k, run);
            let mut search = Ga::new(problem, fitness, ga.clone(), seed)?;
            search.run(|report| {
                progress(SweepProgress {
                    k,
                    run,
                    report: *report,
                })
            });
            let (genome, eval) = search.best();
            let result = RunResult {
                k,
                run,
                seed,
                genome: genome.clone(),
                best: eval.clone(),
                history: search.history().to_vec(),
                stop_reason: search.stop_reason(),
                distinct_evaluations: search.distinct_evaluations(),
            };
            if best
                .as_ref()
                .is_none_or(|b| result.best.fitness > b.best.fitness)
            {
                best = Some(result);
            }
        }
        best_per_k.extend(best);
    }
    Ok(SweepResult::from_runs(best_per_k))
}

/// The two-phase baseline: take every candidate cut, cluster the resulting uniform segments with
/// the same K-medoids and objective, for every K in `ks`, and choose K the same way.
pub fn uniform_baseline(
    problem: &Problem,
    template: FitnessParams,
    ks: &[usize],
) -> Result<SweepResult, GaError> {
    for &k in ks {
        check_fitness(problem, &FitnessParams { k, ..template })?;
    }
    let genome = Genome::all_cuts(problem.cuts.bits());
    let best_per_k = ks
        .iter()
        .map(|&k| {
            let eval = problem.evaluate(&genome, &FitnessParams { k, ..template });
            RunResult {
                k,
                run: 0,
                seed: 0,
                genome: genome.clone(),
                best: Arc::new(eval),
                history: Vec::new(),
                stop_reason: None,
                distinct_evaluations: 1,
            }
        })
        .collect();
    Ok(SweepResult::from_runs(best_per_k))
}
