//! The irradiance cache (Ward, Rubinstein & Clear 1988; Ward & Heckbert 1992;
//! Tabellion & Lamorlette 2004; Křivánek et al. 2006).
//!
//! Owns: the [`Record`] (one final gather at a surface point, with its gradients and
//! validity radius), the [`Cache`] (an octree of records answering "which records
//! cover x"), the weighting strategies ([`Discriminator`]: Ward 1988, Tabellion–
//! Lamorlette 2004, and the anisotropic Hessian records of Schwarzhaupt, Jensen &
//! Jarosz 2012 with their leak test), record creation ([`Creator`]: final gather + gradients +
//! distances + radius clamping), and the record file format (CSV).
//! Must not touch: the window, the film, scene loading. It reads the photon maps only
//! through the final gather.
//!
//! The separation the UI relies on: a record's radius never depends on K or on Ward's
//! accuracy a. Those apply at lookup only ([`Discriminator::reach`] says how far a
//! record reaches for the current K), so changing K keeps every record; the octree is
//! re-bucketed for the new reach ([`Cache::set_reach`]).

pub mod cache;
pub mod create;
pub mod gradient;
pub mod hessian;
pub mod weight;

pub use cache::{Batch, Cache, GatherSite, Lookup, LookupStats, Outcome, Tally};
pub use create::{Creator, GatherCreator, PixelClamp, RadiusClamp, Site};
pub use weight::{Discriminator, HessianWeight, TabellionLamorlette, Ward};

use glam::Vec3A;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::str::FromStr;

/// One irradiance record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Position (world).
    pub p: Vec3A,
    /// Unit normal of the hemisphere gathered (the unperturbed geometric normal).
    pub n: Vec3A,
    /// RGB irradiance.
    pub e: Vec3A,
    /// Rotation gradient per RGB channel: E(n′) ≈ E + (n × n′)·∇r.
    pub grad_r: [Vec3A; 3],
    /// Translation gradient per RGB channel (world, in the tangent plane):
    /// E(x) ≈ E + (x − p)·∇t.
    pub grad_t: [Vec3A; 3],
    /// Harmonic-mean or minimum hit distance of the gather rays (unclamped; ∞ when
    /// every ray escaped).
    pub r_i: f32,
    /// The validity radius R± after the pixel clamps, the gradient limit and
    /// neighbour clamping (world units). Independent of K.
    pub radius: f32,
    /// World size of one pixel at p (the unit of the clamps).
    pub pixel_size: f32,
    /// The pass that made it: 0–4 the prepass levels (16, 8, 4, 2, 1 px), 5 the final pass.
    pub pass: u8,
    /// The second validity radius, along `n × axis` (≤ `radius`). Equal to `radius`
    /// for the isotropic (split-sphere) records; the Hessian strategy's records are
    /// ellipses with semi-axes `radius` along `axis` and `radius2` across it.
    pub radius2: f32,
    /// Unit tangent of the major axis (the direction `radius` applies along).
    pub axis: Vec3A,
    /// The leak test's corral: bit s set when gather rays near the horizon in sector
    /// s (of 32, azimuth measured from `axis` towards `n × axis`) hit a surface within
    /// twice the radius, so a lookup from that direction may be behind a wall
    /// ([`weight::HessianWeight`] traces a short ray to decide).
    pub corral: u32,
    /// The nearest distance, along the tangent plane, at which a corralled ray hit
    /// (∞ without corral): a lookup closer to the record than that is in front of
    /// every blocker and needs no leak test.
    pub corral_dist: f32,
}

/// Passes a record may come from: the prepass levels, then the final pass.
pub const PREPASS_SPACINGS: [u32; 5] = [16, 8, 4, 2, 1];
pub const FINAL_PASS: u8 = PREPASS_SPACINGS.len() as u8;

/// Sectors of [`Record::corral`].
pub const CORRAL_SECTORS: u32 = 32;

impl Record {
    /// An isotropic record of irradiance `e` at p (normal n) with validity radius
    /// `radius` and pixel size `pixel_size`: no gradients, no corral, made by pass 0,
    /// R_i = radius. The one constructor the tests' fixtures start from.
    pub fn isotropic(p: Vec3A, n: Vec3A, e: Vec3A, radius: f32, pixel_size: f32) -> Self {
        Self {
            p,
            n,
            e,
            grad_r: [Vec3A::ZERO; 3],
            grad_t: [Vec3A::ZERO; 3],
            r_i: radius,
            radius,
            pixel_size,
            pass: 0,
            radius2: radius,
            axis: crate::sampling::basis(n).0,
            corral: 0,
            corral_dist: f32::INFINITY,
        }
    }

