//! The `--screenshot` mode: once enough generations have arrived (or the run has ended) and the
//! pictures are drawn, pause the search, ask egui for a screenshot, write it as PNG, print the UI
//! frame times, and close the window.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eframe::egui;

use super::run::{Run, RunStatus};

/// Frame-time bookkeeping, to report how responsive the UI stays during a run: the CPU time of
/// each frame's UI pass, and how many frames the window shows a second.
#[derive(Default)]
pub struct FrameTimes {
    /// CPU time of each `ui` call while a run was active, in milliseconds (the last 2,000).
    busy_ms: Vec<f64>,
    /// Frames shown while a run was active, in all.
    frames: usize,
    /// When the first and the latest of them began.
    span: Option<(Instant, Instant)>,
    /// Wall time between consecutive frames during the run, in milliseconds (the last 2,000).
    interval_ms: Vec<f64>,
}

/// Entries kept of each series.
const KEPT: usize = 2000;

fn keep(v: &mut Vec<f64>, x: f64) {
    if v.len() >= KEPT {
        v.remove(0);
    }
    v.push(x);
}

/// The median, the 95th percentile and the maximum of `v`.
fn quantiles(v: &[f64]) -> Option<(f64, f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Some((at(0.5), at(0.95), v[v.len() - 1]))
}

impl FrameTimes {
    /// Records one frame that began at `began` and whose UI pass took `ms` milliseconds.
    pub fn push(&mut self, began: Instant, ms: f64) {
        keep(&mut self.busy_ms, ms);
        self.frames += 1;
        self.span = Some(match self.span {
            None => (began, began),
            Some((first, last)) => {
                keep(&mut self.interval_ms, (began - last).as_secs_f64() * 1e3);
                (first, began)
            }
        });
    }

    /// Ends a stretch of frames (a run ended): the gap to the next run's frames is no interval.
    pub fn pause(&mut self) {
        self.span = None;
    }

    /// The UI pass's CPU time: median, 95th percentile and maximum, in milliseconds.
    pub fn summary(&self) -> Option<(f64, f64, f64)> {
        quantiles(&self.busy_ms)
    }

    /// The wall time between frames shown: median, 95th percentile and maximum, milliseconds.
    pub fn intervals(&self) -> Option<(f64, f64, f64)> {
        quantiles(&self.interval_ms)
    }

    /// Frames shown a second during the run, from the intervals recorded.
    pub fn frames_per_sec(&self) -> Option<f64> {
        let total: f64 = self.interval_ms.iter().sum();
        (total > 0.0).then(|| self.interval_ms.len() as f64 / (total / 1e3))
    }

    /// Frames recorded.
    pub fn len(&self) -> usize {
        self.frames
    }

    /// Whether no frame was recorded.
    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }
}

/// What the app looks like this frame, as far as the screenshot cares.
pub struct Scene<'a> {
    /// The run, if any.
    pub run: Option<&'a Run>,
    /// Whether an error is in the banner.
    pub error_shown: bool,
    /// Whether a capture is loading.
    pub loading: bool,
    /// Whether every picture is drawn.
    pub pictures_idle: bool,
}

/// The screenshot in progress.
pub struct Screenshot {
    out: PathBuf,
    after_generations: usize,
    requested: bool,
    frames_waited: usize,
    done: Option<Receiver<Result<(), String>>>,
    failure: Arc<Mutex<Option<String>>>,
}

impl Screenshot {
    /// A screenshot to `out` once `after_generations` generation reports have arrived.
    pub fn new(out: PathBuf, after_generations: usize) -> Self {
        Self {
            out,
            after_generations,
            requested: false,
            frames_waited: 0,
            done: None,
            failure: Arc::default(),
        }
    }

    /// Where the screenshot's failure lands, if writing the PNG fails: read it once the window
    /// has closed, to exit non-zero.
    pub fn report_failure_to(&mut self, sink: Arc<Mutex<Option<String>>>) {
        self.failure = sink;
    }

    /// One frame's step; returns true when the search should be paused now.
    pub fn step(&mut self, ctx: &egui::Context, scene: Scene<'_>, times: &FrameTimes) -> bool {
        if let Some(rx) = &self.done {
            if let Ok(result) = rx.try_recv() {
                self.finish(result, times);
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            ctx.request_repaint_after(Duration::from_millis(50));
            return false;
        }
        if !self.ready(&scene) {
            ctx.request_repaint_after(Duration::from_millis(50));
            return false;
        }
        if !self.requested {
            // Hold the search so the picture settles: no new bests, every strip drawn.
            self.requested = true;
            ctx.request_repaint();
            return true;
        }
        if !scene.pictures_idle || self.frames_waited < 2 {
            self.frames_waited += usize::from(scene.pictures_idle);
            ctx.request_repaint();
            return false;
        }
        self.request(ctx);
        false
    }

    fn ready(&self, scene: &Scene<'_>) -> bool {
        match scene.run {
            Some(r) => {
                r.generations_seen() >= self.after_generations && r.live().is_some()
                    || matches!(r.status(), RunStatus::Finished | RunStatus::Stopped)
                    || matches!(r.status(), RunStatus::Failed(_))
            }
            None => scene.error_shown && !scene.loading,
        }
    }

    fn request(&mut self, ctx: &egui::Context) {
        let (tx, rx) = mpsc::channel();
        let path = self.out.clone();
        ctx.request_screenshot(move |image| {
            let picture = crate::render::gpu::Picture {
                width: image.size[0] as u32,
                height: image.size[1] as u32,
                rgba: image.as_raw().to_vec(),
            };
            let _ =
                tx.send(crate::render::gpu::save_png(&picture, &path).map_err(|e| e.to_string()));
        });
        self.done = Some(rx);
        ctx.request_repaint();
    }

    fn finish(&self, result: Result<(), String>, times: &FrameTimes) {
        match result {
            Ok(()) => println!("wrote {}", self.out.display()),
            Err(e) => {
                if let Ok(mut f) = self.failure.lock() {
                    *f = Some(format!(
                        "writing the screenshot {}: {e}",
                        self.out.display()
                    ));
                }
            }
        }
        if let (Some(fps), Some((median, p95, max))) = (times.frames_per_sec(), times.intervals()) {
            println!(
                "ui frames shown during the run: {fps:.1} a second; between frames median \
                 {median:.1} ms, p95 {p95:.1} ms, max {max:.1} ms"
            );
        }
        if let Some((median, p95, max)) = times.summary() {
            println!(
                "ui frame time during the run: median {median:.2} ms, p95 {p95:.2} ms, \
                 max {max:.2} ms over {} frames",
                times.len()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_shown_a_second_come_from_the_gaps_between_frames() {
        let mut t = FrameTimes::default();
        let start = Instant::now();
        // Four frames 250 ms apart, each a 5 ms pass: 4 frames a second, whatever the pass.
        for i in 0..4 {
            t.push(start + Duration::from_millis(250 * i), 5.0);
        }
        assert_eq!(t.len(), 4);
        assert!((t.frames_per_sec().unwrap() - 4.0).abs() < 1e-9);
        assert_eq!(t.summary(), Some((5.0, 5.0, 5.0)));
        // The gap before the next run's frames is not counted.
        t.pause();
        t.push(start + Duration::from_secs(100), 5.0);
        t.push(start + Duration::from_millis(100_500), 5.0);
        let (median, _, max) = t.intervals().unwrap();
        assert_eq!((median, max), (250.0, 500.0));
    }
}
