//! The side panel's settings controls and the copy of the settings they edit.
//!
//! Owns: the edit copy of the job's [`RenderSettings`] (kept while a slider is
//! dragged, or sent and not yet published back), the per-setting widgets of the
//! irradiance cache and the photon pass ([`EditCopy::ui`], one function, drawing
//! each from its entry in the settings table), and when
//! an edit is sent (a drag's end, a click, a key change; not every frame of a
//! drag). Must not touch: the job's settings themselves; it sends them through
//! [`Channel::send_settings`].

use super::channel::Channel;
use eframe::egui;
use icpreview::settings::RenderSettings;
use icpreview::settings::table::{self, Setting, Ty, Value, Widget};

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
    /// not every frame of a drag. Each setting with a widget in the settings table
    /// ([`table::ALL`]) gets it, in the table's order, with the table's label and
    /// slider range.
    pub fn ui(&mut self, ui: &mut egui::Ui, channel: &Channel) {
        use icpreview::irradiance::IcSettings;
        use icpreview::photon::{PhotonSettings, gather::GatherRadiance};
        let Some(frame) = channel.frame().cloned() else {
            ui.label("no scene yet");
            return;
        };
        let mut s = self.0.take().unwrap_or_else(|| frame.settings.clone());
        let mut edit = Edit::default();
        // The lights' sliders only where there is a distant light for them to move.
        let distant = !frame.scene.lights.distant().is_empty();
        for e in table::ALL {
            if let Some(w) = e.widget.filter(|_| distant || !e.key.starts_with("lights.")) {
                edit.widget(ui, e, w, &mut s);
            }
            // Beneath the growth slider: the K (or a) the latest pass used, once grown.
            if e.key == "ic.k_growth" && frame.weighting() != frame.settings.ic.weighting {
                let now = frame.weighting();
                let (name, now) = (param_name(now), now.value());
                ui.small(format!("{name} is now {now:.3}, grown with the passes"));
            }
        }
        s.keep_rules();
        if ui.button("Defaults").on_hover_text("the cache's and the photon pass's defaults").clicked() {
            s.ic = IcSettings { enabled: true, ..IcSettings::default() };
            s.photons = PhotonSettings::default();
            s.gather_radiance = GatherRadiance::default();
            edit.commit = true;
        }
        if edit.commit && !edit.dragging {
            channel.send_settings(s.clone());
        }
        // Kept while a slider is dragged, or until the job publishes the settings
        // sent (a rejected edit stays, beside its error).
        if edit.dragging || s != frame.settings {
            self.0 = Some(s);
        }
    }
}

/// What this frame's widgets did: a slider is being dragged (send nothing yet), or
/// an edit is done (a drag's end, a click, a key change: send it).
#[derive(Default)]
struct Edit {
    dragging: bool,
    commit: bool,
}

impl Edit {
    /// One setting's widget, by its type: a check box, a drop-down over its names,
    /// or a slider over the table's range; an edit is written back
    /// through the table. A parameter the settings do not take (K under Ward's
    /// weighting, a otherwise) shows no widget.
    fn widget(&mut self, ui: &mut egui::Ui, e: &Setting, w: Widget, s: &mut RenderSettings) {
        let v = (e.get)(s);
        let new = match (e.ty, v) {
            (Ty::Bool, Value::Bool(mut on)) => {
                let r = ui.checkbox(&mut on, w.label);
                self.commit |= hover(r, w.hover).changed();
                Value::Bool(on)
            }
            (Ty::Choice(names), Value::Name(mut name)) => {
                self.commit |= combo(ui, w.label, &mut name, names);
                Value::Name(name)
            }
            (Ty::Int { .. }, Value::Int(n)) => Value::Int(self.slider(ui, n as f64, w, true).round() as u64),
            // A value whose 0 means "none" (the target error) below a positive
            // slider: a check box, and the slider while it is ticked.
            (Ty::Real { lo: 0.0, .. }, Value::Real(x)) if w.slider.is_some_and(|r| r.0 > 0.0) => {
                Value::Real(self.optional_slider(ui, x, w))
            }
            (Ty::Real { .. }, Value::Real(x)) => Value::Real(self.slider(ui, x, w, false)),
            _ => return,
        };
        if new != v {
            (e.set)(s, new);
        }
    }

    /// A check box that turns a value on (the slider's geometric middle) or off
    /// (0), and the slider while it is on.
    fn optional_slider(&mut self, ui: &mut egui::Ui, x: f64, w: Widget) -> f64 {
        let Some((lo, hi)) = w.slider else { return x };
        let mut on = x > 0.0;
        let mut x = x;
        ui.horizontal(|ui| {
            let label = if on { "" } else { w.label };
            if hover(ui.checkbox(&mut on, label), w.hover).changed() {
                x = if on { (lo * hi).sqrt() } else { 0.0 };
                self.commit = true;
            }
            if on {
                x = self.slider(ui, x, w, false);
            }
        });
        x
    }

    /// A slider over the widget's range, logarithmic where the range is positive
    /// (linear for angles about 0); the value after this frame.
    fn slider(&mut self, ui: &mut egui::Ui, mut x: f64, w: Widget, integer: bool) -> f64 {
        let Some((lo, hi)) = w.slider else { return x };
        let mut slider = egui::Slider::new(&mut x, lo..=hi).logarithmic(lo > 0.0).text(w.label);
        if integer {
            slider = slider.integer();
        }
        let r = hover(ui.add(slider), w.hover);
        self.dragging |= r.dragged();
        self.commit |= r.drag_stopped() || (r.changed() && !r.dragged());
        x
    }
}

fn hover(r: egui::Response, text: &str) -> egui::Response {
    if text.is_empty() { r } else { r.on_hover_text(text) }
}

/// A drop-down over a choice setting's names; true when another was picked.
fn combo(ui: &mut egui::Ui, label: &str, value: &mut &'static str, names: &[&'static str]) -> bool {
    let mut changed = false;
    egui::ComboBox::from_label(label).selected_text(*value).show_ui(ui, |ui| {
        for &n in names {
            if ui.selectable_label(*value == n, n).clicked() && *value != n {
                *value = n;
                changed = true;
            }
        }
    });
    changed
}