    /// The sector of [`Record::corral`] that the tangent direction d (from p) falls in.
    #[inline]
    pub fn corral_sector(&self, d: Vec3A) -> u32 {
        let (u, v) = (d.dot(self.axis), d.dot(self.n.cross(self.axis)));
        let phi = v.atan2(u).rem_euclid(std::f32::consts::TAU);
        ((phi / std::f32::consts::TAU * CORRAL_SECTORS as f32) as u32).min(CORRAL_SECTORS - 1)
    }

    /// Whether x lies in a blocked sector of the record's corral, beyond the nearest
    /// blocker's half distance (the cells sample the blockers coarsely: a margin).
    #[inline]
    pub fn corralled(&self, x: Vec3A) -> bool {
        let d = x - self.p;
        self.corral != 0
            && d.length_squared() > 0.25 * self.corral_dist * self.corral_dist
            && self.corral & (1 << self.corral_sector(d)) != 0
    }

    /// The normalised elliptical distance of x from the record at `reach` (1/K):
    /// √((Δ·u / s_1)² + (Δ·v / s_2)² + (Δ·n / s_2)²) for Δ = x − p, u the axis,
    /// v = n × u, and semi-axes s_k = max(R_k · reach, pixel). 1 on the rim, < 1
    /// inside; the offset off the tangent plane counts against the minor axis.
    #[inline]
    pub fn ellipse_distance(&self, reach: f32, x: Vec3A) -> f32 {
        let d = x - self.p;
        let s1 = (self.radius * reach).max(self.pixel_size);
        let s2 = (self.radius2 * reach).max(self.pixel_size);
        let (a, b, c) = (d.dot(self.axis) / s1, d.dot(self.n.cross(self.axis)) / s2, d.dot(self.n) / s2);
        (a * a + b * b + c * c).sqrt()
    }

    /// The record keyed at point `p` with unit normal `n` instead of where it was
    /// gathered (see [`cache`]'s keys): its value carried from its own normal n_i to
    /// n by the rotation gradient, E′ = E + (n_i × n)·∇r per channel, clamped at
    /// zero (Ward & Heckbert 1992, as each lookup carries a record to a shading
    /// normal), and its axis laid into the new tangent plane. The gradients stay:
    /// to first order they hold about either normal.
    pub fn keyed(self, p: Vec3A, n: Vec3A) -> Record {
        let rot = self.n.cross(n);
        let mut e = self.e;
        for c in 0..3 {
            e[c] += rot.dot(self.grad_r[c]);
        }
        let axis = (self.axis - n * n.dot(self.axis)).normalize_or(crate::sampling::basis(n).0);
        Record { p, n, e: e.max(Vec3A::ZERO), axis, ..self }
    }

    /// Scales both radii by f (neighbour clamping keeps the ellipse's shape).
    pub fn scale_radii(&mut self, f: f32) {
        self.radius *= f;
        self.radius2 *= f;
    }

    /// The largest relative translation-gradient magnitude, ‖∇t E_c‖·R / E_c over the
    /// channels: how much the record's value changes across its disc (0 = flat).
    pub fn gradient_magnitude(&self) -> f32 {
        let mut g: f32 = 0.0;
        for c in 0..3 {
            let e = self.e[c];
            if e > 0.0 {
                g = g.max(self.grad_t[c].length() * self.radius / e);
            }
        }
        if g.is_finite() { g } else { 0.0 }
    }
}

/// The weighting strategies by name (`--weighting`, `[render.ic] weighting`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WeightingKind {
    /// Ward et al. 1988, accuracy a.
    Ward,
    /// Tabellion & Lamorlette 2004, K.
    Tl,
    /// Schwarzhaupt, Jensen & Jarosz 2012: anisotropic radii from the irradiance
    /// Hessian, TL-style weights over the ellipse, K, and the leak test.
    Hessian,
}

