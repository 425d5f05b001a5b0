//! Speed against error, live: relative MSE of the displayed image against a
//! reference, and the engine's estimate of it without one
//! ([`icpreview::render::estimate`]), plotted against the job's elapsed time, one
//! curve per run or settings change (labelled by K) so earlier runs stay for
//! comparison. The estimate's curves are dashed and labelled as estimates; with a
//! reference loaded they are drawn beside the true ones.
//!
//! Owns: the loaded reference, the curves, their log–log plot and the panel under
//! the image that shows them with the estimate's parts and the time to the target
//! error ([`ErrorPlot`]). Must not touch: the job; it reads published frames.

use eframe::egui;
use icpreview::metrics;
use icpreview::render::Image;
use icpreview::render::session::Frame;
use std::fmt::Write as _;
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
    /// The estimate's curves (no reference needed).
    estimates: Curves,
    /// The latest frame's estimate and time to target, for the panel's line.
    latest: Option<(icpreview::render::estimate::Estimate, Option<f64>, f32)>,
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
        self.estimates = Curves::default();
        self.latest = None;
    }

    /// Adds a frame's error, and its estimate, to the curves of its run and
    /// settings, labelled by K.
    pub fn add_frame(&mut self, frame: &Frame) {
        let ic = &frame.settings.ic;
        let label = if ic.enabled {
            format!("{}={:.3}", super::controls::param_name(ic.weighting), ic.weighting.value())
        } else {
            "IC off".to_string()
        };
        let key = (frame.run, frame.settings_seq);
        if let Some(r) = &self.reference {
            let point = match metrics::compare(&frame.image, &r.image) {
                Ok(c) => Ok((frame.final_passes > 0).then_some([frame.seconds, c.relmse])),
                Err(e) => Err(format!("{e:#}")),
            };
            self.curves.add(key, frame.seq, label.clone(), point);
        }
        let estimate = frame.estimate.as_ref().map(|e| [e.seconds, e.relmse]);
        self.estimates.add(key, frame.seq, format!("{label} (estimate)"), Ok(estimate));
        self.latest = frame.estimate.clone().map(|e| (e, frame.eta, frame.settings.target_error));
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
                }
            }
            if ui.button("Clear curves").clicked() {
                self.curves = Curves::default();
                self.estimates = Curves::default();
            }
        });
        ui.horizontal(|ui| {
            ui.label(estimate_line(self.latest.as_ref()));
        });
        if let Some(n) = &self.curves.note {
            ui.colored_label(ui.visuals().warn_fg_color, n);
        }
        if self.reference.is_some() || !self.estimates.curves.is_empty() {
            show(ui, &self.curves, &self.estimates);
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
    /// Adds a frame's point (seconds, relMSE) to the curve of `key`: `Ok(None)`
    /// where the frame has none yet, `Err` with the reason where it cannot have one.
    pub fn add(&mut self, key: (u64, u64), seq: u64, label: String, point: Result<Option<[f64; 2]>, String>) {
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
        match point {
            Ok(Some(p)) if p[1].is_finite() && p[1] > 0.0 && p[0] > 0.0 => {
                if curve.points.last() != Some(&p) {
                    curve.points.push(p);
                }
                self.note = None;
            }
            Ok(_) => {}
            Err(e) => self.note = Some(e),
        }
    }

    /// The latest error value.
    pub fn latest(&self) -> Option<f64> {
        self.curves.last().and_then(|c| c.points.last()).map(|p| p[1])
    }
}

/// The log–log plot of the true curves (solid) and the estimate's (dashed).
fn show(ui: &mut egui::Ui, truth: &Curves, estimates: &Curves) {
    use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints};
    let pow10 = |m: egui_plot::GridMark, _: &std::ops::RangeInclusive<f64>| format_pow10(m.value);
    let log = |c: &Curve| -> PlotPoints<'static> {
        PlotPoints::from(c.points.iter().map(|p| [p[0].log10(), p[1].log10()]).collect::<Vec<_>>())
    };
    Plot::new("speed-vs-error")
        .height(200.0)
        .legend(Legend::default())
        .x_axis_label("seconds (log)")
        .y_axis_label("relMSE (log)")
        .x_axis_formatter(pow10)
        .y_axis_formatter(pow10)
        .show(ui, |plot| {
            for c in &truth.curves {
                plot.line(Line::new(c.label.clone(), log(c)));
            }
            for c in estimates.curves.iter().filter(|c| !c.points.is_empty()) {
                plot.line(Line::new(c.label.clone(), log(c)).style(LineStyle::dashed_loose()));
            }
        });
}

/// The panel's line on the latest estimate: its value and parts, and the time
/// to the target error where one is set.
fn estimate_line(latest: Option<&(icpreview::render::estimate::Estimate, Option<f64>, f32)>) -> String {
    let Some((e, eta, target)) = latest else {
        return "estimated relMSE: after two final passes (needs the error estimate on)".into();
    };
    let mut line = e.to_string();
    if *target > 0.0 {
        let _ = match eta {
            _ if e.relmse <= *target as f64 => write!(line, " · target {target:.1e} reached"),
            Some(t) => write!(line, " · target {target:.1e} in about {}", seconds_text(*t)),
            None => write!(line, " · target {target:.1e}: no time yet (the estimate is not falling)"),
        };
    }
    line
}

/// Seconds as a short duration.
fn seconds_text(t: f64) -> String {
    if t < 90.0 {
        format!("{t:.0} s")
    } else if t < 5400.0 {
        format!("{:.0} min", t / 60.0)
    } else {
        format!("{:.1} h", t / 3600.0)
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
