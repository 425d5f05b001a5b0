//! The settings table: every render setting declared once, in [`ALL`].
//!
//! Owns: each setting's scene-file key, type and accepted range, default, command-line
//! flag, panel widget and slider range, what a change to it invalidates, whether the
//! cache file's key holds it, and which part of the renderer reads it. From the table
//! follow validation ([`super::RenderSettings::validate`]), the invalidation of a
//! live edit (`render::invalidation`), the cache file's gather key
//! ([`gather_key`]), the refusal of a flag for a part that does not run and the
//! generic part of applying flags ([`super::Overrides::apply`]), and the panel's
//! widgets and ranges. The two serde shapes (the `RenderSettings` structs and the
//! `[render.ic]` file proxy) and the clap flags of [`super::Overrides`] are checked
//! against it by the tests at the end of this file. Adding a setting is one entry
//! here, a field in its struct, and (with a flag) a field in `Overrides`.
//!
//! Rules between settings that no single entry can state (max_px ≥ min_px, the
//! photon integrator needs global photons, K or a by the weighting) are in
//! [`super::RenderSettings::validate`] and [`super::Overrides::apply`].
//!
//! One concept over about 800 lines: the table, most of it its entries.

use super::{Overrides, RenderSettings};
use crate::irradiance::{ACCURACY_RANGE, K_RANGE, Weighting};
use crate::photon::MAX_PHOTONS;
use serde::Serialize;

/// A setting's value, as the table compares, hashes, prints and validates it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(u64),
    Real(f64),
    /// One of a [`Ty::Choice`]'s names.
    Name(&'static str),
    /// Not taken by the current settings (K under Ward's weighting, a otherwise).
    Absent,
}

impl std::fmt::Display for Value {
    /// As a scene file writes it (a TOML literal).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(n) => write!(f, "{n}"),
            Value::Real(x) => write!(f, "{x:?}"),
            Value::Name(s) => write!(f, "\"{s}\""),
            Value::Absent => write!(f, "(not taken)"),
        }
    }
}

/// A setting's type with the values it accepts (bounds inclusive unless `lo_open`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ty {
    Bool,
    Int { lo: u64, hi: u64 },
    Real { lo: f64, hi: f64, lo_open: bool },
    Choice(&'static [&'static str]),
}

impl Ty {
    /// Why `v` is refused, or None where it is accepted.
    pub fn reject(self, v: Value) -> Option<String> {
        match (self, v) {
            (_, Value::Absent) | (Ty::Bool, Value::Bool(_)) => None,
            (Ty::Int { lo, hi }, Value::Int(n)) if n < lo || n > hi => {
                Some(if lo == 0 { format!("must be at most {hi}") } else { format!("must be between {lo} and {hi}") })
            }
            (Ty::Real { lo, hi, lo_open }, Value::Real(x)) => {
                let low = if lo_open { x > lo } else { x >= lo };
                let open = if lo_open { "(" } else { "[" };
                (!(x.is_finite() && low && x <= hi)).then(|| format!("must be in {open}{lo}, {hi}], got {x}"))
            }
            (Ty::Choice(names), Value::Name(s)) if !names.contains(&s) => {
                Some(format!("must be one of {}", names.join(", ")))
            }
            (Ty::Int { .. }, Value::Int(_)) | (Ty::Choice(_), Value::Name(_)) => None,
            (ty, v) => Some(format!("a {ty:?} setting holds {v:?}")),
        }
    }
}

/// What a settings change makes the job rebuild, least to most.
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
    /// The distant lights changed: every record keeps its place, normal and radius
    /// (they depend on the geometry only) and is gathered again; photon maps that
    /// are read are rebuilt; records with Hessian radii (which depend on the
    /// irradiance) are made again.
    Relight,
    /// The records depend on what changed (samples per record, radius, gradients,
    /// clamps, path length): the cache is cleared.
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
            Rebuild::Relight => "relit (records gathered again)",
            Rebuild::Records => "cache rebuilt",
            Rebuild::Photons => "photon maps rebuilt",
        }
    }
}

