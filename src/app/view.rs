//! The image view: fit, 1:1, zoom and pan (right drag), camera navigation
//! ([`super::navigate`]), the record overlay's paint callback and the cursor
//! read-out (the inspector of the side panel).
//!
//! Owns: how the image lies in the view (fitted, or a zoom and an offset), where it
//! was last drawn, what the cursor is over, and the camera the window last asked
//! for ([`Navigation`]). Must not touch: the texture and the overlay's records
//! ([`super::textures`] makes them); it places and draws them.

use super::Prefs;
use super::channel::Channel;
use super::navigate::Navigation;
use super::overlay;
use super::textures::Textures;
use eframe::egui;
use icpreview::render::session::{self, Frame};
use icpreview::scene::Camera;
use std::sync::Arc;

/// What the cursor is over in the image.
struct Hover {
    pixel: (u32, u32),
    radiance: glam::Vec3A,
    depth: f32,
    /// What the cache's lookup uses at the pixel (`None` off any diffuse surface).
    covering: Option<session::Covering>,
    picked: Option<usize>,
}

pub struct View {
    /// Whether the image is fitted to the view (the zoom and offset follow it).
    pub fit: bool,
    /// Points per image pixel when not fitting.
    zoom: f32,
    /// Image centre relative to the view's centre, in points.
    offset: egui::Vec2,
    /// Where the image was last drawn, in points.
    image_rect: Option<egui::Rect>,
    hover: Option<Hover>,
    nav: Navigation,
}

impl View {
    pub fn new(fit: bool) -> Self {
        Self { fit, zoom: 1.0, offset: egui::Vec2::ZERO, image_rect: None, hover: None, nav: Navigation::default() }
    }

    /// One image pixel per screen pixel, centred.
    pub fn one_to_one(&mut self, ctx: &egui::Context) {
        self.fit = false;
        self.zoom = 1.0 / ctx.pixels_per_point();
        self.offset = egui::Vec2::ZERO;
    }

    /// Where the image was last drawn, in points.
    pub fn image_rect(&self) -> Option<egui::Rect> {
        self.image_rect
    }

    /// Forgets what belonged to the scene shown (a new one opens).
    pub fn clear(&mut self) {
        self.hover = None;
        self.nav.clear();
    }

    /// See [`Navigation::catch_up`].
    pub fn catch_up(&mut self, frame: &Frame) {
        self.nav.catch_up(frame);
    }

    /// See [`Navigation::move_camera`].
    pub fn move_camera(&mut self, cam: Camera, channel: &Channel) {
        self.nav.move_camera(cam, channel);
    }

