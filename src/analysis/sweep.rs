//! The choice of K (section 6): run the GA for every K in a range, a few seeded runs each, keep the
//! best run of each K and the whole score-against-K curve (Figure 3, right), and choose K by the
//! highest fitness (the paper), the highest silhouette, or a knee of the reconstruction error
//! ([`KSelection`]).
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
    /// The silhouette of that run's clustering.
    pub silhouette: f64,
    /// That run's compression `R`.
    pub compression: f64,
    /// That run's reconstruction error `E'`.
    pub reconstruction_error: f64,
}

impl SweepPoint {
    /// The point of a run's best classification.
    pub fn of(run: &RunResult) -> Self {
        Self {
            k: run.k,
            best_fitness: run.best.fitness,
            silhouette: run.best.silhouette,
            compression: run.best.compression,
            reconstruction_error: run.best.reconstruction_error,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l_method_finds_the_corner_of_two_lines() {
        // Steep until x = 4, flat after: the knee is at index 2 (x = 4).
        let xs = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        let ys = [10.0, 7.0, 4.0, 3.8, 3.6, 3.4, 3.2];
        assert_eq!(l_method_knee(&xs, &ys), Some(2));
        assert_eq!(l_method_knee(&xs[..3], &ys[..3]), None);
    }

    #[test]
    fn log_chord_knee_finds_the_point_farthest_below_the_log_chord() {
        // ln y falls by ln 2 per step until x = 5, by ln 1.05 after: on a log scale the corner is
        // x = 5 (index 3), though on a linear scale the drops after x = 3 already look small.
        let xs: Vec<f64> = (2..=12).map(f64::from).collect();
        let ys: Vec<f64> = xs
            .iter()
            .map(|&x| {
                if x <= 5.0 {
                    0.5f64.powf(x - 2.0)
                } else {
                    0.125 * (1.0f64 / 1.05).powf(x - 5.0)
                }
            })
            .collect();
        assert_eq!(log_chord_knee(&xs, &ys), Some(3));
        // By hand for three points: ln y = 0, -2, -3 at x = 0, 1, 2; the chord is at -1.5 at
        // x = 1, and the middle point lies 0.5 below it.
        let e = std::f64::consts::E;
        assert_eq!(
            log_chord_knee(&[0.0, 1.0, 2.0], &[1.0, e.powi(-2), e.powi(-3)]),
            Some(1)
        );
        // A curve bulging above its chord has no knee; zero errors are left out.
        assert_eq!(log_chord_knee(&[0.0, 1.0, 2.0], &[1.0, 0.9, 0.1]), None);
        assert_eq!(log_chord_knee(&[0.0, 1.0, 2.0], &[1.0, 0.1, 0.0]), None);
        assert_eq!(
            log_chord_knee(&[0.0, 1.0, 2.0, 3.0, 4.0], &[1.0, 0.1, 0.08, 0.05, 0.0]),
            Some(1)
        );
    }

    #[test]
    fn run_seeds_do_not_depend_on_the_range() {
        assert_eq!(run_seed(1, 8, 0), run_seed(1, 8, 0));
        assert_ne!(run_seed(1, 8, 0), run_seed(1, 9, 0));
        assert_ne!(run_seed(1, 8, 0), run_seed(1, 8, 1));
        assert_ne!(run_seed(1, 8, 0), run_seed(2, 8, 0));
    }
}

/// The outcome of a sweep: the best run of every K and the chosen one.
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// The best run at each K, in increasing K.
    pub best_per_k: Vec<RunResult>,
    /// Index into `best_per_k` of the chosen K (highest score, ties to the smaller K).
    pub chosen: usize,
    /// How it was chosen.
    pub select: KSelection,
}

impl SweepResult {
    /// The chosen run.
    pub fn chosen(&self) -> &RunResult {
        &self.best_per_k[self.chosen]
    }

    /// The curve of best fitness against K.
    pub fn curve(&self) -> Vec<SweepPoint> {
        self.best_per_k.iter().map(SweepPoint::of).collect()
    }