/// What a change of one setting invalidates.
#[derive(Clone, Copy)]
pub enum Invalidates {
    Always(Rebuild),
    /// Decided by the old and the new settings.
    Rule(fn(&RenderSettings, &RenderSettings) -> Rebuild),
}

/// How a setting enters the cache file's key (what records made with it depend on).
#[derive(Clone, Copy)]
pub enum InKey {
    /// Not in the key: records made with another value serve as they are.
    No,
    /// Its value is hashed into the gather key.
    Value,
    /// A value derived from it is (the weighting: only whether records carry
    /// Hessian radii).
    Derived(fn(&RenderSettings) -> Value),
    /// In the photon key, through the photon pass the settings need
    /// ([`RenderSettings::photon_pass`]: the global photons only where read).
    PhotonPass,
}

/// The part of the renderer that reads a setting; a flag for a part that does not
/// run is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Any,
    /// The photon integrator (`--integrator photon`).
    Photon,
    /// The irradiance cache (`--ic on`).
    Cache,
}

impl Part {
    /// Why a flag of this part is refused under `s`, or None where the part runs.
    pub fn not_running(self, s: &RenderSettings) -> Option<&'static str> {
        match self {
            Part::Photon if s.integrator != super::IntegratorKind::Photon => {
                Some("a setting of the photon integrator; the path tracer has no photons (--integrator photon)")
            }
            Part::Cache if !s.ic.enabled => {
                Some("a setting of the irradiance cache, which is off here (it needs --integrator photon --ic on)")
            }
            _ => None,
        }
    }
}

/// A setting's command-line flag.
#[derive(Clone, Copy)]
pub struct Flag {
    pub name: &'static str,
    /// The value the command line gave, where it gave one; the setting's `set`
    /// writes it.
    pub value: fn(&Overrides) -> Option<Value>,
}

/// A flag's value (a field of [`Overrides`]) as the table's [`Value`].
pub trait ToValue: Copy {
    fn to_value(self) -> Value;
}

impl ToValue for u32 {
    fn to_value(self) -> Value {
        Value::Int(self.into())
    }
}
impl ToValue for u64 {
    fn to_value(self) -> Value {
        Value::Int(self)
    }
}
impl ToValue for f32 {
    fn to_value(self) -> Value {
        Value::Real(self.into())
    }
}
impl ToValue for bool {
    fn to_value(self) -> Value {
        Value::Bool(self)
    }
}
impl ToValue for super::OnOff {
    fn to_value(self) -> Value {
        Value::Bool(self.into())
    }
}

/// `ToValue` for the choice flags: their name.
macro_rules! named_value {
    ($($t:ty),+) => {
        $(impl ToValue for $t {
            fn to_value(self) -> Value {
                Value::Name(self.name())
            }
        })+
    };
}
named_value!(
    super::IntegratorKind,
    crate::photon::gather::GatherRadiance,
    crate::irradiance::WeightingKind,
    crate::irradiance::RadiusMode,
    crate::irradiance::Gradients
);

/// A setting's widget in the window's panel.
#[derive(Clone, Copy, Debug)]
pub struct Widget {
    pub label: &'static str,
    pub hover: &'static str,
    /// A slider's range (logarithmic), within the accepted range; None for a
    /// check box or a drop-down.
    pub slider: Option<(f64, f64)>,
}

/// One render setting.
#[derive(Clone, Copy)]
pub struct Setting {
    /// The key in a scene file's `[render]` table (`spp`, `ic.k`, `photons.photons`).
    pub key: &'static str,
    pub doc: &'static str,
    pub ty: Ty,
    /// The value in [`RenderSettings::default`].
    pub default: Value,
    pub flag: Option<Flag>,
    pub widget: Option<Widget>,
    pub invalidates: Invalidates,
    pub in_key: InKey,
    pub part: Part,
    pub get: fn(&RenderSettings) -> Value,
    /// Sets the value (of the entry's type; the panel's widgets and the "Defaults"
    /// button write through it).
    pub set: fn(&mut RenderSettings, Value),
}

