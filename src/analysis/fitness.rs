//! Fitness of a segmentation (section 4.3): cluster its segments with K-medoids (Eq. 2), then score
//! the clustering by compression `R` (Eq. 3) and reconstruction error `E'` (Eq. 4) combined into
//! `F = 1 / (w R + (1 - w) E')` (Eq. 5).
//!
//! Two engines compute it. The reference engine evaluates everything directly: every Eq. 1 value
//! from the table, every time it is needed. The fast engine looks Eq. 1 values up in a
//! [`SegmentCache`] shared by every evaluation on the capture. Both call the same K-medoids with the
//! same numbers, so they give the same clustering to the last bit.

use serde::{Deserialize, Serialize};

use super::distance::DistanceTable;
use super::kmedoids::{self, KMedoidsMethod};
use super::segments::{CandidateCuts, CellMins, Genome, Segment, SegmentCache, segment_distance};

/// How fitness evaluations are carried out. Both engines give identical results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Engine {
    /// Parallel table, cached segment distances, memoised and parallel evaluations.
    #[default]
    Fast,
    /// Single-threaded, everything computed directly, for checking the fast engine.
    Reference,
}

/// How two segments are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentMetric {
    /// Eq. 1: uniform time warping, frame by frame.
    #[default]
    Utw,
    /// The symmetric set (chamfer) distance of [`CellMins::distance`]: blind to phase, so two
    /// stretches of the same cyclic movement match whatever their length and starting point.
    #[value(help = "Symmetric set (chamfer) distance of poses, blind to phase")]
    Chamfer,
}

/// Which objective scores a clustering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Eq. 5: `F = 1 / (w R + (1 - w) E')`.
    #[default]
    Paper,
    /// Eq. 5 with every medoid charged at least `min_medoid_secs` in `R`, so that a class spent
    /// on a short outlier (a stumble, the last fraction of a second of a capture) costs as much
    /// compression as one spent on a real movement.
    #[value(
        name = "floored",
        help = "Eq. 5 with every medoid charged at least --min-medoid-secs"
    )]
    FlooredCompression,
}

/// What the fitness depends on besides the segmentation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitnessParams {
    /// The number of classes K.
    pub k: usize,
    /// The weight `w` of compression against reconstruction error in Eq. 5, in `(0, 1]`.
    pub omega: f64,
    /// The K-medoids algorithm.
    pub kmedoids: KMedoidsMethod,
    /// The objective.
    pub objective: Objective,
    /// The least length a medoid is charged in `R`, in seconds, under
    /// [`Objective::FlooredCompression`]. Default 1.0.
    pub min_medoid_secs: f64,
}

/// A segmentation, its clustering and its scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The objective's value: Eq. 5 for [`Objective::Paper`]. Higher is better.
    pub fitness: f64,
    /// `R`, Eq. 3.
    pub compression: f64,
    /// `E'`, Eq. 4.
    pub reconstruction_error: f64,
    /// Eq. 2, the K-medoids cost.
    pub cost: f64,
    /// The medoid silhouette, weighted by segment length: for each segment,
    /// `(b - a) / max(a, b)` with `a` its distance to its own medoid and `b` to the nearest other
    /// medoid; in `[-1, 1]`, higher for tighter, better separated classes. 0 when K = 1.
    pub silhouette: f64,
    /// The segments, in time order.
    pub segments: Vec<Segment>,
    /// The medoid segment of each cluster.
    pub medoids: Vec<usize>,
    /// The cluster of each segment.
    pub assignment: Vec<usize>,
}

/// The capture-wide data every fitness evaluation shares: the distance table, the candidate cuts
/// and, for the fast engine, the segment-distance cache.
pub struct Problem {
    /// The pose-distance table.
    pub table: DistanceTable,
    /// The candidate cuts.
    pub cuts: CandidateCuts,
    engine: Engine,
    cache: Option<SegmentCache>,
    cells: Option<CellMins>,
}

impl Problem {
    /// Sets up the shared data for `engine`, comparing segments by Eq. 1.
    pub fn new(table: DistanceTable, cuts: CandidateCuts, engine: Engine) -> Self {
        let cache = (engine == Engine::Fast).then(|| SegmentCache::new(&cuts));
        Self {
            table,
            cuts,
            engine,
            cache,
            cells: None,
        }
    }

    /// Compares segments by the set distance over these cell minima instead of Eq. 1.
    pub fn with_chamfer(mut self, cells: CellMins) -> Self {
        self.cells = Some(cells);
        self
    }

