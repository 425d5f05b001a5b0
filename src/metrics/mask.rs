//! The pixels away from edges: where a renderer that samples points in a pixel (its
//! centre, or a jittered point) and one that averages the pixel's square (the
//! references' box filter) see the same smooth surface.
//!
//! Owns: the mask of a scene's camera, made from the scene's geometry alone (no
//! render, so no renderer's noise decides which pixels count). A pixel is away from
//! edges when the primary rays through its centre and its four corners all hit
//! surfaces with the same material that lie in one plane (normals within 0.08° of
//! parallel, the points within 1e-4 of the scene's radius of the centre hit's
//! plane). Pixels whose rays escape, or straddle a silhouette, a crease or a
//! change of material, are edges; a margin of m pixels also drops every pixel within
//! m pixels (in x and in y) of an edge: where radiance changes fast right beside one
//! (the ceiling seen through the gap behind an emitter's edge, contact shadows),
//! a pixel's centre and its box average differ though the pixel is on one plane. Must not touch: rendering, the metrics' sums
//! (they take the mask as a slice of flags).

use crate::scene::Scene;
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;

/// Which pixels of a `width × height` image are away from edges, row 0 on top.
#[derive(Clone, Debug)]
pub struct EdgeMask {
    pub width: u32,
    pub height: u32,
    /// One flag per pixel, row-major: true = away from edges (compared).
    pub inside: Vec<bool>,
}

impl EdgeMask {
    /// The fraction of pixels away from edges.
    pub fn fraction(&self) -> f64 {
        self.inside.iter().filter(|&&b| b).count() as f64 / self.inside.len().max(1) as f64
    }

    /// Whether pixel (x, y) is away from edges.
    pub fn get(&self, x: u32, y: u32) -> bool {
        self.inside[(y * self.width + x) as usize]
    }
}

/// The surface a primary ray meets: its material, unit geometric normal (winding
/// side) and point.
#[derive(Clone, Copy)]
struct Surface {
    material: u32,
    n: Vec3A,
    p: Vec3A,
}

/// Cosine above which two normals count as parallel.
const PARALLEL: f32 = 0.999_999;
/// Distance from a plane (in units of the scene's radius) within which a point lies in it.
const IN_PLANE: f32 = 1e-4;

/// The mask of the scene's camera at its image size, with a margin of `margin`
/// pixels around every edge pixel.
pub fn away_from_edges(scene: &Scene, margin: u32) -> EdgeMask {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let trace = |raster: Vec2| -> Option<Surface> {
        let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
        scene.geometry.intersect(&ray).map(|hit| Surface { material: hit.material, n: hit.ng, p: hit.p })
    };
    // Corners are shared between neighbouring pixels: trace each once.
    let corners: Vec<Option<Surface>> =
        (0..=h).flat_map(|y| (0..=w).map(move |x| (x, y))).map(|(x, y)| trace(Vec2::new(x as f32, y as f32))).collect();
    let tolerance = IN_PLANE * scene.radius();
    let same = |a: &Surface, b: &Surface| {
        a.material == b.material && a.n.dot(b.n) > PARALLEL && (b.p - a.p).dot(a.n).abs() < tolerance
    };
    let mut inside = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let centre = trace(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let corner = |cx: u32, cy: u32| corners[(cy * (w + 1) + cx) as usize];
            let four = [corner(x, y), corner(x + 1, y), corner(x, y + 1), corner(x + 1, y + 1)];
            inside.push(match centre {
                Some(c) => four.iter().all(|s| s.as_ref().is_some_and(|s| same(&c, s))),
                None => false,
            });
        }
    }
    EdgeMask { width: w, height: h, inside: widen(&inside, w, h, margin) }
}

