//! The second stage of the hierarchical extension (the paper's section 7): the classes that the
//! chunks' own searches found are merged into the final ones with the same segment distance.
//!
//! There is no table over the whole input. Every capture keeps its pose features
//! ([`Source`]); two segments of any captures are compared on demand ([`Pool::distance`]), from
//! the pose distances between their frames only. The merge then
//!
//! 1. clusters the chunks' medoids, each weighted by the seconds its class covers, with a
//!    weighted PAM ([`weighted_pam`]) at every K of the range, and scores each K as the direct
//!    search does (compression, reconstruction error, silhouette), so that the same K rule
//!    chooses ([`medoid_sweep`]);
//! 2. assigns every segment of every chunk to its nearest final medoid;
//! 3. refines: each class's medoid becomes the candidate (among the chunk medoids it took in)
//!    nearest to its members, every segment is assigned again, and segments of one class that
//!    meet at a chunk's edge become one ([`refine`]).

use std::ops::Range;

use rayon::prelude::*;

use super::distance::{RowKernel, sliding_min};
use super::features::PoseFeatures;
use super::fitness::SegmentMetric;
use super::sweep::SweepPoint;
use super::{AnalysisError, AnalysisParams, analysis_stride};
use crate::motion::Motion;

/// The most frames of a segment a distance looks at on the segment's own side: a longer segment
/// is sampled at an even stride. The other side is always taken whole.
const MAX_ROW_FRAMES: usize = 48;

/// One capture's pose features, laid out for on-demand distances.
pub struct Source {
    /// Source frames per analysis frame.
    pub stride: usize,
    /// Source frames.
    pub source_frames: usize,
    /// Seconds between analysis frames.
    pub analysis_frame_time_secs: f64,
    /// Analysis frames.
    pub frames: usize,
    /// The half-width of the pose context in analysis frames ([`super::secs_to_frames`]).
    pub context: usize,
    kernel: RowKernel,
    mirror: Option<RowKernel>,
}

impl Source {
    /// The features of `motion` under `params` (its stride, weights and mirroring).
    pub fn new(motion: &Motion, params: &AnalysisParams) -> Result<Self, AnalysisError> {
        if !(params.analysis_fps.is_finite() && params.analysis_fps > 0.0) {
            return Err(AnalysisError::BadRate(params.analysis_fps));
        }
        let stride = analysis_stride(motion.fps(), params.analysis_fps);
        let features = PoseFeatures::extract(motion, stride, &params.features)?;
        let mirror = if params.mirror {
            Some(RowKernel::new(&features.mirrored(motion)?))
        } else {
            None
        };
        let analysis_frame_time_secs = motion.frame_time_secs() * stride as f64;
        Ok(Self {
            stride,
            source_frames: motion.len_frames(),
            analysis_frame_time_secs,
            frames: features.frames,
            context: super::secs_to_frames(params.context_secs, analysis_frame_time_secs),
            kernel: RowKernel::new(&features),
            mirror,
        })
    }

    /// The analysis frames of source frames `start..end`: every analysis frame whose source
    /// frame lies in the range, and at least one.
    pub fn analysis_range(&self, start: usize, end: usize) -> Range<usize> {
        let a = start
            .div_ceil(self.stride)
            .min(self.frames.saturating_sub(1));
        let b = end
            .div_ceil(self.stride)
            .clamp(a + 1, self.frames.max(a + 1));
        a..b
    }
}

/// A segment of one capture, in that capture's analysis frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Piece {
    /// The capture, an index into the pool's sources.
    pub capture: usize,
    /// First analysis frame.
    pub start: usize,
    /// One past the last analysis frame.
    pub end: usize,
}

impl Piece {
    /// Analysis frames.
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    /// Whether it has no frame (never, for a piece of a classification).
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// Every capture's features and how segments are compared.
pub struct Pool {
    /// One per capture.
    pub sources: Vec<Source>,
    /// The segment distance.
    pub metric: SegmentMetric,
}

impl Pool {
    /// The distance of two segments of any captures: the segment distance of the direct search
    /// (the set distance, with mirroring when the sources carry it, or Eq. 1), computed from the
    /// pose distances between their frames. Symmetric: the pair is put in a fixed order first.
    pub fn distance(&self, a: &Piece, b: &Piece) -> f64 {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        if a.is_empty() || b.is_empty() {
            return 0.0;
        }
        match self.metric {
            SegmentMetric::Chamfer => {
                let (sa, sb) = (&self.sources[a.capture], &self.sources[b.capture]);
                let half = sa.context.max(sb.context);
                let plain = chamfer(&sa.kernel, a, &sb.kernel, b, half);
                match &sb.mirror {
                    Some(m) => plain.min(chamfer(&sa.kernel, a, m, b, half)),
                    None => plain,
                }
            }
            SegmentMetric::Utw => self.utw(a, b),
        }
    }