/// The weighting strategy (the proposal's "discriminator") with its accuracy
/// parameter: the one place K (or Ward's a) lives, from the flag or the slider to
/// the lookup's [`Discriminator`] and the octree's reach ([`Weighting::reach`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Weighting {
    /// Ward et al. 1988: records are used where 1/w < a, reaching a·R.
    Ward { a: f32 },
    /// Tabellion & Lamorlette 2004: a record reaches R/K. Smaller K = fewer records,
    /// more interpolation error.
    Tl { k: f32 },
    /// Schwarzhaupt, Jensen & Jarosz 2012, with K as for Tabellion–Lamorlette.
    Hessian { k: f32 },
}

/// Runs `$body` with `$d` bound to the discriminator the [`Weighting`] `$w` makes,
/// so each strategy's lookup is compiled (and dispatched) statically. `$scene` (an
/// `Arc<Scene>`) feeds the Hessian strategy's leak test. The one place a weighting
/// becomes its discriminator, for the job's passes and the viewer's read-out alike.
macro_rules! with_discriminator {
    ($w:expr, $scene:expr, |$d:ident| $body:expr) => {
        match $w {
            $crate::irradiance::Weighting::Tl { k } => {
                let $d = $crate::irradiance::TabellionLamorlette { k };
                $body
            }
            $crate::irradiance::Weighting::Ward { a } => {
                let $d = $crate::irradiance::Ward { a };
                $body
            }
            $crate::irradiance::Weighting::Hessian { k } => {
                let $d = $crate::irradiance::HessianWeight { k, scene: Some($scene.clone()) };
                $body
            }
        }
    };
}
pub(crate) use with_discriminator;

impl Weighting {
    /// Measured by `icpreview bench` on the Cornell box at 256², 16 spp: K = 1 gives
    /// relMSE 2.44e-3 in 1.20 s (370 records), K = 1.5 1.80e-3 in 1.34 s (1112),
    /// K = 2.5 1.72e-3 in 1.89 s (3627): 1.5 is where more records stop paying for
    /// themselves.
    pub const DEFAULT_K: f32 = 1.5;
    /// Ward's a with about the same record count as K = 1.5 (a = 0.6: 1525).
    pub const DEFAULT_A: f32 = 0.6;

    pub fn kind(self) -> WeightingKind {
        match self {
            Weighting::Ward { .. } => WeightingKind::Ward,
            Weighting::Tl { .. } => WeightingKind::Tl,
            Weighting::Hessian { .. } => WeightingKind::Hessian,
        }
    }

    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// The strategy `kind` with this one's K where both take K, its default otherwise.
    pub fn with_kind(self, kind: WeightingKind) -> Self {
        let k = self.k().unwrap_or(Self::DEFAULT_K);
        match kind {
            WeightingKind::Ward => match self {
                Weighting::Ward { a } => Weighting::Ward { a },
                _ => Weighting::Ward { a: Self::DEFAULT_A },
            },
            WeightingKind::Tl => Weighting::Tl { k },
            WeightingKind::Hessian => Weighting::Hessian { k },
        }
    }

    /// K, for the strategies that take it.
    pub fn k(self) -> Option<f32> {
        match self {
            Weighting::Tl { k } | Weighting::Hessian { k } => Some(k),
            Weighting::Ward { .. } => None,
        }
    }

    /// Ward's a, for Ward's weighting.
    pub fn accuracy(self) -> Option<f32> {
        match self {
            Weighting::Ward { a } => Some(a),
            _ => None,
        }
    }

    /// The accuracy parameter: K, or Ward's a.
    pub fn value(self) -> f32 {
        match self {
            Weighting::Tl { k } | Weighting::Hessian { k } => k,
            Weighting::Ward { a } => a,
        }
    }

    /// The accuracy parameter (K or a), its field and its accepted range: what a
    /// slider edits and a table prints.
    pub fn param(&mut self) -> (&mut f32, IcField, (f32, f32)) {
        match self {
            Weighting::Tl { k } | Weighting::Hessian { k } => (k, IcField::K, K_RANGE),
            Weighting::Ward { a } => (a, IcField::Accuracy, ACCURACY_RANGE),
        }
    }

    /// How far a record reaches at lookup, in units of its radius (1/K for
    /// Tabellion–Lamorlette and the Hessian weights, a for Ward): the reach of the
    /// discriminator this weighting makes, so the octree's bucketing and the lookup
    /// cannot disagree.
    pub fn reach(self) -> f32 {
        match self {
            Weighting::Tl { k } => TabellionLamorlette { k }.reach(),
            Weighting::Ward { a } => Ward { a }.reach(),
            Weighting::Hessian { k } => HessianWeight { k, scene: None }.reach(),
        }
    }

