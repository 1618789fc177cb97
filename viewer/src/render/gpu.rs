//! GPU setup: instance, adapter and device (for a window's surface or none), the per-frame
//! composition of the 3D batches and the egui HUD into one colour target, and offscreen targets
//! read back to RGBA images.
//!
//! Works on any wgpu backend; the tests and benchmarks run on Mesa's software Vulkan (llvmpipe /
//! lavapipe). `WGPU_BACKEND` (e.g. `vulkan`, `gl`) and `WGPU_ADAPTER_NAME` pick one.

use crate::render::batch::Batches;
use crate::render::camera::OrbitCamera;
use crate::render::lines::{DEPTH_FORMAT, LineRenderer};

/// The colour format of offscreen targets (egui prefers a non-sRGB target).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// A device and its queue.
pub struct Gpu {
    /// The instance.
    pub instance: wgpu::Instance,
    /// The adapter in use.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// A device for `instance`, able to present to `surface` when one is given.
    pub fn new(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Gpu, GpuError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
            force_fallback_adapter: false,
            compatible_surface: surface,
            apply_limit_buckets: false,
        }))?;
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("quadwalk-viewer"),
                required_limits:
                    wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
                ..Default::default()
            }))?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// A headless device (no window, no surface).
    pub fn headless() -> Result<Gpu, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        Gpu::new(instance, None)
    }

    /// The adapter's name and backend, for the HUD and reports.
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }
}

/// The GPU.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter: no driver.
    #[error("no GPU adapter (install mesa-vulkan-drivers for software Vulkan): {0}")]
    Adapter(#[from] wgpu::RequestAdapterError),
    /// The adapter would not open a device.
    #[error("cannot open the GPU device: {0}")]
    Device(#[from] wgpu::RequestDeviceError),
    /// An offscreen target of no pixels, or larger than the device allows.
    #[error("image size {width}x{height} is outside 1..={max} pixels per side")]
    Size {
        /// Width asked for, pixels.
        width: u32,
        /// Height asked for, pixels.
        height: u32,
        /// The device's limit, pixels.
        max: u32,
    },
    /// Reading a frame back failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
}

/// The HUD, tessellated, ready to draw.
pub struct HudFrame {
    /// The triangles.
    pub primitives: Vec<egui::ClippedPrimitive>,
    /// Texture uploads and frees.
    pub textures: egui::TexturesDelta,
    /// Pixels per point.
    pub pixels_per_point: f32,
}

/// What a frame does with the HUD.
pub enum HudDraw<'a> {
    /// No HUD.
    None,
    /// A new HUD frame: render it into the HUD layer, then composite the layer.
    Fresh(&'a mut HudFrame),
    /// Composite the HUD layer as last rendered (no egui work at all).
    Cached,
}

/// The HUD compositing policy of the window and of offscreen frames alike: the HUD is laid
/// out and rendered afresh only when a frame asks (its refresh is due, or input changed it);
/// in between, frames composite the layer as last rendered, and the 3D view keeps the
/// rectangle that HUD left it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HudCache {
    viewport: Option<Viewport>,
}

impl HudCache {
    /// The 3D viewport the HUD as last rendered left, when this frame may reuse that HUD: it
    /// is shown, no refresh is asked, and one was rendered.
    pub fn reusable(&self, shown: bool, refresh: bool) -> Option<Viewport> {
        self.viewport.filter(|_| shown && !refresh)
    }

    /// The 3D viewport the HUD as last rendered left, if one was.
    pub fn viewport(&self) -> Option<Viewport> {
        self.viewport
    }

    /// A fresh HUD was rendered, leaving `viewport` to the 3D view.
    pub fn rendered(&mut self, viewport: Viewport) {
        self.viewport = Some(viewport);
    }

    /// What a frame draws of the HUD: the `fresh` one, else the cached layer when the frame
    /// `reused` it, else none.
    pub fn draw(fresh: Option<&mut HudFrame>, reused: Option<Viewport>) -> HudDraw<'_> {
        match (fresh, reused) {
            (Some(f), _) => HudDraw::Fresh(f),
            (None, Some(_)) => HudDraw::Cached,
            (None, None) => HudDraw::None,
        }
    }
}