    /// The distances from the medoid `m` to every piece of capture `capture` that runs from
    /// `rows.start` to a cut (`prefix`) or from a cut to `rows.end` (not `prefix`), for every cut
    /// in `cuts` (each strictly inside `rows`), in the order of `cuts`. The set distance in
    /// context, with mirroring when the sources carry it, over every frame of both (no
    /// sampling): one block of frame distances serves every cut, which [`recut`] needs. Eq. 1
    /// pieces by [`Pool::distance`].
    fn split_distances(
        &self,
        capture: usize,
        rows: Range<usize>,
        m: &Piece,
        cuts: Range<usize>,
        prefix: bool,
    ) -> Vec<f64> {
        let piece = |cut: usize| Piece {
            capture,
            start: if prefix { rows.start } else { cut },
            end: if prefix { cut } else { rows.end },
        };
        if self.metric != SegmentMetric::Chamfer {
            return cuts.map(|c| self.distance(&piece(c), m)).collect();
        }
        let (sa, sm) = (&self.sources[capture], &self.sources[m.capture]);
        let half = sa.context.max(sm.context);
        let la = Lattice::of(rows.clone(), 1);
        let lm = Lattice::of(m.start..m.end, 1);
        let (na, nm) = (la.count, lm.count);
        let mut best = vec![f64::INFINITY; cuts.len()];
        for km in std::iter::once(&sm.kernel).chain(sm.mirror.as_ref()) {
            let d = context_block(&sa.kernel, la, km, lm, half);
            let row_min: Vec<f64> = (0..na)
                .map(|i| {
                    d[i * nm..][..nm]
                        .iter()
                        .fold(f32::INFINITY, |a, &v| a.min(v)) as f64
                })
                .collect();
            // Rows in the order they join the piece as its cut moves away from its fixed end.
            let order: Vec<usize> = if prefix {
                (0..na).collect()
            } else {
                (0..na).rev().collect()
            };
            let mut col_min = vec![f32::INFINITY; nm];
            let mut row_sum = 0.0;
            // After `len` rows have joined, the piece is the one of the cut at this index into
            // `cuts`, if that cut is among them.
            let slot = |len: usize| {
                let cut = if prefix {
                    rows.start + len
                } else {
                    rows.end - len
                };
                cuts.contains(&cut).then(|| cut - cuts.start)
            };
            let mut at = vec![f64::INFINITY; cuts.len()];
            for (k, &i) in order.iter().enumerate() {
                row_sum += row_min[i];
                for (c, &v) in col_min.iter_mut().zip(&d[i * nm..][..nm]) {
                    *c = c.min(v);
                }
                let len = k + 1;
                if let Some(s) = slot(len) {
                    let back: f64 = col_min.iter().map(|&v| v as f64).sum::<f64>() / nm as f64;
                    at[s] = 0.5 * (row_sum / len as f64 + back);
                }
            }
            for (b, v) in best.iter_mut().zip(at) {
                *b = b.min(v);
            }
        }
        best
    }

    /// Eq. 1 between two segments: the longer one's frames against the shorter one's at the same
    /// relative time.
    fn utw(&self, a: &Piece, b: &Piece) -> f64 {
        let (long, short) = if a.len() >= b.len() { (a, b) } else { (b, a) };
        let (kl, ks) = (
            &self.sources[long.capture].kernel,
            &self.sources[short.capture].kernel,
        );
        let (l, ls) = (long.len(), short.len());
        let mut one = [0f32];
        let mut sum = 0.0;
        for m in 0..l {
            let f = short.start + m * ls / l;
            kl.fill_range_against(ks, long.start + m, f..f + 1, &mut one);
            sum += one[0] as f64;
        }
        sum / l as f64
    }
}

/// The symmetric set distance of segment `a` (frames of `ka`) and `b` (frames of `kb`):
/// `½ (mean over a of the nearest frame of b + mean over b of the nearest frame of a)`, where two
/// frames are compared in the context of the poses within `half` frames of each (the pose
/// context of [`crate::analysis::distance::DistanceTable::in_context`]; 0 compares single poses).
/// A long segment is sampled at an even stride on both sides alike: the mean runs over its
/// sampled frames, the nearest frame over the other's sampled frames (so a segment and its copy
/// are at 0).
fn chamfer(ka: &RowKernel, a: &Piece, kb: &RowKernel, b: &Piece, half: usize) -> f64 {
    let la = Lattice::of(a.start..a.end, a.len().div_ceil(MAX_ROW_FRAMES));
    let lb = Lattice::of(b.start..b.end, b.len().div_ceil(MAX_ROW_FRAMES));
    let d = context_block(ka, la, kb, lb, half);
    let (na, nb) = (la.count, lb.count);
    let mut row_sum = 0.0;
    let mut col_min = vec![f32::INFINITY; nb];
    for i in 0..na {
        let row = &d[i * nb..][..nb];
        row_sum += row.iter().fold(f32::INFINITY, |m, &v| m.min(v)) as f64;
        for (c, &v) in col_min.iter_mut().zip(row) {
            *c = c.min(v);
        }
    }
    let col_sum: f64 = col_min.iter().map(|&v| v as f64).sum();
    0.5 * (row_sum / na.max(1) as f64 + col_sum / nb.max(1) as f64)
}

/// Frames `first, first + step, …` (`count` of them) of one capture.
#[derive(Clone, Copy, Debug)]
struct Lattice {
    first: usize,
    step: usize,
    count: usize,
}

impl Lattice {
    /// Every `step`-th frame of `range`, from its start.
    fn of(range: Range<usize>, step: usize) -> Self {
        let step = step.max(1);
        Self {
            first: range.start,
            step,
            count: range.len().div_ceil(step),
        }
    }

