//! What the viewport plays: frame ranges of the capture or of the authored motion, one after
//! another, looping or stopping at the end.

/// What is playing in the viewport: a list of frame ranges played one after another, looping.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    /// The ranges, `start..end` in frames, each non-empty.
    ranges: Vec<(usize, usize)>,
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
    /// The open capture.
    Capture,
    /// The motion authored on the timeline.
    Timeline,
}

impl Playback {
    /// Plays `start..end` from its start.
    pub fn new(start: usize, end: usize, label: impl Into<String>) -> Self {
        Self::list(vec![(start, end)], label)
    }

    /// Plays the ranges in order; empty ranges are dropped.
    pub fn list(ranges: Vec<(usize, usize)>, label: impl Into<String>) -> Self {
        let mut ranges: Vec<(usize, usize)> = ranges.into_iter().filter(|(a, b)| b > a).collect();
        if ranges.is_empty() {
            ranges.push((0, 1));
        }
        Self {
            position: ranges[0].0 as f64,
            ranges,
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
        self.index = 0;
        self.position = self.position.min(frames.saturating_sub(1) as f64);
    }

    /// Moves time on by `dt` seconds at `fps`, on to the next range at the end of one, looping.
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
