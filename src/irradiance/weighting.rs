//! The weighting strategy by name and with its accuracy parameter (K or Ward's a):
//! what the flag, the file and the slider set, and the one place it becomes the
//! lookup's [`Discriminator`] ([`with_discriminator`]).

use super::cache;
use super::record::Record;
use super::weight::{Discriminator, HessianWeight, TabellionLamorlette, Ward};
use glam::Vec3A;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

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
    /// Where more records stop paying for themselves in error per second on the
    /// Cornell box ([figures](../../docs/defaults.md#default-k)).
    pub const DEFAULT_K: f32 = 1.5;
    /// Ward's a with about the same record count as K = 1.5.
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

    /// This weighting made `f` times as strict (f ≥ 1): K · f, or Ward's a / f, so
    /// a record reaches 1/f as far ([`IcSettings::weighting_at`] grows K with the
    /// passes this way).
    ///
    /// [`IcSettings::weighting_at`]: super::IcSettings::weighting_at
    pub fn tightened(self, f: f32) -> Self {
        match self {
            Weighting::Tl { k } => Weighting::Tl { k: k * f },
            Weighting::Hessian { k } => Weighting::Hessian { k: k * f },
            Weighting::Ward { a } => Weighting::Ward { a: a / f },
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

named_enum!(WeightingKind, "weighting", Ward => "ward", Tl => "tl", Hessian => "hessian");
