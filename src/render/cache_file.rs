//! The cache file: the irradiance cache's records saved with what they depend on,
//! so a later render can resume from them (`render --save-cache`, `--load-cache`).
//!
//! Owns: the format, and the check that a file belongs to the scene and settings it
//! is loaded for. Must not touch: the cache's lookups; a file is decoded and
//! checked whole before any record enters a cache.
//!
//! **Format (version [`FORMAT_VERSION`]).** The 8 bytes [`MAGIC`], the version as a
//! little-endian u32, then a [`postcard`]-encoded [`CacheFile`]: the [`Keys`], the
//! render settings the records were made with (as JSON text), and the records
//! (every field of [`Record`], as the CSV export has them). Written
//! atomically. A newer or older version is refused, not guessed at.
//!
//! **What a record depends on, and so what must match** ([`Keys`], each an xxh3-64
//! hash, kept apart so a refusal says what differs): the geometry (vertices, shading
//! normals, texture coordinates, material indices), the materials (BSDF, albedo and
//! its texture, emission, the normal or bump map), the lights (the emitting triangles and their radiance),
//! the photon pass, and the gather (where its radiance comes from, guiding, path
//! length, samples per record, the radius estimate, gradients, the pixel clamps,
//! neighbour clamping, paths ending on records, Hessian radii, the keys on mapped
//! surfaces). Not in it: K or
//! Ward's a (they apply at lookup only), the seed, and the camera. A record keeps
//! the pixel clamps of the view that made it (its `pixel_size`); in another view it
//! serves as it is, and the lookup's pixel floor uses that stored size.

use crate::error::{Error, Result};
use crate::irradiance::Record;
use crate::scene::surface_map::SurfaceMap;
use crate::scene::{Bsdf, Scene};
use crate::settings::RenderSettings;
use serde::{Deserialize, Serialize};
use std::path::Path;
use xxhash_rust::xxh3::Xxh3;

/// The first bytes of every cache file.
pub const MAGIC: &[u8; 8] = b"ICPCACHE";
/// The format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Hashes of what a cache's records depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Keys {
    pub geometry: u64,
    pub materials: u64,
    pub lights: u64,
    pub photons: u64,
    pub gather: u64,
}

/// A cache file's content.
#[derive(Serialize, Deserialize)]
pub struct CacheFile {
    pub keys: Keys,
    /// The render settings the records were made with, as the scene file's
    /// `[render]` table would hold them (JSON), for a reader to see; the check uses
    /// the keys.
    pub settings: String,
    pub records: Vec<Record>,
}

fn hash_f32s(h: &mut Xxh3, v: impl IntoIterator<Item = f32>) {
    for x in v {
        h.update(&x.to_bits().to_le_bytes());
    }
}

/// The settings the gather's records depend on, as text to hash.
fn gather_key(s: &RenderSettings) -> String {
    let ic = &s.ic;
    format!(
        "{:?}|{}|{}|{}|{:?}|{:?}|{}|{}|{}|{}|{}|{}",
        s.gather_radiance,
        s.guided,
        s.max_depth,
        ic.samples_per_record,
        ic.radius,
        ic.gradients,
        ic.min_px,
        ic.max_px,
        ic.neighbor_clamp,
        ic.bounce,
        ic.weighting.hessian_radii(),
        ic.base_surface
    )
}