impl Setting {
    /// The flag's name, where the setting has one.
    pub fn flag_name(&self) -> Option<&'static str> {
        self.flag.map(|f| f.name)
    }

    /// What changing this setting from `old` to `new` invalidates (Nothing where its
    /// value is the same).
    pub fn rebuild(&self, old: &RenderSettings, new: &RenderSettings) -> Rebuild {
        if (self.get)(old) == (self.get)(new) {
            return Rebuild::Nothing;
        }
        match self.invalidates {
            Invalidates::Always(r) => r,
            Invalidates::Rule(f) => f(old, new),
        }
    }

    /// The value that enters the cache file's gather key, where one does.
    pub fn key_value(&self, s: &RenderSettings) -> Option<Value> {
        match self.in_key {
            InKey::Value => Some((self.get)(s)),
            InKey::Derived(f) => Some(f(s)),
            InKey::No | InKey::PhotonPass => None,
        }
    }
}

/// The setting with scene-file key `key`.
///
/// # Panics
/// Where no setting has that key (a programming error: keys are literals).
pub fn setting(key: &str) -> &'static Setting {
    ALL.iter().find(|s| s.key == key).unwrap_or_else(|| panic!("no setting `{key}`"))
}

/// The doc of the setting with scene-file key `key`: a flag's help text.
///
/// # Panics
/// Where no setting has that key.
pub const fn doc(key: &str) -> &'static str {
    let mut i = 0;
    while i < ALL.len() {
        if const_eq(ALL[i].key, key) {
            return ALL[i].doc;
        }
        i += 1;
    }
    panic!("no such setting")
}

const fn const_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The text the cache file's gather key hashes: every setting records depend on,
/// `key=value` in table order.
pub fn gather_key(s: &RenderSettings) -> String {
    ALL.iter().filter_map(|e| e.key_value(s).map(|v| format!("{}={v}|", e.key))).collect()
}

impl Value {
    // The accessors below read a value of the entry's own type (a programming error
    // otherwise: the table's `set` closures receive what their `ty` says).
    pub fn bool(self) -> bool {
        matches!(self, Value::Bool(true))
    }
    pub fn int(self) -> u64 {
        match self {
            Value::Int(n) => n,
            Value::Real(x) => x.round().max(0.0) as u64,
            _ => panic!("not a number: {self:?}"),
        }
    }
    pub fn u32(self) -> u32 {
        self.int().min(u32::MAX as u64) as u32
    }
    pub fn real(self) -> f64 {
        match self {
            Value::Real(x) => x,
            Value::Int(n) => n as f64,
            _ => panic!("not a number: {self:?}"),
        }
    }
    pub fn f32(self) -> f32 {
        self.real() as f32
    }
    pub fn name(self) -> &'static str {
        match self {
            Value::Name(n) => n,
            _ => panic!("not a name: {self:?}"),
        }
    }
}

/// A choice setting's value by name (the names are the table's own).
fn named<T: std::str::FromStr>(v: Value) -> T {
    v.name().parse().unwrap_or_else(|_| panic!("unknown name {v:?}"))
}

/// A clap value enum by name.
fn choice<T: clap::ValueEnum>(v: Value) -> T {
    T::from_str(v.name(), true).unwrap_or_else(|_| panic!("unknown name {v:?}"))
}

fn b(x: bool) -> Value {
    Value::Bool(x)
}
fn int(n: impl Into<u64>) -> Value {
    Value::Int(n.into())
}
fn real(x: f32) -> Value {
    Value::Real(x.into())
}

/// The flag `$name`, read from the [`Overrides`] field `$field`.
macro_rules! flag {
    ($name:literal, $field:ident) => {
        Some(Flag { name: $name, value: |o| o.$field.map(ToValue::to_value) })
    };
}

