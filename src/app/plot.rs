//! Speed against error, live: relative MSE of the displayed image against a
//! reference, plotted against the job's elapsed time, one curve per run or settings
//! change (labelled by K) so earlier runs stay for comparison.
//!
//! Owns: the loaded reference, the curves, their log–log plot and the panel under
//! the image that shows them ([`ErrorPlot`]). Must not touch: the job; it reads
//! published frames.

use eframe::egui;
use icpreview::metrics;
use icpreview::render::Image;
use icpreview::render::session::Frame;
use std::path::{Path, PathBuf};

/// A loaded reference image.
pub struct Reference {
    pub path: PathBuf,
    pub image: Image,
}

/// The reference and the error curves measured against it.
#[derive(Default)]
pub struct ErrorPlot {
    reference: Option<Reference>,
    curves: Curves,
    /// Increments with every reference loaded.
    seq: u64,
}

impl ErrorPlot {
    pub fn new(reference: Option<Reference>) -> Self {
        Self { reference, ..Self::default() }
    }

    /// The reference image, if one is loaded.
    pub fn reference(&self) -> Option<&Image> {
        self.reference.as_ref().map(|r| &r.image)
    }

    /// Increments with every reference loaded.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Loads a reference image in place of the current one; the curves start again.
    pub fn load(&mut self, path: &Path) -> Result<(), String> {
        let image = Image::load(path).map_err(|e| format!("{e:#}"))?;
        self.reference = Some(Reference { path: path.to_path_buf(), image });
        self.curves = Curves::default();
        self.seq += 1;
        Ok(())
    }

    /// Drops the curves (a new scene opens).
    pub fn clear_curves(&mut self) {
        self.curves = Curves::default();
    }

    /// Adds a frame's error to the curve of its run and settings, labelled by K.
    pub fn add_frame(&mut self, frame: &Frame) {
        if let Some(r) = &self.reference {
            let ic = &frame.settings.ic;
            let label = if ic.enabled {
                format!("{}={:.3}", super::controls::param_name(ic.weighting), ic.weighting.value())
            } else {
                "IC off".to_string()
            };
            self.curves.add((frame.run, frame.settings_seq), frame.seq, label, frame.seconds, &frame.image, &r.image);
        }
    }

    /// The speed-vs-error panel under the image; true when "Load reference…" was
    /// clicked.
    pub fn panel_ui(&mut self, ui: &mut egui::Ui) -> bool {
        let mut load = false;
        ui.horizontal(|ui| {
            ui.strong("Speed against error");
            load = ui.button("Load reference…").clicked();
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
                        self.curves = Curves::default();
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
        load
    }
}

/// One curve: (seconds, relative MSE) points.
pub struct Curve {
    pub label: String,
    /// (run, settings change) the curve belongs to.
    pub key: (u64, u64),
    pub points: Vec<[f64; 2]>,
    last_seq: u64,
}

/// At most this many curves are kept (the oldest go first).
const MAX_CURVES: usize = 12;

#[derive(Default)]
pub struct Curves {
    pub curves: Vec<Curve>,
    /// Why the current frame has no error value (size mismatch, …).
    pub note: Option<String>,
}

impl Curves {
    /// Adds the error of a frame's image at `seconds` to the curve of `key`.
    pub fn add(&mut self, key: (u64, u64), seq: u64, label: String, seconds: f64, image: &Image, reference: &Image) {
        if self.curves.last().is_none_or(|c| c.key != key) {
            if self.curves.len() == MAX_CURVES {
                self.curves.remove(0);
            }
            self.curves.push(Curve { label, key, points: Vec::new(), last_seq: u64::MAX });
        }
        let Some(curve) = self.curves.last_mut() else { return };
        if curve.last_seq == seq {
            return;
        }
        curve.last_seq = seq;
        match metrics::compare(image, reference) {
            Ok(c) if c.relmse.is_finite() && c.relmse > 0.0 && seconds > 0.0 => {
                curve.points.push([seconds, c.relmse]);
                self.note = None;
            }
            Ok(_) => {}
            Err(e) => self.note = Some(format!("{e:#}")),
        }
    }

    /// The latest error value.
    pub fn latest(&self) -> Option<f64> {
        self.curves.last().and_then(|c| c.points.last()).map(|p| p[1])
    }

    pub fn show(&self, ui: &mut egui::Ui) {
        use egui_plot::{Legend, Line, Plot, PlotPoints};
        let pow10 = |m: egui_plot::GridMark, _: &std::ops::RangeInclusive<f64>| format_pow10(m.value);
        Plot::new("speed-vs-error")
            .height(200.0)
            .legend(Legend::default())
            .x_axis_label("seconds (log)")
            .y_axis_label("relMSE (log)")
            .x_axis_formatter(pow10)
            .y_axis_formatter(pow10)
            .show(ui, |plot| {
                for c in &self.curves {
                    let pts: Vec<[f64; 2]> = c.points.iter().map(|p| [p[0].log10(), p[1].log10()]).collect();
                    plot.line(Line::new(c.label.clone(), PlotPoints::from(pts)));
                }
            });
    }
}

/// An axis label for a log10 value: 10^x with two significant digits.
fn format_pow10(x: f64) -> String {
    let v = 10f64.powf(x);
    if !v.is_finite() {
        String::new()
    } else if (1e-3..1e4).contains(&v) {
        format!("{}", format!("{v:.2e}").parse::<f64>().unwrap_or(v))
    } else {
        format!("{v:.1e}")
    }
}
