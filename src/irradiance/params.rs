//! The cache's parameters ([`IcSettings`], the scene file's `[render.ic]`), their
//! file form ([`IcFile`]: the weighting's name with its K or a beside it), and the
//! choices among them (the radius estimate, the gradients). Each parameter's range,
//! flag and what a change invalidates are declared in the settings table
//! (`crate::settings::table`).

use super::weighting::{Weighting, WeightingKind};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// How R_i is made from the gather rays' hit distances.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RadiusMode {
    /// R_i = N / Σ 1/r_k (Ward 1988's split-sphere estimate).
    Harmonic,
    /// R_i = min r_k (Tabellion & Lamorlette 2004).
    Min,
}

/// Which gradients records carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gradients {
    None,
    /// Ward & Heckbert 1992 (rotation and translation, nearest-distance walls).
    Classic,
    /// Rotation as classic; translation with occlusion-aware walls (see [`gradient`]).
    Occlusion,
}

/// The cache's parameters (scene file `[render.ic]`, CLI `--ic`, `--k`, …). In a
/// file the weighting is a name with its parameter beside it (`weighting = "tl"`,
/// `k = 1.5`; `weighting = "ward"`, `accuracy = 0.6`), read through [`IcFile`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "IcFile", into = "IcFile")]
pub struct IcSettings {
    /// Use the cache (`--ic on`); off = a fresh final gather per pixel sample.
    pub enabled: bool,
    /// The weighting strategy and its K or a. Default from the speed-vs-error sweep.
    pub weighting: Weighting,
    /// Gather rays per record (M × N cells chosen from it, N ≈ πM). The default is
    /// where more rays stop lowering the error per second
    /// ([figures](../../docs/defaults.md#samples-per-record)).
    pub samples_per_record: u32,
    pub radius: RadiusMode,
    /// Validity radius clamps in pixels (world size of a pixel at the record).
    /// [3, 20] px as in Mitsuba 0.6 and YafaRay's IC (pbrt-v2 uses [2.5, 15]).
    pub min_px: f32,
    pub max_px: f32,
    /// Křivánek et al. 2006 neighbour clamping.
    pub neighbor_clamp: bool,
    pub gradients: Gradients,
    /// Record refinement: from final pass [`REFINE_FROM`] on, every final pass also
    /// makes one more independent gather at every record and averages it into the
    /// record's irradiance and gradients, so the records' noise keeps falling with
    /// the passes instead of staying fixed at what one gather left.
    pub refine: bool,
    /// Gather paths read the cache: a path that reaches a diffuse point where a
    /// record is valid ends there with L = L_direct + L_caustic + ρ/π · E_cache,
    /// instead of being traced on (Ward, Rubinstein & Clear 1988; Radiance's ambient
    /// bounces read the cache they fill). Where the gather reads the photon map, the
    /// map's vertex comes first; where the scene has mirrors or glass but no caustic
    /// photons, paths are traced on (the caustic at the end point would be lost).
    /// A path ends after fewer rays, and the cache's own averaging lowers the noise
    /// its end adds ([figures](../../docs/defaults.md#gather-paths-ending-on-the-cache)).
    pub bounce: bool,
    /// Records on normal-, bump-mapped and displaced surfaces are keyed on the base
    /// surface (the geometric normal; the undisplaced point and its smooth normal)
    /// and carried to the mapped normal by their rotation gradient (see
    /// [`cache`]). Off keys them on the mapped normal and the displaced point, as
    /// any other surface: the alternative, kept to measure the special case by
    /// (docs/design/surface-maps.md).
    pub base_surface: bool,
}

/// The final pass (counted from 0) from which [`IcSettings::refine`] refines records:
/// the first passes run at the speed of an unrefined cache, a long render converges.
pub const REFINE_FROM: u32 = 16;

