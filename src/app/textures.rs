//! What the image view draws from a published frame: the image texture (the
//! render or a layer, [`super::layers`]), the layer's legend, and the records made
//! ready for the GPU overlay ([`super::overlay`]).
//!
//! Owns: the texture and the key of what it shows (frame, exposure, transfer
//! curve, layer, reference), the layer the view shows, its legend and why it
//! cannot be shown, the overlay's instance set and its keys, and whether the
//! overlay has a renderer. Each is remade only when its key changes. Must not
//! touch: the job; it reads published frames.

use super::layers::{self, Layer, Legend};
use super::overlay::{self, ColorMode};
use super::{Prefs, snapshot};
use eframe::egui;
use icpreview::render::Image;
use icpreview::render::session::Frame;
use std::sync::Arc;
use std::time::Instant;

/// A record set ready for the GPU.
pub struct InstanceCache {
    key: (u64, ColorMode, u32),
    pub gpu_key: u64,
    /// Changes with the records or the colour mode, not with K (the dots' key).
    pub dots_key: u64,
    pub instances: Arc<Vec<overlay::Instance>>,
    /// The colour scale's ends (radius or gradient).
    pub range: (f32, f32),
}

pub struct Textures {
    texture: Option<egui::TextureHandle>,
    /// What the texture shows: frame, exposure, transfer curve, layer, reference.
    key: (u64, u32, bool, Layer, u64),
    /// The layer the image view shows, its legend, and why it cannot be shown
    /// (the render is shown instead).
    pub layer: Layer,
    legend: Legend,
    layer_note: Option<String>,
    instances: Option<InstanceCache>,
    gpu_keys: u64,
    /// Whether the overlay has a wgpu renderer to draw with.
    overlay_ready: bool,
}

impl Textures {
    pub fn new(layer: Layer, overlay_ready: bool) -> Self {
        Self {
            texture: None,
            key: (u64::MAX, 0, false, Layer::Image, 0),
            layer,
            legend: Legend::None,
            layer_note: None,
            instances: None,
            gpu_keys: 0,
            overlay_ready,
        }
    }

    /// Shows the next layer (the L key).
    pub fn next_layer(&mut self) {
        let all = Layer::ALL;
        let i = all.iter().position(|l| *l == self.layer).unwrap_or(0);
        self.layer = all[(i + 1) % all.len()];
    }

    pub fn texture(&self) -> Option<&egui::TextureHandle> {
        self.texture.as_ref()
    }

    /// Why the chosen layer cannot be shown.
    pub fn layer_note(&self) -> Option<&String> {
        self.layer_note.as_ref()
    }

    /// The overlay's records as last made ready.
    pub fn instances(&self) -> Option<&InstanceCache> {
        self.instances.as_ref()
    }

    pub fn overlay_ready(&self) -> bool {
        self.overlay_ready
    }

    /// Remakes the texture when the frame, the display or the layer changed;
    /// returns how long that took (CPU: the colouring and the upload), or `None`
    /// when the texture was kept.
    pub fn update_texture(
        &mut self,
        ctx: &egui::Context,
        frame: &Frame,
        prefs: &Prefs,
        reference: Option<&Image>,
        reference_seq: u64,
    ) -> Option<f32> {
        let key = (frame.seq, prefs.exposure.to_bits(), prefs.srgb, self.layer, reference_seq);
        if key == self.key {
            return None;
        }
        let started = Instant::now();
        let img = &frame.image;
        let rgb = self.layer_rgb8(frame, prefs, reference);
        let color = egui::ColorImage::from_rgb([img.width as usize, img.height as usize], &rgb);
        let options = egui::TextureOptions {
            magnification: egui::TextureFilter::Nearest,
            minification: egui::TextureFilter::Linear,
            ..Default::default()
        };
        match &mut self.texture {
            Some(t) => t.set(color, options),
            None => self.texture = Some(ctx.load_texture("render", color, options)),
        }
        self.key = key;
        Some(started.elapsed().as_secs_f32())
    }

