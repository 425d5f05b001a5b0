//! The record overlay: every irradiance record as a dot and its validity ellipse,
//! drawn with wgpu inside an egui paint callback, one instanced draw call.
//!
//! A record's validity region at the current K is an ellipse in its tangent plane:
//! semi-axes [`semi_axes`] along `Record::axis` and along `n × axis` (a circle for
//! the split-sphere weightings, where `radius2 == radius`). The shader, the cursor
//! read-out ([`covering`]) and the unit tests use that one definition.
//!
//! The records are drawn into a layer only when what they show changes, and the
//! layer is composited over the image every frame ([`layer`]).
//!
//! Owns: the overlay's GPU resources (pipeline, instance buffer, uploaded only when
//! the records or their colours change, the primary-hit depth texture used to hide
//! occluded discs), the disc styles, and the shader-side culling (records behind
//! the camera or off the image, and discs smaller than their dot, produce no
//! fragments). The records' colours, ellipses, instance data and picking are
//! [`records`]'. Must not touch: the job or the render thread; it draws what the
//! window hands it.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use icpreview::scene::Camera;
use serde::{Deserialize, Serialize};
use std::hash::{Hash, Hasher};
use std::sync::Arc;

mod layer;
mod records;

pub use records::{ColorMode, Instance, frame, instances, pick, ramp, semi_axes};

/// How a record's validity ellipse is drawn (its dot is always drawn).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum DiscStyle {
    /// No ellipse, dots only.
    #[value(name = "dots")]
    Off,
    /// The rims of the records whose ellipse reaches within [`LENS_PT`] of the
    /// cursor, fading out towards the lens's edge; dots elsewhere. The default: on a
    /// dense cache the rims of all records cover the whole image
    /// ([figures](../../docs/defaults.md#overlay-style)), while dots leave it readable and show where records
    /// are, and the lens shows how far they reach where one looks.
    Near,
    /// The rim only: cheap with tens of thousands of overlapping records.
    Outline,
    /// The rim over a faint fill (every covered pixel is shaded and blended once
    /// per record over it: slow with many large, overlapping discs).
    Filled,
}

/// The radius of the cursor's lens in [`DiscStyle::Near`], in points.
pub const LENS_PT: f32 = 90.0;

impl DiscStyle {
    pub const ALL: [DiscStyle; 4] = [DiscStyle::Off, DiscStyle::Near, DiscStyle::Outline, DiscStyle::Filled];
    pub fn name(self) -> &'static str {
        match self {
            DiscStyle::Off => "dots",
            DiscStyle::Near => "near cursor",
            DiscStyle::Outline => "outline",
            DiscStyle::Filled => "filled",
        }
    }
    /// The value the shader reads (`fwd.w`).
    fn code(self) -> f32 {
        match self {
            DiscStyle::Off => 0.0,
            DiscStyle::Outline => 1.0,
            DiscStyle::Filled => 2.0,
            DiscStyle::Near => 3.0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    eye: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    fwd: [f32; 4],
    image: [f32; 4],
    img_rect: [f32; 4],
    viewport: [f32; 4],
    params: [f32; 4],
    cursor: [f32; 4],
}

/// The overlay's GPU resources, kept in egui-wgpu's callback resources.
struct Resources {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    instances: wgpu::Buffer,
    capacity: usize,
    count: u32,
    instances_key: u64,
    depth: Option<(wgpu::Texture, wgpu::BindGroup, [u32; 2])>,
    depth_key: u64,
    layer: layer::Layer,
}

/// Creates the pipeline; call once with the app's wgpu render state.
pub fn init(rs: &egui_wgpu::RenderState) {
    let device = &rs.device;
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("record overlay"),
        source: wgpu::ShaderSource::Wgsl(include_str!("overlay.wgsl").into()),
    });
    let layout = uniform_and_texture_layout(device, "record overlay");
    let attrs = wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4, 3 => Float32x4];
    let instance = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<Instance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &attrs,
    };
    let stages = Stages { label: "record overlay", shader: &shader, vs: "vs_main", fs: "fs_main" };
    let pipeline = premultiplied_pipeline(device, &stages, &layout, &[Some(instance)], rs.target_format);
    let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("record overlay uniforms"),
        size: std::mem::size_of::<Uniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let capacity = 1024;
    let instances = instance_buffer(device, capacity);
    rs.renderer.write().callback_resources.insert(Resources {
        pipeline,
        layout,
        uniforms,
        instances,
        capacity,
        count: 0,
        instances_key: u64::MAX,
        depth: None,
        depth_key: u64::MAX,
        layer: layer::Layer::new(device, rs.target_format),
    });
}

