//! Baking distant lights into one equirectangular image, for a renderer that takes
//! an environment map only (Mitsuba 3's `envmap`, which reads it bilinearly with
//! rows on nodes from pole to pole: see `envmap.rs`).
//!
//! Smooth lights (images, the sky) are sampled at the reading's nodes: texel
//! (c, r) holds L at u = (c + ½)/w, v = r/(h − 1). A sun is far smaller than a
//! texel of any map one would ship, so it is splatted instead: its ∫ L dω is shared
//! among the four texels around its centre with the bilinear weights, each divided
//! by the solid angle its tent covers, so that the reading integrates to the sun's
//! exact power, centred where the sun is.

use super::{Distant, from_uv, to_uv};
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

/// The texels (row-major, row 0 at the zenith) of a `w × h` map holding `lights`.
pub fn bake(lights: &[Distant], w: usize, h: usize) -> Vec<Vec3A> {
    assert!(w >= 1 && h >= 3, "a baked map needs at least 1 × 3 texels");
    let mut texels = vec![Vec3A::ZERO; w * h];
    for (r, row) in texels.chunks_exact_mut(w).enumerate() {
        let v = r as f32 / (h - 1) as f32;
        for (c, t) in row.iter_mut().enumerate() {
            let d = from_uv(Vec2::new((c as f32 + 0.5) / w as f32, v)).0;
            *t = lights.iter().filter(|l| !matches!(l, Distant::Sun(_))).map(|l| l.le(d)).sum();
        }
    }
    let delta = PI / (h - 1) as f32;
    // The solid angle under texel (c, r)'s tent: (2π/w) × its row's weight.
    let tent = |r: usize| {
        let wr = if r == 0 || r == h - 1 {
            1.0 - delta.sin() / delta
        } else {
            2.0 * (r as f32 * delta).sin() * (1.0 - delta.cos()) / delta
        };
        2.0 * PI / w as f32 * wr
    };
    for l in lights {
        let Distant::Sun(s) = l else { continue };
        let uv = to_uv(s.direction());
        let x = uv.x * w as f32 - 0.5;
        let (x0, fx) = (x.floor(), x - x.floor());
        let y = (uv.y * (h - 1) as f32).min((h - 1) as f32 - 1e-3);
        let (r0, fy) = (y as usize, y - y.floor());
        let power = s.integral();
        for (dr, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (dc, wx) in [(0, 1.0 - fx), (1, fx)] {
                let c = ((x0 as isize + dc).rem_euclid(w as isize)) as usize;
                let r = r0 + dr;
                texels[r * w + c] += power * (wx * wy / tent(r));
            }
        }
    }
    texels
}

#[cfg(test)]
mod tests {
    use super::super::{Environment, Sun};
    use super::*;

    #[test]
    fn a_baked_sun_keeps_its_power_and_its_place() {
        // Read back as an environment (the same bilinear reading Mitsuba uses), the
        // baked sun's ∫ L dω is the sun's to float precision (the tents sum to the
        // texels' solid angles exactly), and the map's brightest direction is within
        // a texel of the sun.
        let dir = Vec3A::new(0.4, 0.7, -0.3).normalize();
        let sun = Sun::new(dir, 0.53, Vec3A::new(900.0, 850.0, 800.0));
        let want = sun.integral();
        let (w, h) = (256, 129);
        let texels = bake(&[Distant::Sun(sun)], w, h);
        let env = Environment::image(w, h, texels.clone(), Vec3A::ONE, 0.0).unwrap();
        let rel = ((env.integral() - want) / want).abs().max_element();
        assert!(rel < 1e-4, "baked {} vs {want}", env.integral());
        let k = (0..texels.len()).max_by(|&a, &b| texels[a].x.total_cmp(&texels[b].x)).unwrap();
        let at = from_uv(Vec2::new(((k % w) as f32 + 0.5) / w as f32, (k / w) as f32 / (h - 1) as f32)).0;
        assert!(at.dot(dir).acos() < 2.0 * PI / w as f32, "the sun is baked {}° away", at.dot(dir).acos().to_degrees());
    }
}