    /// How this problem compares segments.
    pub fn metric(&self) -> SegmentMetric {
        if self.cells.is_some() {
            SegmentMetric::Chamfer
        } else {
            SegmentMetric::Utw
        }
    }

    fn direct_distance(&self, a: &Segment, b: &Segment) -> f64 {
        match &self.cells {
            Some(cells) => cells.distance(a, b),
            None => segment_distance(&self.table, a, b),
        }
    }

    /// The engine this problem evaluates with.
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// The distance of two segments: Eq. 1, or the set distance.
    pub fn segment_distance(&self, a: &Segment, b: &Segment) -> f64 {
        match &self.cache {
            Some(cache) => cache.get_or(a, b, || self.direct_distance(a, b)),
            None => self.direct_distance(a, b),
        }
    }

    /// Decodes, clusters and scores a genome. The genome must have at least `k - 1` cuts.
    pub fn evaluate(&self, genome: &Genome, params: &FitnessParams) -> Evaluation {
        let segments = self.cuts.decode(genome);
        self.evaluate_segments(segments, params)
    }

    /// Clusters and scores a segmentation given as segments.
    pub fn evaluate_segments(&self, segments: Vec<Segment>, params: &FitnessParams) -> Evaluation {
        let n = segments.len();
        match (self.engine, &self.cache) {
            (Engine::Fast, Some(cache)) => {
                // One matrix per evaluation, filled from the shared cache.
                let slots = cache.slots(&segments);
                let mut m = vec![0.0; n * n];
                for i in 0..n {
                    for j in i + 1..n {
                        let (a, b) = (&segments[i], &segments[j]);
                        let v = cache.get_slotted((a, slots[i]), (b, slots[j]), || {
                            self.direct_distance(a, b)
                        });
                        m[i * n + j] = v;
                        m[j * n + i] = v;
                    }
                }
                self.score(segments, params, &|i, j| m[i * n + j])
            }
            _ => {
                // The reference engine computes every distance where it is needed.
                let own = segments.clone();
                let direct = |i: usize, j: usize| self.direct_distance(&own[i], &own[j]);
                self.score(segments, params, &direct)
            }
        }
    }

