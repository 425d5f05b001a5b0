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
    /// Gather rays per record (M × N cells chosen from it, N ≈ πM), at its making;
    /// refinement adds gathers of as many where the records' noise costs most. The
    /// default makes the first passes about half as costly for the same error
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
    /// Record refinement: every final pass, from the first, also makes a budget of
    /// independent gathers again, at the records whose noise costs the image most,
    /// and averages each into its record's irradiance and gradients, so the records'
    /// noise keeps falling with the passes instead of staying fixed at what one
    /// gather left. From the first pass, because it then spends the first passes'
    /// gathers where they matter, which lets a record start from fewer samples
    /// ([`IcSettings::samples_per_record`]).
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
    /// How K grows with the passes: from final pass [`GROW_FROM`] on, K is
    /// multiplied by (passes / GROW_FROM)^k_growth, stepped at each doubling of the
    /// passes ([`IcSettings::weighting_at`]); 0 keeps K fixed. A fixed K leaves an
    /// interpolation error every pass shares, which more passes cannot average away
    /// (the error floor); a K that grows makes the records denser as the noise
    /// falls, so the bias keeps falling with it, towards a record per pixel
    /// ([figures](../../docs/defaults.md#k-growth)).
    pub k_growth: f32,
}

/// The final pass from which [`IcSettings::k_growth`] tightens K.
pub const GROW_FROM: u32 = 16;

impl Default for IcSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            weighting: Weighting::Tl { k: Weighting::DEFAULT_K },
            samples_per_record: 128,
            radius: RadiusMode::Harmonic,
            min_px: 3.0,
            max_px: 20.0,
            neighbor_clamp: true,
            gradients: Gradients::Occlusion,
            refine: true,
            bounce: true,
            base_surface: true,
            k_growth: 0.25,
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

    /// The weighting a final pass uses after `passes` final passes: K times
    /// 2^(k_growth · j) once passes ≥ GROW_FROM · 2^j ([`IcSettings::k_growth`]),
    /// stepped at doublings so the octree is re-bucketed a few times, not every
    /// pass, and never beyond the largest K the settings accept.
    pub fn weighting_at(&self, passes: u32) -> Weighting {
        if self.k_growth <= 0.0 || passes < GROW_FROM {
            return self.weighting;
        }
        let doublings = (passes / GROW_FROM).ilog2();
        let most = match self.weighting {
            Weighting::Ward { a } => a / ACCURACY_RANGE.0,
            w => K_RANGE.1 / w.value(),
        };
        self.weighting.tightened((self.k_growth * doublings as f32).exp2().min(most.max(1.0)))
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
    k_growth: Option<f32>,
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
            k_growth: f.k_growth.unwrap_or(d.k_growth),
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
            k_growth: Some(s.k_growth),
        }
    }
}

named_enum!(RadiusMode, "radius mode", Harmonic => "harmonic", Min => "min");
named_enum!(Gradients, "gradients", None => "none", Classic => "classic", Occlusion => "occlusion");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_grows_at_each_doubling_of_the_passes_and_stops_at_the_largest_k() {
        let grown = |w: Weighting, g: f32, passes: u32| {
            IcSettings { weighting: w, k_growth: g, ..IcSettings::default() }.weighting_at(passes).value()
        };
        let tl = Weighting::Tl { k: 1.5 };
        for passes in [0, 15, 16, 1000] {
            assert_eq!(grown(tl, 0.0, passes), 1.5, "growth 0 keeps K at pass {passes}");
        }
        // K · 2^(g · j) from pass 16 · 2^j on: with g = 0.5, ×√2 per doubling, the
        // first at pass 32.
        let close = |a: f32, b: f32| (a - b).abs() < 1e-5 * b;
        assert!(close(grown(tl, 0.5, 16), 1.5));
        assert!(close(grown(tl, 0.5, 31), 1.5));
        assert!(close(grown(tl, 0.5, 32), 1.5 * 2f32.sqrt()));
        assert!(close(grown(tl, 0.5, 63), 1.5 * 2f32.sqrt()));
        assert!(close(grown(tl, 0.5, 64), 3.0));
        assert!(close(grown(tl, 0.5, 1024), 12.0));
        // Never beyond the largest K, nor Ward's a below its smallest.
        assert!(close(grown(tl, 2.0, 1 << 20), K_RANGE.1));
        assert!(close(grown(Weighting::Ward { a: 0.6 }, 0.5, 64), 0.3));
        assert!(close(grown(Weighting::Ward { a: 0.6 }, 2.0, 1 << 20), ACCURACY_RANGE.0));
        assert!(close(grown(Weighting::Hessian { k: 2.0 }, 1.0, 64), 8.0));
    }
}
