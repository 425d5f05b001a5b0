//! The side panel and its parts: progress, the cache's and photons' controls,
//! the record inspector, the error panel and the help window.

use super::*;

impl Viewer {
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        let frame = self.frame.clone();
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("icpreview");
            ui.horizontal(|ui| {
                let portal = "The file dialog needs the XDG desktop portal; without it, drop the file on the \
                              window or pass it on the command line";
                if ui.button("Open…").on_hover_text(format!("Open a scene file (.toml, .obj). {portal}")).clicked() {
                    self.dialog(ui.ctx(), Pick::Scene);
                }
                if ui.button("Open folder…").on_hover_text(portal).clicked() {
                    self.dialog(ui.ctx(), Pick::SceneFolder);
                }
                if ui.button("Cornell box").clicked() {
                    self.open(SceneSource::Builtin);
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Snapshot").on_hover_text("Ctrl+S").clicked() {
                    self.snapshot(ui.ctx());
                }
                if ui.button(if self.paused { "Resume" } else { "Pause" }).clicked() {
                    self.toggle_pause();
                }
                if ui.button("Restart").clicked() {
                    self.restart();
                }
                if ui.button("Help").clicked() {
                    self.prefs.show_help = !self.prefs.show_help;
                }
            });
            ui.horizontal(|ui| {
                let hint = "the cache's records and what they depend on (render --save-cache / --load-cache)";
                if ui.button("Save cache…").on_hover_text(hint).clicked() {
                    self.dialog(ui.ctx(), Pick::SaveCache);
                }
                if ui.button("Load cache…").on_hover_text(hint).clicked() {
                    self.dialog(ui.ctx(), Pick::LoadCache);
                }
                if ui.button("Save camera…").on_hover_text("the view's camera as a camera.json").clicked() {
                    self.dialog(ui.ctx(), Pick::SaveCamera);
                }
                if ui.button("Reset camera").on_hover_text("the scene's camera (Home)").clicked()
                    && let Some(f) = &self.frame
                {
                    let home = f.home_camera.clone();
                    self.move_camera(home);
                }
            });
            if let Some(n) = lock(&self.shared.notice).as_ref() {
                ui.label(n);
            }
            if let Some((m, is_err)) = &self.message {
                let c = if *is_err { ui.visuals().error_fg_color } else { ui.visuals().text_color() };
                ui.colored_label(c, m);
            }
            if let Some(e) = lock(&self.shared.error).clone() {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            ui.separator();
            self.progress_ui(ui, frame.as_deref());
            ui.separator();
            egui::CollapsingHeader::new("Display").default_open(true).show(ui, |ui| {
                ui.add(egui::Slider::new(&mut self.prefs.exposure, -10.0..=10.0).text("exposure (stops)"));
                ui.horizontal(|ui| {
                    ui.radio_value(&mut self.prefs.srgb, true, "sRGB");
                    ui.radio_value(&mut self.prefs.srgb, false, "linear");
                    if ui.button("Fit").on_hover_text("F").clicked() {
                        self.fit = true;
                    }
                    if ui.button("1:1").on_hover_text("1").clicked() {
                        self.one_to_one(ui.ctx());
                    }
                });
                ui.horizontal(|ui| {
                    ui.label("layer");
                    for l in layers::Layer::ALL {
                        ui.radio_value(&mut self.layer, l, l.name());
                    }
                })
                .response
                .on_hover_text(
                    "error: relative error against the reference, log scale; cache: what each pixel's lookup did \
                     in the latest pass; records: how many records it used (L cycles)",
                );
                if let Some(n) = &self.layer_note {
                    ui.colored_label(ui.visuals().warn_fg_color, n);
                }
                ui.checkbox(&mut self.prefs.overlay, "record overlay (O)");
                ui.add(egui::Slider::new(&mut self.prefs.opacity, 0.0..=1.0).text("opacity"));
                ui.add(egui::Slider::new(&mut self.prefs.dot_px, 0.5..=6.0).text("dot size (pt)"));
                ui.horizontal(|ui| {
                    ui.label("ellipses");
                    for s in DiscStyle::ALL {
                        ui.radio_value(&mut self.prefs.disc_style, s, s.name());
                    }
                })
                .response
                .on_hover_text("filled is slow with tens of thousands of overlapping records");
                ui.horizontal(|ui| {
                    ui.label("colour by");
                    for m in ColorMode::ALL {
                        ui.radio_value(&mut self.prefs.color_mode, m, m.name());
                    }
                });
                if let Some(c) = &self.instances {
                    let text = match self.prefs.color_mode {
                        ColorMode::Pass => "red 16 px, orange 8, yellow 4, green 2, blue 1, purple final".to_string(),
                        ColorMode::Radius => {
                            format!("radius {:.2} px (dark) … {:.2} px (yellow)", c.range.0, c.range.1)
                        }
                        ColorMode::Gradient => format!("gradient {:.3} (dark) … {:.3} (yellow)", c.range.0, c.range.1),
                    };
                    ui.small(text);
                }
                if !self.overlay_ready {
                    ui.colored_label(ui.visuals().warn_fg_color, "overlay unavailable: no wgpu renderer");
                }
            });
            egui::CollapsingHeader::new("Irradiance cache").default_open(true).show(ui, |ui| self.controls_ui(ui));
            egui::CollapsingHeader::new("Under the cursor").default_open(true).show(ui, |ui| {
                self.inspector_ui(ui, frame.as_deref());
            });
        });
    }

    /// The speed-vs-error panel under the image.
    pub(super) fn error_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("Speed against error");
            if ui.button("Load reference…").clicked() {
                self.dialog(ui.ctx(), Pick::Reference);
            }
            match &self.reference {
                None => {
                    ui.label("no reference loaded (--reference, the button, or drop an .exr)");
                }
                Some(r) => {
                    ui.label(format!("reference {}", r.path.display()));
                    if let Some(e) = self.curves.latest() {
                        ui.label(format!("relMSE now {e:.4e}"));
                    }
                    if ui.button("Clear curves").clicked() {
                        self.curves = plot::Curves::default();
                    }
                }
            }
        });
        if let Some(n) = &self.curves.note {
            ui.colored_label(ui.visuals().warn_fg_color, n);
        }
        if self.reference.is_some() {
            self.curves.show(ui);
        }
    }

    pub(super) fn progress_ui(&self, ui: &mut egui::Ui, frame: Option<&Frame>) {
        if let Some(l) = lock(&self.shared.loading).clone() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("loading {l}"));
            });
        }
        let Some(f) = frame else { return };
        ui.label(format!("scene: {}", f.scene_name));
        ui.label(format!("{}×{}", f.camera.width, f.camera.height));
        let p = self.shared.progress().unwrap_or_default();
        let state = if f.finished {
            "done".to_string()
        } else if self.paused {
            "paused".to_string()
        } else {
            format!("{} {}", p.stage, p.level_or_pass)
        };
        ui.add(egui::ProgressBar::new(p.fraction()).text(format!("{state} — {:.0}%", 100.0 * p.fraction())));
        egui::Grid::new("stats").num_columns(2).show(ui, |ui| {
            ui.label("passes");
            ui.label(format!("{} ({} final)", f.passes_done, f.final_passes));
            ui.end_row();
            ui.label("records");
            ui.label(format!("{}", f.records.len()));
            ui.end_row();
            ui.label("rays/s");
            ui.label(format!("{:.2} M", f.rays as f64 / f.seconds.max(1e-9) / 1e6));
            ui.end_row();
            ui.label("elapsed");
            ui.label(format!("{:.1} s", f.seconds));
            ui.end_row();
            ui.label("UI frame");
            ui.label(format!("{:.1} ms", 1e3 * self.mean_frame_time()));
            ui.end_row();
            ui.label("memory");
            ui.label(rss_bytes().map_or("?".into(), |b| format!("{:.0} MiB", b as f64 / (1 << 20) as f64)));
            ui.end_row();
            if let Some(r) = &f.rebuild {
                ui.label("last change");
                ui.label(format!("rebuilt: {r}"));
                ui.end_row();
            }
        });
    }

    /// The cache's and photons' settings: edits a copy of the job's
    /// [`RenderSettings`] and sends it when a drag ends or on a click or key change,
    /// not every frame of a drag.
    pub(super) fn controls_ui(&mut self, ui: &mut egui::Ui) {
        use icpreview::irradiance::{Gradients, IcSettings, RadiusMode, WeightingKind};
        use icpreview::photon::{PhotonSettings, gather::GatherRadiance};
        let Some(frame) = self.frame.clone() else {
            ui.label("no scene yet");
            return;
        };
        let mut s = self.edit.take().unwrap_or_else(|| frame.settings.clone());
        let done = |r: &egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
        let mut dragging = false;
        let mut picked = false;
        let mut commit = false;
        let mut slider = |ui: &mut egui::Ui, w: egui::Slider<'_>| {
            let r = ui.add(w);
            dragging |= r.dragged();
            commit |= done(&r);
        };
        let ic = &mut s.ic;
        picked |= ui.checkbox(&mut ic.enabled, "irradiance cache").changed();
        let name = super::param_name(ic.weighting);
        let (v, _, (lo, hi)) = ic.weighting.param();
        slider(ui, egui::Slider::new(v, lo..=hi).logarithmic(true).text(name));
        slider(ui, egui::Slider::new(&mut ic.samples_per_record, 16..=4096).logarithmic(true).text("samples/record"));
        let mut kind = ic.weighting.kind();
        picked |= combo(ui, "weighting", &mut kind, WeightingKind::ALL, WeightingKind::name);
        ic.weighting = ic.weighting.with_kind(kind);
        picked |= combo(ui, "radius", &mut ic.radius, RadiusMode::ALL, RadiusMode::name);
        picked |= combo(ui, "gradients", &mut ic.gradients, Gradients::ALL, Gradients::name);
        picked |= combo(ui, "gather radiance", &mut s.gather_radiance, GatherRadiance::ALL, GatherRadiance::name);
        picked |= ui.checkbox(&mut ic.refine, "refine records").changed();
        picked |= ui
            .checkbox(&mut ic.bounce, "gathers end on records")
            .on_hover_text(
                "a gather path ends where a record is valid, reading its irradiance (Radiance's ambient bounces)",
            )
            .changed();
        picked |= ui
            .checkbox(&mut ic.base_surface, "records on the base surface")
            .on_hover_text(
                "on normal-, bump-mapped and displaced surfaces, records are keyed on the geometric normal and the \
                 undisplaced surface, and carried to the mapped normal by their rotation gradient",
            )
            .changed();
        slider(ui, egui::Slider::new(&mut ic.min_px, 0.25..=64.0).logarithmic(true).text("min radius (px)"));
        slider(ui, egui::Slider::new(&mut ic.max_px, 0.25..=256.0).logarithmic(true).text("max radius (px)"));
        picked |= ui.checkbox(&mut ic.neighbor_clamp, "neighbour clamping").changed();
        ic.max_px = ic.max_px.max(ic.min_px);
        let ph = &mut s.photons;
        slider(ui, egui::Slider::new(&mut ph.photons, 1..=5_000_000).logarithmic(true).text("photons"));
        slider(ui, egui::Slider::new(&mut ph.caustic_photons, 0..=5_000_000).logarithmic(true).text("caustic photons"));
        picked |= ui
            .checkbox(&mut ph.progressive, "progressive photon map")
            .on_hover_text(
                "where the gather reads the map: new maps with more photons and smaller radii as passes go on",
            )
            .changed();
        picked |= ui
            .checkbox(&mut ph.from_scene, "photon count from the scene")
            .on_hover_text("the global photon count sized for a 4-pixel estimate radius")
            .changed();
        if ui.button("Defaults").on_hover_text("the cache's and the photon pass's defaults").clicked() {
            s.ic = IcSettings { enabled: true, ..IcSettings::default() };
            s.photons = PhotonSettings::default();
            s.gather_radiance = GatherRadiance::default();
            picked = true;
        }
        if (commit || picked) && !dragging {
            self.send_settings(s.clone());
        }
        // Kept while a slider is dragged, or until the job publishes the settings
        // sent (a rejected edit stays, beside its error).
        if dragging || s != frame.settings {
            self.edit = Some(s);
        }
    }

    pub(super) fn inspector_ui(&self, ui: &mut egui::Ui, frame: Option<&Frame>) {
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
                let reach = f.settings.ic.reach();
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
            let (s1, s2) = overlay::semi_axes(f.settings.ic.reach(), r);
            ui.small(format!("semi-axes at this K: {:.2} × {:.2} px", s1 / px, s2 / px));
        }
    }

    pub(super) fn help(&mut self, ctx: &egui::Context) {
        let mut open = self.prefs.show_help;
        egui::Window::new("Help").open(&mut open).resizable(false).show(ctx, |ui| {
            egui::Grid::new("keys").num_columns(2).show(ui, |ui| {
                for (k, what) in [
                    ("Ctrl+S", "snapshot into a new folder"),
                    ("O", "toggle the record overlay"),
                    ("F", "fit the image to the view"),
                    ("1", "one image pixel per screen pixel"),
                    ("wheel / right drag", "zoom the image about the cursor / move it"),
                    ("drag", "orbit the camera about its target"),
                    ("shift or middle drag", "pan the camera"),
                    ("Ctrl+wheel", "dolly the camera towards its target"),
                    ("W A S D, Q E", "fly forward, left, back, right, down, up"),
                    ("Home", "back to the scene's camera"),
                    ("L", "next layer: image, error, cache, records"),
                    ("Space", "pause or resume rendering"),
                    ("R", "restart the job"),
                    ("?", "this help"),
                ] {
                    ui.monospace(k);
                    ui.label(what);
                    ui.end_row();
                }
            });
            ui.separator();
            ui.label("Drop a scene file or folder on the window to open it.");
            ui.label("Dots are irradiance records, ellipses their validity discs in the tangent plane.");
            ui.label("Hover over a dot to read its values.");
            ui.label("A camera move keeps every record: only what the new view uncovers gets new ones.");
        });
        self.prefs.show_help = open;
    }
}

/// A drop-down over an enum's values; true when another was picked.
fn combo<T: Copy + PartialEq>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut T,
    options: &[T],
    name: fn(T) -> &'static str,
) -> bool {
    let mut changed = false;
    egui::ComboBox::from_label(label).selected_text(name(*value)).show_ui(ui, |ui| {
        for &o in options {
            if ui.selectable_label(*value == o, name(o)).clicked() && *value != o {
                *value = o;
                changed = true;
            }
        }
    });
    changed
}
