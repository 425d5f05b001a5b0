//! The render settings: one struct, [`RenderSettings`], from the scene file's
//! `[render]` table, the command line ([`Overrides`]) or the window's panel to the
//! code that reads each value.
//!
//! Owns: the integrator choice, the render settings with the cache's
//! ([`IcSettings`]) and the photon pass's ([`PhotonSettings`]) inside them, the
//! table that declares each setting once ([`table`]: key, type, range, default,
//! flag, panel widget, what a change invalidates, the cache key), their validation
//! with the rejected setting named ([`Field`], [`Invalid`]), the command-line
//! overrides ([`Overrides`]) and loading a scene file together with its settings
//! ([`load`]). The scene module reads the `[render]` table into this struct without
//! knowing it (through [`RenderSection`]). Must not touch: integrators, films, the
//! window.

mod overrides;
pub mod table;

pub use overrides::Overrides;
pub use table::{MAX_SPP, Rebuild, Setting};

use crate::irradiance::IcSettings;
use crate::photon::PhotonSettings;
use crate::photon::gather::GatherRadiance;
use crate::scene::{RenderSection, Scene, SceneError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which integrator renders the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// The brute-force reference path tracer.
    Path,
    /// Photon mapping: direct light, caustic map, final gather over the global map.
    Photon,
}

impl IntegratorKind {
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Photon => "photon",
        }
    }
}

/// A switch on the command line (`--ic`, `--refine`, `--overlay`, …): on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OnOff {
    Off,
    On,
}

impl From<OnOff> for bool {
    fn from(v: OnOff) -> bool {
        v == OnOff::On
    }
}

/// The render settings (`[render]` in a scene file; the CLI and the window override
/// them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    pub integrator: IntegratorKind,
    /// Samples per pixel.
    pub spp: u32,
    pub seed: u64,
    /// The error estimate without a reference ([`crate::render::estimate`]).
    pub estimate: bool,
    /// Stop once the estimated relMSE is at or below this; 0: no target.
    pub target_error: f32,
    /// Hard cap on path length; Russian roulette ends paths long before it in any
    /// scene of albedo below one.
    pub max_depth: u32,
    /// The irradiance cache (`[render.ic]`; `photon` integrator only). With it off,
    /// a fresh final gather is made at every pixel sample.
    pub ic: IcSettings,
    /// Final-gather rays per gather (`photon` integrator): M × N cells, M = round(√(rays/π)).
    pub gather_rays: u32,
    /// Photon-guided importance sampling of the gather (Jensen 1995). Off by
    /// default: with path-traced gather rays it needs a global photon pass of its
    /// own, which costs more than it saves in a room lit through wide openings; it
    /// pays where the light arrives through a small opening (`tests/photon.rs`
    /// checks the variance falls there; [figures](../../docs/defaults.md#photon-guiding)).
    pub guided: bool,
    /// Where a gather ray's radiance comes from (`map`, `secondary`, `short`, `path`).
    pub gather_radiance: GatherRadiance,
    /// Light samples per diffuse hit for direct light (`photon` integrator).
    pub direct_samples: u32,
    /// The photon pass (`[render.photons]`).
    pub photons: PhotonSettings,
    /// A live change of the distant lights (`[render.lights]`), relative to the
    /// scene file's `[[lights]]`.
    pub lights: crate::scene::distant::LightAdjust,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::Path,
            spp: 16,
            seed: 0,
            estimate: true,
            target_error: 0.0,
            max_depth: 256,
            ic: IcSettings::default(),
            gather_rays: 64,
            guided: false,
            gather_radiance: GatherRadiance::default(),
            direct_samples: 1,
            photons: PhotonSettings::default(),
            lights: Default::default(),
        }
    }
}

/// A setting that validation rejected, by its table entry: its scene-file key and
/// its flag.
#[derive(Clone, Copy)]
pub struct Field(pub &'static Setting);

impl Field {
    /// The setting with scene-file key `key` (`spp`, `ic.k`, `photons.k_nearest`).
    pub fn of(key: &str) -> Self {
        Field(table::setting(key))
    }

    /// The field's key in a scene file's `[render]` table.
    pub fn key(self) -> String {
        self.0.key.into()
    }

    /// The command-line flag that sets the field (`--spp`, `--k`), where one does.
    pub fn flag(self) -> Option<String> {
        self.0.flag_name().map(String::from)
    }
}

impl PartialEq for Field {
    fn eq(&self, other: &Self) -> bool {
        self.0.key == other.0.key
    }
}

impl std::fmt::Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Field({})", self.0.key)
    }
}

/// A value that validation rejected: which field, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("setting `{}`: {msg}", field.key())]
pub struct Invalid {
    pub field: Field,
    pub msg: String,
}

impl Invalid {
    fn new(key: &str, msg: impl Into<String>) -> Self {
        Self { field: Field::of(key), msg: msg.into() }
    }
}

impl RenderSettings {
    /// Whether the photon integrator needs the global photon map: to read radiance
    /// from it, or to guide the gather by its photons' directions. Without either the
    /// global photon pass is skipped (the caustic map is built where the scene has
    /// mirrors or glass).
    pub fn needs_global_map(&self) -> bool {
        self.gather_radiance.reads_map() || self.guided
    }

    /// The photon pass these settings need: `photons` with no global photons when
    /// nothing reads or is guided by the global map ([`Self::needs_global_map`]).
    pub fn photon_pass(&self) -> PhotonSettings {
        let mut p = self.photons;
        if !self.needs_global_map() {
            p.photons = 0;
        }
        p
    }

