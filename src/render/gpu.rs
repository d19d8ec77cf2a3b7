//! The wgpu side: pipelines built once (toon shading, inverted-hull outline, grid lines), render
//! targets with their own depth buffer and 4x multisampling, and read-back to RGBA bytes.
//!
//! Every picture the program draws goes through [`Renderer::render`] into a [`Target`]: the
//! app's viewport and class strips (shown as egui textures), the "Export class sheet" PNG and the
//! tests. So what the tests check is exactly what the window shows.

use eframe::egui_wgpu::wgpu;
use thiserror::Error;
use wgpu::util::DeviceExt;

use super::geometry::{Camera, LineVertex, Scene, Vertex};

/// The colour format of targets where the device can view a texture in a second format (Vulkan,
/// Metal, DX12): sRGB storage, linear colours in the shaders, the hardware encodes.
pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The colour format of targets elsewhere (GL, whose textures cannot be viewed in a second
/// format): plain storage, and the shaders write sRGB-encoded colours themselves.
pub const PLAIN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SAMPLES: u32 = 4;

/// Rendering failures.
#[derive(Debug, Error)]
pub enum RenderError {
    /// No adapter (no GPU and no software renderer such as Mesa's lavapipe or llvmpipe).
    #[error("no graphics adapter: {0} (install mesa-vulkan-drivers for software Vulkan)")]
    NoAdapter(String),
    /// The device could not be created.
    #[error("could not open the graphics device: {0}")]
    Device(String),
    /// Reading the picture back failed.
    #[error("reading the picture back failed: {0}")]
    ReadBack(String),
    /// A target of zero or oversized dimensions.
    #[error("a {0} x {1} picture cannot be rendered (at most {2} pixels a side)")]
    Size(u32, u32, u32),
    /// The device refused a texture, a pipeline or a draw (an unsupported format or feature,
    /// memory, a lost device).
    #[error("the graphics device refused {0}: {1}")]
    Gpu(&'static str, String),
}

/// How a target's bytes come to be sRGB-encoded, as egui and PNG files want them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorPath {
    /// An sRGB texture ([`TARGET_FORMAT`]) the hardware encodes into, viewed as plain bytes for
    /// egui: needs `DownlevelFlags::VIEW_FORMATS`.
    SrgbTexture,
    /// A plain texture ([`PLAIN_FORMAT`]); the shaders encode (blending and multisample
    /// resolve then work on encoded values, a slight difference at edges).
    ShaderEncode,
}

impl ColorPath {
    /// The path this device supports: the sRGB texture where it can create one with a plain
    /// view, the shader's encode where not (GL).
    pub fn for_device(device: &wgpu::Device) -> Self {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let probe = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("repertoire view-format probe"),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: TARGET_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[PLAIN_FORMAT],
        });
        let refused = pollster::block_on(scope.pop()).is_some();
        probe.destroy();
        if refused {
            Self::ShaderEncode
        } else {
            Self::SrgbTexture
        }
    }

    /// The format targets are stored and rendered in.
    pub fn format(self) -> wgpu::TextureFormat {
        match self {
            Self::SrgbTexture => TARGET_FORMAT,
            Self::ShaderEncode => PLAIN_FORMAT,
        }
    }
}

/// Runs `f` inside a validation and out-of-memory error scope: what the device refuses becomes
/// an error instead of the uncaptured-error handler's panic.
fn guarded<T>(
    device: &wgpu::Device,
    what: &'static str,
    f: impl FnOnce() -> T,
) -> Result<T, RenderError> {
    let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = f();
    let invalid = pollster::block_on(validation.pop());
    let oom = pollster::block_on(memory.pop());
    match invalid.or(oom) {
        Some(e) => Err(RenderError::Gpu(what, e.to_string())),
        None => Ok(value),
    }
}

/// Encodes a linear colour channel to sRGB.
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The shader's uniforms; layout matches `Uniforms` in `shaders/toon.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    clip_from_world: [[f32; 4]; 4],
    light: [f32; 4],
    /// x: outline width; y: 1 when the shader must sRGB-encode its output.
    outline: [f32; 4],
    outline_color: [f32; 4],
}

/// How a scene is drawn besides its geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Linear RGBA background.
    pub background: [f32; 4],
    /// Outline width in world units (0 draws none).
    pub outline_width: f32,
    /// Linear RGBA outline colour.
    pub outline_color: [f32; 4],
}

