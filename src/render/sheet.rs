//! Class pictures: the strip of one segment framed for a picture of a given size, and the class
//! sheet (the paper's Figure 2): one row per class, its medoid's strip first and then a few other
//! members, with a swatch of the class colour at the left and a caption above (the class id, its
//! size in segments and seconds, which strip is the medoid), set in egui's own font.

use eframe::egui::epaint::text::{FontDefinitions, Fonts, TextOptions};
use eframe::egui::{Color32, FontId};
use eframe::egui_wgpu::wgpu;

use super::geometry::{
    Camera, Scene, StripStyle, class_color, fit_orthographic, strip_scene, strip_view_direction,
};
use super::gpu::{Look, Picture, RenderError, Renderer, Target, linear_to_srgb, read_back};
use crate::motion::Motion;
use crate::report::Classification;

/// The background of strips and sheets (linear), a warm paper white.
pub const PAPER: [f32; 4] = [0.87, 0.85, 0.80, 1.0];

/// Outline width of strips, in pixels.
pub const OUTLINE_PX: f32 = 1.8;

/// The look of strips: paper background, a dark outline `outline_width` world units wide.
pub fn strip_look(outline_width: f32) -> Look {
    Look {
        background: PAPER,
        outline_width,
        outline_color: [0.02, 0.02, 0.03, 1.0],
    }
}

/// The strip style for a `width` by `height` picture: poses spaced to fill a wide picture rather
/// than leave it empty at the sides, never closer than the default.
pub fn strip_style(width: u32, height: u32) -> StripStyle {
    let d = StripStyle::default();
    let aspect = width as f64 / height.max(1) as f64;
    // A pose is about 0.6 figure heights wide; the picture holds `aspect * 0.85` of them.
    let fill = (aspect * 0.85 - 0.6) / (d.poses.max(2) - 1) as f64;
    StripStyle {
        spacing: fill.max(d.spacing),
        fade_to: PAPER,
        ..d
    }
}

/// A strip of frames `start..end` in the colour of `class`, with the camera that frames it in a
/// `width` by `height` picture.
pub fn strip(
    motion: &Motion,
    start: usize,
    end: usize,
    class: usize,
    width: u32,
    height: u32,
) -> (Scene, Camera, Look) {
    let style = strip_style(width, height);
    let scene = strip_scene(motion, start, end, class_color(class), &style);
    let bounds = scene
        .bounds()
        .unwrap_or((glam::Vec3::ZERO, glam::Vec3::ONE));
    let camera = fit_orthographic(bounds, strip_view_direction(), width, height, 0.06);
    // World units per pixel, from how far apart a unit step projects: keeps the outline
    // [`OUTLINE_PX`] wide whatever the capture's units and the picture's size.
    let a = camera.to_pixels(bounds.0, width, height);
    let b = camera.to_pixels(bounds.0 + glam::Vec3::Y, width, height);
    let per_unit = match (a, b) {
        (Some(a), Some(b)) => ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt(),
        _ => 1.0,
    };
    let look = strip_look(OUTLINE_PX / per_unit.max(1e-6));
    (scene, camera, look)
}

/// Renders a strip into a new target.
#[allow(clippy::too_many_arguments)] // a picture needs all of these
pub fn render_strip(
    renderer: &Renderer,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    motion: &Motion,
    (start, end): (usize, usize),
    class: usize,
    width: u32,
    height: u32,
) -> Result<(Target, Camera), RenderError> {
    let target = renderer.target(device, width, height)?;
    let (scene, camera, look) = strip(motion, start, end, class, width, height);
    renderer.render(device, queue, &target, &scene, &camera, &look)?;
    Ok((target, camera))
}

/// The sizes of a class sheet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SheetLayout {
    /// Width of the medoid's strip, pixels.
    pub medoid_width: u32,
    /// Width of each other member's strip, pixels.
    pub member_width: u32,
    /// Height of every row, pixels.
    pub row_height: u32,
    /// Other members shown per class.
    pub members: usize,
    /// Gap between pictures and around the sheet, pixels.
    pub gap: u32,
    /// Width of the class-colour swatch at the left of a row.
    pub swatch: u32,
    /// Height of the caption line above each row (0 for none).
    pub caption: u32,
}

