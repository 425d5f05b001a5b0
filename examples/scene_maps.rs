//! Writes the maps of the shipped mapped scenes (deterministic, no input):
//!
//! - `scenes/normal-map/tiles_normal.png`: a tangent-space normal map (256², RGB,
//!   the +y-along-+v convention of `src/scene/surface_map.rs`) of 4 × 4 bevelled
//!   tiles whose edges tilt the normal by up to about 45°;
//! - `scenes/bump/tiles_height.png`: a height map (128², grey) of 4 × 4 tiles
//!   separated by bevelled grooves;
//! - `scenes/displaced/bumps_height.png`: a height map (128², grey) of smooth bumps
//!   at two scales.
//!
//! Run from the repository root: `cargo run --example scene_maps`.

use std::path::Path;

/// Hermite smoothstep from 0 at a to 1 at b.
fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A tile's height at (s, t) ∈ [0, 1]²: 1 inside, falling to 0 over `w` after a
/// flat margin `g` at its edges.
fn tile(s: f64, t: f64, g: f64, w: f64) -> f64 {
    let edge = |x: f64| smoothstep(g, g + w, x) * smoothstep(g, g + w, 1.0 - x);
    edge(s).min(edge(t))
}

/// Texel (x, y) (row 0 at the top) as texture coordinates (v = 0 at the bottom).
fn uv(x: u32, y: u32, size: u32) -> (f64, f64) {
    ((x as f64 + 0.5) / size as f64, 1.0 - (y as f64 + 0.5) / size as f64)
}

fn save(path: &str, size: u32, bytes: &[u8], color: image::ColorType) {
    image::save_buffer(Path::new(path), bytes, size, size, color).expect("the scene folder exists");
    println!("wrote {path}");
}

/// The back wall's normal map: tiles 0.5 world units wide (4 per unit of u on a
/// 2-unit wall), bevels 0.05 units high.
fn normal_map() {
    let size = 256;
    let tiles = 4.0;
    let height = |u: f64, v: f64| 0.05 * tile((u * tiles).fract(), (v * tiles).fract(), 0.02, 0.15);
    let world_per_uv = 2.0;
    let mut buf = Vec::with_capacity((size * size * 3) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = uv(x, y, size);
            let d = 0.25 / size as f64;
            let dhdu = (height(u + d, v) - height(u - d, v)) / (2.0 * d) / world_per_uv;
            let dhdv = (height(u, v + d) - height(u, v - d)) / (2.0 * d) / world_per_uv;
            let n = [-dhdu, -dhdv, 1.0];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            buf.extend(n.map(|c| ((c / len * 0.5 + 0.5) * 255.0).round() as u8));
        }
    }
    save("scenes/normal-map/tiles_normal.png", size, &buf, image::ColorType::Rgb8);
}

/// The floor's bump map: 4 × 4 tiles per texture, grooves between them.
fn bump_map() {
    let size = 128;
    let mut buf = Vec::with_capacity((size * size) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = uv(x, y, size);
            let h = tile((u * 4.0).fract(), (v * 4.0).fract(), 0.03, 0.15);
            buf.push((h * 255.0).round() as u8);
        }
    }
    save("scenes/bump/tiles_height.png", size, &buf, image::ColorType::L8);
}

/// The floor's displacement: 3 × 3 broad bumps and 8 × 8 fine ones.
fn displacement_map() {
    let size = 128;
    let tau = std::f64::consts::TAU;
    let mut buf = Vec::with_capacity((size * size) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = uv(x, y, size);
            let broad = (tau * 3.0 * u).cos() * (tau * 3.0 * v).cos();
            let fine = (tau * 8.0 * u).cos() * (tau * 8.0 * v).cos();
            let h = 0.5 + 0.3 * broad + 0.2 * fine;
            buf.push((h.clamp(0.0, 1.0) * 255.0).round() as u8);
        }
    }
    save("scenes/displaced/bumps_height.png", size, &buf, image::ColorType::L8);
}

fn main() {
    normal_map();
    bump_map();
    displacement_map();
}