/// A picture to draw into: a multisampled colour and depth buffer resolved into a sampleable,
/// copyable texture.
pub struct Target {
    /// The resolved picture, in the [`ColorPath`]'s format.
    pub texture: wgpu::Texture,
    /// A view of `texture` to render into.
    pub view: wgpu::TextureView,
    /// The same bytes viewed as plain `Rgba8Unorm`, for egui: egui treats the texels of the
    /// textures it draws as gamma-encoded, which the bytes are on either path.
    pub gamma_view: wgpu::TextureView,
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Target {
    /// A target of `width` by `height` pixels stored as `path` says (see
    /// [`Renderer::color_path`]).
    pub fn new(
        device: &wgpu::Device,
        path: ColorPath,
        width: u32,
        height: u32,
    ) -> Result<Self, RenderError> {
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Size(width, height, max));
        }
        guarded(device, "a picture texture", || {
            Self::create(device, path, width, height)
        })
    }

    fn create(device: &wgpu::Device, path: ColorPath, width: u32, height: u32) -> Self {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let make = |label, format, samples, usage, view_formats: &[wgpu::TextureFormat]| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        let view_formats: &[wgpu::TextureFormat] = match path {
            ColorPath::SrgbTexture => &[PLAIN_FORMAT],
            ColorPath::ShaderEncode => &[],
        };
        let texture = make(
            "repertoire picture",
            path.format(),
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats,
        );
        let msaa = make(
            "repertoire picture msaa",
            path.format(),
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        let depth = make(
            "repertoire picture depth",
            DEPTH_FORMAT,
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            &[],
        );
        Self {
            view: texture.create_view(&wgpu::TextureViewDescriptor::default()),
            gamma_view: texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("repertoire picture for egui"),
                format: Some(PLAIN_FORMAT),
                ..Default::default()
            }),
            texture,
            msaa: msaa.create_view(&wgpu::TextureViewDescriptor::default()),
            depth: depth.create_view(&wgpu::TextureViewDescriptor::default()),
            width,
            height,
        }
    }
}

/// The pipelines, built once.
pub struct Renderer {
    toon: wgpu::RenderPipeline,
    outline: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    path: ColorPath,
}

impl Renderer {
    /// Compiles `shaders/toon.wgsl` and builds the pipelines for the colour path the device
    /// supports; an error if the device refuses them.
    pub fn new(device: &wgpu::Device) -> Result<Self, RenderError> {
        let path = ColorPath::for_device(device);
        guarded(device, "the figure pipelines", || Self::build(device, path))
    }

    /// How this renderer's targets store colour.
    pub fn color_path(&self) -> ColorPath {
        self.path
    }

    /// A target of `width` by `height` pixels for this renderer.
    pub fn target(
        &self,
        device: &wgpu::Device,
        width: u32,
        height: u32,
    ) -> Result<Target, RenderError> {
        Target::new(device, self.path, width, height)
    }

    fn build(device: &wgpu::Device, path: ColorPath) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("toon.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/toon.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("repertoire uniforms layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("repertoire pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let mesh_attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        let line_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let mesh_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attributes,
        })];
        let line_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attributes,
        })];
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        topology,
                        cull_mode,
                        depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode,
                    front_face: wgpu::FrontFace::Ccw,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: SAMPLES,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: path.format(),
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let triangles = wgpu::PrimitiveTopology::TriangleList;
        Self {
            toon: pipeline(
                "repertoire toon",
                "vs_toon",
                "fs_toon",
                &mesh_buffers,
                triangles,
                Some(wgpu::Face::Back),
                true,
            ),
            // The inverted hull: only the back faces of the pushed-out mesh show, around the edge.
            outline: pipeline(
                "repertoire outline",
                "vs_outline",
                "fs_outline",
                &mesh_buffers,
                triangles,
                Some(wgpu::Face::Front),
                true,
            ),
            lines: pipeline(
                "repertoire grid",
                "vs_line",
                "fs_line",
                &line_buffers,
                wgpu::PrimitiveTopology::LineList,
                None,
                false,
            ),
            layout,
            path,
        }
    }

    /// Draws `scene` through `camera` into `target`, clearing it first; an error if the device
    /// refuses the draw.
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &Target,
        scene: &Scene,
        camera: &Camera,
        look: &Look,
    ) -> Result<(), RenderError> {
        // wgpu panics, rather than reporting, when a buffer made mapped is larger than the
        // device allows, so a scene of many joints is measured first.
        let largest = device.limits().max_buffer_size;
        let buffers = [
            (
                "mesh vertices",
                std::mem::size_of_val(scene.vertices.as_slice()),
            ),
            (
                "mesh indices",
                std::mem::size_of_val(scene.indices.as_slice()),
            ),
            (
                "grid vertices",
                std::mem::size_of_val(scene.lines.as_slice()),
            ),
        ];
        for (what, bytes) in buffers {
            if bytes as u64 > largest {
                return Err(RenderError::Gpu(
                    "a draw",
                    format!(
                        "its {what} take {bytes} bytes, more than the {largest} bytes the \
                         device's largest buffer holds (a skeleton of very many joints)"
                    ),
                ));
            }
        }
        guarded(device, "a draw", || {
            self.draw(device, queue, target, scene, camera, look);
        })
    }

    /// The bind group of one draw's uniforms.
    fn uniforms(
        &self,
        device: &wgpu::Device,
        camera: &Camera,
        look: &Look,
        encode: bool,
    ) -> wgpu::BindGroup {
        let light = (camera.eye.normalize_or_zero() + glam::Vec3::new(0.3, 1.0, 0.2)).normalize();
        let uniforms = Uniforms {
            clip_from_world: camera.clip_from_world.to_cols_array_2d(),
            light: [light.x, light.y, light.z, 0.0],
            outline: [look.outline_width, f32::from(u8::from(encode)), 0.0, 0.0],
            outline_color: look.outline_color,
        };
        let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("repertoire uniforms"),
            contents: bytemuck::bytes_of(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("repertoire uniforms"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buffer.as_entire_binding(),
            }],
        })
    }

    fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &Target,
        scene: &Scene,
        camera: &Camera,
        look: &Look,
    ) {
        let encode = self.path == ColorPath::ShaderEncode;
        let bind_group = self.uniforms(device, camera, look, encode);
        let mesh = (!scene.indices.is_empty()).then(|| {
            (
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("repertoire mesh vertices"),
                    contents: bytemuck::cast_slice(&scene.vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("repertoire mesh indices"),
                    contents: bytemuck::cast_slice(&scene.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
            )
        });
        let lines = (!scene.lines.is_empty()).then(|| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("repertoire grid vertices"),
                contents: bytemuck::cast_slice(&scene.lines),
                usage: wgpu::BufferUsages::VERTEX,
            })
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("repertoire render"),
        });
        {
            let mut background = look.background;
            if encode {
                for c in &mut background[..3] {
                    *c = linear_to_srgb(*c);
                }
            }
            let [r, g, b, a] = background.map(f64::from);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("repertoire pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.msaa,
                    depth_slice: None,
                    resolve_target: Some(&target.view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &bind_group, &[]);
            if let Some(lines) = &lines {
                pass.set_pipeline(&self.lines);
                pass.set_vertex_buffer(0, lines.slice(..));
                pass.draw(0..scene.lines.len() as u32, 0..1);
            }
            if let Some((vertices, indices)) = &mesh {
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.set_pipeline(&self.toon);
                pass.draw_indexed(0..scene.indices.len() as u32, 0, 0..1);
                if look.outline_width > 0.0 {
                    pass.set_pipeline(&self.outline);
                    pass.draw_indexed(0..scene.indices.len() as u32, 0, 0..1);
                }
            }
        }
        queue.submit([encoder.finish()]);
    }
}

