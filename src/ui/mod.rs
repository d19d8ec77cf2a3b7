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

use eframe::egui_wgpu::WgpuError;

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
    .map_err(|e| anyhow::anyhow!("{}", window_failure(&e, |v| std::env::var_os(v).is_some())))?;
    // `--screenshot` fails when the picture could not be written.
    let failed = failure.lock().ok().and_then(|f| f.clone());
    match failed {
        Some(e) => Err(anyhow::anyhow!(e)),
        None => Ok(()),
    }
}

/// What to tell a user whose window could not open: eframe's error, with what it means and what
/// to do for the two failures a fresh machine meets, no display and no graphics driver. `set`
/// says whether an environment variable is set.
fn window_failure(e: &eframe::Error, set: impl Fn(&str) -> bool) -> String {
    let headless = !["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"]
        .iter()
        .any(|v| set(v));
    match e {
        // X11 and Wayland are found through these variables; macOS has a display without them.
        eframe::Error::WinitEventLoop(_) | eframe::Error::Winit(_)
            if cfg!(all(unix, not(target_os = "macos"))) && headless =>
        {
            format!(
                "the window could not open: there is no display (DISPLAY and WAYLAND_DISPLAY are \
                 not set). Run it on a desktop, or on a virtual one (`Xvfb :99 &`, then \
                 `DISPLAY=:99 repertoire …`); `repertoire classify` needs no display. ({e})"
            )
        }
        // No adapter, or none that can draw to the window: what a machine without a graphics
        // driver (or without a software one) gives.
        eframe::Error::Wgpu(
            WgpuError::RequestAdapterError(_)
            | WgpuError::CreateSurfaceError(_)
            | WgpuError::NoSurfaceFormatsAvailable,
        ) => {
            let tried = if set("WGPU_BACKEND") {
                ": WGPU_BACKEND is set and limits the drivers tried, so unset it"
            } else {
                " (Vulkan and OpenGL were tried)"
            };
            format!(
                "the window could not open: no graphics driver could draw it{tried}. On Debian or \
                 Ubuntu, `apt-get install libvulkan1 mesa-vulkan-drivers \
                 libegl1 libegl-mesa0 libgl1-mesa-dri` gives software drivers that need no GPU \
                 (`bash .ci/app` in the repository installs them); `repertoire classify` needs \
                 no driver. ({e})"
            )
        }
        _ => format!("the window could not run: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_that_cannot_open_says_why_and_what_to_do() {
        let wgpu = eframe::Error::Wgpu(WgpuError::NoSurfaceFormatsAvailable);
        let none = |_: &str| false;
        let text = window_failure(&wgpu, none);
        assert!(text.contains("no graphics driver") && text.contains("mesa-vulkan-drivers"));
        assert!(!text.contains("WGPU_BACKEND"));
        let text = window_failure(&wgpu, |v| v == "WGPU_BACKEND" || v == "DISPLAY");
        assert!(text.contains("WGPU_BACKEND is set"), "{text}");
        assert!(!text.contains("were tried"), "{text}");

        // Another wgpu failure is not blamed on a missing driver.
        let picked =
            eframe::Error::Wgpu(WgpuError::CustomNativeAdapterSelectionError("none".into()));
        assert!(
            window_failure(&picked, none).starts_with("the window could not run: "),
            "{}",
            window_failure(&picked, none)
        );
        let other = eframe::Error::AppCreation("broken".into());
        assert_eq!(
            window_failure(&other, none),
            "the window could not run: app creation error: broken"
        );
    }
}
