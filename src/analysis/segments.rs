//! Candidate cuts, the bit-string genome of section 3, and the segment distance of Eq. 1.
//!
//! Segments are 0-based and half-open, `[start, end)` in analysis frames, so the segments of a
//! genome tile the capture exactly. Eq. 1 uses uniform time warping: frame `m = 0..L-1` of the longer
//! segment (length `L`) is matched to frame `floor(m l' / L)` of the shorter one (length `l'`).

use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use thiserror::Error;

use super::distance::DistanceTable;

/// Errors in laying out candidate cuts.
#[derive(Debug, Error, PartialEq)]
pub enum CutsError {
    /// The cut spacing is not a positive finite number of seconds.
    #[error("cut spacing {0} s must be a positive finite number")]
    BadSpacing(f64),
    /// The capture has no frames.
    #[error("the capture has no frames")]
    NoFrames,
    /// The frame time is not a positive finite number of seconds.
    #[error("frame time {0} s must be a positive finite number")]
    BadFrameTime(f64),
    /// The spacing would make more candidate cuts than [`MAX_CANDIDATE_CUTS`].
    #[error(
        "the cut spacing makes {cuts} candidate cuts, more than the limit of {limit}: choose a \
         larger --cut-every-secs"
    )]
    TooManyCuts {
        /// The cuts the spacing would make.
        cuts: usize,
        /// The limit.
        limit: usize,
    },
}

/// The most candidate cuts [`CandidateCuts::regular`] makes: far more than any capture the
/// distance table's own size limit admits (its frames, at one cut per frame), and a bound on the
/// genome length whatever the caller passes.
pub const MAX_CANDIDATE_CUTS: usize = 1_000_000;

/// The pre-allocated cut locations `T_1 .. T_{N-1}` of section 3, in analysis frames.
///
/// # Invariants
/// The cuts are strictly increasing and lie strictly inside `(0, frames)`. Boundary index 0 is
/// frame 0, boundary index `i` in `1..N` is cut `i - 1`, boundary index `N` is `frames`.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateCuts {
    frames: usize,
    cuts: Vec<usize>,
    spacing_secs: f64,
    frame_time_secs: f64,
}

