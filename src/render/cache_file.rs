//! The cache file: the irradiance cache's records saved with what they depend on,
//! so a later render can resume from them (`render --save-cache`, `--load-cache`).
//!
//! Owns: the format, and the check that a file belongs to the scene and settings it
//! is loaded for. Must not touch: the cache's lookups; a file is decoded and
//! checked whole before any record enters a cache.
//!
//! **Format (version [`FORMAT_VERSION`]).** A header of [`HEADER_LEN`] bytes: the 8
//! bytes [`MAGIC`], the version as a little-endian u32, the length of the contents
//! and their xxh3-64 checksum (little-endian u64s); then the contents, a
//! [`postcard`]-encoded [`CacheFile`]: the [`Keys`], the render settings the records
//! were made with (as JSON text), and the records (every field of [`Record`], as the
//! CSV export has them). Written atomically. A newer or older version is refused, not
//! guessed at; so are contents of another length or checksum (a file cut short,
//! altered or damaged), before any of it is decoded.
//!
//! **What a record depends on, and so what must match** ([`Keys`], each an xxh3-64
//! hash, kept apart so a refusal says what differs): the geometry (vertices, shading
//! normals, texture coordinates, material indices), the materials (BSDF, albedo and
//! its texture, emission, the normal or bump map), the lights (the emitting triangles and their radiance),
//! the photon pass the settings need, and the gather: every setting whose entry in
//! the settings table puts it in the key ([`crate::settings::table::InKey`]; the
//! same entries say a live change of it rebuilds the records). Not in it: K or
//! Ward's a (they apply at lookup only), the seed, and the camera. A record keeps
//! the pixel clamps of the view that made it (its `pixel_size`); in another view it
//! serves as it is, and the lookup's pixel floor uses that stored size.

use crate::error::{Error, Result};
use crate::irradiance::Record;
use crate::scene::surface_map::SurfaceMap;
use crate::scene::{Bsdf, Scene};
use crate::settings::{RenderSettings, table};
use serde::{Deserialize, Serialize};
use std::path::Path;
use xxhash_rust::xxh3::{Xxh3, xxh3_64};

/// The first bytes of every cache file.
pub const MAGIC: &[u8; 8] = b"ICPCACHE";
/// The format this build writes and reads.
pub const FORMAT_VERSION: u32 = 2;
/// Bytes before the contents: the magic, the version, the contents' length and
/// their checksum.
pub const HEADER_LEN: usize = 28;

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
        for d in scene.lights.distant() {
            hash_f32s(&mut lights, d.digest_words());
        }
        for l in scene.lights.punctual() {
            hash_f32s(&mut lights, l.digest_words());
        }
        for m in scene.materials.iter().filter(|m| m.is_emitter()) {
            hash_f32s(&mut lights, m.ke_map.iter().flat_map(|t| t.texels.iter().flat_map(|c| c.to_array())));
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
        let photons = xxh3_64(format!("{:?}", settings.photon_pass()).as_bytes());
        let gather = xxh3_64(table::gather_key(settings).as_bytes());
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
    let mut bytes = Vec::with_capacity(HEADER_LEN + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&xxh3_64(&body).to_le_bytes());
    bytes.extend_from_slice(&body);
    crate::output::write_atomic(path, &bytes)
}

/// Reads a cache file and checks it against `scene` and `settings`; errors name the
/// file and say what is wrong (not a cache file, another version, truncated,
/// altered or damaged contents, or which of the keys differ).
pub fn load(path: &Path, scene: &Scene, settings: &RenderSettings) -> Result<Vec<Record>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, "cannot read", e))?;
    let file = decode(&bytes).map_err(|msg| Error::file(path, msg))?;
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

/// Decodes a cache file's bytes after checking its header, its length and the
/// checksum over everything after the header.
fn decode(bytes: &[u8]) -> std::result::Result<CacheFile, String> {
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err("not an icpreview cache file".into());
    }
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != FORMAT_VERSION {
        return Err(format!("cache format version {version}; this icpreview reads version {FORMAT_VERSION}"));
    }
    if bytes.len() < HEADER_LEN {
        return Err(format!("truncated: the header ends after {} of its {HEADER_LEN} bytes", bytes.len()));
    }
    let (len, sum, body) = (word(12), word(20), &bytes[HEADER_LEN..]);
    if (body.len() as u64) < len {
        return Err(format!("truncated: {} of its {len} bytes of records", body.len()));
    }
    if body.len() as u64 > len {
        return Err(format!("corrupt: {} bytes after the records", body.len() as u64 - len));
    }
    if xxh3_64(body) != sum {
        return Err("corrupt: its contents do not match the checksum in its header (altered or damaged)".into());
    }
    let (file, rest): (CacheFile, &[u8]) =
        postcard::take_from_bytes(body).map_err(|e| format!("truncated or corrupt: {e}"))?;
    if !rest.is_empty() {
        return Err(format!("corrupt: {} bytes after the records", rest.len()));
    }
    Ok(file)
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