    /// Draws the shown frame's texture, the overlay and the legend over the
    /// view's area; moves the camera with the input there when `navigate`.
    pub fn show(&mut self, ui: &mut egui::Ui, channel: &Channel, textures: &Textures, prefs: &Prefs, navigate: bool) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        if let Some(e) = channel.error() {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                format!("{e}\n\nOpen another scene (file dialog or drop a file here)."),
                egui::FontId::proportional(16.0),
                ui.visuals().error_fg_color,
            );
        }
        let (Some(frame), Some(tex)) = (channel.frame().cloned(), textures.texture().cloned()) else {
            self.image_rect = None;
            if channel.error().is_none() {
                ui.painter().text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    "starting…",
                    egui::FontId::proportional(16.0),
                    ui.visuals().text_color(),
                );
            }
            return;
        };
        let size = egui::vec2(frame.image.width as f32, frame.image.height as f32);
        if self.fit {
            self.zoom = (rect.width() / size.x).min(rect.height() / size.y).max(1e-3);
            self.offset = egui::Vec2::ZERO;
        }
        if response.dragged_by(egui::PointerButton::Secondary) {
            self.offset += response.drag_delta();
            self.fit = false;
        } else if navigate {
            self.nav.input(ui, &response, &frame, self.zoom, channel);
        }
        if response.hovered() {
            let (scroll, pinch, ctrl) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta(), i.modifiers.command));
            // Ctrl + wheel dollies the camera (`navigate`); the wheel alone zooms the image.
            let factor = if ctrl { 1.0 } else { (scroll / 200.0).exp() * pinch };
            if (factor - 1.0).abs() > 1e-4
                && let Some(pos) = response.hover_pos()
            {
                let new_zoom = (self.zoom * factor).clamp(0.02, 64.0);
                let c = rect.center() + self.offset;
                // Keep the image point under the cursor fixed.
                self.offset += (pos - c) * (1.0 - new_zoom / self.zoom);
                self.zoom = new_zoom;
                self.fit = false;
            }
        }
        let ppp = ui.ctx().pixels_per_point();
        let mut img_rect = egui::Rect::from_center_size(rect.center() + self.offset, size * self.zoom);
        // Snap to whole physical pixels so 1:1 maps texels to pixels exactly.
        img_rect = egui::Rect::from_min_size(
            egui::pos2((img_rect.min.x * ppp).round() / ppp, (img_rect.min.y * ppp).round() / ppp),
            img_rect.size(),
        );
        self.image_rect = Some(img_rect);
        let painter = ui.painter_at(rect);
        painter.image(
            tex.id(),
            img_rect,
            egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
            egui::Color32::WHITE,
        );
        // The inspector.
        self.hover = response.hover_pos().filter(|p| img_rect.contains(*p)).map(|pos| {
            let raster = (pos - img_rect.min) / self.zoom;
            let (x, y) = ((raster.x as u32).min(frame.image.width - 1), (raster.y as u32).min(frame.image.height - 1));
            let depth = frame.depth.get((y * frame.image.width + x) as usize).copied().unwrap_or(f32::INFINITY);
            let covering = frame.covering(x, y);
            let picked = if prefs.overlay {
                overlay::pick(
                    &frame.records,
                    &frame.camera,
                    &frame.depth,
                    glam::Vec2::new(raster.x, raster.y),
                    6.0 / self.zoom,
                )
            } else {
                None
            };
            Hover { pixel: (x, y), radiance: frame.image.get(x, y), depth, covering, picked }
        });
        if prefs.overlay
            && textures.overlay_ready()
            && let Some(inst) = textures.instances()
            && !inst.instances.is_empty()
        {
            let draw = overlay::Draw {
                camera: frame.camera.clone(),
                instances: inst.instances.clone(),
                instances_key: inst.gpu_key,
                dots_key: inst.dots_key,
                depth: frame.depth.clone(),
                depth_key: Arc::as_ptr(&frame.depth) as u64,
                image_rect: img_rect,
                viewport: rect,
                opacity: prefs.opacity,
                dot_px: prefs.dot_px,
                disc: prefs.disc_style,
                picked: self.hover.as_ref().and_then(|h| h.picked),
                cursor: response.hover_pos(),
            };
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(rect, draw));
        }
        textures.draw_legend(&painter, rect);
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            painter.rect_filled(rect, 0.0, egui::Color32::from_black_alpha(120));
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "drop a scene to open it",
                egui::FontId::proportional(20.0),
                egui::Color32::WHITE,
            );
        }
    }

    /// The cursor read-out: the pixel under it, the records its lookup uses, the
    /// record picked.
    pub fn inspector_ui(&self, ui: &mut egui::Ui, frame: Option<&Frame>) {
        let (Some(h), Some(f)) = (&self.hover, frame) else {
            ui.label("move the cursor over the image");
            return;
        };
        let (x, y) = h.pixel;
        ui.label(format!("pixel ({x}, {y})"));
        ui.label(format!("radiance {:.4} {:.4} {:.4}", h.radiance.x, h.radiance.y, h.radiance.z));
        if h.depth.is_finite() {
            ui.label(format!("depth {:.4}", h.depth));
        } else {
            ui.label("depth: no hit");
        }
        match &h.covering {
            None => _ = ui.label("no diffuse surface here"),
            Some(c) => {
                let reach = f.weighting().reach();
                // The records the cache's lookup uses here (weight, in-front and
                // leak tests), heaviest first.
                ui.label(format!("covered by {} record(s)", c.records.len()));
                for &(i, w) in c.records.iter().take(5) {
                    let r = &f.records[i];
                    ui.small(format!(
                        "#{i}: weight {w:.3}, distance {:.4} ({:.2} of the ellipse), radii {:.4} × {:.4}, pass {}",
                        (r.p - c.point).length(),
                        r.ellipse_distance(reach, c.point),
                        r.radius,
                        r.radius2,
                        r.pass
                    ));
                }
            }
        }
        if let Some(i) = h.picked {
            let r = &f.records[i];
            ui.separator();
            ui.label(format!("record #{i}"));
            ui.small(format!("p = ({:.4}, {:.4}, {:.4})", r.p.x, r.p.y, r.p.z));
            ui.small(format!("n = ({:.3}, {:.3}, {:.3})", r.n.x, r.n.y, r.n.z));
            ui.small(format!("E = ({:.4}, {:.4}, {:.4})", r.e.x, r.e.y, r.e.z));
            let px = r.pixel_size.max(1e-30);
            ui.small(format!(
                "R_i {:.4}, radius {:.4} ({:.2} px), pass {}, |∇| {:.4}",
                r.r_i,
                r.radius,
                r.radius / px,
                r.pass,
                r.gradient_magnitude()
            ));
            let (_, a, _) = overlay::frame(r);
            ui.small(format!(
                "radius2 {:.4} ({:.2} px, {:.2} of radius), axis ({:.3}, {:.3}, {:.3})",
                r.radius2,
                r.radius2 / px,
                r.radius2 / r.radius.max(1e-30),
                a.x,
                a.y,
                a.z
            ));
            let (s1, s2) = overlay::semi_axes(f.weighting().reach(), r);
            ui.small(format!("semi-axes at this K: {:.2} × {:.2} px", s1 / px, s2 / px));
        }
    }
}
