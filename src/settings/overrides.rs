//! The render settings' command-line overrides: one set of flags (`--spp`, `--k`,
//! `--ic`, …) that `render`, `view` and `bench` share, applied over what the scene
//! file says and validated together. Owns: which flag sets which field, and the rules
//! between flags (a flag for a part that does not run is an error).

use super::{IntegratorKind, OnOff, RenderSettings};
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
    pub fn apply(&self, s: &mut RenderSettings) -> Result<()> {
        if let Some(i) = self.integrator {
            s.integrator = i;
            if i == IntegratorKind::Path && self.ic.is_none() {
                // The path tracer has no cache: a scene file's `ic.enabled` does not
                // apply to it (as `--ic on` alone picks the photon integrator).
                s.ic.enabled = false;
            }
        }
        if let Some(n) = self.spp {
            s.spp = n;
        }
        if let Some(seed) = self.seed {
            s.seed = seed;
        }
        if let Some(ic) = self.ic {
            s.ic.enabled = ic == OnOff::On;
            if s.ic.enabled && self.integrator.is_none() {
                // The cache lives in the photon integrator.
                s.integrator = IntegratorKind::Photon;
            }
        }
        if let Some(n) = self.samples_per_record {
            s.ic.samples_per_record = n;
        }
        if let Some(w) = self.weighting {
            s.ic.weighting = s.ic.weighting.with_kind(w);
        }
        s.ic.weighting = match (s.ic.weighting, self.k, self.accuracy) {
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
        if let Some(r) = self.radius {
            s.ic.radius = r;
        }
        if let Some(v) = self.min_px {
            s.ic.min_px = v;
        }
        if let Some(v) = self.max_px {
            s.ic.max_px = v;
        }
        if let Some(v) = self.neighbor_clamp {
            s.ic.neighbor_clamp = v == OnOff::On;
        }
        if let Some(v) = self.refine {
            s.ic.refine = v == OnOff::On;
        }
        if let Some(v) = self.bounce {
            s.ic.bounce = v == OnOff::On;
        }
        if let Some(v) = self.base_surface {
            s.ic.base_surface = v == OnOff::On;
        }
        if let Some(g) = self.gradients {
            s.ic.gradients = g;
        }
        if s.ic.enabled && s.integrator != IntegratorKind::Photon {
            return Err(Error::flag("--ic on", "the irradiance cache needs --integrator photon"));
        }
        // A flag for a part that does not run is an error, as `--ic on` with the path
        // tracer is: silently ignoring it would surprise.
        let cache_flags = [
            ("--k", self.k.is_some()),
            ("--accuracy", self.accuracy.is_some()),
            ("--samples-per-record", self.samples_per_record.is_some()),
            ("--weighting", self.weighting.is_some()),
            ("--radius", self.radius.is_some()),
            ("--min-px", self.min_px.is_some()),
            ("--max-px", self.max_px.is_some()),
            ("--neighbor-clamp", self.neighbor_clamp.is_some()),
            ("--refine", self.refine.is_some()),
            ("--bounce", self.bounce.is_some()),
            ("--base-surface", self.base_surface.is_some()),
            ("--gradients", self.gradients.is_some()),
        ];
        if let Some((flag, _)) = cache_flags.iter().find(|f| f.1)
            && !s.ic.enabled
        {
            let msg = "a setting of the irradiance cache, which is off here (it needs --integrator photon --ic on)";
            return Err(Error::flag(*flag, msg));
        }
        let photon_flags = [
            ("--photons", self.photons.is_some()),
            ("--caustic-photons", self.caustic_photons.is_some()),
            ("--progressive-photons", self.progressive_photons.is_some()),
            ("--photons-from-scene", self.photons_from_scene.is_some()),
            ("--gather-rays", self.gather_rays.is_some()),
            ("--guided", self.guided.is_some()),
            ("--gather-radiance", self.gather_radiance.is_some()),
        ];
        if let Some((flag, _)) = photon_flags.iter().find(|f| f.1)
            && s.integrator != IntegratorKind::Photon
        {
            let msg = "a setting of the photon integrator; the path tracer has no photons (--integrator photon)";
            return Err(Error::flag(*flag, msg));
        }
        if let Some(n) = self.photons {
            s.photons.photons = n;
        }
        if let Some(n) = self.caustic_photons {
            s.photons.caustic_photons = n;
        }
        if let Some(v) = self.progressive_photons {
            s.photons.progressive = v.into();
        }
        if let Some(v) = self.photons_from_scene {
            s.photons.from_scene = v.into();
        }
        if let Some(n) = self.gather_rays {
            s.gather_rays = n;
        }
        if let Some(g) = self.guided {
            s.guided = g;
        }
        if let Some(g) = self.gather_radiance {
            s.gather_radiance = g;
        }
        if let Some(n) = self.direct_samples {
            s.direct_samples = n;
        }
        if let Err(e) = s.validate() {
            let field = e.field.flag().unwrap_or_else(|| format!("the scene file's render.{}", e.field.key()));
            return Err(Error::flag(field, e.msg));
        }
        Ok(())
    }
}