impl CandidateCuts {
    /// Cuts every `every_secs` seconds: at analysis frames `round(m every_secs / frame_time_secs)`
    /// for `m = 1, 2, ...` while inside the capture.
    pub fn regular(
        frames: usize,
        frame_time_secs: f64,
        every_secs: f64,
    ) -> Result<Self, CutsError> {
        if !(every_secs.is_finite() && every_secs > 0.0) {
            return Err(CutsError::BadSpacing(every_secs));
        }
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(CutsError::BadFrameTime(frame_time_secs));
        }
        if frames == 0 {
            return Err(CutsError::NoFrames);
        }
        // Cut m lands on frame round(m * step). With a step of at most one frame every boundary
        // is a cut, so the loop below runs over frames, never over `duration / spacing` (which a
        // huge frame time or a tiny spacing makes astronomically many).
        let step = every_secs / frame_time_secs;
        let count = if step <= 1.0 {
            frames - 1
        } else {
            // Bounded by frames / step < frames.
            ((frames as f64 - 0.5) / step).floor().max(0.0) as usize
        };
        if count > MAX_CANDIDATE_CUTS {
            return Err(CutsError::TooManyCuts {
                cuts: count,
                limit: MAX_CANDIDATE_CUTS,
            });
        }
        let cuts: Vec<usize> = if step <= 1.0 {
            (1..frames).collect()
        } else {
            let mut cuts = Vec::with_capacity(count);
            for m in 1..=count + 1 {
                // The same arithmetic as ever, so existing cut positions do not move.
                let at = (m as f64 * every_secs / frame_time_secs).round();
                if at >= frames as f64 {
                    break;
                }
                let at = at as usize;
                if at > cuts.last().copied().unwrap_or(0) {
                    cuts.push(at);
                }
            }
            cuts
        };
        Ok(Self {
            frames,
            cuts,
            spacing_secs: every_secs,
            frame_time_secs,
        })
    }

    /// The same cuts without the last one when it leaves a final segment shorter than half the
    /// spacing, which would otherwise be a fraction of a second of the performer stopping.
    pub fn without_short_tail(mut self) -> Self {
        if let Some(&last) = self.cuts.last() {
            let tail_secs = (self.frames - last) as f64 * self.frame_time_secs;
            if tail_secs < 0.5 * self.spacing_secs {
                self.cuts.pop();
            }
        }
        self
    }

    /// Cuts at the given frames, which are sorted, deduplicated and clipped to `(0, frames)`.
    pub fn at_frames(frames: usize, mut cuts: Vec<usize>) -> Self {
        cuts.sort_unstable();
        cuts.dedup();
        cuts.retain(|&c| c > 0 && c < frames);
        Self {
            frames,
            cuts,
            spacing_secs: f64::NAN,
            frame_time_secs: 1.0,
        }
    }

    /// Seconds per analysis frame (1 for cuts given frame by frame).
    pub fn frame_time_secs(&self) -> f64 {
        self.frame_time_secs
    }

    /// Seconds between regular cuts (NaN for cuts given frame by frame).
    pub fn spacing_secs(&self) -> f64 {
        self.spacing_secs
    }

    /// The number of analysis frames `T`.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The cut locations, in analysis frames.
    pub fn cuts(&self) -> &[usize] {
        &self.cuts
    }

    /// The number of bits of a genome, `N - 1`.
    pub fn bits(&self) -> usize {
        self.cuts.len()
    }

    /// The most segments a genome can make, `N`.
    pub fn max_segments(&self) -> usize {
        self.cuts.len() + 1
    }

    /// The frame of boundary index `i` (0 is the start, `N` the end).
    pub fn boundary_frame(&self, i: usize) -> usize {
        if i == 0 {
            0
        } else if i > self.cuts.len() {
            self.frames
        } else {
            self.cuts[i - 1]
        }
    }

    /// The segments a genome makes, in time order.
    pub fn decode(&self, genome: &Genome) -> Vec<Segment> {
        let mut segments = Vec::with_capacity(genome.ones() + 1);
        let mut start = 0u32;
        let ends = genome
            .bits
            .iter()
            .enumerate()
            .filter(|(_, b)| **b)
            .map(|(i, _)| i as u32 + 1)
            .chain(std::iter::once(self.cuts.len() as u32 + 1));
        for end in ends {
            segments.push(Segment {
                start_frame: self.boundary_frame(start as usize),
                end_frame: self.boundary_frame(end as usize),
                start_boundary: start,
                end_boundary: end,
            });
            start = end;
        }
        segments
    }
}

/// A bit string `b_1 .. b_{N-1}`: bit `m` set means candidate cut `m` is taken.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Genome {
    /// One flag per candidate cut.
    pub bits: Vec<bool>,
}

/// Hashed 64 bits to a word (the GA looks every genome of every generation up among those it
/// has scored), rather than one byte per bit as the derived hash would.
impl std::hash::Hash for Genome {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        state.write_usize(self.bits.len());
        for word in self.bits.chunks(64) {
            let packed = word
                .iter()
                .enumerate()
                .fold(0u64, |w, (i, &b)| w | (u64::from(b) << i));
            state.write_u64(packed);
        }
    }
}

impl Genome {
    /// The number of cuts taken.
    pub fn ones(&self) -> usize {
        self.bits.iter().filter(|b| **b).count()
    }

    /// A genome with every cut taken (the uniform segmentation).
    pub fn all_cuts(bits: usize) -> Self {
        Self {
            bits: vec![true; bits],
        }
    }
}