impl Keys {
    /// The keys of `scene` rendered with `settings`.
    pub fn of(scene: &Scene, settings: &RenderSettings) -> Self {
        let g = &scene.geometry;
        let mut geometry = Xxh3::new();
        let mut lights = Xxh3::new();
        for i in 0..g.len() as u32 {
            let (v, p) = (g.vertices(i), g.prim(i));
            let points = v.iter().flat_map(|v| v.to_array());
            hash_f32s(&mut geometry, points.clone());
            hash_f32s(&mut geometry, p.normals.iter().flatten().flat_map(|n| n.to_array()));
            hash_f32s(&mut geometry, p.uvs.iter().flatten().flat_map(|t| t.to_array()));
            geometry.update(&p.material.to_le_bytes());
            let ke = scene.materials[p.material as usize].ke;
            if ke.max_element() > 0.0 {
                hash_f32s(&mut lights, points.chain(ke.to_array()));
            }
        }
        let mut materials = Xxh3::new();
        for m in &scene.materials {
            let (kind, ior) = match m.bsdf {
                Bsdf::Diffuse => (0u8, 0.0),
                Bsdf::Mirror => (1, 0.0),
                Bsdf::Glass { ior } => (2, ior),
            };
            materials.update(&[kind]);
            hash_f32s(&mut materials, [ior].into_iter().chain(m.kd.to_array()).chain(m.ke.to_array()));
            if let Some(t) = &m.kd_map {
                materials.update(&t.width.to_le_bytes());
                hash_f32s(&mut materials, t.texels.iter().flat_map(|c| c.to_array()));
            }
            let (map, scale) = match &m.surface_map {
                Some(SurfaceMap::Normal(t)) => (Some(t), 1.0),
                Some(SurfaceMap::Bump { height, scale }) => (Some(height), *scale),
                None => (None, 0.0),
            };
            if let Some(t) = map {
                materials.update(&t.width.to_le_bytes());
                hash_f32s(&mut materials, t.texels.iter().flat_map(|c| c.to_array()).chain([scale]));
            }
        }
        let photons = xxhash_rust::xxh3::xxh3_64(format!("{:?}", settings.photon_pass()).as_bytes());
        let gather = xxhash_rust::xxh3::xxh3_64(gather_key(settings).as_bytes());
        Keys { geometry: geometry.digest(), materials: materials.digest(), lights: lights.digest(), photons, gather }
    }

    /// What differs between a file's keys and these, in words (empty when nothing).
    pub fn differences(&self, file: &Keys) -> Vec<&'static str> {
        let pairs = [
            (self.geometry, file.geometry, "the geometry"),
            (self.materials, file.materials, "the materials"),
            (self.lights, file.lights, "the lights"),
            (self.photons, file.photons, "the photon settings"),
            (self.gather, file.gather, "the gather settings"),
        ];
        pairs.iter().filter(|p| p.0 != p.1).map(|p| p.2).collect()
    }
}

/// Writes `records` with the keys of `scene` and `settings` to `path`, atomically.
pub fn save(path: &Path, scene: &Scene, settings: &RenderSettings, records: &[Record]) -> Result<()> {
    let json = serde_json::to_string(settings).map_err(|e| Error::file(path, format!("cannot encode: {e}")))?;
    let file = CacheFile { keys: Keys::of(scene, settings), settings: json, records: records.to_vec() };
    let body = postcard::to_allocvec(&file).map_err(|e| Error::file(path, format!("cannot encode: {e}")))?;
    let mut bytes = Vec::with_capacity(12 + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&body);
    crate::output::write_atomic(path, &bytes)
}

/// Reads a cache file and checks it against `scene` and `settings`; errors name the
/// file and say what is wrong (not a cache file, another version, truncated or
/// corrupt, or which of the keys differ).
pub fn load(path: &Path, scene: &Scene, settings: &RenderSettings) -> Result<Vec<Record>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e))?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(Error::file(path, "not an icpreview cache file"));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != FORMAT_VERSION {
        let msg = format!("cache format version {version}; this icpreview reads version {FORMAT_VERSION}");
        return Err(Error::file(path, msg));
    }
    let (file, rest): (CacheFile, &[u8]) =
        postcard::take_from_bytes(&bytes[12..]).map_err(|e| Error::file(path, format!("truncated or corrupt: {e}")))?;
    if !rest.is_empty() {
        return Err(Error::file(path, format!("corrupt: {} bytes after the records", rest.len())));
    }
    let differ = Keys::of(scene, settings).differences(&file.keys);
    if !differ.is_empty() {
        let msg = format!(
            "made for another scene or settings: {} differ (K and the seed may change; these may not)",
            differ.join(", ")
        );
        return Err(Error::file(path, msg));
    }
    if let Some(i) = file.records.iter().position(|r| !record_is_sane(r)) {
        return Err(Error::file(path, format!("corrupt: record {} holds a non-finite or negative value", i + 1)));
    }
    Ok(file.records)
}

/// Whether a decoded record could have come from the cache: finite position,
/// normal and irradiance, positive radii.
fn record_is_sane(r: &Record) -> bool {
    r.p.is_finite()
        && r.n.is_finite()
        && r.e.is_finite()
        && r.e.min_element() >= 0.0
        && r.radius > 0.0
        && r.radius2 > 0.0
        && r.radius.is_finite()
        && r.pixel_size.is_finite()
}
