//! The app's GPU pictures: class strips and the 3D viewport rendered by [`crate::render`] into
//! offscreen targets on eframe's own device, and shown as egui textures. Strips are cached by
//! segment, so a new best classification only renders the strips it does not share with the last,
//! and at most a few per frame, so the UI never stalls on them.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};

use crate::motion::Motion;
use crate::render::geometry::{Camera, Scene};
use crate::render::gpu::{Look, Renderer, Target, save_png};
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
}

impl Pictures {
    /// Builds the pipelines on eframe's device.
    pub fn new(rs: &egui_wgpu::RenderState) -> Self {
        Self {
            renderer: Renderer::new(&rs.device),
            device: rs.device.clone(),
            queue: rs.queue.clone(),
            egui_renderer: rs.renderer.clone(),
            strips: HashMap::new(),
            viewport: None,
            frame_started: std::time::Instant::now(),
            rendered: 0,
            missing: 0,
        }
    }

    /// Forgets every cached strip (a new capture).
    pub fn clear(&mut self) {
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
    }

    /// Whether every strip asked for in the last frame was ready.
    pub fn idle(&self) -> bool {
        self.missing == 0
    }

    /// The texture of a strip, rendering it if this frame's budget allows; `None` until then.
    pub fn strip(&mut self, motion: &Motion, key: StripKey) -> Option<egui::TextureId> {
        if let Some((_, id)) = self.strips.get(&key) {
            return Some(*id);
        }
        if self.rendered > 0 && self.frame_started.elapsed() > STRIP_BUDGET {
            self.missing += 1;
            return None;
        }
        self.rendered += 1;
        let (target, _) = render_strip(
            &self.renderer,
            &self.device,
            &self.queue,
            motion,
            (key.start, key.end),
            key.class,
            key.width,
            key.height,
        )
        .ok()?;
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
            let target = Target::new(&self.device, width, height).ok()?;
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
        self.renderer
            .render(&self.device, &self.queue, target, scene, camera, look);
        Some(*id)
    }

    /// Renders the class sheet of `c` and writes it as a PNG.
    pub fn export_sheet(
        &self,
        motion: &Motion,
        c: &Classification,
        path: &Path,
    ) -> Result<(), String> {
        let sheet = class_sheet(
            &self.renderer,
            &self.device,
            &self.queue,
            motion,
            c,
            &SheetLayout::default(),
        )
        .map_err(|e| e.to_string())?;
        save_png(&sheet, path).map_err(|e| e.to_string())
    }
}
