//! The renderer: draws line and point [`Batches`] with wgpu, immediate mode, one upload per
//! frame. It knows world coordinates, a camera matrix and pixels, nothing of robots.
//!
//! Lines are instanced quads expanded in screen space to their pixel width (segments crossing the
//! near plane are clipped in the vertex shader); points are camera-facing discs pulled 1 cm
//! toward the eye so a joint wins over the segments that meet in it. Both depth-test against one
//! `Depth32Float` buffer.

use crate::render::batch::{Batches, Line, Point};
use bytemuck::{Pod, Zeroable};
use nalgebra::{Matrix4, Vector3};

/// The depth buffer's format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

const SHADER: &str = r#"
struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    viewport_px: vec4<f32>,
};
@group(0) @binding(0) var<uniform> g: Globals;

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) uv: vec2<f32>,
};

// Two triangles: x selects the end (0 start, 1 end), y the side (-1, +1).
fn corner(i: u32) -> vec2<f32> {
    var c = array<vec2<f32>, 6>(
        vec2<f32>(0.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0));
    return c[i];
}

const NEAR: f32 = 0.01;

@vertex
fn vs_line(@builtin(vertex_index) vi: u32,
           @location(0) a: vec3<f32>, @location(1) width: f32,
           @location(2) b: vec3<f32>, @location(3) color: vec4<f32>) -> VsOut {
    var out: VsOut;
    out.color = color;
    out.uv = vec2<f32>(0.0, 0.0);
    var ca = g.view_proj * vec4<f32>(a, 1.0);
    var cb = g.view_proj * vec4<f32>(b, 1.0);
    if (ca.w < NEAR && cb.w < NEAR) {
        out.pos = vec4<f32>(0.0, 0.0, -2.0, 1.0);
        return out;
    }
    if (ca.w < NEAR) {
        ca = mix(ca, cb, (NEAR - ca.w) / (cb.w - ca.w));
    }
    if (cb.w < NEAR) {
        cb = mix(cb, ca, (NEAR - cb.w) / (ca.w - cb.w));
    }
    let half_vp = 0.5 * g.viewport_px.xy;
    let sa = ca.xy / ca.w * half_vp;
    let sb = cb.xy / cb.w * half_vp;
    let d = sb - sa;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if (len > 1e-6) {
        dir = d / len;
    }
    let n = vec2<f32>(-dir.y, dir.x);
    let k = corner(vi);
    var c = ca;
    var along = -dir;
    if (k.x > 0.5) {
        c = cb;
        along = dir;
    }
    let offset_px = (n * k.y + along) * 0.5 * width;
    out.pos = vec4<f32>(c.xy + offset_px / half_vp * c.w, c.z, c.w);
    return out;
}

@vertex
fn vs_point(@builtin(vertex_index) vi: u32,
            @location(0) p: vec3<f32>, @location(1) size: f32,
            @location(2) color: vec4<f32>) -> VsOut {
    var out: VsOut;
    let toward = g.eye.xyz - p;
    let lift = toward / max(length(toward), 1e-4) * 0.01;
    let c = g.view_proj * vec4<f32>(p + lift, 1.0);
    let k = corner(vi);
    let q = vec2<f32>(k.x * 2.0 - 1.0, k.y);
    let half_vp = 0.5 * g.viewport_px.xy;
    out.pos = vec4<f32>(c.xy + q * 0.5 * size / half_vp * c.w, c.z, c.w);
    out.color = color;
    out.uv = q;
    return out;
}

@fragment
fn fs_line(in: VsOut) -> @location(0) vec4<f32> {
    return in.color;
}

@fragment
fn fs_point(in: VsOut) -> @location(0) vec4<f32> {
    if (dot(in.uv, in.uv) > 1.0) {
        discard;
    }
    return in.color;
}
"#;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    viewport_px: [f32; 4],
}

struct InstanceBuffer {
    buffer: wgpu::Buffer,
    capacity: u64,
    count: u32,
}

impl InstanceBuffer {
    fn new(device: &wgpu::Device, label: &str, capacity: u64) -> InstanceBuffer {
        InstanceBuffer {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
            count: 0,
        }
    }

    fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
        bytes: &[u8],
        count: usize,
    ) {
        let needed = bytes.len() as u64;
        if needed > self.capacity {
            *self = InstanceBuffer::new(device, label, needed.next_power_of_two());
        }
        if !bytes.is_empty() {
            queue.write_buffer(&self.buffer, 0, bytes);
        }
        self.count = u32::try_from(count).unwrap_or(u32::MAX);
    }
}

/// Draws line and point batches.
pub struct LineRenderer {
    line_pipeline: wgpu::RenderPipeline,
    point_pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    lines: InstanceBuffer,
    points: InstanceBuffer,
}

impl LineRenderer {
    /// Pipelines for a colour target of `format` with a [`DEPTH_FORMAT`] depth buffer.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> LineRenderer {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lines"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lines"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let line_attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Float32x4
        ];
        // The line's `pad` field sits between `b` and `color`: skip it by offset.
        let line_attributes = [
            line_attributes[0],
            line_attributes[1],
            line_attributes[2],
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 32,
                shader_location: 3,
            },
        ];
        let point_attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32, 2 => Float32x4
        ];
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        stride: usize,
                        attributes: &[wgpu::VertexAttribute]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride as u64,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes,
                    })],
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: wgpu::StencilState::default(),
                    bias: wgpu::DepthBiasState::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let line_pipeline = pipeline(
            "lines",
            "vs_line",
            "fs_line",
            std::mem::size_of::<Line>(),
            &line_attributes,
        );
        let point_pipeline = pipeline(
            "points",
            "vs_point",
            "fs_point",
            std::mem::size_of::<Point>(),
            &point_attributes,
        );
        LineRenderer {
            line_pipeline,
            point_pipeline,
            globals,
            bind_group,
            lines: InstanceBuffer::new(device, "line instances", 64 * 1024),
            points: InstanceBuffer::new(device, "point instances", 16 * 1024),
        }
    }

    /// Uploads this frame's batches and camera (`view_proj`, the eye, the viewport in pixels).
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        batches: &Batches,
        view_proj: &Matrix4<f32>,
        eye: &Vector3<f32>,
        viewport_px: [f32; 2],
    ) {
        let g = Globals {
            view_proj: (*view_proj).into(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            viewport_px: [viewport_px[0].max(1.0), viewport_px[1].max(1.0), 0.0, 0.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        self.lines.upload(
            device,
            queue,
            "line instances",
            bytemuck::cast_slice(&batches.lines),
            batches.lines.len(),
        );
        self.points.upload(
            device,
            queue,
            "point instances",
            bytemuck::cast_slice(&batches.points),
            batches.points.len(),
        );
    }

    /// Draws what [`LineRenderer::prepare`] uploaded (the caller sets the viewport).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.bind_group, &[]);
        if self.lines.count > 0 {
            pass.set_pipeline(&self.line_pipeline);
            pass.set_vertex_buffer(0, self.lines.buffer.slice(..));
            pass.draw(0..6, 0..self.lines.count);
        }
        if self.points.count > 0 {
            pass.set_pipeline(&self.point_pipeline);
            pass.set_vertex_buffer(0, self.points.buffer.slice(..));
            pass.draw(0..6, 0..self.points.count);
        }
    }
}
