//! The genetic algorithm of section 5.
//!
//! A population of bit strings (random bits with equal probability, repaired to at least `K - 1`
//! cuts) evolves for `G` generations. Each generation keeps the elite unchanged and breeds the rest:
//! parents drawn by roulette over the whole population (probability proportional to fitness),
//! one-point crossover at a position where both parents cut (uniformly among those; if there are
//! none, among positions where either cuts), both children kept, each child mutated with probability
//! `e^(-5 g / G)` by flipping one random bit, then repaired by setting randomly chosen zeros to one.
//!
//! The GA is stepped by its caller ([`Ga::step`]): the command line, the tests, the benchmarks and
//! the worker thread all drive the same code. Every random choice comes from one seeded ChaCha8
//! generator, drawn in the same order whatever the engine, so a seed fixes the result.

use std::collections::HashMap;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::fitness::{Engine, Evaluation, FitnessParams, Problem};
use super::segments::Genome;

/// GA parameters; defaults are the paper's (section 6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GaParams {
    /// Strings per generation, `P`. Default 100.
    pub population: usize,
    /// Generations, `G`. Default 500.
    pub generations: usize,
    /// Best strings copied unchanged into the next generation. Default 10.
    pub elites: usize,
    /// Stop early when the best fitness has not improved for this many generations; `None` runs all
    /// `G`. Default 100.
    pub patience: Option<usize>,
}

impl Default for GaParams {
    fn default() -> Self {
        Self {
            population: 100,
            generations: 500,
            elites: 10,
            patience: Some(100),
        }
    }
}

/// Errors in GA or fitness parameters.
#[derive(Debug, Error, PartialEq)]
pub enum GaError {
    /// The population is too small to breed.
    #[error("population {0} must be at least 2")]
    Population(usize),
    /// More elites than the population holds.
    #[error("elites {elites} must be fewer than the population {population}")]
    Elites {
        /// Elites asked for.
        elites: usize,
        /// The population.
        population: usize,
    },
    /// K is zero or more than the segments the cuts can make.
    #[error(
        "K = {k} needs at least {}, but the capture allows at most {max} (one per \
         {every_secs} s of candidate cuts): choose a smaller K or closer cuts",
        crate::text::count(*.k, "segment")
    )]
    TooManyClasses {
        /// K asked for.
        k: usize,
        /// The most segments possible.
        max: usize,
        /// The cut spacing, for the message.
        every_secs: f64,
    },
    /// K is zero.
    #[error("K must be at least 1")]
    ZeroClasses,
    /// A sweep was asked to run no K at all.
    #[error("the sweep has no K to run")]
    EmptySweep,
    /// The weight w lies outside (0, 1].
    #[error(
        "w = {0} must lie in (0, 1]: at w = 0 the fitness of a perfect reconstruction is infinite"
    )]
    Omega(f64),
}

impl GaParams {
    /// Checks the GA parameters.
    pub fn check(&self) -> Result<(), GaError> {
        if self.population < 2 {
            return Err(GaError::Population(self.population));
        }
        if self.elites >= self.population {
            return Err(GaError::Elites {
                elites: self.elites,
                population: self.population,
            });
        }
        Ok(())
    }
}

/// Checks `K` and `w` against a problem.
pub fn check_fitness(problem: &Problem, fitness: &FitnessParams) -> Result<(), GaError> {
    if fitness.k == 0 {
        return Err(GaError::ZeroClasses);
    }
    if fitness.k > problem.cuts.max_segments() {
        return Err(GaError::TooManyClasses {
            k: fitness.k,
            max: problem.cuts.max_segments(),
            every_secs: problem.cuts.spacing_secs(),
        });
    }
    if !(fitness.omega > 0.0 && fitness.omega <= 1.0) {
        return Err(GaError::Omega(fitness.omega));
    }
    Ok(())
}

