//! What the viewport plays: frame ranges of the open captures (each range of its own capture)
//! or of the authored motion, one after another, looping or stopping at the end.

/// What is playing in the viewport: a list of frame ranges played one after another, looping.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    /// The ranges, `start..end` in frames, each non-empty.
    ranges: Vec<(usize, usize)>,
    /// The capture of each range (an index into the open captures; 0 for the timeline).
    captures: Vec<usize>,
    /// The range playing.
    index: usize,
    /// The current frame within the motion, fractional.
    position: f64,
    playing: bool,
    label: String,
    source: PlaySource,
    /// Whether it starts again at the end (else it stops on the last frame).
    looping: bool,
}

/// Which motion a playback plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaySource {
    /// The open captures (the range's own).
    Capture,
    /// The motion authored on the timeline.
    Timeline,
}

impl Playback {
    /// Plays `start..end` of the first capture from its start.
    pub fn new(start: usize, end: usize, label: impl Into<String>) -> Self {
        Self::list(vec![(start, end)], label)
    }

    /// Plays `start..end` of capture `capture` from its start.
    pub fn of_capture(capture: usize, start: usize, end: usize, label: impl Into<String>) -> Self {
        Self::list_in(vec![(capture, (start, end))], label)
    }

    /// Plays the ranges of the first capture in order; empty ranges are dropped.
    pub fn list(ranges: Vec<(usize, usize)>, label: impl Into<String>) -> Self {
        Self::list_in(ranges.into_iter().map(|r| (0, r)).collect(), label)
    }

    /// Plays `(capture, (start, end))` ranges in order; empty ranges are dropped.
    pub fn list_in(ranges: Vec<(usize, (usize, usize))>, label: impl Into<String>) -> Self {
        let mut ranges: Vec<(usize, (usize, usize))> =
            ranges.into_iter().filter(|(_, (a, b))| b > a).collect();
        if ranges.is_empty() {
            ranges.push((0, (0, 1)));
        }
        let captures = ranges.iter().map(|(c, _)| *c).collect();
        let ranges: Vec<(usize, usize)> = ranges.into_iter().map(|(_, r)| r).collect();
        Self {
            position: ranges[0].0 as f64,
            ranges,
            captures,
            index: 0,
            playing: true,
            label: label.into(),
            source: PlaySource::Capture,
            looping: true,
        }
    }

    /// Plays the authored motion of `frames` frames from `from`.
    pub fn timeline(frames: usize, from: usize, looping: bool) -> Self {
        let mut p = Self::new(0, frames.max(1), "timeline");
        p.position = from.min(frames.saturating_sub(1)) as f64;
        p.source = PlaySource::Timeline;
        p.looping = looping;
        p
    }

    /// The range playing now.
    pub fn range(&self) -> (usize, usize) {
        self.ranges[self.index.min(self.ranges.len() - 1)]
    }

    /// The capture of the range playing now (0 for the timeline).
    pub fn capture(&self) -> usize {
        self.captures
            .get(self.index.min(self.ranges.len() - 1))
            .copied()
            .unwrap_or(0)
    }

    /// The frame to draw.
    pub fn frame(&self) -> usize {
        let (start, end) = self.range();
        (self.position.floor().max(0.0) as usize).clamp(start, end - 1)
    }

    /// Whether time runs.
    pub fn playing(&self) -> bool {
        self.playing
    }

    /// What it is, for the viewport's title.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// Which motion the frames belong to.
    pub fn source(&self) -> PlaySource {
        self.source
    }

    /// Starts or stops time.
    pub fn set_playing(&mut self, playing: bool) {
        self.playing = playing;
    }

    /// Goes to `frame` and holds there.
    pub fn seek(&mut self, frame: usize) {
        self.position = frame as f64;
        self.playing = false;
    }

    /// Sets whether it starts again at the end.
    pub fn set_looping(&mut self, looping: bool) {
        self.looping = looping;
    }

    /// Follows an authored motion that is now `frames` long: one range over all of it, the
    /// position kept within it.
    pub fn follow(&mut self, frames: usize) {
        if self.ranges == [(0, frames)] {
            return;
        }
        self.ranges = vec![(0, frames.max(1))];
        self.captures = vec![0];
        self.index = 0;
        self.position = self.position.min(frames.saturating_sub(1) as f64);
    }

    /// Moves time on by `dt` seconds at `fps`, on to the next range at the end of one, looping.
    /// (Captures opened together share a frame rate, or the timeline could not join them; each
    /// range plays at the rate given.)
    pub fn advance(&mut self, dt: f64, fps: f64) {
        if !self.playing {
            return;
        }
        self.position += dt * fps;
        // Several short ranges may pass in one long frame.
        for _ in 0..self.ranges.len() + 1 {
            let (_, end) = self.range();
            if self.position < end as f64 {
                break;
            }
            if !self.looping && self.index + 1 == self.ranges.len() {
                self.position = end as f64 - 1.0;
                self.playing = false;
                break;
            }
            let over = self.position - end as f64;
            self.index = (self.index + 1) % self.ranges.len();
            let (start, end) = self.range();
            self.position = start as f64 + over.min((end - start) as f64 - 1e-9);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_play_in_turn_and_loop() {
        let mut p = Playback::list(vec![(10, 20), (5, 5), (40, 45)], "two ranges");
        assert_eq!(p.frame(), 10);
        p.advance(0.5, 30.0);
        assert_eq!((p.range(), p.frame()), ((40, 45), 44));
        p.advance(0.1, 30.0);
        assert_eq!((p.range(), p.frame()), ((10, 20), 12));
    }

    #[test]
    fn each_range_plays_its_own_capture() {
        let mut p = Playback::list_in(vec![(1, (10, 20)), (0, (0, 0)), (0, (40, 45))], "two");
        assert_eq!((p.capture(), p.frame()), (1, 10));
        p.advance(0.5, 30.0);
        assert_eq!((p.capture(), p.range(), p.frame()), (0, (40, 45), 44));
        p.advance(0.1, 30.0);
        assert_eq!((p.capture(), p.frame()), (1, 12));
        assert_eq!(Playback::of_capture(2, 5, 9, "one").capture(), 2);
    }

    #[test]
    fn timeline_playback_without_loop_stops_on_the_last_frame() {
        let mut p = Playback::timeline(30, 25, false);
        assert_eq!(p.source(), PlaySource::Timeline);
        p.advance(1.0, 30.0);
        assert_eq!(p.frame(), 29);
        assert!(!p.playing());
        p.follow(10);
        assert_eq!((p.range(), p.frame()), ((0, 10), 9));
        p.seek(3);
        assert_eq!(p.frame(), 3);
    }
}
