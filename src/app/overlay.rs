//! The record overlay: every irradiance record as a dot and its validity ellipse,
//! drawn with wgpu inside an egui paint callback, one instanced draw call.
//!
//! A record's validity region at the current K is an ellipse in its tangent plane:
//! semi-axes [`semi_axes`] along [`Record::axis`] and along `n × axis` (a circle for
//! the split-sphere weightings, where `radius2 == radius`). The shader, the cursor
//! read-out ([`covering`]) and the unit tests use that one definition.
//!
//! The records are drawn into a layer only when what they show changes, and the
//! layer is composited over the image every frame ([`layer`]).
//!
//! Owns: the overlay's GPU resources (pipeline, instance buffer, uploaded only when
//! the records or their colours change, the primary-hit depth texture used to hide
//! occluded discs), the colour and disc styles, the shader-side culling (records
//! behind the camera or off the image, and discs smaller than their dot, produce no
//! fragments), and the CPU-side record picking. Must not touch: the job or the render
//! thread; it draws what the window hands it.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use icpreview::irradiance::Record;
use icpreview::irradiance::weight::support;
use icpreview::scene::Camera;
use serde::{Deserialize, Serialize};
use std::hash::{Hash, Hasher};
use std::sync::Arc;

mod layer;

/// How records are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ColorMode {
    /// Validity radius in pixels, on a log scale.
    Radius,
    /// The pass that created the record.
    Pass,
    /// Gradient magnitude relative to irradiance, on a log scale.
    Gradient,
}

impl ColorMode {
    pub const ALL: [ColorMode; 3] = [ColorMode::Radius, ColorMode::Pass, ColorMode::Gradient];
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Radius => "radius",
            ColorMode::Pass => "pass",
            ColorMode::Gradient => "gradient",
        }
    }
}

/// How a record's validity ellipse is drawn (its dot is always drawn).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum DiscStyle {
    /// No ellipse, dots only.
    #[value(name = "dots")]
    Off,
    /// The rims of the records whose ellipse reaches within [`LENS_PT`] of the
    /// cursor, fading out towards the lens's edge; dots elsewhere. The default: on a
    /// dense cache (Šibenik's 9 k records at 400 × 300) the rims of all records
    /// cover the whole image, while dots leave it readable and show where records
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

/// One record on the GPU: the centre and the two semi-axes of its ellipse at the
/// current reach, its frame, its colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Instance {
    /// Centre (world), semi-axis along `axis` (world).
    pub p_s1: [f32; 4],
    /// Unit normal, semi-axis along `n × axis` (world).
    pub n_s2: [f32; 4],
    /// Unit major axis, orthogonal to `n`; w unused.
    pub axis: [f32; 4],
    pub color: [f32; 4],
}

/// The semi-axes of a record's validity ellipse at `reach` (1/K, or Ward's a): along
/// `axis` and along `n × axis`, each at least the record's pixel, as
/// [`icpreview::irradiance::HessianWeight`] uses them (equal for circular records).
pub fn semi_axes(reach: f32, r: &Record) -> (f32, f32) {
    (support(reach, r), (r.radius2 * reach).max(r.pixel_size))
}

/// The record's unit normal and the tangent frame of its ellipse: (n, major axis,
/// minor axis = n × major). The stored axis is re-orthogonalised against n (a
/// degenerate one, e.g. from an old file, falls back to any tangent).
pub fn frame(r: &Record) -> (glam::Vec3A, glam::Vec3A, glam::Vec3A) {
    let n = r.n.normalize_or(glam::Vec3A::Z);
    let a = (r.axis - n * r.axis.dot(n)).normalize_or(n.any_orthonormal_vector());
    (n, a, n.cross(a))
}

/// The world point on an instance's rim at angle theta from its major axis (what the
/// shader's disc quad, with uv on the unit circle, maps to).
#[cfg(test)]
fn rim_point(inst: &Instance, theta: f32) -> glam::Vec3A {
    let v = |a: [f32; 4]| glam::Vec3A::new(a[0], a[1], a[2]);
    let (p, n, a) = (v(inst.p_s1), v(inst.n_s2), v(inst.axis));
    let b = n.cross(a);
    p + a * (inst.p_s1[3] * theta.cos()) + b * (inst.n_s2[3] * theta.sin())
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

/// Colours of the passes: prepass 16 px … 1 px, then the final pass.
pub const PASS_COLORS: [[f32; 3]; 6] = [
    [0.89, 0.10, 0.11],
    [1.00, 0.50, 0.00],
    [1.00, 0.90, 0.10],
    [0.30, 0.69, 0.29],
    [0.22, 0.49, 0.72],
    [0.60, 0.31, 0.64],
];

/// A perceptual ramp (approximately viridis), t in [0, 1].
pub fn ramp(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.231, 0.322, 0.545],
        [0.129, 0.569, 0.549],
        [0.369, 0.788, 0.384],
        [0.992, 0.906, 0.145],
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f]
}