    /// This lattice carried `reach` steps further each way, within `0..frames`: its frames, and
    /// the index in them of this lattice's first frame.
    fn widened(&self, reach: usize, frames: usize) -> (Self, usize) {
        let before = reach.min(self.first / self.step);
        let last = self.first + (self.count.max(1) - 1) * self.step;
        let after = reach.min(frames.saturating_sub(last + 1) / self.step);
        (
            Self {
                first: self.first - before * self.step,
                step: self.step,
                count: before + self.count + after,
            },
            before,
        )
    }

    fn frame(&self, k: usize) -> usize {
        self.first + k * self.step
    }
}

/// The distances in context between the frames of lattice `la` of `ka` and those of `lb` of
/// `kb` (`la.count` rows of `lb.count`): for two frames `i` and `j`, the set distance between the
/// poses within `half` frames of `i` and those within `half` frames of `j`, windows clipped at
/// each capture's ends. A window holds the frames of its lattice's stride, so a long segment
/// sampled at a stride is compared in a context sampled at the same stride (at stride 1, every
/// frame: the direct search's context).
fn context_block(
    ka: &RowKernel,
    la: Lattice,
    kb: &RowKernel,
    lb: Lattice,
    half: usize,
) -> Vec<f32> {
    let (na, nb) = (la.count, lb.count);
    let mut out = vec![0f32; na * nb];
    if na == 0 || nb == 0 {
        return out;
    }
    // Each side's window, in steps of its lattice, and the widened lattices every window lies in.
    let (ra, rb) = (half / la.step, half / lb.step);
    let (wa, oa) = la.widened(ra, ka.frames());
    let (wb, ob) = lb.widened(rb, kb.frames());
    // The raw pose distances between the widened lattices (b's frames gathered, so that a
    // stride computes only the frames it keeps).
    let gathered;
    let (kb, cols) = if wb.step == 1 {
        (kb, wb.first..wb.first + wb.count)
    } else {
        let frames: Vec<usize> = (0..wb.count).map(|c| wb.frame(c)).collect();
        gathered = kb.gather(&frames);
        (&gathered, 0..wb.count)
    };
    let mut raw = vec![0f32; wa.count * wb.count];
    for r in 0..wa.count {
        ka.fill_range_against(
            kb,
            wa.frame(r),
            cols.clone(),
            &mut raw[r * wb.count..][..wb.count],
        );
    }
    if half == 0 || (ra == 0 && rb == 0) {
        for i in 0..na {
            out[i * nb..][..nb].copy_from_slice(&raw[(i + oa) * wb.count + ob..][..nb]);
        }
        return out;
    }
    let (ca, cb) = (wa.count, wb.count);
    // near_b[r][jb]: the least distance from widened row r to the window of b's frame jb; then
    // there[ia][jb], its mean over the window of a's frame ia.
    let mut near_b = vec![0f32; ca * nb];
    for r in 0..ca {
        let mins = sliding_min(&raw[r * cb..][..cb], rb);
        near_b[r * nb..][..nb].copy_from_slice(&mins[ob..ob + nb]);
    }
    // And back: near_a[c][ia], the least distance from widened column c to the window of a's
    // frame ia; its mean over the window of b's frame jb.
    let mut near_a = vec![0f32; cb * na];
    let mut column = vec![0f32; ca];
    for c in 0..cb {
        for (r, v) in column.iter_mut().enumerate() {
            *v = raw[r * cb + c];
        }
        let mins = sliding_min(&column, ra);
        near_a[c * na..][..na].copy_from_slice(&mins[oa..oa + na]);
    }
    // Window means by prefix sums, in double precision.
    let mut sum_b = vec![0f64; (ca + 1) * nb];
    for r in 0..ca {
        for jb in 0..nb {
            sum_b[(r + 1) * nb + jb] = sum_b[r * nb + jb] + near_b[r * nb + jb] as f64;
        }
    }
    let mut sum_a = vec![0f64; (cb + 1) * na];
    for c in 0..cb {
        for ia in 0..na {
            sum_a[(c + 1) * na + ia] = sum_a[c * na + ia] + near_a[c * na + ia] as f64;
        }
    }
    let window = |k: usize, radius: usize, count: usize| {
        (k.saturating_sub(radius), (k + radius + 1).min(count))
    };
    for ia in 0..na {
        let (lo_a, hi_a) = window(ia + oa, ra, ca);
        for jb in 0..nb {
            let (lo_b, hi_b) = window(jb + ob, rb, cb);
            let there = (sum_b[hi_a * nb + jb] - sum_b[lo_a * nb + jb]) / (hi_a - lo_a) as f64;
            let back = (sum_a[hi_b * na + ia] - sum_a[lo_b * na + ia]) / (hi_b - lo_b) as f64;
            out[ia * nb + jb] = 0.5 * (there as f32 + back as f32);
        }
    }
    out
}

/// A weighted K-medoids clustering of a few hundred items.
#[derive(Clone, Debug, PartialEq)]
pub struct Weighted {
    /// The medoid items, one per cluster.
    pub medoids: Vec<usize>,
    /// The cluster of each item.
    pub assignment: Vec<usize>,
    /// `sum_i w_i d(i, medoid(i))`.
    pub cost: f64,
}

/// PAM (Kaufman and Rousseeuw) on `n` items with weights `w` and the full distance matrix `d`
/// (row-major, `n * n`): greedy BUILD, then the best single swap while one lowers the weighted
/// cost. Deterministic: ties go to the lower index.
pub fn weighted_pam(n: usize, k: usize, w: &[f64], d: &[f64]) -> Weighted {
    let k = k.clamp(1, n.max(1));
    if n == 0 {
        return Weighted {
            medoids: Vec::new(),
            assignment: Vec::new(),
            cost: 0.0,
        };
    }
    let at = |i: usize, j: usize| d[i * n + j];
    // BUILD.
    let mut medoids: Vec<usize> = Vec::with_capacity(k);
    let mut nearest = vec![f64::INFINITY; n];
    while medoids.len() < k {
        let mut best = (f64::INFINITY, usize::MAX);
        for c in (0..n).filter(|c| !medoids.contains(c)) {
            let cost: f64 = (0..n).map(|j| w[j] * nearest[j].min(at(j, c))).sum();
            if cost < best.0 {
                best = (cost, c);
            }
        }
        let c = best.1;
        medoids.push(c);
        for (j, slot) in nearest.iter_mut().enumerate() {
            *slot = slot.min(at(j, c));
        }
    }
    // SWAP.
    let mut cost = total_cost(n, &medoids, w, &at);
    for _ in 0..1000 {
        // Nearest and second-nearest medoid slot of every item.
        let (first, second): (Vec<(usize, f64)>, Vec<f64>) = (0..n)
            .map(|j| {
                let mut best = (0, f64::INFINITY);
                let mut next = f64::INFINITY;
                for (s, &m) in medoids.iter().enumerate() {
                    let v = at(j, m);
                    if v < best.1 {
                        next = best.1;
                        best = (s, v);
                    } else if v < next {
                        next = v;
                    }
                }
                (best, next)
            })
            .unzip();
        let mut best = (cost, usize::MAX, usize::MAX);
        for c in (0..n).filter(|c| !medoids.contains(c)) {
            for s in 0..medoids.len() {
                let mut new = 0.0;
                for j in 0..n {
                    let without = if first[j].0 == s {
                        second[j]
                    } else {
                        first[j].1
                    };
                    new += w[j] * without.min(at(j, c));
                }
                if new < best.0 - 1e-12 * best.0.abs() {
                    best = (new, s, c);
                }
            }
        }
        if best.1 == usize::MAX {
            break;
        }
        medoids[best.1] = best.2;
        cost = total_cost(n, &medoids, w, &at);
    }
    let assignment = assign(n, &medoids, &at);
    Weighted {
        medoids,
        assignment,
        cost,
    }
}

fn total_cost(n: usize, medoids: &[usize], w: &[f64], at: &impl Fn(usize, usize) -> f64) -> f64 {
    (0..n)
        .map(|j| {
            w[j] * medoids
                .iter()
                .map(|&m| at(j, m))
                .fold(f64::INFINITY, f64::min)
        })
        .sum()
}

fn assign(n: usize, medoids: &[usize], at: &impl Fn(usize, usize) -> f64) -> Vec<usize> {
    (0..n)
        .map(|j| {
            let mut best = (0, f64::INFINITY);
            for (s, &m) in medoids.iter().enumerate() {
                let v = at(j, m);
                if v < best.1 {
                    best = (s, v);
                }
            }
            best.0
        })
        .collect()
}

/// What the medoid sweep needs to score a clustering as the direct search scores one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scoring {
    /// The weight `w` of compression in Eq. 5.
    pub omega: f64,
    /// The least seconds a medoid is charged in `R` (0 for the paper's objective).
    pub floor_secs: f64,
    /// The seconds of every capture together.
    pub total_secs: f64,
    /// The largest pose distance (Eq. 4's normaliser): the largest of the chunks'.
    pub d_max: f64,
    /// `sum over segments of seconds × distance to its chunk medoid`: the error already inside
    /// the chunks' classes, which merging adds to.
    pub within_secs_distance: f64,
}

