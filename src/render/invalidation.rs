//! What a settings change invalidates: a pure function of the old and the new
//! settings (and of what the job has built), so the window's live edits keep every
//! photon, record and sample they can (Mitsuba 3's `parameters_changed` is the
//! model). The job applies the answer ([`super::progressive::Job::set_settings`]).

use crate::settings::{IntegratorKind, RenderSettings};
use serde::Serialize;

/// What a settings change made the job rebuild, least to most.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Rebuild {
    /// Nothing to redo (e.g. more samples per pixel: the job just goes on).
    Nothing,
    /// The image restarts; photon maps and records are kept.
    Restart,
    /// K, a or the weighting changed: every record is kept, the octree is re-bucketed,
    /// the prepass adds only the records now missing, the image re-interpolates.
    Reinterpolate,
    /// The records depend on what changed (samples per record, radius, gradients,
    /// clamps): the cache is cleared.
    Records,
    /// The photon maps depend on what changed: maps, cache and image are rebuilt.
    Photons,
}

impl Rebuild {
    pub fn name(self) -> &'static str {
        match self {
            Rebuild::Nothing => "nothing",
            Rebuild::Restart => "image restarted",
            Rebuild::Reinterpolate => "re-interpolated (records kept)",
            Rebuild::Records => "cache rebuilt",
            Rebuild::Photons => "photon maps rebuilt",
        }
    }
}

/// What the job's photon maps hold (None: no maps built yet).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Built {
    /// The global map's precomputed irradiance.
    pub irradiance: bool,
    /// The global map itself.
    pub global: bool,
}

/// What going from `old` to `new` makes the job rebuild, given what its photon maps
/// hold (`built`). The most a change needs wins:
/// - photons: the photon settings, the seed (with the photon integrator), or maps
///   that lack what the new settings read;
/// - records: what records are made from (samples per record, radius mode, Hessian
///   radii, gradients, clamps, neighbour clamping, bounce reads, the keys on mapped
///   surfaces, guiding, where the gather's radiance comes from);
/// - re-interpolation: what lookups use (K, a, the weighting);
/// - restart: what the image is made with (integrator, cache on/off, seed, depth,
///   direct samples, per-pixel gather rays);
/// - nothing: the sample count (the job goes on or stops earlier) and refinement.
pub fn invalidation(old: &RenderSettings, new: &RenderSettings, built: Option<Built>) -> Rebuild {
    let (oi, ni) = (&old.ic, &new.ic);
    let lacks = built
        .is_some_and(|b| (new.gather_radiance.reads_map() && !b.irradiance) || (new.needs_global_map() && !b.global));
    let photon_integrator = new.integrator == IntegratorKind::Photon;
    if old.photons != new.photons || (old.seed != new.seed && photon_integrator) || lacks {
        return Rebuild::Photons;
    }
    let records = oi.samples_per_record != ni.samples_per_record
        || oi.weighting.hessian_radii() != ni.weighting.hessian_radii()
        || oi.radius != ni.radius
        || oi.gradients != ni.gradients
        || oi.min_px != ni.min_px
        || oi.max_px != ni.max_px
        || oi.neighbor_clamp != ni.neighbor_clamp
        || oi.bounce != ni.bounce
        || oi.base_surface != ni.base_surface
        || old.guided != new.guided
        || old.gather_radiance != new.gather_radiance;
    if records {
        return Rebuild::Records;
    }
    if oi.weighting != ni.weighting {
        return Rebuild::Reinterpolate;
    }
    let image = old.integrator != new.integrator
        || oi.enabled != ni.enabled
        || old.seed != new.seed
        || old.max_depth != new.max_depth
        || old.direct_samples != new.direct_samples
        || old.gather_rays != new.gather_rays;
    if image { Rebuild::Restart } else { Rebuild::Nothing }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::irradiance::Weighting;
    use crate::photon::gather::GatherRadiance;

    fn base() -> RenderSettings {
        let mut s = RenderSettings { integrator: IntegratorKind::Photon, ..RenderSettings::default() };
        s.ic.enabled = true;
        s
    }

    /// `change` applied to the default cached settings needs `want`.
    fn case(want: Rebuild, built: Option<Built>, change: impl Fn(&mut RenderSettings)) {
        let old = base();
        let mut new = old.clone();
        change(&mut new);
        assert_eq!(invalidation(&old, &new, built), want, "{new:?}");
    }

    #[test]
    fn each_setting_invalidates_what_depends_on_it() {
        let all = Some(Built { irradiance: true, global: true });
        case(Rebuild::Nothing, all, |_| {});
        case(Rebuild::Nothing, all, |s| s.spp *= 2);
        case(Rebuild::Nothing, all, |s| s.ic.refine = !s.ic.refine);
        case(Rebuild::Reinterpolate, all, |s| s.ic.weighting = Weighting::Tl { k: 2.0 });
        case(Rebuild::Reinterpolate, all, |s| s.ic.weighting = Weighting::Ward { a: 0.3 });
        case(Rebuild::Records, all, |s| s.ic.weighting = Weighting::Hessian { k: 1.5 });
        case(Rebuild::Records, all, |s| s.ic.samples_per_record = 64);
        case(Rebuild::Records, all, |s| s.ic.max_px = 10.0);
        case(Rebuild::Records, all, |s| s.ic.bounce = !s.ic.bounce);
        case(Rebuild::Records, all, |s| s.ic.base_surface = !s.ic.base_surface);
        case(Rebuild::Records, all, |s| s.guided = !s.guided);
        case(Rebuild::Records, all, |s| s.gather_radiance = GatherRadiance::Map);
        case(Rebuild::Restart, all, |s| s.direct_samples = 4);
        case(Rebuild::Restart, all, |s| s.ic.enabled = false);
        case(Rebuild::Photons, all, |s| s.seed = 9);
        case(Rebuild::Photons, all, |s| s.photons.photons = 1000);
        // The path tracer has no photons: its seed only restarts the image.
        let old = RenderSettings { integrator: IntegratorKind::Path, ..RenderSettings::default() };
        let new = RenderSettings { seed: 9, ..old.clone() };
        assert_eq!(invalidation(&old, &new, None), Rebuild::Restart);
    }

    #[test]
    fn maps_that_lack_what_the_new_settings_read_are_rebuilt() {
        // Built for path-traced gathers (no precomputed irradiance): a gather that
        // reads the map needs it, even though no photon setting changed.
        let lean = Some(Built { irradiance: false, global: false });
        case(Rebuild::Photons, lean, |s| s.gather_radiance = GatherRadiance::Map);
        case(Rebuild::Photons, lean, |s| s.guided = true);
        case(Rebuild::Reinterpolate, lean, |s| s.ic.weighting = Weighting::Tl { k: 2.0 });
    }
}