const fn widget(label: &'static str, hover: &'static str) -> Option<Widget> {
    Some(Widget { label, hover, slider: None })
}
const fn slider(label: &'static str, lo: f64, hi: f64) -> Option<Widget> {
    Some(Widget { label, hover: "", slider: Some((lo, hi)) })
}

const INTEGRATORS: &[&str] = &["path", "photon"];
const WEIGHTINGS: &[&str] = &["ward", "tl", "hessian"];
const RADII: &[&str] = &["harmonic", "min"];
const GRADIENTS: &[&str] = &["none", "classic", "occlusion"];
const GATHER_RADIANCE: &[&str] = &["map", "secondary", "short", "path"];

/// The largest samples-per-pixel count accepted.
pub const MAX_SPP: u32 = 1 << 20;

/// A seed change gives the photon integrator new photon maps; the path tracer only
/// restarts. Records made with another seed are equally valid, so the seed is in no
/// cache key.
fn seed_rule(_: &RenderSettings, new: &RenderSettings) -> Rebuild {
    if new.integrator == super::IntegratorKind::Photon { Rebuild::Photons } else { Rebuild::Restart }
}

/// The weighting decides how records are made only through their Hessian radii.
fn weighting_rule(old: &RenderSettings, new: &RenderSettings) -> Rebuild {
    let hessian = |s: &RenderSettings| s.ic.weighting.hessian_radii();
    if hessian(old) != hessian(new) { Rebuild::Records } else { Rebuild::Reinterpolate }
}

use Invalidates::Always;
use Rebuild::{Nothing, Photons, Records, Reinterpolate, Relight, Restart};