    /// [`Self::photon_pass`] for `scene`: with
    /// [`PhotonSettings::from_scene`], the global photon count derived from it
    /// ([`crate::photon::scene_photons`]).
    pub fn photon_pass_for(&self, scene: &Scene) -> PhotonSettings {
        let mut p = self.photon_pass();
        if p.from_scene && p.photons > 0 {
            p.photons = crate::photon::scene_photons(scene, p.k_nearest, self.seed);
        }
        p
    }

    /// Keeps the one rule between settings that an editor can satisfy by itself:
    /// max_px is at least min_px (raised to it). The window's panel calls it after
    /// every edit, so a slider never produces settings that validation refuses.
    pub fn keep_rules(&mut self) {
        self.ic.max_px = self.ic.max_px.max(self.ic.min_px);
    }

    /// Checks the values; on error names the field and the reason. Each setting's
    /// range is its table entry's ([`table::ALL`]); the rules between settings follow.
    pub fn validate(&self) -> Result<(), Invalid> {
        for e in table::ALL {
            if let Some(msg) = e.ty.reject((e.get)(self)) {
                return Err(Invalid { field: Field(e), msg });
            }
        }
        if self.ic.max_px < self.ic.min_px {
            let msg = format!("must be at least min_px = {}, got {}", self.ic.min_px, self.ic.max_px);
            return Err(Invalid::new("ic.max_px", msg));
        }
        if self.target_error > 0.0 && !self.estimate {
            let msg = "a target error needs the error estimate (estimate = true, --estimate on)";
            return Err(Invalid::new("target_error", msg));
        }
        if self.integrator == IntegratorKind::Photon && self.photons.photons == 0 {
            let msg = "the photon integrator needs at least 1 global photon";
            return Err(Invalid::new("photons.photons", msg));
        }
        Ok(())
    }
}

impl RenderSection for RenderSettings {
    fn check(&self) -> Result<(), (String, String)> {
        self.validate().map_err(|e| (e.field.key(), e.msg))
    }
}

/// Loads a scene (a directory, a `.toml` scene file, or an `.obj` with `camera.json`
/// beside it) and the render settings it carries: the file's `[render]` table, or
/// the defaults where it has none. Errors name the file and the line or field.
pub fn load(path: &Path) -> Result<(Scene, RenderSettings), SceneError> {
    Scene::load_with::<RenderSettings>(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::irradiance::{Weighting, WeightingKind};

    fn ic(toml_text: &str) -> Result<IcSettings, String> {
        toml::from_str::<RenderSettings>(toml_text).map(|s| s.ic).map_err(|e| e.to_string())
    }

    #[test]
    fn a_scene_files_weighting_takes_its_own_parameter_only() {
        assert_eq!(ic("[ic]\nk = 2").unwrap().weighting, Weighting::Tl { k: 2.0 });
        assert_eq!(ic("[ic]\nweighting = \"hessian\"").unwrap().weighting, Weighting::Hessian { k: 1.5 });
        assert_eq!(ic("[ic]\nweighting = \"ward\"\naccuracy = 0.3").unwrap().weighting, Weighting::Ward { a: 0.3 });
        let e = ic("[ic]\nweighting = \"ward\"\nk = 2").unwrap_err();
        assert!(e.contains("ward takes `accuracy`"), "{e}");
        let e = ic("[ic]\naccuracy = 0.3").unwrap_err();
        assert!(e.contains("tl takes `k`"), "{e}");
        assert!(ic("[ic]\nkk = 1").unwrap_err().contains("unknown field"));
        // Written and read back: the same settings (snapshots store them so).
        for w in [Weighting::Ward { a: 0.4 }, Weighting::Hessian { k: 3.0 }] {
            let s = RenderSettings { ic: IcSettings { weighting: w, ..IcSettings::default() }, ..Default::default() };
            let back: RenderSettings = toml::from_str(&toml::to_string(&s).unwrap()).unwrap();
            assert_eq!(back, s);
        }
    }

    #[test]
    fn the_flags_set_the_weightings_parameter_and_refuse_the_other() {
        let on = |o: Overrides| {
            let mut s = RenderSettings::default();
            Overrides { ic: Some(OnOff::On), ..o }.apply(&mut s).map(|_| s.ic.weighting).map_err(|e| e.to_string())
        };
        assert_eq!(on(Overrides { k: Some(3.0), ..Default::default() }), Ok(Weighting::Tl { k: 3.0 }));
        let hessian = Overrides { weighting: Some(WeightingKind::Hessian), k: Some(0.5), ..Default::default() };
        assert_eq!(on(hessian), Ok(Weighting::Hessian { k: 0.5 }));
        let ward = Overrides { weighting: Some(WeightingKind::Ward), ..Default::default() };
        assert_eq!(on(ward.clone()), Ok(Weighting::Ward { a: Weighting::DEFAULT_A }));
        assert!(on(Overrides { k: Some(1.0), ..ward }).unwrap_err().starts_with("--k:"));
        assert!(on(Overrides { accuracy: Some(0.5), ..Default::default() }).unwrap_err().starts_with("--accuracy:"));
        // Out of range: the flag is named, from the typed field.
        assert!(on(Overrides { k: Some(100.0), ..Default::default() }).unwrap_err().starts_with("--k: must be in"));
        let e = on(Overrides { caustic_photons: Some(u32::MAX), ..Default::default() }).unwrap_err();
        assert!(e.starts_with("--caustic-photons: must be at most"), "{e}");
    }
}
