//! The render settings' command-line overrides: one set of flags (`--spp`, `--k`,
//! `--ic`, …) that `render`, `view` and `bench` share, applied over what the scene
//! file says and validated together. Owns: clap's view of the flags (one optional
//! field each; the settings table names each field's flag, and its tests check the
//! two agree) and the rules between flags (the integrator, the cache switch and the
//! weighting's parameter).

use super::{IntegratorKind, OnOff, RenderSettings, table};
use crate::error::{Error, Result};
use crate::irradiance::{Gradients, RadiusMode, Weighting, WeightingKind};
use crate::photon::gather::GatherRadiance;

/// Overrides of [`RenderSettings`], each flag optional (absent: the scene file's
/// value, or the default). Each flag's help is its setting's doc in the table.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Overrides {
    #[arg(long, value_enum, help = table::doc("integrator"))]
    pub integrator: Option<IntegratorKind>,
    #[arg(long, help = table::doc("spp"))]
    pub spp: Option<u32>,
    #[arg(long, help = table::doc("seed"))]
    pub seed: Option<u64>,
    #[arg(long, value_enum, help = table::doc("estimate"))]
    pub estimate: Option<OnOff>,
    #[arg(long, help = table::doc("target_error"))]
    pub target_error: Option<f32>,
    #[arg(long, value_enum, help = table::doc("ic.enabled"))]
    pub ic: Option<OnOff>,
    #[arg(long, help = table::doc("photons.photons"))]
    pub photons: Option<u32>,
    #[arg(long, help = table::doc("photons.caustic_photons"))]
    pub caustic_photons: Option<u32>,
    #[arg(long, value_enum, help = table::doc("photons.progressive"))]
    pub progressive_photons: Option<OnOff>,
    #[arg(long, value_enum, help = table::doc("photons.from_scene"))]
    pub photons_from_scene: Option<OnOff>,
    #[arg(long, help = table::doc("gather_rays"))]
    pub gather_rays: Option<u32>,
    #[arg(long, help = table::doc("guided"))]
    pub guided: Option<bool>,
    #[arg(long, value_enum, help = table::doc("gather_radiance"))]
    pub gather_radiance: Option<GatherRadiance>,
    #[arg(long, help = table::doc("direct_samples"))]
    pub direct_samples: Option<u32>,
    #[arg(long, help = table::doc("ic.k"))]
    pub k: Option<f32>,
    #[arg(long, help = table::doc("ic.accuracy"))]
    pub accuracy: Option<f32>,
    #[arg(long, help = table::doc("ic.samples_per_record"))]
    pub samples_per_record: Option<u32>,
    #[arg(long, help = table::doc("ic.weighting"))]
    pub weighting: Option<WeightingKind>,
    #[arg(long, help = table::doc("ic.radius"))]
    pub radius: Option<RadiusMode>,
    #[arg(long, help = table::doc("ic.min_px"))]
    pub min_px: Option<f32>,
    #[arg(long, help = table::doc("ic.max_px"))]
    pub max_px: Option<f32>,
    #[arg(long, value_enum, help = table::doc("ic.neighbor_clamp"))]
    pub neighbor_clamp: Option<OnOff>,
    #[arg(long, value_enum, help = table::doc("ic.refine"))]
    pub refine: Option<OnOff>,
    #[arg(long, value_enum, help = table::doc("ic.bounce"))]
    pub bounce: Option<OnOff>,
    #[arg(long, value_enum, help = table::doc("ic.base_surface"))]
    pub base_surface: Option<OnOff>,
    #[arg(long, help = table::doc("ic.gradients"))]
    pub gradients: Option<Gradients>,
    #[arg(long, help = table::doc("ic.k_growth"))]
    pub k_growth: Option<f32>,
    #[arg(long, allow_hyphen_values = true, help = table::doc("lights.turn_deg"))]
    pub turn_lights: Option<f32>,
    #[arg(long, allow_hyphen_values = true, help = table::doc("lights.sun_raise_deg"))]
    pub raise_sun: Option<f32>,
    #[arg(long, help = table::doc("lights.sky_scale"))]
    pub sky_scale: Option<f32>,
    #[arg(long, help = table::doc("lights.envmap_scale"))]
    pub envmap_scale: Option<f32>,
}

impl Overrides {
    /// Applies the flags given to `s` and validates the result; errors name the flag.
    ///
    /// The integrator, the cache switch and the weighting with its K or a are applied
    /// first, together (each decides how the others read); then every flag given is
    /// written by its entry in the settings table ([`table::ALL`]; for those first
    /// ones a second, idempotent write), which also says which part of the renderer
    /// reads it: a flag for a part that does not run is an error, as `--ic on` with
    /// the path tracer is (silently ignoring it would surprise).
    pub fn apply(&self, s: &mut RenderSettings) -> Result<()> {
        self.apply_integrator(s)?;
        self.apply_weighting(s)?;
        for e in table::ALL {
            let Some((flag, v)) = e.flag.and_then(|f| Some((f.name, (f.value)(self)?))) else { continue };
            if let Some(msg) = e.part.not_running(s) {
                return Err(Error::flag(flag, msg));
            }
            (e.set)(s, v);
        }
        if let Err(e) = s.validate() {
            let field = e.field.flag().unwrap_or_else(|| format!("the scene file's render.{}", e.field.key()));
            return Err(Error::flag(field, e.msg));
        }
        Ok(())
    }

    /// `--integrator` and `--ic`: the path tracer has no cache (a scene file's
    /// `ic.enabled` does not apply to it), and `--ic on` alone picks the photon
    /// integrator, where the cache lives.
    fn apply_integrator(&self, s: &mut RenderSettings) -> Result<()> {
        if let Some(i) = self.integrator {
            s.integrator = i;
            if i == IntegratorKind::Path && self.ic.is_none() {
                s.ic.enabled = false;
            }
        }
        if let Some(ic) = self.ic {
            s.ic.enabled = ic == OnOff::On;
            if s.ic.enabled && self.integrator.is_none() {
                s.integrator = IntegratorKind::Photon;
            }
        }
        if s.ic.enabled && s.integrator != IntegratorKind::Photon {
            return Err(Error::flag("--ic on", "the irradiance cache needs --integrator photon"));
        }
        Ok(())
    }

    /// `--weighting`, `--k` and `--accuracy`: K belongs to tl and hessian, a to ward;
    /// the other is an error, not ignored.
    fn apply_weighting(&self, s: &mut RenderSettings) -> Result<()> {
        let mut w = s.ic.weighting;
        if let Some(kind) = self.weighting {
            w = w.with_kind(kind);
        }
        s.ic.weighting = match (w, self.k, self.accuracy) {
            (Weighting::Ward { .. }, Some(_), _) => {
                return Err(Error::flag("--k", "a parameter of the tl and hessian weightings; ward takes --accuracy"));
            }
            (w @ (Weighting::Tl { .. } | Weighting::Hessian { .. }), _, Some(_)) => {
                let msg = format!("a parameter of the ward weighting; {} takes --k", w.name());
                return Err(Error::flag("--accuracy", msg));
            }
            (Weighting::Ward { .. }, None, Some(a)) => Weighting::Ward { a },
            (w, k, _) => w.with_k(k),
        };
        Ok(())
    }
}
