//! icpreview: irradiance caching inside a two-pass photon-mapping renderer.
//!
//! The engine, usable without any window (`cargo build --lib --no-default-features`).
//! Data flows one way: scene → (photon maps → irradiance cache) → image → file or
//! window. The modules, in that order; none imports one listed after it:
//!
//! - [`sampling`]: random streams, the per-sample context and sampling warps;
//! - [`scene`]: loading OBJ/MTL/TOML/camera files, geometry and BVH, materials,
//!   scattering, lights, camera;
//! - [`error`]: the library's typed error;
//! - [`output`]: output files, checked before the work and written atomically;
//! - [`photon`]: photon maps and the final gather;
//! - [`irradiance`]: the irradiance cache: records, gradients, weighting, the octree;
//! - [`settings`]: the render settings, their validation, the command-line
//!   overrides, and loading a scene with its settings;
//! - [`render`]: integrators, the film, the progressive job, the interactive session;
//! - [`metrics`]: error against a reference image; with the `bench` feature (a
//!   default), the speed-vs-error bench.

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