impl Default for SheetLayout {
    fn default() -> Self {
        Self {
            medoid_width: 520,
            member_width: 300,
            row_height: 150,
            members: 3,
            gap: 8,
            swatch: 14,
            caption: 22,
        }
    }
}

impl SheetLayout {
    /// The sheet's size for `classes` rows.
    pub fn size(&self, classes: usize) -> (u32, u32) {
        let width = self.gap
            + self.swatch
            + self.gap
            + self.medoid_width
            + self.members as u32 * (self.gap + self.member_width)
            + self.gap;
        let height = self.gap + classes.max(1) as u32 * (self.caption + self.row_height + self.gap);
        (width, height)
    }

    /// The top of row `row`'s caption.
    pub fn caption_y(&self, row: usize) -> u32 {
        self.gap + row as u32 * (self.caption + self.row_height + self.gap)
    }

    /// The top of row `row`'s strips.
    pub fn row_y(&self, row: usize) -> u32 {
        self.caption_y(row) + self.caption
    }

    /// The left edge of the medoid's strip.
    pub fn medoid_x(&self) -> u32 {
        self.gap + self.swatch + self.gap
    }
}

/// The ink of the sheet's captions (sRGB).
pub const CAPTION_INK: [u8; 3] = [38, 38, 44];

/// Renders the whole repertoire as one picture (the paper's Figure 2). `motions` holds the
/// motion of each of the classification's captures, in its order; every strip is drawn from its
/// segment's own capture.
pub fn class_sheet(
    renderer: &Renderer,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    motions: &[&Motion],
    c: &Classification,
    layout: &SheetLayout,
) -> Result<Picture, RenderError> {
    let (width, height) = layout.size(c.classes.len());
    let to8 = |v: f32| (linear_to_srgb(v) * 255.0).round().clamp(0.0, 255.0) as u8;
    let paper = [to8(PAPER[0]), to8(PAPER[1]), to8(PAPER[2]), 255];
    let mut sheet = Picture {
        width,
        height,
        rgba: paper.repeat(width as usize * height as usize),
    };
    let mut fonts = Fonts::new(TextOptions::default(), FontDefinitions::default());
    for (row, class) in c.classes.iter().enumerate() {
        caption(&mut sheet, &mut fonts, c, class.id, layout, row);
        let y = layout.row_y(row);
        let [r, g, b] = super::geometry::class_color_srgb(class.id);
        fill(
            &mut sheet,
            layout.gap,
            y,
            layout.swatch,
            layout.row_height,
            [r, g, b, 255],
        );
        let mut x = layout.medoid_x();
        let mut segments = vec![(class.medoid_segment, layout.medoid_width)];
        segments.extend(
            c.other_members(class.id, layout.members)
                .into_iter()
                .map(|m| (m, layout.member_width)),
        );
        for (segment, w) in segments {
            let s = c.segments[segment];
            let Some(motion) = motions.get(s.capture) else {
                continue;
            };
            let (target, _) = render_strip(
                renderer,
                device,
                queue,
                motion,
                (s.start_frame, s.end_frame),
                class.id,
                w,
                layout.row_height,
            )?;
            let picture = read_back(device, queue, &target)?;
            blit(&mut sheet, &picture, x, y);
            x += w + layout.gap;
        }
    }
    Ok(sheet)
}