const COMPOSITE_SHADER: &str = r#"
@group(0) @binding(0) var layer: texture_2d<f32>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(layer, vec2<i32>(p.xy), 0);
}
"#;

struct HudLayer {
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    size: [u32; 2],
}

/// Draws one frame: the clear, the 3D batches in a viewport, the HUD over everything.
///
/// egui renders into its own layer (a texture of the target's size), which a one-texel-per-
/// pixel pass composites over the scene. A caller that knows the HUD has not changed composites
/// the layer as it is ([`HudDraw::Cached`]): on a software rasteriser egui's own pass costs
/// several times the whole 3D view, so the window redraws the HUD at [`HUD_REFRESH_HZ`] and on
/// input.
pub struct FrameRenderer {
    lines: LineRenderer,
    egui: egui_wgpu::Renderer,
    format: wgpu::TextureFormat,
    composite: wgpu::RenderPipeline,
    composite_layout: wgpu::BindGroupLayout,
    layer: Option<HudLayer>,
    depth: Option<(wgpu::TextureView, [u32; 2])>,
}

/// How often the window redraws an unchanged HUD, Hz (it also redraws on every input event).
pub const HUD_REFRESH_HZ: f64 = 10.0;

/// A viewport rectangle in pixels: x, y, width, height.
pub type Viewport = [f32; 4];

impl FrameRenderer {
    /// A renderer for colour targets of `format`.
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> FrameRenderer {
        let device = &gpu.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("hud composite"),
            source: wgpu::ShaderSource::Wgsl(COMPOSITE_SHADER.into()),
        });
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hud layer"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hud composite"),
            bind_group_layouts: &[Some(&composite_layout)],
            immediate_size: 0,
        });
        let composite = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("hud composite"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                buffers: &[],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    // egui's layer holds premultiplied colour.
                    blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        FrameRenderer {
            lines: LineRenderer::new(device, format),
            egui: egui_wgpu::Renderer::new(
                device,
                format,
                egui_wgpu::RendererOptions {
                    dithering: false,
                    ..Default::default()
                },
            ),
            format,
            composite,
            composite_layout,
            layer: None,
            depth: None,
        }
    }

    fn depth_view(&mut self, device: &wgpu::Device, size: [u32; 2]) -> wgpu::TextureView {
        if let Some((view, s)) = &self.depth
            && *s == size
        {
            return view.clone();
        }
        let view = create_texture(
            device,
            "depth",
            size,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        self.depth = Some((view.clone(), size));
        view
    }

    fn layer_view(&mut self, device: &wgpu::Device, size: [u32; 2]) -> wgpu::TextureView {
        if let Some(layer) = &self.layer
            && layer.size == size
        {
            return layer.view.clone();
        }
        let view = create_texture(
            device,
            "hud layer",
            size,
            self.format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hud layer"),
            layout: &self.composite_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        self.layer = Some(HudLayer {
            view: view.clone(),
            bind_group,
            size,
        });
        view
    }

    /// Renders into `target` (of `size` pixels): the batches seen by `camera` inside
    /// `viewport`, then the HUD as `hud` says (a fresh frame's texture deltas are applied and
    /// cleared). Submits the work.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        gpu: &Gpu,
        target: &wgpu::TextureView,
        size: [u32; 2],
        background: [f32; 4],
        batches: &Batches,
        camera: &OrbitCamera,
        viewport: Viewport,
        hud: HudDraw<'_>,
    ) {
        let [vx, vy, vw, vh] = clamp_viewport(viewport, size);
        let depth = self.depth_view(&gpu.device, size);
        self.lines.prepare(
            &gpu.device,
            &gpu.queue,
            batches,
            &camera.view_proj(vw / vh.max(1.0)),
            &camera.eye(),
            [vw, vh],
        );
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let mut buffers = Vec::new();
        let composite = match hud {
            HudDraw::None => false,
            HudDraw::Cached => self.layer.as_ref().is_some_and(|l| l.size == size),
            HudDraw::Fresh(frame) => {
                let layer = self.layer_view(&gpu.device, size);
                let screen = egui_wgpu::ScreenDescriptor {
                    size_in_pixels: size,
                    pixels_per_point: frame.pixels_per_point,
                };
                for (id, deltas) in &frame.textures.set {
                    for delta in deltas {
                        self.egui
                            .update_texture(&gpu.device, &gpu.queue, *id, delta);
                    }
                }
                buffers = self.egui.update_buffers(
                    &gpu.device,
                    &gpu.queue,
                    &mut encoder,
                    &frame.primitives,
                    &screen,
                );
                {
                    let mut pass = encoder
                        .begin_render_pass(&wgpu::RenderPassDescriptor {
                            label: Some("hud"),
                            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                                view: &layer,
                                resolve_target: None,
                                ops: wgpu::Operations {
                                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                                    store: wgpu::StoreOp::Store,
                                },
                                depth_slice: None,
                            })],
                            depth_stencil_attachment: None,
                            occlusion_query_set: None,
                            timestamp_writes: None,
                            multiview_mask: None,
                        })
                        .forget_lifetime();
                    self.egui.render(&mut pass, &frame.primitives, &screen);
                }
                for id in &frame.textures.free {
                    self.egui.free_texture(id);
                }
                frame.textures.clear();
                true
            }
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: f64::from(background[0]),
                            g: f64::from(background[1]),
                            b: f64::from(background[2]),
                            a: f64::from(background[3]),
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                    depth_slice: None,
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                occlusion_query_set: None,
                timestamp_writes: None,
                multiview_mask: None,
            });
            if vw >= 1.0 && vh >= 1.0 {
                pass.set_viewport(vx, vy, vw, vh, 0.0, 1.0);
                self.lines.draw(&mut pass);
            }
            if let (true, Some(layer)) = (composite, &self.layer) {
                pass.set_viewport(0.0, 0.0, size[0] as f32, size[1] as f32, 0.0, 1.0);
                pass.set_pipeline(&self.composite);
                pass.set_bind_group(0, &layer.bind_group, &[]);
                pass.draw(0..3, 0..1);
            }
        }
        buffers.push(encoder.finish());
        gpu.queue.submit(buffers);
    }
}