    /// Clusters the segments with the distance `d` between segment indices, then scores them.
    fn score(
        &self,
        segments: Vec<Segment>,
        params: &FitnessParams,
        d: &impl Fn(usize, usize) -> f64,
    ) -> Evaluation {
        let n = segments.len();
        let clustering = kmedoids::cluster(params.kmedoids, n, params.k, d);
        let frames = self.cuts.frames() as f64;
        let floor = match params.objective {
            Objective::Paper => 0.0,
            Objective::FlooredCompression => params.min_medoid_secs / self.cuts.frame_time_secs(),
        };
        let compression = clustering
            .medoids
            .iter()
            .map(|&m| (segments[m].len_frames() as f64).max(floor))
            .sum::<f64>()
            / frames;
        let d_max = self.table.d_max();
        let mut weighted = 0.0;
        for (i, s) in segments.iter().enumerate() {
            let medoid = clustering.medoids[clustering.assignment[i]];
            weighted += s.len_frames() as f64 / frames * d(i, medoid);
        }
        let reconstruction_error = if d_max > 0.0 { weighted / d_max } else { 0.0 };
        let mut silhouette = 0.0;
        if clustering.medoids.len() > 1 {
            for (i, s) in segments.iter().enumerate() {
                let own = clustering.assignment[i];
                let a = d(i, clustering.medoids[own]);
                let mut b = f64::INFINITY;
                for (c, &m) in clustering.medoids.iter().enumerate() {
                    if c != own {
                        b = b.min(d(i, m));
                    }
                }
                let width = a.max(b);
                if width > 0.0 {
                    silhouette += s.len_frames() as f64 / frames * (b - a) / width;
                }
            }
        }
        let fitness = match params.objective {
            Objective::Paper | Objective::FlooredCompression => {
                1.0 / (params.omega * compression + (1.0 - params.omega) * reconstruction_error)
            }
        };
        Evaluation {
            fitness,
            compression,
            reconstruction_error,
            cost: clustering.cost,
            silhouette,
            segments,
            medoids: clustering.medoids,
            assignment: clustering.assignment,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames 0..8 where frames 0-3 are pose "a" and 4-7 pose "b" at distance 2, except frame 5
    /// which is 1 away from both. Symmetric, zero diagonal, d_max = 2.
    fn toy_table() -> DistanceTable {
        let kind: [i32; 8] = [0, 0, 0, 0, 2, 1, 2, 2];
        let n = kind.len();
        let values = (0..n * n)
            .map(|i| {
                let (a, b) = (i / n, i % n);
                if a == b {
                    0.0
                } else {
                    (kind[a] - kind[b]).abs() as f32
                }
            })
            .collect();
        DistanceTable::from_values(n, values).unwrap()
    }

    fn params(k: usize) -> FitnessParams {
        FitnessParams {
            k,
            omega: 0.25,
            kmedoids: KMedoidsMethod::Paper,
            objective: Objective::Paper,
            min_medoid_secs: 1.0,
        }
    }

    #[test]
    fn k_equal_n_gives_r_one_e_zero_f_four() {
        for engine in [Engine::Reference, Engine::Fast] {
            let p = Problem::new(
                toy_table(),
                CandidateCuts::at_frames(8, vec![2, 4, 6]),
                engine,
            );
            let e = p.evaluate(&Genome::all_cuts(3), &params(4));
            assert_eq!(e.compression, 1.0);
            assert_eq!(e.reconstruction_error, 0.0);
            assert_eq!(e.fitness, 4.0);
        }
    }

    #[test]
    fn the_floor_charges_short_medoids_a_full_floor() {
        // Cuts given frame by frame have a frame time of 1, so a floor of 3 s is 3 frames.
        let p = Problem::new(
            toy_table(),
            CandidateCuts::at_frames(8, vec![2, 4, 6]),
            Engine::Fast,
        );
        let mut floored = params(2);
        floored.objective = Objective::FlooredCompression;
        floored.min_medoid_secs = 3.0;
        let plain = p.evaluate(&Genome::all_cuts(3), &params(2));
        let e = p.evaluate(&Genome::all_cuts(3), &floored);
        // Same clustering as by hand below; both medoids are 2 frames long, charged 3 each.
        assert_eq!(e.medoids, plain.medoids);
        assert_eq!(e.compression, 6.0 / 8.0);
        assert_eq!(e.fitness, 1.0 / (0.25 * 0.75 + 0.75 * 0.0625));
    }

    #[test]
    fn eq3_to_eq5_by_hand() {
        // Cuts at 2, 4, 6 all taken: segments [0,2) [2,4) [4,6) [6,8), K = 2.
        // Seeds: segments 0 and 1 (both pose a). D(s0,s1) = 0.
        // D(s2, s0): frames 4,5 vs 0,1: (2 + 1) / 2 = 1.5. D(s3, s0): (2 + 2) / 2 = 2.
        // Pass 1: s2, s3 are as close to s0 as to s1: they join c0 (lower index).
        // c0 = {s0, s2, s3}: totals s0: 1.5 + 2 = 3.5; s2: 1.5 + D(s2,s3) (frames 4,5 vs 6,7:
        // (0 + 1) / 2 = 0.5) = 2.0; s3: 2 + 0.5 = 2.5 -> medoid s2. c1 = {s1} keeps s1.
        // Pass 2: s0: D(s0,s2) = 1.5 vs D(s0,s1) = 0 -> c1; s3: D(s3,s2) = 0.5 vs D(s3,s1) = 2 -> c0.
        // c0 = {s2, s3}: totals 0.5, 0.5 -> s2. c1 = {s0, s1}: totals 0, 0 -> s0.
        // Pass 3: s1: D(s1, s2) = 1.5 vs D(s1, s0) = 0 -> c1. No change.
        // R = (2 + 2) / 8 = 0.5.
        // E' = (1 / 2) * sum L/T * D: s3 contributes 2/8 * 0.5, others 0 -> 0.0625.
        // F = 1 / (0.25 * 0.5 + 0.75 * 0.0625) = 1 / 0.171875.
        for engine in [Engine::Reference, Engine::Fast] {
            let p = Problem::new(
                toy_table(),
                CandidateCuts::at_frames(8, vec![2, 4, 6]),
                engine,
            );
            let e = p.evaluate(&Genome::all_cuts(3), &params(2));
            assert_eq!(e.medoids, vec![2, 0]);
            assert_eq!(e.assignment, vec![1, 1, 0, 0]);
            assert_eq!(e.compression, 0.5);
            assert_eq!(e.reconstruction_error, 0.0625);
            assert_eq!(e.fitness, 1.0 / 0.171875);
            assert_eq!(e.cost, 0.5);
        }
    }
}
