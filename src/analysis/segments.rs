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
}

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
        if frames == 0 {
            return Err(CutsError::NoFrames);
        }
        let mut cuts = Vec::new();
        for m in 1.. {
            let at = (m as f64 * every_secs / frame_time_secs).round();
            if at >= frames as f64 {
                break;
            }
            let at = at as usize;
            if at > cuts.last().copied().unwrap_or(0) {
                cuts.push(at);
            }
        }
        Ok(Self {
            frames,
            cuts,
            spacing_secs: every_secs,
        })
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
        }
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
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Genome {
    /// One flag per candidate cut.
    pub bits: Vec<bool>,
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

/// The most entries the dense cache may hold (8 bytes each: 128 MiB).
const DENSE_CACHE_LIMIT: usize = 1 << 24;

/// A cache of Eq. 1 values for every pair of segments that candidate cuts can make, shared by all
/// threads and all GA runs on the same capture. Values are computed by [`segment_distance`] on first
/// use, so a cached value is the very number a direct computation gives.
pub struct SegmentCache {
    segments: usize,
    store: Store,
}

enum Store {
    /// One slot per unordered pair; `EMPTY` marks a slot not yet computed.
    Dense(Vec<AtomicU64>),
    /// For captures with too many candidate segments for a dense array.
    Sharded(Vec<Mutex<HashMap<u64, f64>>>),
}

/// A NaN bit pattern that Eq. 1 never produces, marking an empty dense slot.
const EMPTY: u64 = u64::MAX;

impl SegmentCache {
    /// A cache for the segments of `cuts`.
    pub fn new(cuts: &CandidateCuts) -> Self {
        let n = cuts.max_segments();
        let segments = n * (n + 1) / 2;
        let pairs = segments.saturating_mul(segments + 1) / 2;
        let store = if pairs <= DENSE_CACHE_LIMIT {
            Store::Dense((0..pairs).map(|_| AtomicU64::new(EMPTY)).collect())
        } else {
            Store::Sharded((0..64).map(|_| Mutex::new(HashMap::new())).collect())
        };
        Self { segments, store }
    }

    /// How many distinct segments candidate cuts can make.
    pub fn segment_count(&self) -> usize {
        self.segments
    }

    fn segment_id(s: &Segment) -> usize {
        let (a, b) = (s.start_boundary as usize, s.end_boundary as usize);
        b * (b - 1) / 2 + a
    }

    /// Eq. 1 for two segments, from the cache or computed and stored.
    pub fn distance(&self, table: &DistanceTable, a: &Segment, b: &Segment) -> f64 {
        let (i, j) = {
            let (i, j) = (Self::segment_id(a), Self::segment_id(b));
            if i <= j { (i, j) } else { (j, i) }
        };
        if i == j {
            return 0.0;
        }
        let pair = j * (j + 1) / 2 + i;
        match &self.store {
            Store::Dense(slots) => {
                let slot = &slots[pair];
                let bits = slot.load(Ordering::Relaxed);
                if bits != EMPTY {
                    return f64::from_bits(bits);
                }
                let d = segment_distance(table, a, b);
                // Two threads may both compute a missing value; they store the same number.
                slot.store(d.to_bits(), Ordering::Relaxed);
                d
            }
            Store::Sharded(shards) => {
                let key = pair as u64;
                let shard = &shards[(key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 58) as usize];
                if let Some(&d) = lock(shard).get(&key) {
                    return d;
                }
                let d = segment_distance(table, a, b);
                lock(shard).insert(key, d);
                d
            }
        }
    }
}

/// Locks a shard; a poisoned lock still holds valid numbers, so it is used as it is.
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
                assert_eq!(cache.distance(&t, a, b).to_bits(), direct.to_bits());
                assert_eq!(cache.distance(&t, a, b).to_bits(), direct.to_bits());
            }
        }
    }
}