    fn from_runs(best_per_k: Vec<RunResult>, select: KSelection) -> Self {
        let points: Vec<SweepPoint> = best_per_k.iter().map(SweepPoint::of).collect();
        let chosen = choose(&points, select).unwrap_or(0);
        Self {
            best_per_k,
            chosen,
            select,
        }
    }
}

/// The index of the point `select` picks among `points` (in any order; a sweep's finished K or
/// all of them): the knee rules on `E'` against K, falling back to the highest fitness when
/// there is no knee; the highest fitness; or the highest silhouette. Ties go to the smaller K.
/// `None` for no points. The sweep's own choice and the app's best-so-far both come from here.
pub fn choose(points: &[SweepPoint], select: KSelection) -> Option<usize> {
    if points.is_empty() {
        return None;
    }
    let mut sorted: Vec<usize> = (0..points.len()).collect();
    sorted.sort_by_key(|&i| points[i].k);
    let ks: Vec<f64> = sorted.iter().map(|&i| points[i].k as f64).collect();
    let errors: Vec<f64> = sorted
        .iter()
        .map(|&i| points[i].reconstruction_error)
        .collect();
    let knee = match select {
        KSelection::Knee => l_method_knee(&ks, &errors),
        KSelection::LogKnee => log_chord_knee(&ks, &errors),
        KSelection::Fitness | KSelection::Silhouette => None,
    };
    if let Some(at) = knee {
        return Some(sorted[at]);
    }
    let score = |p: &SweepPoint| match select {
        KSelection::Silhouette => p.silhouette,
        KSelection::Fitness | KSelection::Knee | KSelection::LogKnee => p.best_fitness,
    };
    let mut chosen = sorted[0];
    for &i in &sorted {
        if score(&points[i]) > score(&points[chosen]) {
            chosen = i;
        }
    }
    Some(chosen)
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

/// How the sweep chooses K from its runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum KSelection {
    /// The highest fitness (section 6 of the paper).
    #[default]
    Fitness,
    /// The highest medoid silhouette of the best run at each K (Kaufman and Rousseeuw's criterion
    /// for K-medoids), which compares clusterings with different K on one scale.
    #[value(help = "The highest medoid silhouette")]
    Silhouette,
    /// The knee of the reconstruction error `E'` against K, found by the L-method of Salvador and
    /// Chan (2004): the K that splits the curve into the two straight lines fitting it best. Past
    /// the knee another class only splits a movement; before it, classes still merge movements.
    /// Needs at least four K; with fewer it falls back to [`KSelection::Fitness`].
    #[value(help = "The knee of E' against K (L-method)")]
    Knee,
    /// The knee of `ln E'` against K: the K farthest below the straight line joining the first
    /// and the last point of that curve ([`log_chord_knee`]). On a log scale a class that removes
    /// a fifth of the error left counts the same whether it is the third class or the ninth, so a
    /// short but distinct movement is not drowned by the large early drops the way it is on a
    /// linear scale. Falls back to [`KSelection::Fitness`] when no point lies below the line.
    #[value(help = "The knee of ln E' against K: the K farthest below its chord")]
    LogKnee,
}

/// The knee of a decreasing curve on a log scale: the index of the point farthest below the
/// chord of `ln y` against `x` from the first point to the last (vertical distance, which ranks
/// points as the perpendicular distance does). Points with `y <= 0` (no error left) or a
/// non-finite value are left out. Ties go to the smaller index. `None` with fewer than three
/// points left, or when none lies strictly below the chord.
pub fn log_chord_knee(xs: &[f64], ys: &[f64]) -> Option<usize> {
    let points: Vec<(usize, f64, f64)> = xs
        .iter()
        .zip(ys)
        .enumerate()
        .filter(|(_, (x, y))| x.is_finite() && y.is_finite() && **y > 0.0)
        .map(|(i, (&x, &y))| (i, x, y.ln()))
        .collect();
    let (&(_, x0, y0), &(_, x1, y1)) = (points.first()?, points.last()?);
    if points.len() < 3 || x1 <= x0 {
        return None;
    }
    let slope = (y1 - y0) / (x1 - x0);
    let mut best: Option<(f64, usize)> = None;
    for &(i, x, y) in &points[1..points.len() - 1] {
        let below = y0 + slope * (x - x0) - y;
        if below > 0.0 && best.is_none_or(|(b, _)| below > b) {
            best = Some((below, i));
        }
    }
    best.map(|(_, i)| i)
}

/// The knee of a curve by the L-method: the index `c` (not the first or last) minimising
/// `|left| rmse(left) + |right| rmse(right)` of straight-line fits to points `0..=c` and `c..`.
/// Ties go to the smaller index. `None` for fewer than four points.
pub fn l_method_knee(xs: &[f64], ys: &[f64]) -> Option<usize> {
    let n = xs.len().min(ys.len());
    if n < 4 {
        return None;
    }
    let fit = |x: &[f64], y: &[f64]| -> f64 {
        let m = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / m, y.iter().sum::<f64>() / m);
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        let sse: f64 = x
            .iter()
            .zip(y)
            .map(|(a, b)| (my + slope * (a - mx) - b).powi(2))
            .sum();
        (sse / m).sqrt()
    };
    let mut best: Option<(f64, usize)> = None;
    for c in 1..n - 1 {
        let total =
            (c + 1) as f64 * fit(&xs[..=c], &ys[..=c]) + (n - c) as f64 * fit(&xs[c..n], &ys[c..n]);
        if best.is_none_or(|(b, _)| total < b) {
            best = Some((total, c));
        }
    }
    best.map(|(_, c)| c)
}

