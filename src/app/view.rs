//! The image view: fit, 1:1, zoom and pan, the record overlay's paint callback,
//! the cursor read-out.

use super::*;

impl Viewer {
    pub(super) fn image_view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        if let Some(e) = lock(&self.shared.error).clone() {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                format!("{e}\n\nOpen another scene (file dialog or drop a file here)."),
                egui::FontId::proportional(16.0),
                ui.visuals().error_fg_color,
            );
        }
        let (Some(frame), Some(tex)) = (self.frame.clone(), self.texture.as_ref()) else {
            self.image_rect = None;
            if lock(&self.shared.error).is_none() {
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
        if response.dragged() {
            self.offset += response.drag_delta();
            self.fit = false;
        }
        if response.hovered() {
            let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            let factor = (scroll / 200.0).exp() * pinch;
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
            let picked = if self.prefs.overlay {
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
        if self.prefs.overlay
            && self.overlay_ready
            && let Some(inst) = &self.instances
            && !inst.instances.is_empty()
        {
            let draw = overlay::Draw {
                camera: frame.camera.clone(),
                instances: inst.instances.clone(),
                instances_key: inst.gpu_key,
                depth: frame.depth.clone(),
                depth_key: Arc::as_ptr(&frame.depth) as u64,
                image_rect: img_rect,
                viewport: rect,
                opacity: self.prefs.opacity,
                dot_px: self.prefs.dot_px,
                disc: self.prefs.disc_style,
                picked: self.hover.as_ref().and_then(|h| h.picked),
            };
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(rect, draw));
        }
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
}