/// One segment `[start_frame, end_frame)` of a decoded genome, with the candidate-boundary indices it
/// runs between (which identify it in the segment-distance cache).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Segment {
    /// First analysis frame.
    pub start_frame: usize,
    /// One past the last analysis frame.
    pub end_frame: usize,
    /// Boundary index of the start.
    pub start_boundary: u32,
    /// Boundary index of the end.
    pub end_boundary: u32,
}

impl Segment {
    /// The length in frames, `L(s)`.
    pub fn len_frames(&self) -> usize {
        self.end_frame - self.start_frame
    }
}

/// The segment distance of Eq. 1 computed directly from the table.
pub fn segment_distance(table: &DistanceTable, a: &Segment, b: &Segment) -> f64 {
    let (long, short) = if a.len_frames() >= b.len_frames() {
        (a, b)
    } else {
        (b, a)
    };
    let l = long.len_frames();
    let ls = short.len_frames();
    if l == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for m in 0..l {
        let row = table.row(long.start_frame + m);
        sum += row[short.start_frame + m * ls / l] as f64;
    }
    sum / l as f64
}

/// For every analysis frame and every cell between consecutive candidate boundaries, the least
/// pose distance from the frame to any frame of the cell; optionally also to the mirrored frames.
/// Segments are unions of cells, so these minima give the set distance below exactly. A sparse
/// table over the cells of each frame answers "least distance from this frame to a run of cells"
/// in two look-ups, so one segment pair costs `O(frames of both)` instead of `O(frames²)`.
///
/// # Invariants
/// `mins` holds `levels` layers of `frames * cells` values; layer `l` at `(f, c)` is the least
/// distance from frame `f` to cells `c .. c + 2^l` (where those exist). `mirror_mins` likewise.
#[derive(Clone, Debug)]
pub struct CellMins {
    cells: usize,
    frames: usize,
    mins: Vec<f32>,
    mirror_mins: Option<Vec<f32>>,
}

/// Adds the sparse-table layers above layer 0 (which holds `frames * cells` values).
fn sparse_layers(mut layer0: Vec<f32>, frames: usize, cells: usize) -> Vec<f32> {
    let levels = usize::BITS as usize - cells.max(1).leading_zeros() as usize;
    let size = frames * cells;
    layer0.resize(size * levels, f32::INFINITY);
    for l in 1..levels {
        let half = 1 << (l - 1);
        let (lower, upper) = layer0.split_at_mut(size * l);
        let prev = &lower[size * (l - 1)..];
        let this = &mut upper[..size];
        for f in 0..frames {
            for c in 0..cells {
                let right = if c + half < cells {
                    prev[f * cells + c + half]
                } else {
                    f32::INFINITY
                };
                this[f * cells + c] = prev[f * cells + c].min(right);
            }
        }
    }
    layer0
}

impl CellMins {
    /// Builds the minima from the table, and from the mirrored table (`d(a, mirror(b))` at
    /// `(a, b)`) when it is given.
    pub fn new(
        table: &DistanceTable,
        cuts: &CandidateCuts,
        mirror: Option<&DistanceTable>,
    ) -> Self {
        use rayon::prelude::*;
        let n = table.frames();
        let cells = cuts.max_segments();
        let bounds: Vec<(usize, usize)> = (0..cells)
            .map(|c| (cuts.boundary_frame(c), cuts.boundary_frame(c + 1)))
            .collect();
        let reduce = |row: &[f32], out: &mut [f32]| {
            for (o, &(a, b)) in out.iter_mut().zip(&bounds) {
                *o = row[a..b].iter().fold(f32::INFINITY, |m, &v| m.min(v));
            }
        };
        let layer0 = |table: &DistanceTable| {
            let mut mins = vec![0f32; n * cells];
            mins.par_chunks_mut(cells.max(1))
                .enumerate()
                .for_each(|(a, out)| reduce(table.row(a), out));
            sparse_layers(mins, n, cells)
        };
        let mins = layer0(table);
        let mirror_mins = mirror.map(layer0);
        Self {
            cells,
            frames: n,
            mins,
            mirror_mins,
        }
    }

