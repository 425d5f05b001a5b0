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
/// value, or the default).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Overrides {
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorKind>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Irradiance cache: `off` = a fresh final gather at every pixel sample.
    #[arg(long, value_enum)]
    pub ic: Option<OnOff>,
    /// Photon paths emitted for the global map (photon integrator).
    #[arg(long)]
    pub photons: Option<u32>,
    /// Photon paths emitted for the caustic map (0 disables caustics from photons).
    #[arg(long)]
    pub caustic_photons: Option<u32>,
    /// Progressive photon mapping: the final passes rebuild the maps with more
    /// photons and smaller estimate radii (only where the gather reads the map).
    #[arg(long, value_enum)]
    pub progressive_photons: Option<OnOff>,
    /// Derive the global photon count from the scene (its area and the pixel
    /// footprint) instead of --photons.
    #[arg(long, value_enum)]
    pub photons_from_scene: Option<OnOff>,
    /// Final-gather rays per gather (photon integrator).
    #[arg(long)]
    pub gather_rays: Option<u32>,
    /// Photon-guided importance sampling of the final gather.
    #[arg(long)]
    pub guided: Option<bool>,
    /// Where a gather ray's radiance comes from: map (the global map at its hit),
    /// secondary (direct light there plus one bounce that reads the map), short
    /// (secondary for rays shorter than two photon radii, map otherwise) or path
    /// (path tracing on from the hit, no map).
    #[arg(long, value_enum)]
    pub gather_radiance: Option<GatherRadiance>,
    /// Light samples per diffuse hit (photon integrator).
    #[arg(long)]
    pub direct_samples: Option<u32>,
    /// Tabellion–Lamorlette accuracy K (records reach R/K; smaller = fewer records).
    #[arg(long)]
    pub k: Option<f32>,
    /// Ward 1988 accuracy a (records are used where 1/w < a).
    #[arg(long)]
    pub accuracy: Option<f32>,
    /// Gather rays per irradiance record (M × N cells, N ≈ πM).
    #[arg(long)]
    pub samples_per_record: Option<u32>,
    /// Record weighting: tl (Tabellion–Lamorlette, K), ward (a), or hessian
    /// (anisotropic radii from the irradiance Hessian, K, with the leak test).
    #[arg(long)]
    pub weighting: Option<WeightingKind>,
    /// R_i from the gather distances: harmonic or min.
    #[arg(long)]
    pub radius: Option<RadiusMode>,
    /// Smallest validity radius in pixels.
    #[arg(long)]
    pub min_px: Option<f32>,
    /// Largest validity radius in pixels.
    #[arg(long)]
    pub max_px: Option<f32>,
    /// Neighbour clamping of record radii (Křivánek et al. 2006).
    #[arg(long, value_enum)]
    pub neighbor_clamp: Option<OnOff>,
    /// Record refinement: from final pass 16 on, each pass adds one more gather to
    /// every record, so long renders converge.
    #[arg(long, value_enum)]
    pub refine: Option<OnOff>,
    /// Gather paths end on the cache's own records where one is valid (Radiance's
    /// ambient bounces), instead of being traced on.
    #[arg(long, value_enum)]
    pub bounce: Option<OnOff>,
    /// Records on normal-, bump-mapped and displaced surfaces keyed on the base
    /// surface (on, the default) or on the mapped normal and displaced point (off).
    #[arg(long, value_enum)]
    pub base_surface: Option<OnOff>,
    /// Record gradients: none, classic (Ward–Heckbert) or occlusion (occlusion-aware).
    #[arg(long)]
    pub gradients: Option<Gradients>,
}

impl Overrides {
    /// Applies the flags given to `s` and validates the result; errors name the flag.
    ///
    /// The integrator, the cache switch and the weighting with its K or a are applied
    /// here, together (each decides how the others read); every other flag by its
    /// entry in the settings table ([`table::ALL`]), which also says which part of
    /// the renderer reads it: a flag for a part that does not run is an error, as
    /// `--ic on` with the path tracer is (silently ignoring it would surprise).
    pub fn apply(&self, s: &mut RenderSettings) -> Result<()> {
        self.apply_integrator(s)?;
        self.apply_weighting(s)?;
        for e in table::ALL {
            let Some(flag) = e.flag else { continue };
            if !(flag.given)(self) {
                continue;
            }
            if let Some(msg) = e.part.not_running(s) {
                return Err(Error::flag(flag.name, msg));
            }
            (flag.apply)(self, s);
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