/// Every render setting: the image's, the cache's, the gather's, the photon
/// pass's (the panel shows its widgets in this order).
pub const ALL: &[Setting] = &[
    Setting {
        key: "integrator",
        doc: "Which integrator renders the image: the reference path tracer, or photon mapping.",
        ty: Ty::Choice(INTEGRATORS),
        default: Value::Name("path"),
        flag: flag!("--integrator", integrator),
        widget: None,
        invalidates: Always(Restart),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| Value::Name(s.integrator.name()),
        set: |s, v| s.integrator = choice(v),
    },
    Setting {
        key: "spp",
        doc: "Samples per pixel.",
        ty: Ty::Int { lo: 1, hi: MAX_SPP as u64 },
        default: Value::Int(16),
        flag: flag!("--spp", spp),
        widget: None,
        invalidates: Always(Nothing),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| int(s.spp),
        set: |s, v| s.spp = v.u32(),
    },
    Setting {
        key: "estimate",
        doc: "Estimate the image's error without a reference after every pass: noise from two half-images, bias at path-traced probe pixels (about a tenth of the render's rays; off, the passes' samples are one sequence, a little less noisy at few samples).",
        ty: Ty::Bool,
        default: Value::Bool(true),
        flag: flag!("--estimate", estimate),
        widget: widget(
            "error estimate",
            "noise from two half-images, bias at path-traced probe pixels (about 10 % of the rays); switching it restarts the image",
        ),
        // The passes' samples are two sequences with it and one without.
        invalidates: Always(Restart),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| b(s.estimate),
        set: |s, v| s.estimate = v.bool(),
    },
    Setting {
        key: "target_error",
        doc: "Stop once the estimated relMSE is at or below this (0: render all --spp passes; needs the estimate).",
        ty: Ty::Real { lo: 0.0, hi: 1.0, lo_open: false },
        default: Value::Real(0.0),
        flag: flag!("--target-error", target_error),
        widget: slider("stop at relMSE", 1e-5, 1e-1),
        invalidates: Always(Nothing),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| real(s.target_error),
        set: |s, v| s.target_error = v.f32(),
    },
    Setting {
        key: "seed",
        doc: "The seed of every random stream.",
        ty: Ty::Int { lo: 0, hi: u64::MAX },
        default: Value::Int(0),
        flag: flag!("--seed", seed),
        widget: None,
        invalidates: Invalidates::Rule(seed_rule),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| int(s.seed),
        set: |s, v| s.seed = v.int(),
    },
    Setting {
        key: "max_depth",
        doc: "Hard cap on path length (camera paths and the gather's paths alike).",
        ty: Ty::Int { lo: 1, hi: 100_000 },
        default: Value::Int(256),
        flag: None,
        widget: None,
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Any,
        get: |s| int(s.max_depth),
        set: |s, v| s.max_depth = v.u32(),
    },
    Setting {
        key: "direct_samples",
        doc: "Light samples per diffuse hit for direct light.",
        ty: Ty::Int { lo: 1, hi: 4096 },
        default: Value::Int(1),
        flag: flag!("--direct-samples", direct_samples),
        widget: None,
        invalidates: Always(Restart),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| int(s.direct_samples),
        set: |s, v| s.direct_samples = v.u32(),
    },
    Setting {
        key: "ic.enabled",
        doc: "The irradiance cache (photon integrator); off: a fresh final gather per pixel sample.",
        ty: Ty::Bool,
        default: Value::Bool(false),
        flag: flag!("--ic", ic),
        widget: widget("irradiance cache", ""),
        invalidates: Always(Restart),
        in_key: InKey::No,
        part: Part::Any,
        get: |s| b(s.ic.enabled),
        set: |s, v| s.ic.enabled = v.bool(),
    },
    Setting {
        key: "ic.weighting",
        doc: "Record weighting: tl (Tabellion–Lamorlette, K), ward (a), hessian (anisotropic radii, K).",
        ty: Ty::Choice(WEIGHTINGS),
        default: Value::Name("tl"),
        flag: flag!("--weighting", weighting),
        widget: widget("weighting", ""),
        invalidates: Invalidates::Rule(weighting_rule),
        in_key: InKey::Derived(|s| b(s.ic.weighting.hessian_radii())),
        part: Part::Cache,
        get: |s| Value::Name(s.ic.weighting.name()),
        set: |s, v| s.ic.weighting = s.ic.weighting.with_kind(named(v)),
    },
    Setting {
        key: "ic.k",
        doc: "Accuracy K of the tl and hessian weightings: a record reaches R/K.",
        ty: Ty::Real { lo: K_RANGE.0 as f64, hi: K_RANGE.1 as f64, lo_open: false },
        default: Value::Real(Weighting::DEFAULT_K as f64),
        flag: flag!("--k", k),
        widget: slider("K", K_RANGE.0 as f64, K_RANGE.1 as f64),
        invalidates: Always(Reinterpolate),
        in_key: InKey::No,
        part: Part::Cache,
        get: |s| s.ic.weighting.k().map_or(Value::Absent, real),
        set: |s, v| s.ic.weighting = s.ic.weighting.with_k(Some(v.f32())),
    },
    Setting {
        key: "ic.accuracy",
        doc: "Accuracy a of Ward's weighting: records are used where 1/w < a.",
        ty: Ty::Real { lo: ACCURACY_RANGE.0 as f64, hi: ACCURACY_RANGE.1 as f64, lo_open: false },
        default: Value::Absent,
        flag: flag!("--accuracy", accuracy),
        widget: slider("a", ACCURACY_RANGE.0 as f64, ACCURACY_RANGE.1 as f64),
        invalidates: Always(Reinterpolate),
        in_key: InKey::No,
        part: Part::Cache,
        get: |s| s.ic.weighting.accuracy().map_or(Value::Absent, real),
        set: |s, v| {
            if s.ic.weighting.accuracy().is_some() {
                s.ic.weighting = Weighting::Ward { a: v.f32() }
            }
        },
    },
    Setting {
        key: "ic.samples_per_record",
        doc: "Gather rays per irradiance record (M × N cells, N ≈ πM).",
        ty: Ty::Int { lo: 4, hi: 1 << 16 },
        default: Value::Int(128),
        flag: flag!("--samples-per-record", samples_per_record),
        widget: slider("samples/record", 16.0, 4096.0),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| int(s.ic.samples_per_record),
        set: |s, v| s.ic.samples_per_record = v.u32(),
    },
    Setting {
        key: "ic.radius",
        doc: "R_i from the gather distances: harmonic (Ward 1988) or min (Tabellion–Lamorlette).",
        ty: Ty::Choice(RADII),
        default: Value::Name("harmonic"),
        flag: flag!("--radius", radius),
        widget: widget("radius", ""),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| Value::Name(s.ic.radius.name()),
        set: |s, v| s.ic.radius = named(v),
    },
    Setting {
        key: "ic.min_px",
        doc: "Smallest validity radius, in pixels at the record.",
        ty: Ty::Real { lo: 0.0, hi: 1e5, lo_open: true },
        default: Value::Real(3.0),
        flag: flag!("--min-px", min_px),
        widget: slider("min radius (px)", 0.25, 64.0),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| real(s.ic.min_px),
        set: |s, v| s.ic.min_px = v.f32(),
    },
    Setting {
        key: "ic.max_px",
        doc: "Largest validity radius, in pixels at the record (at least min_px).",
        ty: Ty::Real { lo: 0.0, hi: 1e5, lo_open: true },
        default: Value::Real(20.0),
        flag: flag!("--max-px", max_px),
        widget: slider("max radius (px)", 0.25, 256.0),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| real(s.ic.max_px),
        set: |s, v| s.ic.max_px = v.f32(),
    },
    Setting {
        key: "ic.neighbor_clamp",
        doc: "Neighbour clamping of record radii (Křivánek et al. 2006).",
        ty: Ty::Bool,
        default: Value::Bool(true),
        flag: flag!("--neighbor-clamp", neighbor_clamp),
        widget: widget("neighbour clamping", ""),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| b(s.ic.neighbor_clamp),
        set: |s, v| s.ic.neighbor_clamp = v.bool(),
    },
    Setting {
        key: "ic.gradients",
        doc: "Record gradients: none, classic (Ward–Heckbert) or occlusion (occlusion-aware).",
        ty: Ty::Choice(GRADIENTS),
        default: Value::Name("occlusion"),
        flag: flag!("--gradients", gradients),
        widget: widget("gradients", ""),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| Value::Name(s.ic.gradients.name()),
        set: |s, v| s.ic.gradients = named(v),
    },
    Setting {
        key: "ic.refine",
        doc: "Record refinement: each final pass also gathers again at the records whose noise costs the image most and averages it in, so long renders converge.",
        ty: Ty::Bool,
        default: Value::Bool(true),
        flag: flag!("--refine", refine),
        widget: widget("refine records", ""),
        invalidates: Always(Nothing),
        in_key: InKey::No,
        part: Part::Cache,
        get: |s| b(s.ic.refine),
        set: |s, v| s.ic.refine = v.bool(),
    },
    Setting {
        key: "ic.k_growth",
        doc: "How K grows with the passes: from final pass 16 on, K times (passes / 16)^k_growth, stepped at each doubling (the first at pass 32); 0 keeps K fixed.",
        ty: Ty::Real { lo: 0.0, hi: 2.0, lo_open: false },
        default: Value::Real(0.25),
        flag: flag!("--k-growth", k_growth),
        widget: slider("K growth", 0.0, 1.0),
        invalidates: Always(Reinterpolate),
        in_key: InKey::No,
        part: Part::Cache,
        get: |s| real(s.ic.k_growth),
        set: |s, v| s.ic.k_growth = v.f32(),
    },
    Setting {
        key: "ic.bounce",
        doc: "Gather paths end on the cache's own records where one is valid (Radiance's ambient bounces), instead of being traced on.",
        ty: Ty::Bool,
        default: Value::Bool(true),
        flag: flag!("--bounce", bounce),
        widget: widget(
            "gathers end on records",
            "a gather path ends where a record is valid, reading its irradiance (Radiance's ambient bounces)",
        ),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| b(s.ic.bounce),
        set: |s, v| s.ic.bounce = v.bool(),
    },
    Setting {
        key: "ic.base_surface",
        doc: "Records on normal-, bump-mapped and displaced surfaces keyed on the base surface (on) or on the mapped normal and displaced point (off).",
        ty: Ty::Bool,
        default: Value::Bool(true),
        flag: flag!("--base-surface", base_surface),
        widget: widget(
            "records on the base surface",
            "on normal-, bump-mapped and displaced surfaces, records are keyed on the geometric normal and the \
             undisplaced surface, and carried to the mapped normal by their rotation gradient",
        ),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Cache,
        get: |s| b(s.ic.base_surface),
        set: |s, v| s.ic.base_surface = v.bool(),
    },
    Setting {
        key: "gather_rays",
        doc: "Final-gather rays per gather made at a pixel sample (the cache off).",
        ty: Ty::Int { lo: 1, hi: 65_536 },
        default: Value::Int(64),
        flag: flag!("--gather-rays", gather_rays),
        widget: None,
        invalidates: Always(Restart),
        in_key: InKey::No,
        part: Part::Photon,
        get: |s| int(s.gather_rays),
        set: |s, v| s.gather_rays = v.u32(),
    },
    Setting {
        key: "guided",
        doc: "Photon-guided importance sampling of the final gather (Jensen 1995).",
        ty: Ty::Bool,
        default: Value::Bool(false),
        flag: flag!("--guided", guided),
        widget: None,
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Photon,
        get: |s| b(s.guided),
        set: |s, v| s.guided = v.bool(),
    },
    Setting {
        key: "gather_radiance",
        doc: "Where a gather ray's radiance comes from: map (the global map at its hit), secondary (direct light there plus one bounce that reads the map), short (secondary for rays shorter than two photon radii, map otherwise) or path (path tracing on from the hit, no map).",
        ty: Ty::Choice(GATHER_RADIANCE),
        default: Value::Name("path"),
        flag: flag!("--gather-radiance", gather_radiance),
        widget: widget("gather radiance", ""),
        invalidates: Always(Records),
        in_key: InKey::Value,
        part: Part::Photon,
        get: |s| Value::Name(s.gather_radiance.name()),
        set: |s, v| s.gather_radiance = choice(v),
    },
    Setting {
        key: "photons.photons",
        doc: "Photon paths emitted for the global map.",
        ty: Ty::Int { lo: 0, hi: MAX_PHOTONS as u64 },
        default: Value::Int(200_000),
        flag: flag!("--photons", photons),
        widget: slider("photons", 1.0, 5e6),
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| int(s.photons.photons),
        set: |s, v| s.photons.photons = v.u32(),
    },
    Setting {
        key: "photons.caustic_photons",
        doc: "Photon paths emitted for the caustic map (0: no caustic map).",
        ty: Ty::Int { lo: 0, hi: MAX_PHOTONS as u64 },
        default: Value::Int(200_000),
        flag: flag!("--caustic-photons", caustic_photons),
        widget: slider("caustic photons", 0.0, 5e6),
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| int(s.photons.caustic_photons),
        set: |s, v| s.photons.caustic_photons = v.u32(),
    },
    Setting {
        key: "photons.k_nearest",
        doc: "Photons per density estimate.",
        ty: Ty::Int { lo: 1, hi: 10_000 },
        default: Value::Int(64),
        flag: None,
        widget: None,
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| int(s.photons.k_nearest),
        set: |s, v| s.photons.k_nearest = v.u32(),
    },
    Setting {
        key: "photons.precompute_every",
        doc: "Irradiance is precomputed at every n-th global photon.",
        ty: Ty::Int { lo: 1, hi: 1000 },
        default: Value::Int(4),
        flag: None,
        widget: None,
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| int(s.photons.precompute_every),
        set: |s, v| s.photons.precompute_every = v.u32(),
    },
    Setting {
        key: "photons.max_depth",
        doc: "Maximum bounces of a photon path.",
        ty: Ty::Int { lo: 1, hi: 10_000 },
        default: Value::Int(64),
        flag: None,
        widget: None,
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| int(s.photons.max_depth),
        set: |s, v| s.photons.max_depth = v.u32(),
    },
    Setting {
        key: "photons.progressive",
        doc: "Progressive photon mapping: the final passes rebuild the maps with more photons and smaller estimate radii (only where the gather reads the map).",
        ty: Ty::Bool,
        default: Value::Bool(false),
        flag: flag!("--progressive-photons", progressive_photons),
        widget: widget(
            "progressive photon map",
            "where the gather reads the map: new maps with more photons and smaller radii as passes go on",
        ),
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| b(s.photons.progressive),
        set: |s, v| s.photons.progressive = v.bool(),
    },
    Setting {
        key: "photons.from_scene",
        doc: "Derive the global photon count from the scene (its area and the pixel footprint) instead of --photons.",
        ty: Ty::Bool,
        default: Value::Bool(false),
        flag: flag!("--photons-from-scene", photons_from_scene),
        widget: widget("photon count from the scene", "the global photon count sized for a 4-pixel estimate radius"),
        invalidates: Always(Photons),
        in_key: InKey::PhotonPass,
        part: Part::Photon,
        get: |s| b(s.photons.from_scene),
        set: |s, v| s.photons.from_scene = v.bool(),
    },
    Setting {
        key: "lights.turn_deg",
        doc: "Turns the distant lights (suns, the sky's sun, environment maps) about +Y, degrees: the sun's azimuth.",
        ty: Ty::Real { lo: -360.0, hi: 360.0, lo_open: false },
        default: Value::Real(0.0),
        flag: flag!("--turn-lights", turn_lights),
        widget: slider("turn lights (°)", -180.0, 180.0),
        invalidates: Always(Relight),
        in_key: InKey::Value,
        part: Part::Any,
        get: |s| real(s.lights.turn_deg),
        set: |s, v| s.lights.turn_deg = v.f32(),
    },
    Setting {
        key: "lights.sun_raise_deg",
        doc: "Raises the suns and the sky's sun by this many degrees of altitude (kept between 0.5° and 89.5°).",
        ty: Ty::Real { lo: -90.0, hi: 90.0, lo_open: false },
        default: Value::Real(0.0),
        flag: flag!("--raise-sun", raise_sun),
        widget: slider("raise sun (°)", -90.0, 90.0),
        invalidates: Always(Relight),
        in_key: InKey::Value,
        part: Part::Any,
        get: |s| real(s.lights.sun_raise_deg),
        set: |s, v| s.lights.sun_raise_deg = v.f32(),
    },
    Setting {
        key: "lights.sky_scale",
        doc: "Multiplies the skies' radiance.",
        ty: Ty::Real { lo: 0.0, hi: 100.0, lo_open: true },
        default: Value::Real(1.0),
        flag: flag!("--sky-scale", sky_scale),
        widget: slider("sky ×", 0.05, 4.0),
        invalidates: Always(Relight),
        in_key: InKey::Value,
        part: Part::Any,
        get: |s| real(s.lights.sky_scale),
        set: |s, v| s.lights.sky_scale = v.f32(),
    },
    Setting {
        key: "lights.envmap_scale",
        doc: "Multiplies the environment maps' radiance.",
        ty: Ty::Real { lo: 0.0, hi: 100.0, lo_open: true },
        default: Value::Real(1.0),
        flag: flag!("--envmap-scale", envmap_scale),
        widget: slider("envmap ×", 0.05, 4.0),
        invalidates: Always(Relight),
        in_key: InKey::Value,
        part: Part::Any,
        get: |s| real(s.lights.envmap_scale),
        set: |s, v| s.lights.envmap_scale = v.f32(),
    },
];

#[cfg(test)]
mod tests;