/// What a sweep runs: which K, how many seeded runs each, under which seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    /// The K values, in the order they run; increasing, for the knees of
    /// [`KSelection`] to read a curve.
    pub ks: Vec<usize>,
    /// Seeded GA runs per K; the best is kept. At least 1.
    pub runs_per_k: usize,
    /// The user's seed; each run's seed is [`run_seed`] of it.
    pub seed: u64,
    /// How K is chosen.
    pub select: KSelection,
    /// How far, in seconds, the cuts of each K's best classification may move to frame
    /// resolution once its runs are done ([`Problem::refine_cuts`]); 0 keeps them on the
    /// candidate cuts (the paper).
    pub refine_secs: f64,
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
    let mut sweeper = Sweeper::new(problem, template, ga, plan)?;
    while let Some(step) = sweeper.step()? {
        progress(step);
    }
    sweeper.finish().ok_or(GaError::EmptySweep)
}

/// A sweep stepped by its caller, one generation at a time: what [`sweep`] runs, and what the
/// app's worker drives so it can report, pause and stop between generations.
pub struct Sweeper<'a> {
    problem: &'a Problem,
    template: FitnessParams,
    ga: GaParams,
    plan: SweepPlan,
    /// Index into `plan.ks` of the K running now.
    k_index: usize,
    /// The run at that K.
    run: usize,
    current: Option<Ga<'a>>,
    best_at_k: Option<RunResult>,
    best_per_k: Vec<RunResult>,
}

impl<'a> Sweeper<'a> {
    /// Checks every parameter and K against the problem; runs nothing yet.
    pub fn new(
        problem: &'a Problem,
        template: FitnessParams,
        ga: &GaParams,
        plan: &SweepPlan,
    ) -> Result<Self, GaError> {
        ga.check()?;
        if plan.ks.is_empty() {
            return Err(GaError::EmptySweep);
        }
        for &k in &plan.ks {
            check_fitness(problem, &FitnessParams { k, ..template })?;
        }
        Ok(Self {
            problem,
            template,
            ga: ga.clone(),
            plan: SweepPlan {
                runs_per_k: plan.runs_per_k.max(1),
                ..plan.clone()
            },
            k_index: 0,
            run: 0,
            current: None,
            best_at_k: None,
            best_per_k: Vec::with_capacity(plan.ks.len()),
        })
    }

    /// Runs one generation (the first call of a run draws and scores its generation 0) and says
    /// what it did; `None` once every run is done.
    pub fn step(&mut self) -> Result<Option<SweepProgress>, GaError> {
        loop {
            let Some(&k) = self.plan.ks.get(self.k_index) else {
                return Ok(None);
            };
            let run = self.run;
            match &mut self.current {
                None => {
                    let seed = run_seed(self.plan.seed, k, run);
                    let fitness = FitnessParams { k, ..self.template };
                    let ga = Ga::new(self.problem, fitness, self.ga.clone(), seed)?;
                    let report = ga.history()[0];
                    self.current = Some(ga);
                    return Ok(Some(SweepProgress { k, run, report }));
                }
                Some(ga) => {
                    if let Some(report) = ga.step() {
                        return Ok(Some(SweepProgress { k, run, report }));
                    }
                    self.finish_run(k, run);
                }
            }
        }
    }