    /// Whether records are made with Hessian radii (the weighting decides how records
    /// are made, not only how they are used).
    pub fn hessian_radii(self) -> bool {
        self.kind() == WeightingKind::Hessian
    }

    /// The records valid at (x, n) under this weighting, as the cache's lookup finds
    /// them ([`cache::valid_records`]: the weight, the in-front test and, for the
    /// Hessian strategy, the leak test against `scene`): (index, weight), heaviest
    /// first. What the viewer's cursor read-out shows.
    pub fn valid_records(
        self,
        scene: &std::sync::Arc<crate::scene::Scene>,
        records: &[Record],
        x: Vec3A,
        n: Vec3A,
    ) -> Vec<(usize, f32)> {
        with_discriminator!(self, scene, |d| cache::valid_records(&d, records, x, n))
    }

    /// This weighting with K = `k` where one is given (and the weighting takes K).
    pub fn with_k(self, k: Option<f32>) -> Self {
        match (self, k) {
            (Weighting::Tl { .. }, Some(k)) => Weighting::Tl { k },
            (Weighting::Hessian { .. }, Some(k)) => Weighting::Hessian { k },
            _ => self,
        }
    }
}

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

macro_rules! named_enum {
    ($t:ty, $what:literal, $($v:ident => $s:literal),+) => {
        impl $t {
            pub const ALL: &'static [$t] = &[$(<$t>::$v),+];
            pub fn name(self) -> &'static str {
                match self { $(<$t>::$v => $s),+ }
            }
        }
        impl FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s.to_ascii_lowercase().as_str() {
                    $($s => Ok(<$t>::$v),)+
                    _ => Err(format!(concat!("unknown ", $what, " `{}` (expected {})"), s,
                        [$($s),+].join(", "))),
                }
            }
        }
    };
}
named_enum!(WeightingKind, "weighting", Ward => "ward", Tl => "tl", Hessian => "hessian");
named_enum!(RadiusMode, "radius mode", Harmonic => "harmonic", Min => "min");
named_enum!(Gradients, "gradients", None => "none", Classic => "classic", Occlusion => "occlusion");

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
    /// Gather rays per record (M × N cells chosen from it, N ≈ πM). 128 / 256 / 512
    /// measured 2.61 / 2.44 / 2.39e-3 at K = 1 (1.25 / 1.20 / 1.41 s): 256 is kept.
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
    /// Measured in the README ("Gather paths that end on the cache"): on Šibenik it
    /// halves the gather's rays, relMSE 8.4e-3 → 6.4e-3 at 0.8× the time.
    pub bounce: bool,
    /// Records on normal-, bump-mapped and displaced surfaces are keyed on the base
    /// surface (the geometric normal; the undisplaced point and its smooth normal)
    /// and carried to the mapped normal by their rotation gradient (see
    /// [`cache`]). Off keys them on the mapped normal and the displaced point, as
    /// any other surface: the alternative the README measures.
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

/// Range of K the window's slider and the CLI accept.
pub const K_RANGE: (f32, f32) = (0.05, 20.0);
/// Range of Ward's a.
pub const ACCURACY_RANGE: (f32, f32) = (0.01, 2.0);
/// At most this many gather rays per record.
pub const MAX_SAMPLES_PER_RECORD: u32 = 1 << 16;

/// A field of [`IcSettings`] that validation can reject.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IcField {
    K,
    Accuracy,
    SamplesPerRecord,
    MinPx,
    MaxPx,
}

impl IcField {
    /// The field's key in a scene file's `[render.ic]` table.
    pub fn key(self) -> &'static str {
        match self {
            IcField::K => "k",
            IcField::Accuracy => "accuracy",
            IcField::SamplesPerRecord => "samples_per_record",
            IcField::MinPx => "min_px",
            IcField::MaxPx => "max_px",
        }
    }
}

