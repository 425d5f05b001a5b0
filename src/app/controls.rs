//! The side panel's settings controls and the copy of the settings they edit.
//!
//! Owns: the edit copy of the job's [`RenderSettings`] (kept while a slider is
//! dragged, or sent and not yet published back), the per-setting widgets of the
//! irradiance cache and the photon pass ([`EditCopy::ui`], one function), and when
//! an edit is sent (a drag's end, a click, a key change; not every frame of a
//! drag). Must not touch: the job's settings themselves; it sends them through
//! [`Channel::send_settings`].

use super::channel::Channel;
use eframe::egui;
use icpreview::settings::RenderSettings;

/// What the weighting's parameter is called: K, or Ward's a.
pub fn param_name(w: icpreview::irradiance::Weighting) -> &'static str {
    if w.k().is_some() { "K" } else { "a" }
}

/// The side panel's settings while they are being edited; `None` shows the job's.
#[derive(Default)]
pub struct EditCopy(Option<RenderSettings>);

impl EditCopy {
    /// Drops the edit (a new scene shows its own settings).
    pub fn clear(&mut self) {
        self.0 = None;
    }

    /// The cache's and photons' settings: edits a copy of the shown frame's
    /// [`RenderSettings`] and sends it when a drag ends or on a click or key change,
    /// not every frame of a drag.
    pub fn ui(&mut self, ui: &mut egui::Ui, channel: &Channel) {
        use icpreview::irradiance::{Gradients, IcSettings, RadiusMode, WeightingKind};
        use icpreview::photon::{PhotonSettings, gather::GatherRadiance};
        let Some(frame) = channel.frame().cloned() else {
            ui.label("no scene yet");
            return;
        };
        let mut s = self.0.take().unwrap_or_else(|| frame.settings.clone());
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
        let name = param_name(ic.weighting);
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
            channel.send_settings(s.clone());
        }
        // Kept while a slider is dragged, or until the job publishes the settings
        // sent (a rejected edit stays, beside its error).
        if dragging || s != frame.settings {
            self.0 = Some(s);
        }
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