    /// Ends the run in progress and moves on to the next run or K.
    fn finish_run(&mut self, k: usize, run: usize) {
        let Some(ga) = self.current.take() else {
            return;
        };
        let result = run_result(&ga, k, run, run_seed(self.plan.seed, k, run));
        self.keep_if_best_at_k(result);
        self.run += 1;
        if self.run >= self.plan.runs_per_k {
            self.close_k();
            self.run = 0;
            self.k_index += 1;
        }
    }

    /// Keeps the best of the K that ends, its cuts moved to frame resolution.
    fn close_k(&mut self) {
        let best = self.best_at_k.take().map(|r| self.refined(r));
        self.best_per_k.extend(best);
    }

    /// `result` with its cuts moved to frame resolution, as the plan says.
    fn refined(&self, mut result: RunResult) -> RunResult {
        let radius =
            super::secs_to_frames(self.plan.refine_secs, self.problem.cuts.frame_time_secs());
        if radius > 0 {
            let fitness = FitnessParams {
                k: result.k,
                ..self.template
            };
            result.best = Arc::new(self.problem.refine_cuts(&result.best, &fitness, radius));
        }
        result
    }

    /// Keeps `result` as the best at its K if it beats the one kept so far.
    fn keep_if_best_at_k(&mut self, result: RunResult) {
        if self
            .best_at_k
            .as_ref()
            .is_none_or(|b| result.best.fitness > b.best.fitness)
        {
            self.best_at_k = Some(result);
        }
    }

    /// The run in progress as it stands, if any.
    pub fn current_result(&self) -> Option<RunResult> {
        let (k, run, ga) = self.current()?;
        Some(run_result(ga, k, run, run_seed(self.plan.seed, k, run)))
    }

    /// The run in progress, if any: its K, run index and GA.
    pub fn current(&self) -> Option<(usize, usize, &Ga<'a>)> {
        let ga = self.current.as_ref()?;
        Some((self.plan.ks[self.k_index], self.run, ga))
    }

    /// The best run of every K finished so far, in the order run.
    pub fn finished(&self) -> &[RunResult] {
        &self.best_per_k
    }

    /// The number of GA runs the plan holds, and how many have finished.
    pub fn runs(&self) -> (usize, usize) {
        let total = self.plan.ks.len() * self.plan.runs_per_k;
        let done = self.k_index * self.plan.runs_per_k + self.run;
        (total, done.min(total))
    }

    /// The plan being run.
    pub fn plan(&self) -> &SweepPlan {
        &self.plan
    }

    /// Chooses K among the runs finished so far. A sweep stopped early keeps its finished K and
    /// the best of a run cut short; `None` if nothing has run.
    pub fn finish(mut self) -> Option<SweepResult> {
        if let Some(result) = self.current_result() {
            self.keep_if_best_at_k(result);
        }
        self.close_k();
        if self.best_per_k.is_empty() {
            return None;
        }
        Some(SweepResult::from_runs(self.best_per_k, self.plan.select))
    }
}

/// The outcome of a GA run as it stands.
fn run_result(ga: &Ga<'_>, k: usize, run: usize, seed: u64) -> RunResult {
    let (genome, eval) = ga.best();
    RunResult {
        k,
        run,
        seed,
        genome: genome.clone(),
        best: eval.clone(),
        history: ga.history().to_vec(),
        stop_reason: ga.stop_reason(),
        distinct_evaluations: ga.distinct_evaluations(),
    }
}

/// The two-phase baseline: take every candidate cut, cluster the resulting uniform segments with
/// the same K-medoids and objective, for every K in `ks`, and choose K the same way.
pub fn uniform_baseline(
    problem: &Problem,
    template: FitnessParams,
    ks: &[usize],
    select: KSelection,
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
    Ok(SweepResult::from_runs(best_per_k, select))
}