impl Default for IcSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            weighting: Weighting::Tl { k: Weighting::DEFAULT_K },
            samples_per_record: 256,
            radius: RadiusMode::Harmonic,
            min_px: 3.0,
            max_px: 20.0,
            neighbor_clamp: true,
            gradients: Gradients::Occlusion,
            refine: true,
            bounce: true,
            base_surface: true,
        }
    }
}

/// Range of K the flag, the scene file and the window's slider accept (declared
/// here, below the settings table that names it, for the lookups that need it).
pub const K_RANGE: (f32, f32) = (0.05, 20.0);
/// Range of Ward's a.
pub const ACCURACY_RANGE: (f32, f32) = (0.01, 2.0);
impl IcSettings {
    /// How far a record reaches at lookup ([`Weighting::reach`]).
    pub fn reach(&self) -> f32 {
        self.weighting.reach()
    }
}

/// [`IcSettings`] as a scene file writes it: the weighting's name, and K or a beside
/// it (only the one the weighting takes; the other is an error, not ignored).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IcFile {
    enabled: Option<bool>,
    weighting: Option<WeightingKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    k: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    accuracy: Option<f32>,
    samples_per_record: Option<u32>,
    radius: Option<RadiusMode>,
    min_px: Option<f32>,
    max_px: Option<f32>,
    neighbor_clamp: Option<bool>,
    gradients: Option<Gradients>,
    refine: Option<bool>,
    bounce: Option<bool>,
    base_surface: Option<bool>,
}

impl TryFrom<IcFile> for IcSettings {
    type Error = String;
    fn try_from(f: IcFile) -> Result<Self, String> {
        let d = IcSettings::default();
        let kind = f.weighting.unwrap_or(d.weighting.kind());
        let weighting = match (kind, f.k, f.accuracy) {
            (WeightingKind::Ward, Some(_), _) => {
                return Err("`k` is a parameter of the tl and hessian weightings; ward takes `accuracy`".into());
            }
            (WeightingKind::Tl | WeightingKind::Hessian, _, Some(_)) => {
                return Err(format!("`accuracy` is a parameter of the ward weighting; {} takes `k`", kind.name()));
            }
            (WeightingKind::Ward, None, a) => Weighting::Ward { a: a.unwrap_or(Weighting::DEFAULT_A) },
            (_, k, None) => d.weighting.with_kind(kind).with_k(k),
        };
        Ok(IcSettings {
            enabled: f.enabled.unwrap_or(d.enabled),
            weighting,
            samples_per_record: f.samples_per_record.unwrap_or(d.samples_per_record),
            radius: f.radius.unwrap_or(d.radius),
            min_px: f.min_px.unwrap_or(d.min_px),
            max_px: f.max_px.unwrap_or(d.max_px),
            neighbor_clamp: f.neighbor_clamp.unwrap_or(d.neighbor_clamp),
            gradients: f.gradients.unwrap_or(d.gradients),
            refine: f.refine.unwrap_or(d.refine),
            bounce: f.bounce.unwrap_or(d.bounce),
            base_surface: f.base_surface.unwrap_or(d.base_surface),
        })
    }
}

impl From<IcSettings> for IcFile {
    fn from(s: IcSettings) -> Self {
        IcFile {
            enabled: Some(s.enabled),
            weighting: Some(s.weighting.kind()),
            k: s.weighting.k(),
            accuracy: s.weighting.accuracy(),
            samples_per_record: Some(s.samples_per_record),
            radius: Some(s.radius),
            min_px: Some(s.min_px),
            max_px: Some(s.max_px),
            neighbor_clamp: Some(s.neighbor_clamp),
            gradients: Some(s.gradients),
            refine: Some(s.refine),
            bounce: Some(s.bounce),
            base_surface: Some(s.base_surface),
        }
    }
}

named_enum!(RadiusMode, "radius mode", Harmonic => "harmonic", Min => "min");
named_enum!(Gradients, "gradients", None => "none", Classic => "classic", Occlusion => "occlusion");
