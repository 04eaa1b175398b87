//! GPU side: one pipeline, one vertex and uniform buffer per view, drawn in
//! egui's render pass through an `egui_wgpu` paint callback.
//!
//! The vertex buffer of a view is created once per mesh size (grown when a
//! larger mesh is opened, never shrunk) and overwritten with
//! `Queue::write_buffer` when the shape changes; a frame with an unchanged
//! shape uploads only the 160-byte uniform block.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use nalgebra::Matrix4;

use crate::mesh::GpuVertex;

/// WGSL source of the surface shader (Blinn–Phong headlight, two-sided,
/// optional wireframe from barycentric coordinates).
pub const SHADER: &str = include_str!("surface.wgsl");

/// Depth format the egui pass is configured with (`depth_buffer: 24`).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// The uniform block (`Uniforms` in the shader), 160 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable, PartialEq)]
pub struct Uniforms {
    /// Clip-from-world.
    pub view_proj: [[f32; 4]; 4],
    /// View-from-world (normals use its rotation part).
    pub view: [[f32; 4]; 4],
    /// `x`: wireframe (0/1), `y`: output gamma (1 for an sRGB target,
    /// 1/2.2 otherwise), `z`, `w`: unused.
    pub params: [f32; 4],
    /// Background-independent ambient level in `x`; `y..w` unused.
    pub light: [f32; 4],
}

impl Uniforms {
    /// The block for the given matrices and switches.
    pub fn new(view_proj: Matrix4<f32>, view: Matrix4<f32>, wireframe: bool, srgb: bool) -> Self {
        let m = |m: Matrix4<f32>| -> [[f32; 4]; 4] { m.into() };
        Self {
            view_proj: m(view_proj),
            view: m(view),
            params: [
                if wireframe { 1.0 } else { 0.0 },
                if srgb { 1.0 } else { 1.0 / 2.2 },
                0.0,
                0.0,
            ],
            light: [0.22, 0.0, 0.0, 0.0],
        }
    }
}

/// GPU buffers of one view.
pub struct GpuView {
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    capacity: u64,
    count: u32,
}

/// Everything the paint callbacks need, stored in egui-wgpu's callback
/// resources.
pub struct GpuScene {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    views: Vec<GpuView>,
    /// Whether the target format is sRGB (the shader then skips its gamma).
    pub srgb: bool,
}

impl GpuScene {
    /// Builds the pipeline for `target_format` and registers the scene in
    /// the renderer's callback resources.
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let device = &render_state.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shellpca surface"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shellpca uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: std::num::NonZeroU64::new(
                        std::mem::size_of::<Uniforms>() as u64
                    ),
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shellpca surface"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shellpca surface"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<GpuVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![
                        0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x3
                    ],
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
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                targets: &[Some(wgpu::ColorTargetState {
                    format: render_state.target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        let scene = Self {
            pipeline,
            layout,
            views: Vec::new(),
            srgb: render_state.target_format.is_srgb(),
        };
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(scene);
    }

    /// Makes sure view `index` exists and can hold `needed` vertices.
    fn ensure(&mut self, device: &wgpu::Device, index: usize, needed: usize) {
        let bytes = (needed.max(1) * std::mem::size_of::<GpuVertex>()) as u64;
        while self.views.len() <= index {
            let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("shellpca view uniforms"),
                size: std::mem::size_of::<Uniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("shellpca view uniforms"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                }],
            });
            let vertices = vertex_buffer(device, bytes);
            self.views.push(GpuView {
                uniforms,
                bind_group,
                vertices,
                capacity: bytes,
                count: 0,
            });
        }
        let view = &mut self.views[index];
        if view.capacity < bytes {
            view.vertices = vertex_buffer(device, bytes);
            view.capacity = bytes;
        }
    }

    /// Uploads the vertices of view `index` (called when its shape changed).
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        index: usize,
        vertices: &[GpuVertex],
    ) {
        self.ensure(device, index, vertices.len());
        let view = &mut self.views[index];
        queue.write_buffer(&view.vertices, 0, bytemuck::cast_slice(vertices));
        view.count = vertices.len() as u32;
    }
}

fn vertex_buffer(device: &wgpu::Device, bytes: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("shellpca surface vertices"),
        size: bytes,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The paint callback of one view: writes its uniforms, then draws.
pub struct ViewCallback {
    /// Which [`GpuView`].
    pub index: usize,
    /// Its uniforms this frame.
    pub uniforms: Uniforms,
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(scene) = resources.get_mut::<GpuScene>() {
            scene.ensure(device, self.index, 0);
            queue.write_buffer(
                &scene.views[self.index].uniforms,
                0,
                bytemuck::bytes_of(&self.uniforms),
            );
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(scene) = resources.get::<GpuScene>() else {
            return;
        };
        let Some(view) = scene.views.get(self.index) else {
            return;
        };
        if view.count == 0 {
            return;
        }
        pass.set_pipeline(&scene.pipeline);
        pass.set_bind_group(0, &view.bind_group, &[]);
        pass.set_vertex_buffer(0, view.vertices.slice(..));
        pass.draw(0..view.count, 0..1);
    }
}
