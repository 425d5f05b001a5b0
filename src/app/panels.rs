//! The side panel's layout and its sections that belong to no one part: the
//! buttons, the status lines, the progress, the Display section and the help
//! window. The settings controls are [`super::controls`]'s, the cursor read-out
//! [`super::view`]'s, the error plot under the image [`super::plot`]'s.

use super::channel::Channel;
use super::dialogs::Pick;
use super::layers::Layer;
use super::overlay::{ColorMode, DiscStyle};
use super::textures::Textures;
use super::timing::Timing;
use super::view::View;
use super::{Prefs, Viewer};
use eframe::egui;
use icpreview::render::session::{Frame, SceneSource};

impl Viewer {
    /// The side panel: the buttons, the status lines, the progress, the display
    /// settings, the settings controls and the cursor read-out.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        let frame = self.channel.frame().cloned();
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("icpreview");
            ui.horizontal(|ui| {
                let portal = "The file dialog needs the XDG desktop portal; without it, drop the file on the \
                              window or pass it on the command line";
                if ui.button("Open…").on_hover_text(format!("Open a scene file (.toml, .obj). {portal}")).clicked() {
                    self.dialogs.open(ui.ctx(), Pick::Scene);
                }
                if ui.button("Open folder…").on_hover_text(portal).clicked() {
                    self.dialogs.open(ui.ctx(), Pick::SceneFolder);
                }
                if ui.button("Cornell box").clicked() {
                    self.open(SceneSource::Builtin);
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Snapshot").on_hover_text("Ctrl+S").clicked() {
                    self.snapshot(ui.ctx());
                }
                if ui.button(if self.channel.paused() { "Resume" } else { "Pause" }).clicked() {
                    self.channel.toggle_pause();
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
                    self.dialogs.open(ui.ctx(), Pick::SaveCache);
                }
                if ui.button("Load cache…").on_hover_text(hint).clicked() {
                    self.dialogs.open(ui.ctx(), Pick::LoadCache);
                }
                if ui.button("Save camera…").on_hover_text("the view's camera as a camera.json").clicked() {
                    self.dialogs.open(ui.ctx(), Pick::SaveCamera);
                }
                if ui.button("Reset camera").on_hover_text("the scene's camera (Home)").clicked()
                    && let Some(f) = self.channel.frame()
                {
                    let home = f.home_camera.clone();
                    self.view.move_camera(home, &self.channel);
                }
            });
            if let Some(n) = self.channel.notice() {
                ui.label(n);
            }
            if let Some((m, is_err)) = &self.message {
                let c = if *is_err { ui.visuals().error_fg_color } else { ui.visuals().text_color() };
                ui.colored_label(c, m);
            }
            if let Some(e) = self.channel.error() {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            ui.separator();
            progress_ui(ui, &self.channel, &self.timing, frame.as_deref());
            ui.separator();
            egui::CollapsingHeader::new("Display").default_open(true).show(ui, |ui| {
                display_ui(ui, &mut self.prefs, &mut self.view, &mut self.textures, frame.as_deref());
            });
            egui::CollapsingHeader::new("Irradiance cache")
                .default_open(true)
                .show(ui, |ui| self.edit.ui(ui, &self.channel));
            egui::CollapsingHeader::new("Under the cursor").default_open(true).show(ui, |ui| {
                self.view.inspector_ui(ui, frame.as_deref());
            });
        });
    }
}