fn create_texture(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size[0].max(1),
                height: size[1].max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

/// Keeps a viewport inside the target.
fn clamp_viewport(v: Viewport, size: [u32; 2]) -> Viewport {
    let (w, h) = (size[0] as f32, size[1] as f32);
    let x = v[0].clamp(0.0, w);
    let y = v[1].clamp(0.0, h);
    [x, y, v[2].clamp(0.0, w - x), v[3].clamp(0.0, h - y)]
}

/// An offscreen colour target with a readback buffer.
pub struct Offscreen {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    readback: wgpu::Buffer,
    size: [u32; 2],
    padded_row: u32,
}

impl Offscreen {
    /// A `width` × `height` target of [`OFFSCREEN_FORMAT`].
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Result<Offscreen, GpuError> {
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(GpuError::Size { width, height, max });
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_row = (width * 4).div_ceil(align) * align;
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Ok(Offscreen {
            texture,
            view,
            readback,
            size: [width, height],
            padded_row,
        })
    }

    /// The view to render into.
    pub fn view(&self) -> &wgpu::TextureView {
        &self.view
    }

    /// Width and height, pixels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// Copies the target back to the CPU (waits for the GPU).
    pub fn read(&self, gpu: &Gpu) -> Result<image::RgbaImage, GpuError> {
        let [w, h] = self.size;
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        encoder.copy_texture_to_buffer(
            self.texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue.submit([encoder.finish()]);
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|_| GpuError::Readback("the readback was dropped".to_owned()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let mut pixels = Vec::with_capacity((w * h * 4) as usize);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            for row in data.chunks(self.padded_row as usize).take(h as usize) {
                pixels.extend_from_slice(&row[..(w * 4) as usize]);
            }
        }
        self.readback.unmap();
        image::RgbaImage::from_raw(w, h, pixels)
            .ok_or_else(|| GpuError::Readback("its size does not match the image".to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viewports_stay_inside_the_target() {
        assert_eq!(
            clamp_viewport([-5.0, 10.0, 500.0, 500.0], [100, 200]),
            [0.0, 10.0, 100.0, 190.0]
        );
    }
}
