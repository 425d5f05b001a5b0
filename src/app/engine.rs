//! The viewer's adapter over the engine's progressive job.
//!
//! Owns: the one place where the window meets [`icpreview::render::progressive::Job`]
//! — stepping, live progress, the image, depth and record snapshots, statistics, and
//! applying the viewer's controls to [`RenderSettings`]. Everything else in `app`
//! talks to [`Engine`] and [`Controls`] only, so a change in the engine's API is
//! absorbed here. Must not touch: the window, egui, wgpu; it runs on the render thread.

pub use icpreview::irradiance::Record;
use icpreview::irradiance::{Gradients, IcSettings, RadiusMode, Weighting};
use icpreview::photon::gather::GatherRadiance;
use icpreview::render::Image;
use icpreview::render::progressive::{Job, Stage};
use icpreview::scene::{Camera, IntegratorKind, RenderSettings, Scene};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

pub use icpreview::render::progressive::ProgressSnapshot;

/// Reads the progress of a running step from another thread.
pub type ProgressReader = Arc<dyn Fn() -> ProgressSnapshot + Send + Sync>;

/// The irradiance-cache and photon controls the window offers; persisted between
/// runs. Enum choices are kept by name so a stored value that the engine no longer
/// knows falls back to the default instead of failing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Controls {
    pub ic_enabled: bool,
    pub k: f32,
    /// Ward's accuracy a (used with the `ward` weighting).
    pub accuracy: f32,
    pub samples_per_record: u32,
    pub weighting: String,
    pub radius: String,
    pub min_px: f32,
    pub max_px: f32,
    pub neighbor_clamp: bool,
    pub gradients: String,
    pub photons: u32,
    pub caustic_photons: u32,
    /// Where gather rays take their radiance from (see `GatherRadiance`).
    pub gather_radiance: String,
    /// Record refinement in the final passes.
    pub refine: bool,
    /// Gather paths end on the cache's records where one is valid.
    pub bounce: bool,
}

impl Default for Controls {
    fn default() -> Self {
        let ic = IcSettings::default();
        let ph = icpreview::photon::PhotonSettings::default();
        Self {
            ic_enabled: true,
            k: ic.k,
            accuracy: ic.accuracy,
            samples_per_record: ic.samples_per_record,
            weighting: ic.weighting.name().into(),
            radius: ic.radius.name().into(),
            min_px: ic.min_px,
            max_px: ic.max_px,
            neighbor_clamp: ic.neighbor_clamp,
            gradients: ic.gradients.name().into(),
            photons: ph.photons,
            caustic_photons: ph.caustic_photons,
            gather_radiance: GatherRadiance::default().name().into(),
            refine: ic.refine,
            bounce: ic.bounce,
        }
    }
}

/// The range the K slider covers (logarithmic).
pub const K_RANGE: (f32, f32) = icpreview::irradiance::K_RANGE;
/// The range of Ward's a.
pub const ACCURACY_RANGE: (f32, f32) = icpreview::irradiance::ACCURACY_RANGE;

/// Choices offered for the enum-valued controls: (weighting, radius, gradients,
/// gather radiance).
pub fn choices() -> [Vec<&'static str>; 4] {
    [
        Weighting::ALL.iter().map(|w| w.name()).collect(),
        RadiusMode::ALL.iter().map(|r| r.name()).collect(),
        Gradients::ALL.iter().map(|g| g.name()).collect(),
        GatherRadiance::ALL.iter().map(|g| g.name()).collect(),
    ]
}

/// Final passes the window accumulates before a job counts as done.
pub const VIEW_SPP: u32 = 1024;