    /// Whether mirrored minima are present.
    pub fn has_mirror(&self) -> bool {
        self.mirror_mins.is_some()
    }

    /// The mean over the frames of `a` of the least distance to any frame of `b`.
    fn directed(&self, mins: &[f32], a: &Segment, b: &Segment) -> f64 {
        let (c0, c1) = (b.start_boundary as usize, b.end_boundary as usize);
        let cells = self.cells;
        let len = c1 - c0;
        let level = (usize::BITS - 1 - len.leading_zeros()) as usize;
        let layer = &mins[level * self.frames * cells..][..self.frames * cells];
        let (left, right) = (c0, c1 - (1 << level));
        let mut sum = 0.0;
        for f in a.start_frame..a.end_frame {
            sum += layer[f * cells + left].min(layer[f * cells + right]) as f64;
        }
        sum / a.len_frames().max(1) as f64
    }

    /// The symmetric set distance of two segments (a chamfer distance on poses):
    /// `½ (mean over a of the nearest pose in b + mean over b of the nearest pose in a)`, and with
    /// mirroring the smaller of that and the same for `b` mirrored.
    pub fn distance(&self, a: &Segment, b: &Segment) -> f64 {
        let plain = 0.5 * (self.directed(&self.mins, a, b) + self.directed(&self.mins, b, a));
        match &self.mirror_mins {
            None => plain,
            Some(m) => {
                let mirrored = 0.5 * (self.directed(m, a, b) + self.directed(m, b, a));
                plain.min(mirrored)
            }
        }
    }
}

/// The most pair slots the dense part of the cache may hold (8 bytes each: 128 MiB).
const DENSE_CACHE_LIMIT: usize = 1 << 24;

/// A cache of segment distances for the pairs of segments that candidate cuts can make, shared by
/// all threads and all GA runs on the same capture. Values are computed on first use by the same
/// function a direct computation calls, so a cached value is the very number it gives.
///
/// Each segment gets a *slot*. When every possible segment fits (short captures), its slot is
/// computed from its boundaries; otherwise slots are handed out as segments are first seen, up to
/// a capacity. Pairs of slotted segments live in a dense triangular array of atomics; pairs with
/// an unslotted segment go to a hashed overflow. Where a value is stored never changes what it is.
pub struct SegmentCache {
    segments: usize,
    index: SlotIndex,
    dense: Vec<AtomicU64>,
    overflow: Vec<Mutex<HashMap<u64, f64, BuildMix>>>,
}

enum SlotIndex {
    /// Slot = the segment's own index among all possible segments.
    Arithmetic,
    /// Slots handed out in order of first sight, up to `capacity`.
    Assigned {
        ids: std::sync::RwLock<HashMap<u64, u32, BuildMix>>,
        capacity: usize,
    },
}

/// A cheap hasher for the cache's integer keys (a multiply and a rotate, as in FxHash): the keys
/// are indices the cache makes itself, so no defence against crafted collisions is needed.
#[derive(Clone, Copy, Default)]
struct BuildMix;

struct Mix(u64);

impl std::hash::BuildHasher for BuildMix {
    type Hasher = Mix;
    fn build_hasher(&self) -> Mix {
        Mix(0)
    }
}

impl std::hash::Hasher for Mix {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517C_C1B7_2722_0A95);
    }
}

/// Shards of the hashed overflow: enough that two threads rarely meet on one lock.
const SHARDS: usize = 256;

/// A NaN bit pattern that no segment distance produces, marking an empty dense slot.
const EMPTY: u64 = u64::MAX;

fn triangle(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    j * (j + 1) / 2 + i
}

