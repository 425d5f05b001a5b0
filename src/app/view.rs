//! The image view: fit, 1:1, zoom and pan (right drag), camera navigation
//! ([`super::navigate`]), the record overlay's paint callback, the layer's legend,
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
        let (Some(frame), Some(tex)) = (self.frame.clone(), self.texture.clone()) else {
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
        if response.dragged_by(egui::PointerButton::Secondary) {
            self.offset += response.drag_delta();
            self.fit = false;
        } else if self.automation.is_none() {
            self.navigate(ui, &response, &frame);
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
                dots_key: inst.dots_key,
                depth: frame.depth.clone(),
                depth_key: Arc::as_ptr(&frame.depth) as u64,
                image_rect: img_rect,
                viewport: rect,
                opacity: self.prefs.opacity,
                dot_px: self.prefs.dot_px,
                disc: self.prefs.disc_style,
                picked: self.hover.as_ref().and_then(|h| h.picked),
                cursor: response.hover_pos(),
            };
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(rect, draw));
        }
        self.draw_legend(&painter, rect);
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

    /// The layer's legend in the lower left corner of the view: a colour
    /// bar with its labels, or the named colours.
    fn draw_legend(&self, painter: &egui::Painter, area: egui::Rect) {
        let font = egui::FontId::proportional(12.0);
        let pad = 6.0;
        let bg = egui::Color32::from_black_alpha(170);
        let text = egui::Color32::WHITE;
        match &self.legend {
            layers::Legend::None => {}
            layers::Legend::Ramp { title, labels } => {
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
            layers::Legend::Swatches(items) => {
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