/// The flags with every false flag spread `margin` pixels in x and in y.
fn widen(inside: &[bool], w: u32, h: u32, margin: u32) -> Vec<bool> {
    if margin == 0 {
        return inside.to_vec();
    }
    let (w, h, m) = (w as i64, h as i64, margin as i64);
    let at = |x: i64, y: i64| inside[(y * w + x) as usize];
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            { (y - m).max(0)..=(y + m).min(h - 1) }.all(|yy| ((x - m).max(0)..=(x + m).min(w - 1)).all(|xx| at(xx, yy)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cornell_box_mask_drops_silhouettes_creases_and_the_background() {
        let scene = Scene::builtin_cornell_box();
        let m = away_from_edges(&scene, 0);
        assert_eq!((m.width, m.height), (scene.camera.width, scene.camera.height));
        let f = m.fraction();
        // About 6 % of the image is outside the box; the edges take a few % more.
        assert!((0.80..0.93).contains(&f), "fraction {f}");
        let cam = &scene.camera;
        let pixel = |p: Vec3A| {
            let r = cam.project(p).expect("in front of the camera");
            (r.x as u32, r.y as u32)
        };
        // The middle of the back wall and of the floor are inside.
        let (x, y) = pixel(Vec3A::new(0.0, 0.5, -1.0));
        assert!(m.get(x, y));
        // (The floor's open part left of the short box: its front edge crosses the
        // image's centre column near z = 0.6.)
        let (x, y) = pixel(Vec3A::new(-0.6, -1.0, 0.5));
        assert!(m.get(x, y));
        // (The back wall's creases are not checked by position: at 256² they fall
        // exactly on pixel boundaries, row 201 and column 55, so no pixel straddles
        // them. The silhouettes below are the edges that cut through pixels.)
        // Outside the box (the top-left corner of the image) nothing is hit.
        assert!(!m.get(0, 0));
        // Every box silhouette is an edge: along each image row, a change of the
        // hit's material or plane between neighbouring pixel centres has an edge
        // pixel on one side of it.
        let trace = |x: u32, y: u32| {
            let ray = Ray::new(cam.eye, cam.direction(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)), 0.0, f32::INFINITY);
            scene.geometry.intersect(&ray).map(|h| (h.prim, h.material, h.ng))
        };
        let mut changes = 0;
        for y in (0..m.height).step_by(7) {
            for x in 0..m.width - 1 {
                let (a, b) = (trace(x, y), trace(x + 1, y));
                let differ = match (a, b) {
                    (Some(a), Some(b)) => a.1 != b.1 || a.2.dot(b.2) < PARALLEL,
                    (None, None) => false,
                    _ => true,
                };
                if differ {
                    changes += 1;
                    assert!(
                        !m.get(x, y) || !m.get(x + 1, y),
                        "a surface change between ({x},{y}) and ({}, {y}) with both pixels inside",
                        x + 1
                    );
                }
            }
        }
        assert!(changes > 50, "only {changes} changes found: the test checks nothing");
        // A margin of one pixel drops the neighbours of every edge pixel, and only them.
        let wide = away_from_edges(&scene, 1);
        assert!(wide.fraction() < f - 0.02, "{} against {f}", wide.fraction());
        for y in 1..m.height - 1 {
            for x in 1..m.width - 1 {
                let near = (y - 1..=y + 1).all(|yy| (x - 1..=x + 1).all(|xx| m.get(xx, yy)));
                assert_eq!(wide.get(x, y), near, "({x}, {y})");
            }
        }
    }

    #[test]
    fn a_margin_spreads_each_edge_pixel_into_a_square() {
        let mut flags = vec![true; 25];
        flags[2 * 5 + 2] = false; // the centre of 5 × 5
        let wide = widen(&flags, 5, 5, 1);
        let dropped: Vec<usize> = (0..25).filter(|&i| !wide[i]).collect();
        assert_eq!(dropped, vec![6, 7, 8, 11, 12, 13, 16, 17, 18]);
        assert_eq!(widen(&flags, 5, 5, 0), flags);
        // At the border the square is cut, not wrapped around.
        let mut corner = vec![true; 9];
        corner[0] = false;
        let wide = widen(&corner, 3, 3, 1);
        assert_eq!(wide, vec![false, false, true, false, false, true, true, true, true]);
    }
}
