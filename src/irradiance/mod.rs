//! The irradiance cache (Ward, Rubinstein & Clear 1988; Ward & Heckbert 1992;
//! Tabellion & Lamorlette 2004; Křivánek et al. 2006).
//!
//! Owns, a file each: the [`Record`] (`record`: one final gather at a surface point,
//! with its gradients and validity radius), the [`Cache`] (`cache`: an octree of
//! records answering "which records cover x", with its keys, validity test and
//! statistics), the weighting by name and parameter ([`Weighting`], `weighting`) and
//! the strategies it makes ([`Discriminator`], `weight`: Ward 1988, Tabellion–
//! Lamorlette 2004, and the anisotropic Hessian records of Schwarzhaupt, Jensen &
//! Jarosz 2012 with their leak test, `hessian`), record creation ([`Creator`],
//! `create`: final gather + gradients (`gradient`) + distances + radius clamping),
//! the cache's parameters ([`IcSettings`], `params`) and the record file (CSV,
//! `csv`). Must not touch: the window, the film, scene loading. It reads the photon
//! maps only through the final gather.
//!
//! The separation the UI relies on: a record's radius never depends on K or on Ward's
//! accuracy a. Those apply at lookup only ([`Discriminator::reach`] says how far a
//! record reaches for the current K), so changing K keeps every record; the octree is
//! re-bucketed for the new reach ([`Cache::set_reach`]).

/// `FromStr` and the names of a choice setting's values (`ALL`, `name`).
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

pub mod cache;
pub mod create;
mod csv;
pub mod gradient;
pub mod hessian;
mod params;
mod record;
pub mod weight;
mod weighting;

pub use cache::{Batch, Cache, GatherSite, Lookup, LookupStats, Outcome, Tally};
pub use create::{Creator, GatherCreator, PixelClamp, RadiusClamp, Site};
pub use csv::{CSV_HEADER, read_records_csv, write_records_csv};
pub use params::{ACCURACY_RANGE, Gradients, IcFile, IcSettings, K_RANGE, RadiusMode};
pub use record::{CORRAL_SECTORS, FINAL_PASS, PREPASS_SPACINGS, Record};
pub use weight::{Discriminator, HessianWeight, TabellionLamorlette, Ward};
pub(crate) use weighting::with_discriminator;
pub use weighting::{Weighting, WeightingKind};