/// The Display section: exposure, transfer curve, fit and 1:1, the layer, the
/// record overlay's style.
fn display_ui(ui: &mut egui::Ui, prefs: &mut Prefs, view: &mut View, textures: &mut Textures, frame: Option<&Frame>) {
    ui.horizontal(|ui| {
        ui.add(egui::Slider::new(&mut prefs.exposure, -10.0..=10.0).text("exposure (stops)"));
        let hover = "the exposure that puts the image's median luminance at mid-grey (a daylit scene's radiance \
                     is in the hundreds)";
        if ui.button("Auto").on_hover_text(hover).clicked()
            && let Some(e) = frame.filter(|f| f.has_image).and_then(|f| auto_exposure(&f.image))
        {
            prefs.exposure = e;
        }
    });
    ui.horizontal(|ui| {
        ui.radio_value(&mut prefs.srgb, true, "sRGB");
        ui.radio_value(&mut prefs.srgb, false, "linear");
        if ui.button("Fit").on_hover_text("F").clicked() {
            view.fit = true;
        }
        if ui.button("1:1").on_hover_text("1").clicked() {
            view.one_to_one(ui.ctx());
        }
    });
    ui.horizontal(|ui| {
        ui.label("layer");
        for l in Layer::ALL {
            ui.radio_value(&mut textures.layer, l, l.name());
        }
    })
    .response
    .on_hover_text(
        "error: relative error against the reference, log scale; cache: what each pixel's lookup did \
             in the latest pass; records: how many records it used (L cycles)",
    );
    if let Some(n) = textures.layer_note() {
        ui.colored_label(ui.visuals().warn_fg_color, n);
    }
    ui.checkbox(&mut prefs.overlay, "record overlay (O)");
    ui.add(egui::Slider::new(&mut prefs.opacity, 0.0..=1.0).text("opacity"));
    ui.add(egui::Slider::new(&mut prefs.dot_px, 0.5..=6.0).text("dot size (pt)"));
    ui.horizontal(|ui| {
        ui.label("ellipses");
        for s in DiscStyle::ALL {
            ui.radio_value(&mut prefs.disc_style, s, s.name());
        }
    })
    .response
    .on_hover_text("filled is slow with tens of thousands of overlapping records");
    ui.horizontal(|ui| {
        ui.label("colour by");
        for m in ColorMode::ALL {
            ui.radio_value(&mut prefs.color_mode, m, m.name());
        }
    });
    if let Some(c) = textures.instances() {
        let text = match prefs.color_mode {
            ColorMode::Pass => "red 16 px, orange 8, yellow 4, green 2, blue 1, purple final".to_string(),
            ColorMode::Radius => {
                format!("radius {:.2} px (dark) … {:.2} px (yellow)", c.range.0, c.range.1)
            }
            ColorMode::Gradient => format!("gradient {:.3} (dark) … {:.3} (yellow)", c.range.0, c.range.1),
        };
        ui.small(text);
    }
    if !textures.overlay_ready() {
        ui.colored_label(ui.visuals().warn_fg_color, "overlay unavailable: no wgpu renderer");
    }
}

/// The scene, its progress and the job's figures.
fn progress_ui(ui: &mut egui::Ui, channel: &Channel, timing: &Timing, frame: Option<&Frame>) {
    if let Some(l) = channel.loading() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("loading {l}"));
        });
    }
    let Some(f) = frame else { return };
    ui.label(format!("scene: {}", f.scene_name));
    ui.label(format!("{}×{}", f.camera.width, f.camera.height));
    let p = channel.progress().unwrap_or_default();
    let state = if f.finished {
        "done".to_string()
    } else if channel.paused() {
        "paused".to_string()
    } else {
        format!("{} {}", p.stage, p.level_or_pass)
    };
    // A finished job's progress is its last stage's, which has no work to count:
    // the bar is then full, not at that stage's 0 %.
    let fraction = if f.finished { 1.0 } else { p.fraction() };
    ui.add(egui::ProgressBar::new(fraction).text(format!("{state} — {:.0}%", 100.0 * fraction)));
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
        ui.label(format!("{:.1} ms", 1e3 * timing.mean_frame_time()));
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

/// The help window (the keys), while `show` is set; its close button clears it.
pub fn help(ctx: &egui::Context, show: &mut bool) {
    let mut open = *show;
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
    *show = open;
}

/// Resident memory of this process (Linux `/proc/self/statm`).
fn rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// The Auto exposure for `image` when `exposure` shows it mostly clipped (over
/// half its lit pixels white) or nearly black (its median below 1 % grey), else
/// `None`.
pub(super) fn exposure_if_unreadable(image: &icpreview::render::Image, exposure: f32) -> Option<f32> {
    let gain = exposure.exp2();
    let lum: Vec<f32> = image
        .pixels
        .iter()
        .map(|p| icpreview::scene::luminance(*p) * gain)
        .filter(|l| *l > 0.0 && l.is_finite())
        .collect();
    if lum.is_empty() {
        return None;
    }
    let white = lum.iter().filter(|l| **l >= 1.0).count();
    let dark = lum.iter().filter(|l| **l < 0.01).count();
    (2 * white > lum.len() || 2 * dark > lum.len()).then(|| auto_exposure(image)).flatten()
}

/// The exposure (stops, within the slider's ±10) that maps the median luminance of
/// `image`'s lit pixels to 0.18; `None` for a black image.
fn auto_exposure(image: &icpreview::render::Image) -> Option<f32> {
    let mut lum: Vec<f32> =
        image.pixels.iter().map(|p| icpreview::scene::luminance(*p)).filter(|l| *l > 0.0 && l.is_finite()).collect();
    if lum.is_empty() {
        return None;
    }
    let mid = lum.len() / 2;
    let median = *lum.select_nth_unstable_by(mid, f32::total_cmp).1;
    Some((0.18 / median).log2().clamp(-10.0, 10.0))
}