impl SegmentCache {
    /// A cache for the segments of `cuts`.
    pub fn new(cuts: &CandidateCuts) -> Self {
        let n = cuts.max_segments();
        let segments = n * (n + 1) / 2;
        let (index, slots) = if segments.saturating_mul(segments + 1) / 2 <= DENSE_CACHE_LIMIT {
            (SlotIndex::Arithmetic, segments)
        } else {
            // The most slots whose pairs fit the dense limit.
            let capacity = ((2.0 * DENSE_CACHE_LIMIT as f64).sqrt() as usize).saturating_sub(1);
            let ids = std::sync::RwLock::new(HashMap::with_hasher(BuildMix));
            (SlotIndex::Assigned { ids, capacity }, capacity)
        };
        Self {
            segments,
            index,
            dense: (0..slots * (slots + 1) / 2)
                .map(|_| AtomicU64::new(EMPTY))
                .collect(),
            overflow: (0..SHARDS)
                .map(|_| Mutex::new(HashMap::with_hasher(BuildMix)))
                .collect(),
        }
    }

    /// How many distinct segments candidate cuts can make.
    pub fn segment_count(&self) -> usize {
        self.segments
    }

    fn segment_id(s: &Segment) -> usize {
        let (a, b) = (s.start_boundary as usize, s.end_boundary as usize);
        b * (b - 1) / 2 + a
    }

    /// The slot of each segment (`None` when the slots are all taken).
    pub fn slots(&self, segments: &[Segment]) -> Vec<Option<u32>> {
        match &self.index {
            SlotIndex::Arithmetic => segments
                .iter()
                .map(|s| Some(Self::segment_id(s) as u32))
                .collect(),
            SlotIndex::Assigned { ids, capacity } => segments
                .iter()
                .map(|s| {
                    let key = Self::segment_id(s) as u64;
                    if let Some(&id) = read(ids).get(&key) {
                        return Some(id);
                    }
                    let mut ids = write(ids);
                    let next = ids.len();
                    if let Some(&id) = ids.get(&key) {
                        Some(id)
                    } else if next < *capacity {
                        ids.insert(key, next as u32);
                        Some(next as u32)
                    } else {
                        None
                    }
                })
                .collect(),
        }
    }