/// The scalar a colour mode shows for a record (finite, or 0).
pub fn mode_value(mode: ColorMode, r: &Record) -> f32 {
    let v = match mode {
        ColorMode::Radius => r.radius / r.pixel_size.max(1e-30),
        ColorMode::Pass => r.pass as f32,
        ColorMode::Gradient => r.gradient_magnitude(),
    };
    if v.is_finite() { v } else { 0.0 }
}

/// The range of a log-scaled mode over the records (5th to 95th percentile), for
/// the colour ramp and its legend.
pub fn value_range(mode: ColorMode, records: &[Record]) -> (f32, f32) {
    if mode == ColorMode::Pass || records.is_empty() {
        return (0.0, 5.0);
    }
    let mut v: Vec<f32> = records.iter().map(|r| mode_value(mode, r)).filter(|v| *v > 0.0).collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_by(f32::total_cmp);
    let lo = v[v.len() / 20];
    let hi = v[(v.len() * 19 / 20).min(v.len() - 1)];
    (lo, hi.max(lo * 1.0001))
}

/// Builds the instances for a colour mode. Each ellipse is drawn where the record is
/// used at the current K (or a): its [`semi_axes`], `reach` × the radii (at least its
/// pixel), so moving K grows or shrinks the ellipses as the cache sees them.
pub fn instances(mode: ColorMode, records: &[Record], reach: f32) -> (Vec<Instance>, (f32, f32)) {
    let range = value_range(mode, records);
    let (llo, lhi) = (range.0.max(1e-30).ln(), range.1.max(1e-30).ln());
    let inst = records
        .iter()
        .map(|r| {
            let v = mode_value(mode, r);
            let c = match mode {
                ColorMode::Pass => PASS_COLORS[(r.pass as usize).min(5)],
                _ => ramp(if v > 0.0 { (v.ln() - llo) / (lhi - llo).max(1e-6) } else { 0.0 }),
            };
            let (n, a, _) = frame(r);
            let (s1, s2) = semi_axes(reach, r);
            Instance {
                p_s1: [r.p.x, r.p.y, r.p.z, s1],
                n_s2: [n.x, n.y, n.z, s2],
                axis: [a.x, a.y, a.z, 0.0],
                color: [c[0], c[1], c[2], 1.0],
            }
        })
        .collect();
    (inst, range)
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

/// The distance from the eye to the primary hit through raster pixel (x, y).
fn depth_at(camera: &Camera, depth: &[f32], raster: glam::Vec2) -> Option<f32> {
    let (w, h) = (camera.width as i64, camera.height as i64);
    let (x, y) = (raster.x.floor() as i64, raster.y.floor() as i64);
    if x < 0 || y < 0 || x >= w || y >= h || depth.len() != (w * h) as usize {
        return None;
    }
    Some(depth[(y * w + x) as usize])
}

/// Whether a record's centre is visible (not behind the primary-hit surface), with
/// the same tolerance as the shader.
fn visible(camera: &Camera, depth: &[f32], r: &Record) -> Option<glam::Vec2> {
    let q = camera.project(r.p)?;
    let d = depth_at(camera, depth, q)?;
    let dist = (r.p - camera.eye).length();
    (dist <= d + 0.15 * r.radius + 2e-3 * dist).then_some(q)
}

/// The visible record whose centre projects nearest to `raster`, within `max_px`
/// raster pixels.
pub fn pick(records: &[Record], camera: &Camera, depth: &[f32], raster: glam::Vec2, max_px: f32) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, r) in records.iter().enumerate() {
        let Some(q) = camera.project(r.p) else { continue };
        let d2 = q.distance_squared(raster);
        if d2 > max_px * max_px || best.is_some_and(|(_, b)| d2 >= b) {
            continue;
        }
        if visible(camera, depth, r).is_some() {
            best = Some((i, d2));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    fn record(p: Vec3A, radius: f32, pass: u8) -> Record {
        Record {
            grad_t: [Vec3A::X; 3],
            pass,
            axis: Vec3A::X,
            ..Record::isotropic(p, Vec3A::Z, Vec3A::ONE, radius, 0.01)
        }
    }

    fn camera() -> Camera {
        Camera::new(Vec3A::new(0.0, 0.0, 3.9), Vec3A::ZERO, Vec3A::Y, 39.3077, 64, 64)
    }

    /// The primary-hit depth of [`camera`] looking at a wall at z = 0 filling the view:
    /// the distance to the plane through each pixel centre.
    fn wall_depth(cam: &Camera) -> Vec<f32> {
        (0..64 * 64)
            .map(|i| {
                let d = cam.direction(glam::Vec2::new((i % 64) as f32 + 0.5, (i / 64) as f32 + 0.5));
                3.9 / -d.z
            })
            .collect()
    }

    #[test]
    fn pick_finds_the_visible_record_under_the_cursor() {
        let cam = camera();
        let depth = wall_depth(&cam);
        let recs = [record(Vec3A::ZERO, 0.1, 0), record(Vec3A::new(0.5, 0.0, 0.0), 0.1, 1)];
        let q = cam.project(recs[1].p).unwrap();
        assert_eq!(pick(&recs, &cam, &depth, q + glam::Vec2::new(1.0, 0.0), 4.0), Some(1));
        // A record behind the wall is neither visible nor picked.
        let hidden = [record(Vec3A::new(0.0, 0.0, -1.0), 0.1, 0)];
        assert_eq!(pick(&hidden, &cam, &depth, glam::Vec2::new(32.0, 32.0), 4.0), None);
    }

    /// A Hessian-style record: an ellipse with its major axis at 30° in the z = 0 wall.
    fn ellipse_record() -> Record {
        let mut r = record(Vec3A::new(0.1, -0.2, 0.0), 0.4, 5);
        r.radius2 = 0.1;
        let phi = 30f32.to_radians();
        // Stored with a component along n: the overlay must drop it.
        r.axis = Vec3A::new(phi.cos(), phi.sin(), 0.3).normalize();
        r
    }

    #[test]
    fn ellipse_semi_axes_lie_along_the_axis_and_across_it() {
        let r = ellipse_record();
        let reach = 0.5;
        let (inst, _) = instances(ColorMode::Radius, &[r], reach);
        let inst = inst[0];
        assert_eq!((inst.p_s1[3], inst.n_s2[3]), (0.2, 0.05));
        let phi = 30f32.to_radians();
        let major = Vec3A::new(phi.cos(), phi.sin(), 0.0);
        let minor = Vec3A::Z.cross(major);
        let axis = Vec3A::new(inst.axis[0], inst.axis[1], inst.axis[2]);
        assert!((axis - major).length() < 1e-5, "axis {axis} re-orthogonalised against n");
        // The rim: radius·reach along the axis, radius2·reach across it, in the plane.
        let tip = rim_point(&inst, 0.0) - r.p;
        let side = rim_point(&inst, std::f32::consts::FRAC_PI_2) - r.p;
        assert!((tip - 0.2 * major).length() < 1e-5, "tip {tip}");
        assert!((side - 0.05 * minor).length() < 1e-5, "side {side}");
        // The drawn rim is the lookup's: the record's ellipse distance is 1 on it
        // (with the axis in the tangent plane, as the engine makes it).
        let in_plane = Record { axis: major, ..r };
        for k in 0..16 {
            let q = rim_point(&inst, k as f32 * 0.4);
            assert!((in_plane.ellipse_distance(reach, q) - 1.0).abs() < 1e-4);
            assert!(q.z.abs() < 1e-6);
        }
        // Projected with the camera, the ellipse is long along the axis and thin across.
        let cam = camera();
        let c = cam.project(r.p).unwrap();
        let (long, short) = (cam.project(r.p + tip).unwrap() - c, cam.project(r.p + side).unwrap() - c);
        assert!(long.length() > 3.5 * short.length(), "{long} vs {short} px");
    }

    #[test]
    fn colours_stay_finite_and_passes_get_their_colour() {
        let mut recs = vec![record(Vec3A::ZERO, 0.1, 2), record(Vec3A::X, 0.2, 5)];
        recs[0].pixel_size = 0.0;
        recs[1].grad_t[0] = Vec3A::NAN;
        for mode in ColorMode::ALL {
            let (inst, range) = instances(mode, &recs, 1.0);
            assert!(range.0.is_finite() && range.1.is_finite());
            assert!(inst.iter().all(|i| i.color.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c))));
        }
        let (inst, _) = instances(ColorMode::Pass, &recs, 1.0);
        assert_eq!(inst[0].color[..3], PASS_COLORS[2]);
        assert_eq!(inst[1].color[..3], PASS_COLORS[5]);
    }
}