/// A bind group layout of a uniform buffer (binding 0, both stages) and an
/// unfilterable 2-D texture the fragment stage loads from (binding 1): what both of
/// the overlay's pipelines bind.
fn uniform_and_texture_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
        ],
    })
}

/// The bind group of [`uniform_and_texture_layout`]: `uniforms` and `view`.
fn uniform_and_texture_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    view: &wgpu::TextureView,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(view) },
        ],
    })
}

/// A shader's entry points, named for a pipeline.
struct Stages<'a> {
    label: &'a str,
    shader: &'a wgpu::ShaderModule,
    vs: &'a str,
    fs: &'a str,
}

/// A pipeline of `stages` over one bind group of `layout` that blends premultiplied
/// colour into targets of `format` (no depth, one sample).
fn premultiplied_pipeline(
    device: &wgpu::Device,
    stages: &Stages<'_>,
    layout: &wgpu::BindGroupLayout,
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(stages.label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(stages.label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: stages.shader,
            entry_point: Some(stages.vs),
            compilation_options: Default::default(),
            buffers,
        },
        fragment: Some(wgpu::FragmentState {
            module: stages.shader,
            entry_point: Some(stages.fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        multiview_mask: None,
        cache: None,
    })
}

fn instance_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("record overlay instances"),
        size: (capacity * std::mem::size_of::<Instance>()) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// What one frame of the overlay draws.
pub struct Draw {
    pub camera: Camera,
    pub instances: Arc<Vec<Instance>>,
    /// Changes whenever `instances` does.
    pub instances_key: u64,
    /// Changes whenever the instances' dots do (their centres and colours, not the
    /// ellipses' semi-axes, which follow K).
    pub dots_key: u64,
    pub depth: Arc<Vec<f32>>,
    pub depth_key: u64,
    /// The image's rectangle and the viewport (the callback's rectangle), in points.
    pub image_rect: egui::Rect,
    pub viewport: egui::Rect,
    pub opacity: f32,
    pub dot_px: f32,
    pub disc: DiscStyle,
    pub picked: Option<usize>,
    /// The cursor over the image, in points (the lens of [`DiscStyle::Near`]).
    pub cursor: Option<egui::Pos2>,
}

impl Draw {
    fn uniforms(&self, ppp: f32, screen_px: [u32; 2]) -> Uniforms {
        let vp = egui::epaint::ViewportInPixels::from_points(&self.viewport, ppp, screen_px);
        let c = &self.camera;
        let f = c.forward();
        let right = f.cross(c.up).normalize();
        let up = right.cross(f);
        let tan_v = (0.5 * c.vfov_deg.to_radians()).tan();
        let tan_h = tan_v * c.width as f32 / c.height as f32;
        // The image origin relative to the viewport's (rounded) origin, in pixels.
        let img_min =
            egui::vec2(self.image_rect.min.x * ppp - vp.left_px as f32, self.image_rect.min.y * ppp - vp.top_px as f32);
        let sx = self.image_rect.width() * ppp / c.width as f32;
        let sy = self.image_rect.height() * ppp / c.height as f32;
        let near = 1e-4 * (c.target - c.eye).length().max(1e-6);
        Uniforms {
            eye: [c.eye.x, c.eye.y, c.eye.z, near],
            right: [right.x, right.y, right.z, tan_h],
            up: [up.x, up.y, up.z, tan_v],
            fwd: [f.x, f.y, f.z, self.disc.code()],
            image: [c.width as f32, c.height as f32, c.width as f32, c.height as f32],
            img_rect: [img_min.x, img_min.y, sx, sy],
            viewport: [vp.width_px.max(1) as f32, vp.height_px.max(1) as f32, vp.left_px as f32, vp.top_px as f32],
            params: [self.opacity, self.dot_px * ppp, self.picked.map_or(-1.0, |i| i as f32), 1.0],
            cursor: match self.cursor {
                Some(p) => [p.x * ppp - vp.left_px as f32, p.y * ppp - vp.top_px as f32, LENS_PT * ppp, 0.0],
                None => [0.0, 0.0, 0.0, 0.0],
            },
        }
    }
}

impl Draw {
    /// Three vertices for the dot, six more for the ellipse where one can show: not
    /// with dots only, nor with the lens while the pointer is off the image (on the
    /// side panel's K slider, say), when the shader would collapse every ellipse
    /// anyway; a software rasteriser spends its time on those vertices.
    fn vertices(&self) -> u32 {
        let ellipses = match self.disc {
            DiscStyle::Off => false,
            DiscStyle::Near => self.cursor.is_some(),
            DiscStyle::Outline | DiscStyle::Filled => true,
        };
        if ellipses { 9 } else { 3 }
    }

    /// What the layer shows: the records' uniforms, the instances (their dots alone
    /// when no ellipse is drawn), the depth they are hidden by.
    fn layer_key(&self, u: &Uniforms, vertices: u32) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        bytemuck::bytes_of(u).hash(&mut h);
        vertices.hash(&mut h);
        if vertices > 3 { self.instances_key } else { self.dots_key }.hash(&mut h);
        self.depth_key.hash(&mut h);
        h.finish()
    }

    /// Uploads the instances (when they changed) and the primary-hit depth (when it
    /// changed or its size did).
    fn upload(&self, device: &wgpu::Device, queue: &wgpu::Queue, res: &mut Resources) {
        if res.instances_key != self.instances_key {
            if self.instances.len() > res.capacity {
                res.capacity = self.instances.len().next_power_of_two();
                res.instances = instance_buffer(device, res.capacity);
            }
            queue.write_buffer(&res.instances, 0, bytemuck::cast_slice(&self.instances));
            res.count = self.instances.len() as u32;
            res.instances_key = self.instances_key;
        }
        let (w, h) = (self.camera.width, self.camera.height);
        let depth_ok = self.depth.len() == w as usize * h as usize;
        if depth_ok && (res.depth_key != self.depth_key || res.depth.as_ref().is_none_or(|d| d.2 != [w, h])) {
            let size = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
            let recreate = res.depth.as_ref().is_none_or(|d| d.2 != [w, h]);
            if recreate {
                let tex = device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("primary-hit depth"),
                    size,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::R32Float,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                    view_formats: &[],
                });
                let view = tex.create_view(&wgpu::TextureViewDescriptor::default());
                let bind = uniform_and_texture_group(device, "record overlay", &res.layout, &res.uniforms, &view);
                res.depth = Some((tex, bind, [w, h]));
            }
            if let Some((tex, _, _)) = &res.depth {
                // Escaped rays: a large finite depth (textures of R32Float may hold
                // inf, but keep the comparison free of inf arithmetic).
                let data: Vec<f32> = self.depth.iter().map(|d| if d.is_finite() { *d } else { 3.0e38 }).collect();
                queue.write_texture(
                    tex.as_image_copy(),
                    bytemuck::cast_slice(&data),
                    wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
                    size,
                );
            }
            res.depth_key = self.depth_key;
        }
    }
}