/// The chunk medoids merged at one K, and its point of the score-against-K curve.
#[derive(Clone, Debug, PartialEq)]
pub struct MedoidRun {
    /// The clustering of the chunk medoids.
    pub clustering: Weighted,
    /// Its scores.
    pub point: SweepPoint,
}

/// Clusters the `n` chunk medoids (weights `w`: the seconds each one's class covers; `lengths`:
/// each medoid's own seconds; `d`: their distances) at every K of `ks` and scores each as Eq. 3
/// to 5 would, each chunk segment standing for itself by its chunk medoid: `R` charges the final
/// medoids' lengths (floored), `E'` adds the distance from each chunk medoid to its final medoid,
/// weighted by its class's seconds, to the error inside the chunks.
pub fn medoid_sweep(
    n: usize,
    w: &[f64],
    lengths: &[f64],
    d: &[f64],
    ks: &[usize],
    scoring: &Scoring,
) -> Vec<MedoidRun> {
    ks.par_iter()
        .map(|&k| {
            let clustering = weighted_pam(n, k, w, d);
            let total = scoring.total_secs.max(f64::MIN_POSITIVE);
            let compression = clustering
                .medoids
                .iter()
                .map(|&m| lengths[m].max(scoring.floor_secs))
                .sum::<f64>()
                / total;
            let error = (scoring.within_secs_distance + clustering.cost) / total;
            let reconstruction_error = if scoring.d_max > 0.0 {
                error / scoring.d_max
            } else {
                0.0
            };
            let mut silhouette = 0.0;
            let weight: f64 = w.iter().sum::<f64>().max(f64::MIN_POSITIVE);
            if clustering.medoids.len() > 1 {
                for i in 0..n {
                    let own = clustering.assignment[i];
                    let a = d[i * n + clustering.medoids[own]];
                    let b = clustering
                        .medoids
                        .iter()
                        .enumerate()
                        .filter(|&(c, _)| c != own)
                        .map(|(_, &m)| d[i * n + m])
                        .fold(f64::INFINITY, f64::min);
                    let width = a.max(b);
                    if width > 0.0 {
                        silhouette += w[i] / weight * (b - a) / width;
                    }
                }
            }
            let fitness =
                1.0 / (scoring.omega * compression + (1.0 - scoring.omega) * reconstruction_error);
            MedoidRun {
                point: SweepPoint {
                    k: clustering.medoids.len(),
                    best_fitness: fitness,
                    silhouette,
                    compression,
                    reconstruction_error,
                },
                clustering,
            }
        })
        .collect()
}

