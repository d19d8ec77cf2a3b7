//! The first stage of the hierarchical extension: a capture cut into chunks of about
//! `chunk_secs` each, every cut moved to the quietest moment near where it falls, so that a
//! chunk's edge seldom splits a movement.

use std::ops::Range;

use crate::motion::Motion;
use crate::motion::rotation::rotation_angle_between;

/// The source frames of each chunk of `motion`: `ceil(duration / chunk_secs)` chunks (so none is
/// longer than `chunk_secs`, give or take the moved cut) of about equal length, each inner cut moved to the frame of least motion within a tenth of
/// a chunk (at most a third of the gap to the next cut) of its even place. Every cut falls on a
/// multiple of `stride`, so that a chunk's analysis frames are the capture's. The chunks tile
/// `0..frames` and none is empty.
pub fn plan(motion: &Motion, chunk_secs: f64, stride: usize) -> Vec<Range<usize>> {
    let frames = motion.len_frames();
    let stride = stride.max(1);
    let secs = motion.duration_secs();
    let count = if chunk_secs > 0.0 && chunk_secs.is_finite() {
        (secs / chunk_secs - 1e-9).ceil().max(1.0) as usize
    } else {
        1
    };
    // No chunk shorter than a few analysis frames.
    let count = count.min((frames / (4 * stride)).max(1));
    if count <= 1 {
        return std::iter::once(0..frames).collect();
    }
    let activity = activity(motion);
    let even = frames as f64 / count as f64;
    let reach = ((even / 10.0).min(even / 3.0) as usize).max(1);
    let mut cuts = Vec::with_capacity(count + 1);
    cuts.push(0);
    for i in 1..count {
        let at = (i as f64 * even).round() as usize;
        let lo = at.saturating_sub(reach).max(cuts[cuts.len() - 1] + stride);
        let hi = (at + reach).min(frames - stride);
        let mut best = (f64::INFINITY, at);
        let mut f = lo.div_ceil(stride) * stride;
        while f <= hi {
            if activity[f] < best.0 {
                best = (activity[f], f);
            }
            f += stride;
        }
        let cut = (best.1 / stride) * stride;
        if cut > cuts[cuts.len() - 1] && cut < frames {
            cuts.push(cut);
        }
    }
    cuts.push(frames);
    cuts.windows(2).map(|w| w[0]..w[1]).collect()
}

/// How much the body moves at each source frame: the summed rotation of every joint since the
/// previous frame, smoothed over a quarter of a second.
fn activity(motion: &Motion) -> Vec<f64> {
    let poses = motion.poses();
    let raw: Vec<f64> = (0..poses.len())
        .map(|f| {
            if f == 0 {
                return 0.0;
            }
            poses[f]
                .rotations
                .iter()
                .zip(&poses[f - 1].rotations)
                .map(|(a, b)| rotation_angle_between(*a, *b))
                .sum()
        })
        .collect();
    let half = ((0.125 / motion.frame_time_secs()).round() as usize).max(1);
    let mut prefix = vec![0.0; raw.len() + 1];
    for (i, v) in raw.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    (0..raw.len())
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half + 1).min(raw.len()));
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::synth;

    #[test]
    fn chunks_tile_the_capture_on_the_stride_and_fall_near_even_places() {
        let capture = synth::generate(&synth::SynthParams::default()).unwrap();
        let motion = &capture.motion;
        let frames = motion.len_frames();
        let secs = motion.duration_secs();
        let chunks = plan(motion, secs / 4.0, 4);
        assert_eq!(chunks.len(), 4);
        assert_eq!(chunks[0].start, 0);
        assert_eq!(chunks[3].end, frames);
        for w in chunks.windows(2) {
            assert_eq!(w[0].end, w[1].start);
        }
        let even = frames as f64 / 4.0;
        for (i, c) in chunks.iter().enumerate().skip(1) {
            assert_eq!(c.start % 4, 0, "{chunks:?}");
            let off = (c.start as f64 - i as f64 * even).abs();
            assert!(
                off <= even / 10.0 + 4.0,
                "cut {i} at {} is {off} off",
                c.start
            );
        }
        // One chunk when the capture fits in one; two when it is a little longer.
        assert_eq!(plan(motion, secs * 1.01, 4), vec![0..frames]);
        assert_eq!(plan(motion, secs * 0.9, 4).len(), 2);
    }

    #[test]
    fn a_cut_moves_to_the_still_moment_near_it() {
        // A capture that moves all the time except for a still stretch just after its middle.
        let capture = synth::generate(&synth::SynthParams::default()).unwrap();
        let motion = &capture.motion;
        let frames = motion.len_frames();
        let mut poses = motion.poses().to_vec();
        let still = frames / 2 + frames / 40;
        for f in still - 5..still + 5 {
            poses[f] = poses[still - 6].clone();
        }
        let held = Motion::new(motion.skeleton().clone(), motion.frame_time_secs(), poses).unwrap();
        let chunks = plan(&held, held.duration_secs() / 2.0, 1);
        assert_eq!(chunks.len(), 2);
        let cut = chunks[0].end;
        assert!(
            (still - 5..still + 5).contains(&cut),
            "cut at {cut}, still {still}"
        );
    }
}