/// An RGBA picture read back from a target: 8 bits a channel, sRGB, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

impl Picture {
    /// The pixel at `(x, y)`.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }
}

/// Copies a target's picture back to the CPU, waiting for the GPU.
pub fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    target: &Target,
) -> Result<Picture, RenderError> {
    let unpadded = target.width * 4;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("repertoire read-back"),
        size: u64::from(padded) * u64::from(target.height),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("repertoire read-back"),
    });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &target.texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(target.height),
            },
        },
        wgpu::Extent3d {
            width: target.width,
            height: target.height,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::ReadBack(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::ReadBack(e.to_string()))?
        .map_err(|e| RenderError::ReadBack(e.to_string()))?;
    let mut rgba = Vec::with_capacity((unpadded * target.height) as usize);
    {
        let view = buffer
            .get_mapped_range(..)
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        for row in view.chunks(padded as usize) {
            rgba.extend_from_slice(&row[..unpadded as usize]);
        }
    }
    buffer.unmap();
    Ok(Picture {
        width: target.width,
        height: target.height,
        rgba,
    })
}

/// A device of its own, for rendering without a window (tests, `--sheet` exports): any adapter,
/// a software one included.
pub fn headless_device() -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    // Vulkan (lavapipe without a GPU) first, GL only if that finds nothing: probing GL through
    // EGL with no display prints complaints. `WGPU_BACKEND` overrides both.
    if std::env::var_os("WGPU_BACKEND").is_some() {
        return device_on(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    }
    match headless_device_on(wgpu::Backends::PRIMARY) {
        Err(RenderError::NoAdapter(_)) => headless_device_on(wgpu::Backends::GL),
        other => other,
    }
}

/// A device of its own on one of `backends` (`Backends::GL` to try the GL path on a machine
/// that has Vulkan too).
pub fn headless_device_on(
    backends: wgpu::Backends,
) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends;
    device_on(desc)
}

fn device_on(desc: wgpu::InstanceDescriptor) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::default(),
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("repertoire offscreen"),
        ..Default::default()
    }))
    .map_err(|e| RenderError::Device(e.to_string()))?;
    // What no error scope catches is reported, not panicked on; the failing call's own scope
    // has already turned it into an error.
    device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
        eprintln!("graphics error: {e}");
    }));
    Ok((device, queue))
}

/// Writes a picture as a PNG file, through a temporary file and a rename so a failure leaves no
/// half-written file.
pub fn save_png(picture: &Picture, path: &std::path::Path) -> std::io::Result<()> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, picture.width, picture.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&picture.rgba)
            .map_err(std::io::Error::other)?;
    }
    crate::files::write_atomic(path, &bytes)
}