/// The full distance matrix of `pieces` (row-major), computed in parallel.
pub fn distance_matrix(pool: &Pool, pieces: &[Piece]) -> Vec<f64> {
    let n = pieces.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (0..n)
                .map(|j| {
                    if j > i {
                        pool.distance(&pieces[i], &pieces[j])
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            d[i * n + j] = rows[i][j];
            d[j * n + i] = rows[i][j];
        }
    }
    d
}

/// A segment of the merged classification, before it is numbered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assigned {
    /// The segment.
    pub piece: Piece,
    /// Its source frames in its capture.
    pub frames: (usize, usize),
    /// The chunk it came from (an index over every chunk).
    pub chunk: usize,
    /// Its final class (an index into the medoids).
    pub class: usize,
    /// Its distance to that class's medoid.
    pub distance: f64,
}

/// Assigns every segment to its nearest medoid (ties to the lower class), in parallel.
pub fn assign_all(pool: &Pool, segments: &mut [Assigned], medoids: &[Piece]) {
    segments.par_iter_mut().for_each(|s| {
        let mut best = (0, f64::INFINITY);
        for (c, m) in medoids.iter().enumerate() {
            let v = if *m == s.piece {
                0.0
            } else {
                pool.distance(&s.piece, m)
            };
            if v < best.1 {
                best = (c, v);
            }
        }
        s.class = best.0;
        s.distance = best.1;
    });
}

/// The most members a medoid candidate is measured against in [`refine`]; larger classes are
/// sampled at an even stride.
pub const MAX_REFINE_MEMBERS: usize = 96;