    /// The distance of two segments with the given slots, from the cache or computed by `compute`
    /// and stored. The cache serves one segment distance only: every call must pass the same
    /// function.
    pub fn get_slotted(
        &self,
        (a, slot_a): (&Segment, Option<u32>),
        (b, slot_b): (&Segment, Option<u32>),
        compute: impl FnOnce() -> f64,
    ) -> f64 {
        let (ia, ib) = (Self::segment_id(a), Self::segment_id(b));
        if ia == ib {
            return 0.0;
        }
        if let (Some(sa), Some(sb)) = (slot_a, slot_b) {
            let slot = &self.dense[triangle(sa as usize, sb as usize)];
            let bits = slot.load(Ordering::Relaxed);
            if bits != EMPTY {
                return f64::from_bits(bits);
            }
            let d = compute();
            // Two threads may both compute a missing value; they store the same number.
            slot.store(d.to_bits(), Ordering::Relaxed);
            return d;
        }
        let key = triangle(ia, ib) as u64;
        let shard =
            &self.overflow[(key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize % SHARDS];
        if let Some(&d) = lock(shard).get(&key) {
            return d;
        }
        let d = compute();
        lock(shard).insert(key, d);
        d
    }

    /// The distance of two segments, from the cache or computed by `compute` and stored.
    pub fn get_or(&self, a: &Segment, b: &Segment, compute: impl FnOnce() -> f64) -> f64 {
        let slots = self.slots(&[*a, *b]);
        self.get_slotted((a, slots[0]), (b, slots[1]), compute)
    }
}

fn read<T>(l: &std::sync::RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    l.read().unwrap_or_else(|e| e.into_inner())
}

fn write<T>(l: &std::sync::RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    l.write().unwrap_or_else(|e| e.into_inner())
}

/// Locks a shard; a poisoned lock still holds valid numbers, so it is used as it is (likewise
/// for `read` and `write`).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(start: usize, end: usize) -> Segment {
        Segment {
            start_frame: start,
            end_frame: end,
            start_boundary: 0,
            end_boundary: 0,
        }
    }

    /// A table over frames 0..4 with d(a, b) = |a - b| (so every value is easy to add by hand).
    fn line_table(n: usize) -> DistanceTable {
        let values = (0..n * n)
            .map(|i| ((i / n) as f32 - (i % n) as f32).abs())
            .collect();
        DistanceTable::from_values(n, values).unwrap()
    }

    #[test]
    fn hostile_spacings_and_frame_times_end_quickly() {
        // A frame time of 1e9 s with cuts every 0.5 s: every frame boundary is a cut, found
        // without stepping through 2e9 spacings per frame.
        let cuts = CandidateCuts::regular(5, 1e9, 0.5).unwrap();
        assert_eq!(cuts.cuts(), &[1, 2, 3, 4]);
        let cuts = CandidateCuts::regular(5, 1.0 / 120.0, 1e-9).unwrap();
        assert_eq!(cuts.cuts(), &[1, 2, 3, 4]);
        // A spacing longer than the capture: no cut.
        assert!(
            CandidateCuts::regular(5, 0.1, 1e300)
                .unwrap()
                .cuts()
                .is_empty()
        );
        assert!(matches!(
            CandidateCuts::regular(MAX_CANDIDATE_CUTS + 2, 1.0, 0.5),
            Err(CutsError::TooManyCuts { .. })
        ));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(CandidateCuts::regular(5, bad, 0.5).is_err());
            assert!(CandidateCuts::regular(5, 0.1, bad).is_err());
        }
    }

    #[test]
    fn regular_cuts_every_second() {
        let cuts = CandidateCuts::regular(100, 0.1, 1.0).unwrap();
        assert_eq!(cuts.cuts(), &[10, 20, 30, 40, 50, 60, 70, 80, 90]);
        // A cut that would land on the last frame boundary is not a cut.
        let cuts = CandidateCuts::regular(90, 0.1, 1.0).unwrap();
        assert_eq!(cuts.cuts(), &[10, 20, 30, 40, 50, 60, 70, 80]);
    }

    #[test]
    fn decode_tiles_the_capture() {
        let cuts = CandidateCuts::at_frames(10, vec![3, 5, 8]);
        let g = Genome {
            bits: vec![true, false, true],
        };
        let s = cuts.decode(&g);
        let spans: Vec<_> = s.iter().map(|s| (s.start_frame, s.end_frame)).collect();
        assert_eq!(spans, vec![(0, 3), (3, 8), (8, 10)]);
        assert_eq!(
            s.iter()
                .map(|s| (s.start_boundary, s.end_boundary))
                .collect::<Vec<_>>(),
            vec![(0, 1), (1, 3), (3, 4)]
        );
        let none = cuts.decode(&Genome {
            bits: vec![false; 3],
        });
        assert_eq!((none[0].start_frame, none[0].end_frame), (0, 10));
    }

    #[test]
    fn eq1_by_hand() {
        let t = line_table(10);
        // Equal lengths: frames (0,5), (1,6), (2,7) match: (5 + 5 + 5) / 3.
        assert_eq!(segment_distance(&t, &seg(0, 3), &seg(5, 8)), 5.0);
        // Longer [0,4) against shorter [6,8): m = 0..3 -> 6 + floor(m * 2 / 4) = 6, 6, 7, 7.
        // |0-6| + |1-6| + |2-7| + |3-7| = 6 + 5 + 5 + 4 = 20, over L = 4.
        assert_eq!(segment_distance(&t, &seg(0, 4), &seg(6, 8)), 5.0);
        // Longer [2,5) against one frame [9,10): 7 + 6 + 5 = 18, over 3.
        assert_eq!(segment_distance(&t, &seg(2, 5), &seg(9, 10)), 6.0);
        // Symmetric, and zero on itself.
        assert_eq!(
            segment_distance(&t, &seg(6, 8), &seg(0, 4)),
            segment_distance(&t, &seg(0, 4), &seg(6, 8))
        );
        assert_eq!(segment_distance(&t, &seg(2, 6), &seg(2, 6)), 0.0);
    }

    /// The set distance straight from its definition, over full tables.
    fn brute_chamfer(d: &dyn Fn(usize, usize) -> f64, a: &Segment, b: &Segment) -> f64 {
        let directed = |x: &Segment, y: &Segment| {
            (x.start_frame..x.end_frame)
                .map(|i| {
                    (y.start_frame..y.end_frame)
                        .map(|j| d(i, j))
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / x.len_frames() as f64
        };
        0.5 * (directed(a, b) + directed(b, a))
    }

    #[test]
    fn cell_minima_give_the_set_distance_exactly() {
        use rand::{RngExt, SeedableRng};
        let n = 23;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut plain = vec![0f32; n * n];
        let mut mirror = vec![0f32; n * n];
        for a in 0..n {
            for b in a..n {
                let v = if a == b {
                    0.0
                } else {
                    rng.random_range(0..100) as f32
                };
                plain[a * n + b] = v;
                plain[b * n + a] = v;
                let m = rng.random_range(0..100) as f32;
                mirror[a * n + b] = m;
                mirror[b * n + a] = m;
            }
        }
        let table = DistanceTable::from_values(n, plain.clone()).unwrap();
        // A mirrored table has no zero diagonal, so it is built without that check.
        let mirrored = DistanceTable::wrap(n, mirror.clone());
        let cuts = CandidateCuts::at_frames(n, vec![3, 4, 9, 12, 17, 20]);
        let with_mirror = CellMins::new(&table, &cuts, Some(&mirrored));
        let without = CellMins::new(&table, &cuts, None);
        let all = cuts.decode(&Genome::all_cuts(cuts.bits()));
        // Every segment the cuts can make: from boundary i to boundary j.
        let mut segments = Vec::new();
        for i in 0..all.len() {
            for j in i..all.len() {
                segments.push(Segment {
                    start_frame: all[i].start_frame,
                    end_frame: all[j].end_frame,
                    start_boundary: all[i].start_boundary,
                    end_boundary: all[j].end_boundary,
                });
            }
        }
        let d = |a: usize, b: usize| plain[a * n + b] as f64;
        let dm = |a: usize, b: usize| mirror[a * n + b] as f64;
        for a in &segments {
            for b in &segments {
                let exact = brute_chamfer(&d, a, b);
                assert!((without.distance(a, b) - exact).abs() < 1e-9, "{a:?} {b:?}");
                let exact_m = exact.min(brute_chamfer(&dm, a, b));
                assert!(
                    (with_mirror.distance(a, b) - exact_m).abs() < 1e-9,
                    "{a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn a_short_tail_merges_into_the_last_segment() {
        let cuts = CandidateCuts::regular(95, 0.1, 1.0).unwrap();
        assert_eq!(cuts.cuts().last(), Some(&90));
        // The tail [90, 95) is 0.5 s: not shorter than half the spacing, so it stays.
        assert_eq!(cuts.clone().without_short_tail().cuts().last(), Some(&90));
        let cuts = CandidateCuts::regular(93, 0.1, 1.0).unwrap();
        assert_eq!(cuts.without_short_tail().cuts().last(), Some(&80));
    }

    #[test]
    fn cache_returns_the_direct_value() {
        let t = line_table(10);
        let cuts = CandidateCuts::at_frames(10, vec![2, 4, 6, 8]);
        let cache = SegmentCache::new(&cuts);
        let g = Genome {
            bits: vec![true, false, true, true],
        };
        let s = cuts.decode(&g);
        for a in &s {
            for b in &s {
                let direct = segment_distance(&t, a, b);
                let cached = || cache.get_or(a, b, || segment_distance(&t, a, b));
                assert_eq!(cached().to_bits(), direct.to_bits());
                assert_eq!(cached().to_bits(), direct.to_bits());
            }
        }
    }
}
