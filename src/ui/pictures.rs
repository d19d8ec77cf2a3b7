//! The app's GPU pictures: class strips and the 3D viewport rendered by [`crate::render`] into
//! offscreen targets on eframe's own device, and shown as egui textures. Strips are cached by
//! segment, so a new best classification only renders the strips it does not share with the last,
//! and at most a few per frame, so the UI never stalls on them.

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};

use crate::motion::Motion;
use crate::render::geometry::{Camera, Scene};
use crate::render::gpu::{Look, RenderError, Renderer, Target, save_png};
use crate::render::sheet::{SheetLayout, class_sheet, render_strip};
use crate::report::Classification;

/// Time a frame may spend rendering strips (at least one is rendered per frame): software
/// rendering takes a few milliseconds a strip, and the UI must stay responsive.
const STRIP_BUDGET: std::time::Duration = std::time::Duration::from_millis(6);
/// Cached strips kept before the cache is emptied.
const STRIP_CACHE: usize = 400;

/// Which strip: a segment, in a class's colour, at a size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StripKey {
    /// The capture (an index into the open captures).
    pub capture: usize,
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
    /// The class (its colour).
    pub class: usize,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// GPU state of the app.
pub struct Pictures {
    device: wgpu::Device,
    queue: wgpu::Queue,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    renderer: Renderer,
    strips: HashMap<StripKey, (Target, egui::TextureId)>,
    viewport: Option<(Target, egui::TextureId)>,
    frame_started: std::time::Instant,
    rendered: usize,
    missing: usize,
    /// Medoid strips asked for but not ready, this frame and the last: while there are any,
    /// other members wait, so each class shows its medoid first.
    medoids_missing: usize,
    medoids_pending: bool,
    /// Strips the device refused, not tried again: they stay placeholders.
    failed: HashMap<StripKey, String>,
    /// The first GPU error not shown yet: a refused render, or one the device reported outside
    /// any error scope (which would otherwise panic in wgpu's default handler).
    error: Arc<Mutex<Option<String>>>,
    graphics: String,
}