    /// The displayed pixels: the chosen layer, or the render where the layer cannot
    /// be shown (the reason is kept for the panel).
    fn layer_rgb8(&mut self, frame: &Frame, prefs: &Prefs, reference: Option<&Image>) -> Vec<u8> {
        let layer = match self.layer {
            Layer::Image => Err(String::new()),
            l => layers::render(
                l,
                layers::Sources {
                    image: &frame.image,
                    reference,
                    lookups: &frame.lookups,
                    estimate: frame.estimate_map.as_deref(),
                },
            ),
        };
        match layer {
            Ok(r) => {
                self.legend = r.legend;
                self.layer_note = None;
                r.rgb
            }
            Err(why) => {
                self.legend = Legend::None;
                self.layer_note = (!why.is_empty()).then_some(why);
                snapshot::display_rgb8(&frame.image, prefs.exposure, prefs.srgb)
            }
        }
    }

    /// Remakes the overlay's instances when the records, the colour mode or K
    /// changed.
    pub fn update_instances(&mut self, frame: &Frame, color_mode: ColorMode) {
        let reach = frame.weighting().reach();
        let ikey = (frame.records_seq, color_mode, reach.to_bits());
        if self.instances.as_ref().is_none_or(|c| c.key != ikey) {
            let (inst, range) = overlay::instances(color_mode, &frame.records, reach);
            self.gpu_keys += 1;
            let dots_key = match &self.instances {
                Some(c) if (c.key.0, c.key.1) == (ikey.0, ikey.1) => c.dots_key,
                _ => self.gpu_keys,
            };
            self.instances =
                Some(InstanceCache { key: ikey, gpu_key: self.gpu_keys, dots_key, instances: Arc::new(inst), range });
        }
    }

    /// The layer's legend in the lower left corner of the view: a colour
    /// bar with its labels, or the named colours.
    pub fn draw_legend(&self, painter: &egui::Painter, area: egui::Rect) {
        let font = egui::FontId::proportional(12.0);
        let pad = 6.0;
        let bg = egui::Color32::from_black_alpha(170);
        let text = egui::Color32::WHITE;
        match &self.legend {
            Legend::None => {}
            Legend::Ramp { title, labels } => {
                let size = egui::vec2(200.0, 44.0);
                let r = egui::Rect::from_min_size(area.left_bottom() + egui::vec2(pad, -pad - size.y), size);
                painter.rect_filled(r, 3.0, bg);
                painter.text(r.left_top() + egui::vec2(6.0, 3.0), egui::Align2::LEFT_TOP, *title, font.clone(), text);
                let bar =
                    egui::Rect::from_min_size(r.left_top() + egui::vec2(6.0, 18.0), egui::vec2(size.x - 12.0, 8.0));
                let steps = 48;
                for i in 0..steps {
                    let c = overlay::ramp((i as f32 + 0.5) / steps as f32).map(|v| (v * 255.0) as u8);
                    let x0 = bar.left() + bar.width() * i as f32 / steps as f32;
                    let cell = egui::Rect::from_min_max(
                        egui::pos2(x0, bar.top()),
                        egui::pos2(x0 + bar.width() / steps as f32 + 0.5, bar.bottom()),
                    );
                    painter.rect_filled(cell, 0.0, egui::Color32::from_rgb(c[0], c[1], c[2]));
                }
                let n = labels.len().max(2) - 1;
                for (i, l) in labels.iter().enumerate() {
                    let x = bar.left() + bar.width() * i as f32 / n as f32;
                    let align = match i {
                        0 => egui::Align2::LEFT_TOP,
                        i if i == n => egui::Align2::RIGHT_TOP,
                        _ => egui::Align2::CENTER_TOP,
                    };
                    painter.text(egui::pos2(x, bar.bottom() + 1.0), align, l, font.clone(), text);
                }
            }
            Legend::Swatches(items) => {
                let line = 16.0;
                let size = egui::vec2(250.0, 6.0 + line * items.len() as f32);
                let r = egui::Rect::from_min_size(area.left_bottom() + egui::vec2(pad, -pad - size.y), size);
                painter.rect_filled(r, 3.0, bg);
                for (i, (name, c)) in items.iter().enumerate() {
                    let y = r.top() + 3.0 + line * i as f32;
                    let sw = egui::Rect::from_min_size(egui::pos2(r.left() + 6.0, y + 3.0), egui::vec2(10.0, 10.0));
                    painter.rect_filled(sw, 1.0, egui::Color32::from_rgb(c[0], c[1], c[2]));
                    painter.text(
                        egui::pos2(sw.right() + 6.0, y + 1.0),
                        egui::Align2::LEFT_TOP,
                        name,
                        font.clone(),
                        text,
                    );
                }
            }
        }
    }
}