impl IcSettings {
    /// Checks the values; on error the field and the reason.
    pub fn validate(&self) -> Result<(), (IcField, String)> {
        let mut w = self.weighting;
        let (v, field, (lo, hi)) = w.param();
        if !(v.is_finite() && *v >= lo && *v <= hi) {
            return Err((field, format!("must be in [{lo}, {hi}], got {v}")));
        }
        if self.samples_per_record < 4 || self.samples_per_record > MAX_SAMPLES_PER_RECORD {
            return Err((
                IcField::SamplesPerRecord,
                format!("must be in [4, {MAX_SAMPLES_PER_RECORD}], got {}", self.samples_per_record),
            ));
        }
        if !(self.min_px.is_finite() && self.min_px > 0.0) {
            return Err((IcField::MinPx, format!("must be a positive number of pixels, got {}", self.min_px)));
        }
        if !(self.max_px.is_finite() && self.max_px >= self.min_px && self.max_px <= 1e5) {
            return Err((IcField::MaxPx, format!("must be in [min_px = {}, 1e5], got {}", self.min_px, self.max_px)));
        }
        Ok(())
    }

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

/// The CSV header of a record file (one record per following line).
pub const CSV_HEADER: &str = "px,py,pz,nx,ny,nz,er,eg,eb,\
grx_r,gry_r,grz_r,grx_g,gry_g,grz_g,grx_b,gry_b,grz_b,\
gtx_r,gty_r,gtz_r,gtx_g,gty_g,gtz_g,gtx_b,gty_b,gtz_b,r_i,radius,pixel_size,pass,radius2,axis_x,axis_y,axis_z,corral,corral_dist";

/// Fields per CSV line.
const CSV_FIELDS: usize = 37;

/// Writes records as CSV (header + one line each), atomically.
pub fn write_records_csv(path: &Path, records: &[Record]) -> crate::Result<()> {
    use std::fmt::Write;
    let mut s = String::with_capacity(64 + records.len() * 300);
    s.push_str(CSV_HEADER);
    s.push('\n');
    for r in records {
        let mut v: Vec<f32> = Vec::with_capacity(31);
        v.extend(r.p.to_array());
        v.extend(r.n.to_array());
        v.extend(r.e.to_array());
        for g in r.grad_r.iter().chain(&r.grad_t) {
            v.extend(g.to_array());
        }
        v.extend([r.r_i, r.radius, r.pixel_size]);
        for x in v {
            // `inf` for an unbounded R_i: Rust's float parser reads it back.
            let _ = write!(s, "{x},");
        }
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            r.pass, r.radius2, r.axis.x, r.axis.y, r.axis.z, r.corral, r.corral_dist
        );
    }
    crate::output::write_atomic(path, s.as_bytes())
}

/// Reads a record file written by [`write_records_csv`]; errors name the line.
pub fn read_records_csv(path: &Path) -> crate::Result<Vec<Record>> {
    use crate::Error;
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let at = |line: usize, msg: String| Error::Line { path: path.to_path_buf(), line, msg };
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim() == CSV_HEADER => {}
        _ => return Err(at(1, format!("not a record file (expected the header `{CSV_HEADER}`)"))),
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let no = i + 2;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != CSV_FIELDS {
            return Err(at(no, format!("expected {CSV_FIELDS} fields, found {}", f.len())));
        }
        let mut v = [0f32; 34];
        for (k, x) in f[..30].iter().chain(&f[31..35]).enumerate() {
            let k_field = if k < 30 { k + 1 } else { k + 2 };
            v[k] = x.trim().parse().map_err(|_| at(no, format!("field {k_field}: `{x}` is not a number")))?;
        }
        let pass: u8 = f[30].trim().parse().map_err(|_| at(no, format!("bad pass `{}`", f[30])))?;
        let corral: u32 = f[35].trim().parse().map_err(|_| at(no, format!("bad corral `{}`", f[35])))?;
        let corral_dist: f32 =
            f[36].trim().parse().map_err(|_| at(no, format!("field 37: `{}` is not a number", f[36])))?;
        let v3 = |k: usize| Vec3A::new(v[k], v[k + 1], v[k + 2]);
        out.push(Record {
            p: v3(0),
            n: v3(3),
            e: v3(6),
            grad_r: [v3(9), v3(12), v3(15)],
            grad_t: [v3(18), v3(21), v3(24)],
            r_i: v[27],
            radius: v[28],
            pixel_size: v[29],
            pass,
            radius2: v[30],
            axis: Vec3A::new(v[31], v[32], v[33]),
            corral,
            corral_dist,
        });
    }
    Ok(out)
}