/// What one generation did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationReport {
    /// The generation number; the initial population is generation 0.
    pub generation: usize,
    /// The best fitness so far (the elite keeps it from falling).
    pub best_fitness: f64,
    /// The mean fitness of this generation.
    pub mean_fitness: f64,
    /// Whether this generation found a better string than any before.
    pub improved: bool,
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// All `G` generations ran.
    Generations,
    /// The best fitness did not improve for `patience` generations.
    Stalled,
}

#[derive(Clone)]
struct Individual {
    genome: Genome,
    eval: Arc<Evaluation>,
}

/// A GA run in progress.
pub struct Ga<'a> {
    problem: &'a Problem,
    fitness: FitnessParams,
    params: GaParams,
    rng: ChaCha8Rng,
    population: Vec<Individual>,
    generation: usize,
    best: Individual,
    last_improvement: usize,
    history: Vec<GenerationReport>,
    memo: HashMap<Genome, Arc<Evaluation>>,
    distinct_evaluations: usize,
    stop: Option<StopReason>,
}

impl<'a> Ga<'a> {
    /// Starts a run: draws and evaluates the initial population (generation 0).
    pub fn new(
        problem: &'a Problem,
        fitness: FitnessParams,
        params: GaParams,
        seed: u64,
    ) -> Result<Self, GaError> {
        params.check()?;
        check_fitness(problem, &fitness)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let bits = problem.cuts.bits();
        let genomes: Vec<Genome> = (0..params.population)
            .map(|_| {
                let mut g = Genome {
                    bits: (0..bits).map(|_| rng.random_bool(0.5)).collect(),
                };
                repair(&mut g, fitness.k, &mut rng);
                g
            })
            .collect();
        let mut memo = HashMap::new();
        let mut distinct_evaluations = 0;
        let population = evaluate_all(
            problem,
            &fitness,
            &mut memo,
            &mut distinct_evaluations,
            genomes,
        );
        let best = best_of(&population).clone();
        let mut ga = Self {
            problem,
            fitness,
            params,
            rng,
            population,
            generation: 0,
            best,
            last_improvement: 0,
            history: Vec::new(),
            memo,
            distinct_evaluations,
            stop: None,
        };
        ga.record(true);
        Ok(ga)
    }

    /// Breeds and evaluates the next generation. Returns `None` once the run has stopped.
    pub fn step(&mut self) -> Option<GenerationReport> {
        if self.is_done() {
            return None;
        }
        let g = self.generation + 1;
        let mutation = (-5.0 * g as f64 / self.params.generations as f64).exp();

        // Elites: the best strings, ties to the earlier one in the population.
        let mut order: Vec<usize> = (0..self.population.len()).collect();
        order.sort_by(|&a, &b| {
            self.population[b]
                .eval
                .fitness
                .total_cmp(&self.population[a].eval.fitness)
        });
        let mut next: Vec<Individual> = order[..self.params.elites]
            .iter()
            .map(|&i| self.population[i].clone())
            .collect();

        // Children, bred in pairs; an odd last child is the first of its pair.
        let wheel = Roulette::new(self.population.iter().map(|i| i.eval.fitness));
        let k = self.fitness.k;
        let mut children = Vec::with_capacity(self.params.population - next.len());
        while next.len() + children.len() < self.params.population {
            let a = &self.population[wheel.spin(&mut self.rng)].genome;
            let b = &self.population[wheel.spin(&mut self.rng)].genome;
            let (mut c1, mut c2) = crossover(a, b, &mut self.rng);
            for child in [&mut c1, &mut c2] {
                if self.rng.random_bool(mutation.clamp(0.0, 1.0)) && !child.bits.is_empty() {
                    let at = self.rng.random_range(0..child.bits.len());
                    child.bits[at] = !child.bits[at];
                }
                repair(child, k, &mut self.rng);
            }
            children.push(c1);
            if next.len() + children.len() < self.params.population {
                children.push(c2);
            }
        }
        next.extend(evaluate_all(
            self.problem,
            &self.fitness,
            &mut self.memo,
            &mut self.distinct_evaluations,
            children,
        ));
        self.population = next;
        self.generation = g;

        let candidate = best_of(&self.population).clone();
        let improved = candidate.eval.fitness > self.best.eval.fitness;
        if improved {
            self.best = candidate;
            self.last_improvement = g;
        }
        let report = self.record(improved);
        if g >= self.params.generations {
            self.stop = Some(StopReason::Generations);
        } else if let Some(patience) = self.params.patience
            && g - self.last_improvement >= patience
        {
            self.stop = Some(StopReason::Stalled);
        }
        Some(report)
    }