/// The most members of a class [`refine`] tries as its medoid, besides the chunk medoids in it,
/// spread evenly over the class.
pub const MAX_REFINE_OPTIONS: usize = 16;

/// Refines a merged classification: for each class, the candidate medoid (among `candidates`,
/// the chunk medoids, that sit in the class, and up to [`MAX_REFINE_OPTIONS`] members spread over
/// it) with the least length-weighted distance to the class's members (sampled evenly when many)
/// replaces the medoid; then every segment is assigned again. Returns whether a medoid changed.
pub fn refine(
    pool: &Pool,
    segments: &mut [Assigned],
    medoids: &mut [Piece],
    candidates: &[Piece],
) -> bool {
    let mut changed = false;
    let k = medoids.len();
    let new: Vec<Piece> = (0..k)
        .into_par_iter()
        .map(|c| {
            let members: Vec<&Assigned> = segments.iter().filter(|s| s.class == c).collect();
            let step = members.len().div_ceil(MAX_REFINE_MEMBERS).max(1);
            let sample: Vec<&Assigned> = members.iter().step_by(step).copied().collect();
            let mut options: Vec<Piece> = candidates
                .iter()
                .copied()
                .filter(|p| members.iter().any(|s| s.piece == *p))
                .collect();
            // And members spread over the class: a chunk's medoid may be a short stretch, which
            // the set distance finds inside many movements; a longer member may lead better.
            let step = members.len().div_ceil(MAX_REFINE_OPTIONS).max(1);
            options.extend(members.iter().step_by(step).map(|s| s.piece));
            if !options.contains(&medoids[c]) {
                options.push(medoids[c]);
            }
            options.sort();
            options.dedup();
            let cost = |m: &Piece| -> f64 {
                sample
                    .iter()
                    .map(|s| {
                        let d = if s.piece == *m {
                            0.0
                        } else {
                            pool.distance(&s.piece, m)
                        };
                        s.piece.len() as f64 * d
                    })
                    .sum()
            };
            let current = cost(&medoids[c]);
            let mut best = (current, medoids[c]);
            for m in options {
                let v = cost(&m);
                if v < best.0 - 1e-12 * best.0.abs() {
                    best = (v, m);
                }
            }
            best.1
        })
        .collect();
    for (old, new) in medoids.iter_mut().zip(new) {
        if *old != new {
            *old = new;
            changed = true;
        }
    }
    if changed {
        assign_all(pool, segments, medoids);
    }
    changed
}

