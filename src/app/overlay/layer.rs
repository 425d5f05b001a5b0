//! The overlay's layer: the records are drawn into a texture of the viewport's size
//! only when what they show changes (the records, the view, the style, the cursor's
//! lens), and each frame composites that texture over the image in one quad.
//!
//! Under a software rasteriser (lavapipe or llvmpipe, the window's lot on a machine
//! without a display GPU) drawing every record's triangles each frame is a large
//! share of the frame ([figures](../../../docs/defaults.md#overlay-layer)); an idle
//! frame now costs one quad. A K change with dots only leaves the layer as it was
//! (dots do not depend on K).
//!
//! Owns: the layer texture, the composite pipeline and its uniforms, the key of what
//! the layer holds. Must not touch: the records' pipeline (the overlay draws into the
//! target this hands it).

use eframe::egui_wgpu::wgpu;

/// Where the composite quad lies (see `layer.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Placement {
    /// The quad in the viewport's clip space: min x, min y, max x, max y.
    pub rect: [f32; 4],
    /// The viewport's origin in the framebuffer (px); zw unused.
    pub origin: [f32; 4],
}

impl Placement {
    /// The quad over `min..max` (pixels relative to a viewport of `size` pixels whose
    /// origin in the framebuffer is `origin`), clipped to the viewport; None when
    /// nothing of it is inside.
    pub fn new(min: [f32; 2], max: [f32; 2], size: [f32; 2], origin: [f32; 2]) -> Option<Self> {
        let (x0, y0) = (min[0].max(0.0), min[1].max(0.0));
        let (x1, y1) = (max[0].min(size[0]), max[1].min(size[1]));
        if !(x1 > x0 && y1 > y0) {
            return None;
        }
        // Pixels to clip space: x right, y up.
        let cx = |x: f32| x / size[0] * 2.0 - 1.0;
        let cy = |y: f32| 1.0 - y / size[1] * 2.0;
        Some(Self { rect: [cx(x0), cy(y1), cx(x1), cy(y0)], origin: [origin[0], origin[1], 0.0, 0.0] })
    }
}

struct Target {
    view: wgpu::TextureView,
    bind: wgpu::BindGroup,
    size: [u32; 2],
}

/// The layer and its composite step.
pub struct Layer {
    pipeline: wgpu::RenderPipeline,
    bind_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    format: wgpu::TextureFormat,
    target: Option<Target>,
    /// What the layer holds (None: nothing yet, or its texture is new).
    key: Option<u64>,
    placed: Option<Placement>,
}

impl Layer {
    /// The composite pipeline for frames of `format` (the layer has that format too,
    /// so what it stores is what the frame would have been given).
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("record overlay layer"),
            source: wgpu::ShaderSource::Wgsl(include_str!("layer.wgsl").into()),
        });
        let bind_layout = super::uniform_and_texture_layout(device, "record overlay layer");
        let stages = super::Stages { label: "record overlay layer", shader: &shader, vs: "vs_layer", fs: "fs_layer" };
        let pipeline = super::premultiplied_pipeline(device, &stages, &bind_layout, &[], format);
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("record overlay layer uniforms"),
            size: std::mem::size_of::<Placement>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { pipeline, bind_layout, uniforms, format, target: None, key: None, placed: None }
    }

    /// Makes the layer's texture `size` pixels (a new texture, when the size changed,
    /// holds nothing).
    fn resize(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("record overlay layer"),
                size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: self.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let bind = super::uniform_and_texture_group(
                device,
                "record overlay layer",
                &self.bind_layout,
                &self.uniforms,
                &view,
            );
            self.target = Some(Target { view, bind, size });
            self.key = None;
        }
    }

    /// Redraws the layer when `key` (what it is to show) differs from what it holds:
    /// clears it to transparent and lets `draw` record the records' draw into the
    /// pass.
    pub fn update(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
        key: u64,
        draw: impl FnOnce(&mut wgpu::RenderPass<'_>),
    ) {
        let size = [size[0].max(1), size[1].max(1)];
        self.resize(device, size);
        let Some(Target { view, .. }) = &self.target else { return };
        if self.key == Some(key) {
            return;
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("record overlay layer"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        draw(&mut pass);
        drop(pass);
        self.key = Some(key);
    }

    /// Where the next composite goes (None: nowhere).
    pub fn place(&mut self, queue: &wgpu::Queue, placement: Option<Placement>) {
        if placement != self.placed
            && let Some(p) = placement
        {
            queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&p));
        }
        self.placed = placement;
    }

    /// Composites the layer over the frame.
    pub fn paint(&self, pass: &mut wgpu::RenderPass<'static>) {
        let (Some(t), Some(_), Some(_)) = (&self.target, self.key, self.placed) else { return };
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &t.bind, &[]);
        pass.draw(0..6, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_maps_pixels_to_clip_space_and_clips_to_the_viewport() {
        // A 200 × 100 viewport; the image from (50, 25) to (150, 75) is the middle half.
        let p = Placement::new([50.0, 25.0], [150.0, 75.0], [200.0, 100.0], [10.0, 20.0]).unwrap();
        assert_eq!(p.rect, [-0.5, -0.5, 0.5, 0.5]);
        assert_eq!(p.origin[..2], [10.0, 20.0]);
        // An image larger than the viewport is clipped to it.
        let p = Placement::new([-100.0, -50.0], [400.0, 300.0], [200.0, 100.0], [0.0, 0.0]).unwrap();
        assert_eq!(p.rect, [-1.0, -1.0, 1.0, 1.0]);
        // One wholly off the viewport places nothing.
        assert!(Placement::new([250.0, 0.0], [300.0, 50.0], [200.0, 100.0], [0.0, 0.0]).is_none());
    }
}