    /// Steps until the run stops.
    pub fn run(&mut self, mut on_generation: impl FnMut(&GenerationReport)) {
        while let Some(report) = self.step() {
            on_generation(&report);
        }
    }

    /// Whether the run has stopped.
    pub fn is_done(&self) -> bool {
        self.stop.is_some()
    }

    /// Why the run stopped, once it has.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stop
    }

    /// The best string found so far and its evaluation.
    pub fn best(&self) -> (&Genome, &Arc<Evaluation>) {
        (&self.best.genome, &self.best.eval)
    }

    /// Generation reports so far, starting with generation 0.
    pub fn history(&self) -> &[GenerationReport] {
        &self.history
    }

    /// The current generation number.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// The GA parameters.
    pub fn params(&self) -> &GaParams {
        &self.params
    }

    /// How many strings were actually clustered and scored (the fast engine skips repeats).
    pub fn distinct_evaluations(&self) -> usize {
        self.distinct_evaluations
    }

    fn record(&mut self, improved: bool) -> GenerationReport {
        let mean = self.population.iter().map(|i| i.eval.fitness).sum::<f64>()
            / self.population.len() as f64;
        let report = GenerationReport {
            generation: self.generation,
            best_fitness: self.best.eval.fitness,
            mean_fitness: mean,
            improved,
        };
        self.history.push(report);
        report
    }
}

/// The first of the best, so ties go to the earlier string.
fn best_of(population: &[Individual]) -> &Individual {
    let mut best = &population[0];
    for i in &population[1..] {
        if i.eval.fitness > best.eval.fitness {
            best = i;
        }
    }
    best
}

/// Evaluates genomes: one by one for the reference engine; for the fast engine, each distinct
/// genome not seen before once, in parallel, remembered in `memo`.
fn evaluate_all(
    problem: &Problem,
    fitness: &FitnessParams,
    memo: &mut HashMap<Genome, Arc<Evaluation>>,
    distinct: &mut usize,
    genomes: Vec<Genome>,
) -> Vec<Individual> {
    match problem.engine() {
        Engine::Reference => genomes
            .into_iter()
            .map(|genome| {
                *distinct += 1;
                let eval = Arc::new(problem.evaluate(&genome, fitness));
                Individual { genome, eval }
            })
            .collect(),
        Engine::Fast => {
            let mut missing: Vec<&Genome> =
                genomes.iter().filter(|g| !memo.contains_key(*g)).collect();
            missing.sort_unstable();
            missing.dedup();
            let fresh: Vec<(Genome, Arc<Evaluation>)> = missing
                .par_iter()
                .map(|g| ((*g).clone(), Arc::new(problem.evaluate(g, fitness))))
                .collect();
            *distinct += fresh.len();
            memo.extend(fresh);
            genomes
                .into_iter()
                .map(|genome| {
                    let eval = memo
                        .get(&genome)
                        .cloned()
                        .unwrap_or_else(|| Arc::new(problem.evaluate(&genome, fitness)));
                    Individual { genome, eval }
                })
                .collect()
        }
    }
}

/// Roulette-wheel selection over fitness values.
struct Roulette {
    cumulative: Vec<f64>,
}