impl egui_wgpu::CallbackTrait for Draw {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<Resources>() else { return Vec::new() };
        self.upload(device, queue, res);
        let mut u = self.uniforms(screen.pixels_per_point, screen.size_in_pixels);
        let (size, origin) = ([u.viewport[0], u.viewport[1]], [u.viewport[2], u.viewport[3]]);
        // The layer is the viewport: its pixels start at 0.
        u.viewport[2] = 0.0;
        u.viewport[3] = 0.0;
        let vertices = self.vertices();
        if vertices == 3 {
            // Only the ellipses read the lens.
            u.cursor = [0.0; 4];
        }
        let key = self.layer_key(&u, vertices);
        let Resources { pipeline, uniforms, instances, count, depth, layer, .. } = res;
        let (Some((_, bind, _)), true) = (depth.as_ref(), *count > 0) else {
            layer.place(queue, None);
            return Vec::new();
        };
        layer.update(device, encoder, [size[0] as u32, size[1] as u32], key, |pass| {
            queue.write_buffer(uniforms, 0, bytemuck::bytes_of(&u));
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &*bind, &[]);
            pass.set_vertex_buffer(0, instances.slice(..));
            pass.draw(0..vertices, 0..*count);
        });
        // The composite covers the image only: the shader discards every fragment
        // off it.
        let min = [u.img_rect[0], u.img_rect[1]];
        let max = [min[0] + u.img_rect[2] * u.image[0], min[1] + u.img_rect[3] * u.image[1]];
        layer.place(queue, layer::Placement::new(min, max, size, origin));
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(res) = resources.get::<Resources>() {
            res.layer.paint(pass);
        }
    }
}