/// Row `row`'s caption: the class, its size, and which strip is the medoid.
fn caption(
    sheet: &mut Picture,
    fonts: &mut Fonts,
    c: &Classification,
    class: usize,
    layout: &SheetLayout,
    row: usize,
) {
    if layout.caption == 0 {
        return;
    }
    let members = c.classes.get(class).map_or(0, |cl| cl.members.len());
    let size = (layout.caption as f32 * 0.68).max(6.0);
    let y = layout.caption_y(row) + layout.caption / 6;
    let s = c.classes.get(class).map(|cl| c.segments[cl.medoid_segment]);
    let medoid = s.map_or(String::new(), |s| {
        let of = match c.captures.get(s.capture) {
            Some(capture) if c.captures.len() > 1 => {
                let name = std::path::Path::new(&capture.path)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                format!(" of {}", crate::files::printable(&name))
            }
            _ => String::new(),
        };
        format!(
            " · medoid first: frames {}..{}{of} ({:.1} s)",
            s.start_frame,
            s.end_frame,
            c.segment_secs(&s)
        )
    });
    let text = format!(
        "Class {class} · {members} segment{} · {:.1} s{medoid}",
        if members == 1 { "" } else { "s" },
        c.class_secs(class)
    );
    draw_text(sheet, fonts, &text, layout.gap, y, size, CAPTION_INK);
    let others = layout.medoid_x() + layout.medoid_width + layout.gap;
    if layout.members > 0 && members > 1 && others < sheet.width {
        draw_text(sheet, fonts, "other members", others, y, size, CAPTION_INK);
    }
}

/// Sets `text` at `(x, y)` (its top left) in egui's proportional font, `size` pixels high,
/// blending the glyphs' coverage from the font atlas over the picture.
fn draw_text(
    p: &mut Picture,
    fonts: &mut Fonts,
    text: &str,
    x: u32,
    y: u32,
    size: f32,
    ink: [u8; 3],
) {
    let mut view = fonts.with_pixels_per_point(1.0);
    let galley = view.layout_no_wrap(text.to_string(), FontId::proportional(size), Color32::WHITE);
    let atlas = view.image();
    for placed in &galley.rows {
        for glyph in &placed.row.glyphs {
            let uv = glyph.uv_rect;
            if uv.is_nothing() {
                continue;
            }
            let left = (x as f32 + placed.pos.x + glyph.pos.x + uv.offset.x).round() as i64;
            let top = (y as f32 + placed.pos.y + glyph.pos.y + uv.offset.y).round() as i64;
            for ty in uv.min[1]..uv.max[1] {
                for tx in uv.min[0]..uv.max[0] {
                    let coverage = atlas.pixels[ty as usize * atlas.size[0] + tx as usize].a();
                    let px = left + i64::from(tx - uv.min[0]);
                    let py = top + i64::from(ty - uv.min[1]);
                    blend(p, px, py, ink, coverage);
                }
            }
        }
    }
}

/// Blends `ink` over the pixel at `(x, y)` by `coverage` (0 to 255); outside the picture,
/// nothing.
fn blend(p: &mut Picture, x: i64, y: i64, ink: [u8; 3], coverage: u8) {
    if coverage == 0 || x < 0 || y < 0 || x >= i64::from(p.width) || y >= i64::from(p.height) {
        return;
    }
    let i = pixel_index(p, x as u32, y as u32);
    let a = u32::from(coverage);
    for (k, &c) in ink.iter().enumerate() {
        let d = u32::from(p.rgba[i + k]);
        p.rgba[i + k] = ((u32::from(c) * a + d * (255 - a) + 127) / 255) as u8;
    }
}

/// The offset of pixel `(x, y)`'s first byte, in `usize`: a tall sheet has more bytes than a
/// `u32` counts.
fn pixel_index(p: &Picture, x: u32, y: u32) -> usize {
    (y as usize * p.width as usize + x as usize) * 4
}

fn fill(p: &mut Picture, x0: u32, y0: u32, w: u32, h: u32, color: [u8; 4]) {
    for y in y0..(y0 + h).min(p.height) {
        for x in x0..(x0 + w).min(p.width) {
            let i = pixel_index(p, x, y);
            p.rgba[i..i + 4].copy_from_slice(&color);
        }
    }
}

fn blit(dst: &mut Picture, src: &Picture, x0: u32, y0: u32) {
    for y in 0..src.height {
        if y0 + y >= dst.height {
            break;
        }
        let w = src.width.min(dst.width.saturating_sub(x0)) as usize * 4;
        let s = pixel_index(src, 0, y);
        let d = pixel_index(dst, x0, y0 + y);
        dst.rgba[d..d + w].copy_from_slice(&src.rgba[s..s + w]);
    }
}