/// Moves cuts where that lowers the objective: each cut between two segments of one capture in
/// different classes (neither a medoid) tries every analysis frame within `radius` of it (both
/// segments keeping at least 4 frames), and takes the one that most lowers the two segments'
/// length-weighted distances to their medoids: the frame-resolution cuts of the direct search's
/// [`crate::analysis::fitness::Problem::refine_cuts`], for the merged classes. The cuts of one
/// junction are scored over every frame of both segments, from one block of frame distances per
/// medoid; the distances stored for the moved segments are
/// [`Pool::distance`]'s. One pass, in parallel over every other cut and then the rest, so that
/// no two moves touch one segment. `strides` gives each capture's source frames per analysis
/// frame. Returns the cuts moved.
pub fn recut(
    pool: &Pool,
    segments: &mut [Assigned],
    medoids: &[Piece],
    strides: &[usize],
    radius: usize,
) -> usize {
    let radius = radius as isize;
    let mut moved = 0;
    for parity in [0, 1] {
        let cuts: Vec<usize> = (1..segments.len())
            .filter(|&i| i % 2 == parity)
            .filter(|&i| {
                let (a, b) = (&segments[i - 1], &segments[i]);
                a.piece.capture == b.piece.capture
                    && a.piece.end == b.piece.start
                    && a.class != b.class
                    && !medoids.contains(&a.piece)
                    && !medoids.contains(&b.piece)
            })
            .collect();
        let moves: Vec<Option<(usize, isize, f64, f64)>> = cuts
            .par_iter()
            .map(|&i| {
                let (a, b) = (segments[i - 1], segments[i]);
                let (ma, mb) = (medoids[a.class], medoids[b.class]);
                let here = a.piece.end as isize;
                let lo = (here - radius).max(a.piece.start as isize + 4);
                let hi = (here + radius).min(b.piece.end as isize - 4);
                if lo > hi || lo > here || hi < here {
                    return None;
                }
                let (lo, hi) = (lo as usize, hi as usize);
                let rows = a.piece.start..b.piece.end;
                let capture = a.piece.capture;
                let to_a = pool.split_distances(capture, rows.clone(), &ma, lo..hi + 1, true);
                let to_b = pool.split_distances(capture, rows.clone(), &mb, lo..hi + 1, false);
                let cost = |cut: usize| {
                    let k = cut - lo;
                    (cut - rows.start) as f64 * to_a[k] + (rows.end - cut) as f64 * to_b[k]
                };
                let now = cost(a.piece.end);
                let mut best: Option<usize> = None;
                let mut best_cost = now;
                for cut in lo..=hi {
                    let c = cost(cut);
                    if cut != a.piece.end && c < best_cost - 1e-12 * best_cost.abs() {
                        best_cost = c;
                        best = Some(cut);
                    }
                }
                best.map(|cut| {
                    let pa = Piece {
                        end: cut,
                        ..a.piece
                    };
                    let pb = Piece {
                        start: cut,
                        ..b.piece
                    };
                    (
                        i,
                        cut as isize - here,
                        pool.distance(&pa, &ma),
                        pool.distance(&pb, &mb),
                    )
                })
            })
            .collect();
        for (i, shift, da, db) in moves.into_iter().flatten() {
            let stride = strides.get(segments[i].piece.capture).copied().unwrap_or(1);
            let cut = (segments[i - 1].piece.end as isize + shift) as usize;
            segments[i - 1].piece.end = cut;
            segments[i - 1].distance = da;
            segments[i].piece.start = cut;
            segments[i].distance = db;
            // The source frame of an analysis frame is its stride's multiple.
            let source = cut * stride;
            segments[i - 1].frames.1 = source;
            segments[i].frames.0 = source;
            moved += 1;
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a line with the distance |a - b|.
    fn line(xs: &[f64]) -> Vec<f64> {
        let n = xs.len();
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                d[i * n + j] = (xs[i] - xs[j]).abs();
            }
        }
        d
    }

    #[test]
    fn segments_of_two_captures_compare_by_their_frames_alone() {
        use crate::motion::synth;
        let capture = synth::generate(&synth::SynthParams::default()).unwrap();
        let params = AnalysisParams {
            segment_metric: SegmentMetric::Chamfer,
            mirror: true,
            ..AnalysisParams::default()
        };
        // The same motion as two captures: a segment matches its copy in the other exactly.
        let pool = Pool {
            sources: vec![
                Source::new(&capture.motion, &params).unwrap(),
                Source::new(&capture.motion, &params).unwrap(),
            ],
            metric: SegmentMetric::Chamfer,
        };
        let a = Piece {
            capture: 0,
            start: 100,
            end: 160,
        };
        let copy = Piece { capture: 1, ..a };
        assert_eq!(pool.distance(&a, &copy), 0.0);
        // Another stretch is farther, the same both ways, and a long segment is sampled.
        let b = Piece {
            capture: 1,
            start: 1500,
            end: 1700,
        };
        let d = pool.distance(&a, &b);
        assert!(d > 0.0);
        assert_eq!(d, pool.distance(&b, &a));
        // Eq. 1 between a segment and its copy is 0 as well.
        let utw = Pool {
            metric: SegmentMetric::Utw,
            ..pool
        };
        assert_eq!(utw.distance(&a, &copy), 0.0);
        assert!(utw.distance(&a, &b) > 0.0);
        // Source frames map to analysis frames on the stride.
        let s = &utw.sources[0];
        assert_eq!(s.stride, 1);
        assert_eq!(s.analysis_range(10, 20), 10..20);
    }

    #[test]
    fn pieces_in_context_compare_as_the_direct_search_compares_them() {
        use crate::motion::synth;
        let capture = synth::generate(&synth::SynthParams::default()).unwrap();
        let params = AnalysisParams {
            segment_metric: SegmentMetric::Chamfer,
            mirror: true,
            context_secs: 0.5,
            cut_every_secs: 0.5,
            ..AnalysisParams::default()
        };
        let prepared = crate::analysis::prepare(&capture.motion, &params).unwrap();
        let pool = Pool {
            sources: vec![Source::new(&capture.motion, &params).unwrap()],
            metric: SegmentMetric::Chamfer,
        };
        assert!(pool.sources[0].context > 0);
        let segments = prepared
            .problem
            .cuts
            .decode(&crate::analysis::segments::Genome::all_cuts(
                prepared.problem.cuts.bits(),
            ));
        // Short segments (no sampling), at the capture's start, middle and end.
        let picks: Vec<_> = [0, 1, segments.len() / 2, segments.len() - 1]
            .iter()
            .map(|&i| segments[i])
            .collect();
        let piece = |s: &crate::analysis::segments::Segment| Piece {
            capture: 0,
            start: s.start_frame,
            end: s.end_frame,
        };
        for a in &picks {
            for b in &picks {
                let direct = prepared.problem.segment_distance(a, b);
                let merged = pool.distance(&piece(a), &piece(b));
                assert!(
                    (direct - merged).abs() <= 1e-5 * direct.max(1e-9),
                    "{a:?} {b:?}: {direct} vs {merged}"
                );
            }
        }
    }

    #[test]
    fn a_cut_moves_to_where_the_poses_change() {
        use crate::motion::synth;
        // Two held poses: frames 0..100 of one, 100..200 of the other, at 30 fps (stride 1).
        let capture = synth::generate(&synth::SynthParams::default()).unwrap();
        let m = &capture.motion;
        let poses: Vec<_> = (0..200)
            .map(|f| m.poses()[if f < 100 { 0 } else { 700 }].clone())
            .collect();
        let held = Motion::new(m.skeleton().clone(), m.frame_time_secs(), poses).unwrap();
        let mut params = AnalysisParams {
            segment_metric: SegmentMetric::Chamfer,
            ..AnalysisParams::default()
        };
        // Poses alone: the jump between the two poses has no speed to count.
        params.features.velocity_weight = 0.0;
        let pool = Pool {
            sources: vec![Source::new(&held, &params).unwrap()],
            metric: SegmentMetric::Chamfer,
        };
        let piece = |start, end| Piece {
            capture: 0,
            start,
            end,
        };
        let medoids = [piece(0, 40), piece(160, 200)];
        let mut segments: Vec<Assigned> = [(0, 40, 0), (40, 96, 0), (96, 160, 1), (160, 200, 1)]
            .iter()
            .map(|&(a, b, class)| Assigned {
                piece: piece(a, b),
                frames: (a, b),
                chunk: 0,
                class,
                distance: pool.distance(&piece(a, b), &medoids[class]),
            })
            .collect();
        assert!(segments[2].distance > 0.0);
        assert_eq!(recut(&pool, &mut segments, &medoids, &[1], 6), 1);
        assert_eq!(segments[1].piece.end, 100);
        assert_eq!(segments[2].piece.start, 100);
        assert_eq!((segments[1].frames.1, segments[2].frames.0), (100, 100));
        assert_eq!(segments[2].distance, 0.0);
        // At the true cut, nothing moves again.
        assert_eq!(recut(&pool, &mut segments, &medoids, &[1], 6), 0);
    }

    #[test]
    fn weighted_pam_finds_two_groups_and_weights_pull_the_medoid() {
        // Two groups on a line; K = 2 puts one medoid in each.
        let xs = [0.0, 1.0, 2.0, 10.0, 11.0, 12.0];
        let d = line(&xs);
        let w = [1.0; 6];
        let c = weighted_pam(6, 2, &w, &d);
        let mut m = c.medoids.clone();
        m.sort();
        assert_eq!(m, vec![1, 4]);
        assert_eq!(c.assignment[0], c.assignment[2]);
        assert_ne!(c.assignment[0], c.assignment[3]);
        assert_eq!(c.cost, 4.0);
        // A heavy item at 0 makes it the first group's medoid: cost 1*1 + 1*2 + 1 + 1 = 5,
        // against 100*1 + 1 + 1 + 1 with the medoid at 1.
        let w = [100.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let c = weighted_pam(6, 2, &w, &d);
        assert!(c.medoids.contains(&0), "{:?}", c.medoids);
        assert_eq!(c.cost, 5.0);
        // K = n leaves nothing to pay; K larger than n is clipped.
        assert_eq!(weighted_pam(6, 9, &[1.0; 6], &d).cost, 0.0);
    }

    #[test]
    fn the_medoid_sweep_scores_each_k_as_eq_3_to_5() {
        let xs = [0.0, 1.0, 10.0, 11.0];
        let d = line(&xs);
        let w = [2.0, 2.0, 2.0, 2.0];
        let lengths = [1.0, 1.0, 1.0, 1.0];
        let scoring = Scoring {
            omega: 0.25,
            floor_secs: 2.0,
            total_secs: 8.0,
            d_max: 4.0,
            within_secs_distance: 8.0,
        };
        let runs = medoid_sweep(4, &w, &lengths, &d, &[1, 2, 4], &scoring);
        assert_eq!(runs.len(), 3);
        // K = 2: medoids cost 2 s each (floored), R = 4 / 8; the two non-medoids are 1 away,
        // weighted 2 each: E' = (8 + 4) / 8 / 4 = 0.375.
        let p = runs[1].point;
        assert_eq!(p.k, 2);
        assert_eq!(p.compression, 0.5);
        assert_eq!(p.reconstruction_error, 0.375);
        assert_eq!(p.best_fitness, 1.0 / (0.25 * 0.5 + 0.75 * 0.375));
        // K = 4: nothing merged, only the error inside the chunks: 8 / 8 / 4.
        assert_eq!(runs[2].point.reconstruction_error, 0.25);
        // The error falls with K, compression rises.
        assert!(runs[0].point.reconstruction_error > p.reconstruction_error);
        assert!(runs[0].point.compression < p.compression);
    }
}