impl Controls {
    /// Writes the controls into render settings: the photon integrator (the cache
    /// lives in it), the cache parameters, the photon counts. Values the engine would
    /// reject are clamped into range; unknown names keep the current choice.
    pub fn apply(&self, s: &mut RenderSettings) {
        s.integrator = IntegratorKind::Photon;
        s.spp = s.spp.max(VIEW_SPP);
        let ic = &mut s.ic;
        let finite = |v: f32, d: f32| if v.is_finite() { v } else { d };
        ic.enabled = self.ic_enabled;
        ic.k = finite(self.k, 1.0).clamp(K_RANGE.0, K_RANGE.1);
        ic.accuracy = finite(self.accuracy, 0.3).clamp(ACCURACY_RANGE.0, ACCURACY_RANGE.1);
        ic.samples_per_record = self.samples_per_record.clamp(4, icpreview::irradiance::MAX_SAMPLES_PER_RECORD);
        ic.weighting = Weighting::from_str(&self.weighting).unwrap_or(ic.weighting);
        ic.radius = RadiusMode::from_str(&self.radius).unwrap_or(ic.radius);
        ic.gradients = Gradients::from_str(&self.gradients).unwrap_or(ic.gradients);
        ic.min_px = finite(self.min_px, 3.0).clamp(0.01, 1e4);
        ic.max_px = finite(self.max_px, 20.0).clamp(ic.min_px, 1e5);
        ic.neighbor_clamp = self.neighbor_clamp;
        ic.refine = self.refine;
        ic.bounce = self.bounce;
        if let Some(g) = GatherRadiance::ALL.iter().find(|g| g.name() == self.gather_radiance) {
            s.gather_radiance = *g;
        }
        s.photons.photons = self.photons.clamp(1, icpreview::photon::MAX_PHOTONS);
        s.photons.caustic_photons = self.caustic_photons.min(icpreview::photon::MAX_PHOTONS);
    }
}

/// A progressive render of one scene, as the window drives it.
pub struct Engine {
    job: Job,
}

impl Engine {
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Self {
        let mut job = Job::new(scene, settings);
        job.set_preview(true);
        Self { job }
    }

    /// One work unit; false when finished or cancelled.
    pub fn step(&mut self) -> bool {
        self.job.step()
    }

    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.job.cancel_flag()
    }

    pub fn progress_reader(&self) -> ProgressReader {
        let p = self.job.progress();
        Arc::new(move || p.snapshot())
    }

    /// Whether the step about to run is the photon pass (not counted as a pass by
    /// `--exit-after-passes`).
    pub fn in_photon_stage(&self) -> bool {
        self.job.stage() == Stage::Photons
    }

    pub fn image(&self) -> Image {
        let mut img = self.job.image();
        for p in &mut img.pixels {
            if !p.is_finite() {
                *p = glam::Vec3A::ZERO;
            }
        }
        img
    }

    pub fn records(&self) -> Vec<Record> {
        self.job.records()
    }

    /// Distance to the primary hit per pixel (∞ on a miss); empty before the first step.
    pub fn depth(&self) -> &[f32] {
        self.job.depth()
    }

    pub fn camera(&self) -> &Camera {
        &self.job.scene().camera
    }

    /// The job's statistics as JSON (written into snapshots) and the numbers the
    /// window shows: (seconds, rays).
    pub fn stats(&self) -> (serde_json::Value, f64, u64) {
        let s = self.job.render_stats();
        let v = serde_json::to_value(&s).unwrap_or(serde_json::Value::Null);
        (v, s.seconds, s.rays)
    }

    pub fn settings(&self) -> &RenderSettings {
        self.job.settings()
    }

    /// Final passes accumulated.
    pub fn final_passes(&self) -> u32 {
        self.job.passes_done()
    }

    /// Applies new settings between steps; returns what was rebuilt
    /// (`None` when nothing needed redoing).
    pub fn set_settings(&mut self, s: RenderSettings) -> Option<&'static str> {
        use icpreview::render::progressive::Rebuild;
        match self.job.set_settings(s) {
            Rebuild::Nothing => None,
            r => Some(r.name()),
        }
    }

    pub fn finished(&self) -> bool {
        self.job.finished()
    }
}

/// Writes the records as CSV (atomically), readable with
/// [`icpreview::irradiance::read_records_csv`].
pub fn write_records_csv(path: &Path, records: &[Record]) -> anyhow::Result<()> {
    icpreview::irradiance::write_records_csv(path, records)
}
