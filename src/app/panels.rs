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
                    self.dialog(ui.ctx(), false, false);
                }
                if ui.button("Open folder…").on_hover_text(portal).clicked() {
                    self.dialog(ui.ctx(), false, true);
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
                self.dialog(ui.ctx(), true, false);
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

    pub(super) fn controls_ui(&mut self, ui: &mut egui::Ui) {
        let [weightings, radii, gradients, radiances] = engine::choices();
        let c = &mut self.prefs.controls;
        // Send when a drag ends or on a keyboard / click change, not every frame of a drag.
        let done = |r: egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
        let mut commit = ui.checkbox(&mut c.ic_enabled, "irradiance cache").changed();
        commit |= done(
            ui.add(egui::Slider::new(&mut c.k, engine::K_RANGE.0..=engine::K_RANGE.1).logarithmic(true).text("K")),
        );
        commit |= done(
            ui.add(egui::Slider::new(&mut c.samples_per_record, 16..=4096).logarithmic(true).text("samples/record")),
        );
        let combo = |ui: &mut egui::Ui, label: &str, value: &mut String, options: &[&'static str]| {
            let mut changed = false;
            egui::ComboBox::from_label(label.to_string()).selected_text(value.clone()).show_ui(ui, |ui| {
                for o in options {
                    if ui.selectable_label(value == o, *o).clicked() && value != o {
                        *value = o.to_string();
                        changed = true;
                    }
                }
            });
            changed
        };
        commit |= combo(ui, "weighting", &mut c.weighting, &weightings);
        commit |= combo(ui, "radius", &mut c.radius, &radii);
        commit |= combo(ui, "gradients", &mut c.gradients, &gradients);
        commit |= combo(ui, "gather radiance", &mut c.gather_radiance, &radiances);
        commit |= ui.checkbox(&mut c.refine, "refine records").changed();
        commit |= ui
            .checkbox(&mut c.bounce, "gathers end on records")
            .on_hover_text(
                "a gather path ends where a record is valid, reading its irradiance (Radiance's ambient bounces)",
            )
            .changed();
        commit |= done(ui.add(egui::Slider::new(&mut c.min_px, 0.25..=64.0).logarithmic(true).text("min radius (px)")));
        commit |=
            done(ui.add(egui::Slider::new(&mut c.max_px, 0.25..=256.0).logarithmic(true).text("max radius (px)")));
        commit |= ui.checkbox(&mut c.neighbor_clamp, "neighbour clamping").changed();
        commit |= done(ui.add(egui::Slider::new(&mut c.photons, 1..=5_000_000).logarithmic(true).text("photons")));
        commit |= done(
            ui.add(egui::Slider::new(&mut c.caustic_photons, 0..=5_000_000).logarithmic(true).text("caustic photons")),
        );
        if c.max_px < c.min_px {
            c.max_px = c.min_px;
        }
        if ui.button("Defaults").clicked() {
            *c = Controls::default();
            commit = true;
        }
        if commit {
            self.send_controls();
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
        ui.label(format!("covered by {} record(s)", h.covering.len()));
        for c in h.covering.iter().take(5) {
            let r = &f.records[c.index];
            ui.small(format!(
                "#{}: distance {:.4} ({:.2} of the ellipse) / radii {:.4} × {:.4}, pass {}",
                c.index, c.distance, c.ellipse, r.radius, r.radius2, r.pass
            ));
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
                    ("wheel / drag", "zoom about the cursor / pan"),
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
        });
        self.prefs.show_help = open;
    }
}
