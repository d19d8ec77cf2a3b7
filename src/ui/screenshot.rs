//! The `--screenshot` mode: once enough generations have arrived (or the run has ended) and the
//! pictures are drawn, pause the search, ask egui for a screenshot, write it as PNG, print the UI
//! frame times, and close the window.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use eframe::egui;

use super::run::{Run, RunStatus};

/// Frame-time bookkeeping, to report how responsive the UI stays during a run.
#[derive(Default)]
pub struct FrameTimes {
    /// CPU time of each `ui` call while a run was active, in milliseconds (the last 2,000).
    busy_ms: Vec<f64>,
}

impl FrameTimes {
    /// Records one frame's time.
    pub fn push(&mut self, ms: f64) {
        if self.busy_ms.len() >= 2000 {
            self.busy_ms.remove(0);
        }
        self.busy_ms.push(ms);
    }

    /// The median, the 95th percentile and the maximum, in milliseconds.
    pub fn summary(&self) -> Option<(f64, f64, f64)> {
        if self.busy_ms.is_empty() {
            return None;
        }
        let mut v = self.busy_ms.clone();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Some((at(0.5), at(0.95), v[v.len() - 1]))
    }

    /// Frames recorded.
    pub fn len(&self) -> usize {
        self.busy_ms.len()
    }

    /// Whether no frame was recorded.
    pub fn is_empty(&self) -> bool {
        self.busy_ms.is_empty()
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
        if let Some((median, p95, max)) = times.summary() {
            println!(
                "ui frame time during the run: median {median:.2} ms, p95 {p95:.2} ms, \
                 max {max:.2} ms over {} frames",
                times.len()
            );
        }
    }
}
