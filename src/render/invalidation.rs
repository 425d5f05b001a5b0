//! What a settings change invalidates: a pure function of the old and the new
//! settings (and of what the job has built), so the window's live edits keep every
//! photon, record and sample they can (Mitsuba 3's `parameters_changed` is the
//! model). What each setting's change needs is its entry in the settings table;
//! this adds what the job has built. The job applies the answer
//! ([`super::progressive::Job::set_settings`]).

pub use crate::settings::Rebuild;
use crate::settings::{RenderSettings, table};

/// What the job's photon maps hold (None: no maps built yet).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Built {
    /// The global map's precomputed irradiance.
    pub irradiance: bool,
    /// The global map itself.
    pub global: bool,
}

/// What going from `old` to `new` makes the job rebuild, given what its photon maps
/// hold (`built`): the most that any changed setting needs, by its entry in the
/// settings table ([`crate::settings::table::ALL`]), or the photon maps where they
/// lack what the new settings read.
pub fn invalidation(old: &RenderSettings, new: &RenderSettings, built: Option<Built>) -> Rebuild {
    let lacks = built
        .is_some_and(|b| (new.gather_radiance.reads_map() && !b.irradiance) || (new.needs_global_map() && !b.global));
    if lacks {
        return Rebuild::Photons;
    }
    table::ALL.iter().map(|e| e.rebuild(old, new)).max().unwrap_or(Rebuild::Nothing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::irradiance::Weighting;
    use crate::photon::gather::GatherRadiance;
    use crate::settings::IntegratorKind;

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
        case(Rebuild::Relight, all, |s| s.lights.turn_deg = 30.0);
        case(Rebuild::Relight, all, |s| s.lights.sky_scale = 2.0);
        case(Rebuild::Records, all, |s| s.ic.max_px = 10.0);
        case(Rebuild::Records, all, |s| s.ic.bounce = !s.ic.bounce);
        case(Rebuild::Records, all, |s| s.ic.base_surface = !s.ic.base_surface);
        case(Rebuild::Records, all, |s| s.guided = !s.guided);
        case(Rebuild::Records, all, |s| s.gather_radiance = GatherRadiance::Map);
        case(Rebuild::Restart, all, |s| s.direct_samples = 4);
        // The gather's paths are capped at max_depth too: records depend on it (and
        // the cache file's key holds it).
        case(Rebuild::Records, all, |s| s.max_depth = 8);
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
