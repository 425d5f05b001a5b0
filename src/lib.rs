//! icpreview: irradiance caching inside a two-pass photon-mapping renderer.
//!
//! The engine, usable without any window. Data flows one way:
//! scene → (photon maps → irradiance cache) → image → file or window.
//!
//! - [`scene`]: loading OBJ/MTL/TOML/camera files, geometry and BVH, materials,
//!   lights, camera;
//! - [`sampling`]: random streams and sampling warps;
//! - [`output`]: output files, checked before the work and written atomically;
//! - [`photon`]: photon maps and the final gather;
//! - [`irradiance`]: the irradiance cache: records, gradients, weighting, the octree;
//! - [`render`]: integrators (the reference path tracer, photon mapping), the film,
//!   the tiled job;
//! - [`metrics`]: error against a reference image.

pub mod error;
pub mod irradiance;
pub mod metrics;
pub mod output;
pub mod photon;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod settings;

pub use error::{Error, Result};