impl Pictures {
    /// Builds the pipelines on eframe's device, and routes the device's uncaptured errors to
    /// [`Pictures::take_error`] and stderr instead of a panic.
    pub fn new(rs: &egui_wgpu::RenderState) -> Result<Self, RenderError> {
        let error: Arc<Mutex<Option<String>>> = Arc::default();
        let sink = error.clone();
        rs.device
            .on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let message = format!("graphics error: {e}");
                eprintln!("{message}");
                if let Ok(mut slot) = sink.lock() {
                    slot.get_or_insert(message);
                }
            }));
        Ok(Self {
            renderer: Renderer::new(&rs.device)?,
            device: rs.device.clone(),
            queue: rs.queue.clone(),
            egui_renderer: rs.renderer.clone(),
            strips: HashMap::new(),
            viewport: None,
            frame_started: std::time::Instant::now(),
            rendered: 0,
            missing: 0,
            medoids_missing: 0,
            medoids_pending: false,
            failed: HashMap::new(),
            error,
            graphics: String::new(),
        }
        .described(rs))
    }

    fn described(mut self, rs: &egui_wgpu::RenderState) -> Self {
        let info = rs.adapter.get_info();
        self.graphics = format!(
            "{} on {} ({:?} colour path)",
            info.backend,
            info.name,
            self.renderer.color_path()
        );
        self
    }

    /// The backend, adapter and colour path, as "gl on llvmpipe (...) (ShaderEncode colour path)".
    pub fn graphics(&self) -> &str {
        &self.graphics
    }

    /// The first GPU error since the last call, to show in the window.
    pub fn take_error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    fn report(&self, e: &RenderError) {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert_with(|| e.to_string());
        }
    }

    /// How many strips the device refused (they show as placeholders).
    pub fn failed_strips(&self) -> usize {
        self.failed.len()
    }

    /// Forgets every cached strip (a new capture).
    pub fn clear(&mut self) {
        self.failed.clear();
        let mut r = self.egui_renderer.write();
        for (_, (_, id)) in self.strips.drain() {
            r.free_texture(&id);
        }
    }

    /// Starts a frame's budget of strip renders.
    pub fn begin_frame(&mut self) {
        // Emptied between frames, never during one: a texture freed mid-frame would be missing
        // from shapes already laid out.
        if self.strips.len() >= STRIP_CACHE {
            self.clear();
        }
        self.frame_started = std::time::Instant::now();
        self.rendered = 0;
        self.missing = 0;
        self.medoids_pending = self.medoids_missing > 0;
        self.medoids_missing = 0;
    }

    /// Whether every strip asked for in the last frame was ready.
    pub fn idle(&self) -> bool {
        self.missing == 0
    }

    /// Whether a strip is rendered already.
    pub fn has_strip(&self, key: &StripKey) -> bool {
        self.strips.contains_key(key)
    }

    /// The texture of a strip, rendering it if this frame's budget allows; `None` until then,
    /// and for good if the device refused it (the error goes to [`Pictures::take_error`]).
    /// Medoid strips go first: while one was missing in the last frame, other strips wait.
    pub fn strip(
        &mut self,
        motion: &Motion,
        key: StripKey,
        medoid: bool,
    ) -> Option<egui::TextureId> {
        if let Some((_, id)) = self.strips.get(&key) {
            return Some(*id);
        }
        if self.failed.contains_key(&key) {
            return None;
        }
        let over_budget = self.rendered > 0 && self.frame_started.elapsed() > STRIP_BUDGET;
        if over_budget || (!medoid && self.medoids_pending) {
            self.missing += 1;
            self.medoids_missing += usize::from(medoid);
            return None;
        }
        self.rendered += 1;
        let rendered = render_strip(
            &self.renderer,
            &self.device,
            &self.queue,
            motion,
            (key.start, key.end),
            key.class,
            key.width,
            key.height,
        );
        let (target, _) = match rendered {
            Ok(r) => r,
            Err(e) => {
                self.report(&e);
                self.failed.insert(key, e.to_string());
                return None;
            }
        };
        let id = self.egui_renderer.write().register_native_texture(
            &self.device,
            &target.gamma_view,
            wgpu::FilterMode::Linear,
        );
        self.strips.insert(key, (target, id));
        Some(id)
    }

    /// Renders the viewport's scene at `width` by `height` pixels and returns its texture.
    pub fn viewport(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        look: &Look,
        width: u32,
        height: u32,
    ) -> Option<egui::TextureId> {
        let resize = self
            .viewport
            .as_ref()
            .is_none_or(|(t, _)| (t.width, t.height) != (width, height));
        if resize {
            let target = match self.renderer.target(&self.device, width, height) {
                Ok(t) => t,
                Err(e) => {
                    self.report(&e);
                    return None;
                }
            };
            let mut r = self.egui_renderer.write();
            let id = match self.viewport.take() {
                Some((_, id)) => {
                    r.update_egui_texture_from_wgpu_texture(
                        &self.device,
                        &target.gamma_view,
                        wgpu::FilterMode::Linear,
                        id,
                    );
                    id
                }
                None => r.register_native_texture(
                    &self.device,
                    &target.gamma_view,
                    wgpu::FilterMode::Linear,
                ),
            };
            self.viewport = Some((target, id));
        }
        let (target, id) = self.viewport.as_ref()?;
        match self
            .renderer
            .render(&self.device, &self.queue, target, scene, camera, look)
        {
            Ok(()) => Some(*id),
            Err(e) => {
                self.report(&e);
                None
            }
        }
    }

    /// Renders the class sheet of `c`, each strip from its own capture of `motions` (in the
    /// order of `c.captures`), and writes it as a PNG.
    pub fn export_sheet(
        &self,
        motions: &[&Motion],
        c: &Classification,
        path: &Path,
    ) -> Result<(), String> {
        let sheet = class_sheet(
            &self.renderer,
            &self.device,
            &self.queue,
            motions,
            c,
            &SheetLayout::default(),
        )
        .map_err(|e| e.to_string())?;
        save_png(&sheet, path).map_err(|e| e.to_string())
    }
}