impl Roulette {
    fn new(fitness: impl Iterator<Item = f64>) -> Self {
        let mut total = 0.0;
        let cumulative = fitness
            .map(|f| {
                total += f.max(0.0);
                total
            })
            .collect();
        Self { cumulative }
    }

    fn spin(&self, rng: &mut ChaCha8Rng) -> usize {
        let total = self.cumulative.last().copied().unwrap_or(0.0);
        if total.is_nan() || total <= 0.0 {
            return rng.random_range(0..self.cumulative.len());
        }
        let r = rng.random::<f64>() * total;
        self.cumulative
            .partition_point(|&c| c <= r)
            .min(self.cumulative.len() - 1)
    }
}

/// One-point crossover at a position where both parents cut, else where either cuts, else anywhere:
/// child one is `a` up to and including the position and `b` after it; child two the other way.
pub fn crossover(a: &Genome, b: &Genome, rng: &mut ChaCha8Rng) -> (Genome, Genome) {
    let n = a.bits.len().min(b.bits.len());
    if n == 0 {
        return (a.clone(), b.clone());
    }
    let both: Vec<usize> = (0..n).filter(|&i| a.bits[i] && b.bits[i]).collect();
    let pool = if both.is_empty() {
        (0..n).filter(|&i| a.bits[i] || b.bits[i]).collect()
    } else {
        both
    };
    let p = if pool.is_empty() {
        rng.random_range(0..n)
    } else {
        pool[rng.random_range(0..pool.len())]
    };
    let mut c1 = a.bits[..=p].to_vec();
    c1.extend_from_slice(&b.bits[p + 1..]);
    let mut c2 = b.bits[..=p].to_vec();
    c2.extend_from_slice(&a.bits[p + 1..]);
    (Genome { bits: c1 }, Genome { bits: c2 })
}

/// Sets randomly chosen zeros to one until at least `k - 1` bits are set (or all are).
pub fn repair(genome: &mut Genome, k: usize, rng: &mut ChaCha8Rng) {
    let need = k.saturating_sub(1).min(genome.bits.len());
    let mut ones = genome.ones();
    while ones < need {
        let zeros: Vec<usize> = (0..genome.bits.len())
            .filter(|&i| !genome.bits[i])
            .collect();
        let at = zeros[rng.random_range(0..zeros.len())];
        genome.bits[at] = true;
        ones += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(s: &str) -> Genome {
        Genome {
            bits: s.chars().map(|c| c == '1').collect(),
        }
    }

    #[test]
    fn crossover_prefers_common_cuts() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // The only common cut is position 2.
        let (a, b) = (g("111100"), g("001011"));
        for _ in 0..50 {
            let (c1, c2) = crossover(&a, &b, &mut rng);
            assert_eq!(c1, g("111011"));
            assert_eq!(c2, g("001100"));
        }
    }

    #[test]
    fn crossover_falls_back_to_either_cut() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (a, b) = (g("100000"), g("000001"));
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..100 {
            let (c1, _) = crossover(&a, &b, &mut rng);
            seen.insert(c1.bits.clone());
        }
        // Position 0 gives a's first bit then b's tail; position 5 gives all of a.
        assert_eq!(seen.len(), 2);
        assert!(seen.contains(&g("100001").bits));
        assert!(seen.contains(&g("100000").bits));
    }

    #[test]
    fn repair_sets_enough_cuts() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut x = g("000000");
        repair(&mut x, 4, &mut rng);
        assert_eq!(x.ones(), 3);
        let mut y = g("000");
        repair(&mut y, 10, &mut rng);
        assert_eq!(y.ones(), 3);
    }

    #[test]
    fn roulette_follows_fitness() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let wheel = Roulette::new([1.0, 0.0, 3.0].into_iter());
        let mut counts = [0usize; 3];
        for _ in 0..4000 {
            counts[wheel.spin(&mut rng)] += 1;
        }
        assert_eq!(counts[1], 0);
        assert!(counts[2] > 2 * counts[0], "{counts:?}");
    }
}
