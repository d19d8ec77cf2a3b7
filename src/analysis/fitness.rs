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
    /// The mirrored table (`d(a, mirror(b))` at `(a, b)`), kept for distances between segments
    /// whose ends are not candidate cuts ([`Problem::refine_cuts`]).
    mirror: Option<DistanceTable>,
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
            mirror: None,
        }
    }

    /// Compares segments by the set distance over these cell minima instead of Eq. 1; `mirror`
    /// is the mirrored table the minima were made from, if any.
    pub fn with_chamfer(mut self, cells: CellMins, mirror: Option<DistanceTable>) -> Self {
        self.cells = Some(cells);
        self.mirror = mirror;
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
        self.scored(segments, clustering, params, d)
    }

    /// Scores a clustering of the segments (Eqs. 3 to 5 and the silhouette).
    fn scored(
        &self,
        segments: Vec<Segment>,
        clustering: kmedoids::Clustering,
        params: &FitnessParams,
        d: &impl Fn(usize, usize) -> f64,
    ) -> Evaluation {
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

/// The mean over the frames of `a` of the least value of `table` towards any frame of `b`.
fn directed(table: &DistanceTable, a: (usize, usize), b: (usize, usize)) -> f64 {
    let mut sum = 0.0;
    for f in a.0..a.1 {
        let row = &table.row(f)[b.0..b.1];
        sum += row.iter().fold(f32::INFINITY, |m, &v| m.min(v)) as f64;
    }
    sum / (a.1 - a.0).max(1) as f64
}

impl Problem {
    /// The segment distance of any two frame ranges, whether or not their ends are candidate
    /// cuts, computed from the tables: the set distance (with mirroring when the problem has it),
    /// or Eq. 1. On segments between candidate cuts it gives what [`Problem::segment_distance`]
    /// gives, to the last bit.
    pub fn frame_distance(&self, a: &Segment, b: &Segment) -> f64 {
        if self.cells.is_none() {
            return segment_distance(&self.table, a, b);
        }
        let (ra, rb) = ((a.start_frame, a.end_frame), (b.start_frame, b.end_frame));
        let set = |t: &DistanceTable| 0.5 * (directed(t, ra, rb) + directed(t, rb, ra));
        let plain = set(&self.table);
        match &self.mirror {
            Some(m) => plain.min(set(m)),
            None => plain,
        }
    }

    /// Moves the cuts of a classification to frame resolution, where that lowers the objective:
    /// every cut between two segments of different classes (neither a medoid) moves to the
    /// analysis frame within `radius` frames of where the search put it that most lowers the
    /// two segments' length-weighted distances to their medoids, each segment keeping at least
    /// half a cut spacing. Passes alternate over every other cut, so that no two moves touch one
    /// segment, until nothing moves (at most `radius` passes). Then every segment goes to its
    /// nearest medoid and the classification is scored again, so `E'` can only fall.
    ///
    /// The moved segments keep the boundary indices of the candidate cuts they came from, which
    /// no longer name their frames: compare them with [`Problem::frame_distance`], never through
    /// the cache or the cell minima.
    ///
    /// The search itself sees only the candidate cuts, a cut spacing apart; this lets the
    /// boundaries of its answer sit where the movements change. Each cut is judged on its own
    /// and the moves are applied in a fixed order, so the result does not depend on the thread
    /// count.
    pub fn refine_cuts(
        &self,
        eval: &Evaluation,
        params: &FitnessParams,
        radius: usize,
    ) -> Evaluation {
        use rayon::prelude::*;
        let mut segments = eval.segments.clone();
        if radius == 0 || segments.len() < 2 {
            return eval.clone();
        }
        // Half a cut spacing, in frames; one frame for cuts given frame by frame.
        let spacing = self.cuts.spacing_secs() / self.cuts.frame_time_secs();
        let shortest = if spacing.is_finite() {
            (spacing / 2.0).round().max(1.0) as usize
        } else {
            1
        };
        let is_medoid: Vec<bool> = (0..segments.len())
            .map(|i| eval.medoids.contains(&i))
            .collect();
        let medoid_of = |i: usize| eval.medoids[eval.assignment[i]];
        let original: Vec<usize> = segments.iter().map(|s| s.start_frame).collect();
        for _ in 0..radius {
            let mut moved = false;
            for parity in [0, 1] {
                let cuts: Vec<usize> = (1..segments.len())
                    .filter(|&i| i % 2 == parity)
                    .filter(|&i| {
                        eval.assignment[i - 1] != eval.assignment[i]
                            && !is_medoid[i - 1]
                            && !is_medoid[i]
                    })
                    .collect();
                let moves: Vec<Option<(usize, usize)>> = cuts
                    .par_iter()
                    .map(|&i| {
                        let (a, b) = (segments[i - 1], segments[i]);
                        let (ma, mb) =
                            (eval.segments[medoid_of(i - 1)], eval.segments[medoid_of(i)]);
                        let cost = |cut: usize| {
                            let pa = Segment {
                                end_frame: cut,
                                ..a
                            };
                            let pb = Segment {
                                start_frame: cut,
                                ..b
                            };
                            pa.len_frames() as f64 * self.frame_distance(&pa, &ma)
                                + pb.len_frames() as f64 * self.frame_distance(&pb, &mb)
                        };
                        let now = cost(a.end_frame);
                        let lo = (original[i].saturating_sub(radius)).max(a.start_frame + shortest);
                        let hi = (original[i] + radius).min(b.end_frame.saturating_sub(shortest));
                        let mut best = (now, a.end_frame);
                        for cut in lo..=hi {
                            if cut == a.end_frame {
                                continue;
                            }
                            let c = cost(cut);
                            if c < best.0 - 1e-12 * best.0.abs() {
                                best = (c, cut);
                            }
                        }
                        (best.1 != a.end_frame).then_some((i, best.1))
                    })
                    .collect();
                for (i, cut) in moves.into_iter().flatten() {
                    segments[i - 1].end_frame = cut;
                    segments[i].start_frame = cut;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
        let n = segments.len();
        let own = segments.clone();
        let d = |i: usize, j: usize| {
            if i == j {
                0.0
            } else {
                self.frame_distance(&own[i], &own[j])
            }
        };
        let clustering = kmedoids::clustering_for(eval.medoids.clone(), n, &d, 0);
        self.scored(segments, clustering, params, &d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::distance::tests::line_table;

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

    #[test]
    fn frame_distances_agree_with_the_cell_minima_on_candidate_cuts() {
        // An irregular symmetric table, and its "mirror" another symmetric table.
        let n = 20;
        let value = |a: usize, b: usize, m: usize| {
            if a == b && m == 0 {
                0.0
            } else {
                ((a * b * 31 + (a + b) * 7 + m * 5) % 17) as f32 * 0.25
            }
        };
        let table =
            |m| DistanceTable::from_values(n, (0..n * n).map(|i| value(i / n, i % n, m)).collect());
        let plain = table(0).unwrap();
        let mirror = DistanceTable::wrap(n, (0..n * n).map(|i| value(i / n, i % n, 1)).collect());
        let cuts = CandidateCuts::at_frames(n, vec![3, 7, 8, 12, 17]);
        let cells = CellMins::new(&plain, &cuts, Some(&mirror));
        let p = Problem::new(plain, cuts, Engine::Fast).with_chamfer(cells, Some(mirror));
        let segments = p.cuts.decode(&Genome::all_cuts(5));
        for a in &segments {
            for b in &segments {
                assert_eq!(
                    p.frame_distance(a, b),
                    p.segment_distance(a, b),
                    "{a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn refining_moves_a_cut_to_where_the_movement_changes() {
        // The poses change at frame 11, between the candidate cuts at 8 and 12: 0 before, 5
        // after, but 5.5 on frames 12..16 so that the medoid of the second movement is a later
        // segment (a cut next to a medoid stays).
        let xs: Vec<f32> = (0..24)
            .map(|f| {
                if f < 11 {
                    0.0
                } else if (12..16).contains(&f) {
                    5.5
                } else {
                    5.0
                }
            })
            .collect();
        let table = line_table(&xs);
        let cuts = CandidateCuts::at_frames(24, vec![4, 8, 12, 16, 20]);
        let cells = CellMins::new(&table, &cuts, None);
        let p = Problem::new(table, cuts, Engine::Fast).with_chamfer(cells, None);
        let fitness = FitnessParams {
            kmedoids: KMedoidsMethod::FasterPam,
            ..params(2)
        };
        let e = p.evaluate(&Genome::all_cuts(5), &fitness);
        assert_eq!(e.assignment, vec![0, 0, 0, 1, 1, 1]);
        assert!(
            e.medoids.iter().all(|&m| m != 2 && m != 3),
            "{:?}",
            e.medoids
        );
        // Within 3 frames the cut finds frame 11, and the error falls; within 0 it stays.
        let r = p.refine_cuts(&e, &fitness, 3);
        let ends: Vec<usize> = r.segments.iter().map(|s| s.end_frame).collect();
        assert_eq!(ends, vec![4, 8, 11, 16, 20, 24]);
        assert!(r.reconstruction_error < e.reconstruction_error);
        assert!(r.fitness > e.fitness);
        assert_eq!(r.medoids, e.medoids);
        assert_eq!(p.refine_cuts(&e, &fitness, 0), e);
        // The change is one frame from the cut at 12, so a radius of 1 reaches it.
        let one = p.refine_cuts(&e, &fitness, 1);
        assert_eq!(one.segments[2].end_frame, 11);
    }
}
