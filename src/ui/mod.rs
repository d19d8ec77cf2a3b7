//! The desktop app: eframe with the wgpu renderer.
//!
//! [`app`] owns the state and runs the frame loop. Its rooms: [`mod@run`] is the view a run's
//! worker events build, [`playback`] what the viewport plays, [`commands`] the actions panels ask
//! for and the file operations behind them, [`dialogs`] the file dialogs, [`screenshot`] the
//! `--screenshot` mode. [`panels`] and [`timeline`] draw a read-only view and return actions,
//! [`pictures`] renders class strips and the viewport on eframe's wgpu device, [`settings`]
//! persists recent files and parameters. The GA runs on the `ga-worker` thread of
//! [`crate::worker`]; the UI only polls it.

pub mod app;
pub mod commands;
pub mod dialogs;
pub mod panels;
pub mod pictures;
pub mod playback;
pub mod run;
pub mod screenshot;
pub mod settings;
pub mod timeline;

use std::sync::{Arc, Mutex};

pub use app::{ReApp, Startup};

/// Opens the window and runs until it is closed.
pub fn run(startup: Startup) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_title("Repertoire")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let failure: Arc<Mutex<Option<String>>> = Arc::default();
    let sink = failure.clone();
    eframe::run_native(
        "Repertoire",
        options,
        Box::new(move |cc| {
            let mut app = ReApp::new(cc, startup);
            app.report_screenshot_failure_to(sink);
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not run: {e}"))?;
    // `--screenshot` fails when the picture could not be written.
    let failed = failure.lock().ok().and_then(|f| f.clone());
    match failed {
        Some(e) => Err(anyhow::anyhow!(e)),
        None => Ok(()),
    }
}
