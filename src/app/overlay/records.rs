//! What the overlay shows of each record, on the CPU: its colour (by radius, pass
//! or gradient, [`ColorMode`]), its validity ellipse at the current K
//! ([`semi_axes`] along [`frame`]'s axes), the instance data the GPU draws from,
//! and which record the cursor picks.
//!
//! Owns: the colour modes, the ramp and the pass colours, the instance layout
//! (shared with `overlay.wgsl`), the ellipse's definition and the picking. Must
//! not touch: the GPU; [`super`] uploads and draws the instances.

use icpreview::irradiance::Record;
use icpreview::irradiance::weight::support;
use icpreview::scene::Camera;
use serde::{Deserialize, Serialize};

/// How records are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ColorMode {
    /// Validity radius in pixels, on a log scale.
    Radius,
    /// The pass that created the record.
    Pass,
    /// Gradient magnitude relative to irradiance, on a log scale.
    Gradient,
}

impl ColorMode {
    pub const ALL: [ColorMode; 3] = [ColorMode::Radius, ColorMode::Pass, ColorMode::Gradient];
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Radius => "radius",
            ColorMode::Pass => "pass",
            ColorMode::Gradient => "gradient",
        }
    }
}

/// One record on the GPU: the centre and the two semi-axes of its ellipse at the
/// current reach, its frame, its colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Instance {
    /// Centre (world), semi-axis along `axis` (world).
    pub p_s1: [f32; 4],
    /// Unit normal, semi-axis along `n × axis` (world).
    pub n_s2: [f32; 4],
    /// Unit major axis, orthogonal to `n`; w unused.
    pub axis: [f32; 4],
    pub color: [f32; 4],
}

/// The semi-axes of a record's validity ellipse at `reach` (1/K, or Ward's a): along
/// `axis` and along `n × axis`, each at least the record's pixel, as
/// [`icpreview::irradiance::HessianWeight`] uses them (equal for circular records).
pub fn semi_axes(reach: f32, r: &Record) -> (f32, f32) {
    (support(reach, r), (r.radius2 * reach).max(r.pixel_size))
}

/// The record's unit normal and the tangent frame of its ellipse: (n, major axis,
/// minor axis = n × major). The stored axis is re-orthogonalised against n (a
/// degenerate one, e.g. from an old file, falls back to any tangent).
pub fn frame(r: &Record) -> (glam::Vec3A, glam::Vec3A, glam::Vec3A) {
    let n = r.n.normalize_or(glam::Vec3A::Z);
    let a = (r.axis - n * r.axis.dot(n)).normalize_or(n.any_orthonormal_vector());
    (n, a, n.cross(a))
}

/// The world point on an instance's rim at angle theta from its major axis (what the
/// shader's disc quad, with uv on the unit circle, maps to).
#[cfg(test)]
fn rim_point(inst: &Instance, theta: f32) -> glam::Vec3A {
    let v = |a: [f32; 4]| glam::Vec3A::new(a[0], a[1], a[2]);
    let (p, n, a) = (v(inst.p_s1), v(inst.n_s2), v(inst.axis));
    let b = n.cross(a);
    p + a * (inst.p_s1[3] * theta.cos()) + b * (inst.n_s2[3] * theta.sin())
}

/// Colours of the passes: prepass 16 px … 1 px, then the final pass.
pub const PASS_COLORS: [[f32; 3]; 6] = [
    [0.89, 0.10, 0.11],
    [1.00, 0.50, 0.00],
    [1.00, 0.90, 0.10],
    [0.30, 0.69, 0.29],
    [0.22, 0.49, 0.72],
    [0.60, 0.31, 0.64],
];

/// A perceptual ramp (approximately viridis), t in [0, 1].
pub fn ramp(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.231, 0.322, 0.545],
        [0.129, 0.569, 0.549],
        [0.369, 0.788, 0.384],
        [0.992, 0.906, 0.145],
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f]
}

/// The scalar a colour mode shows for a record (finite, or 0).
pub fn mode_value(mode: ColorMode, r: &Record) -> f32 {
    let v = match mode {
        ColorMode::Radius => r.radius / r.pixel_size.max(1e-30),
        ColorMode::Pass => r.pass as f32,
        ColorMode::Gradient => r.gradient_magnitude(),
    };
    if v.is_finite() { v } else { 0.0 }
}

/// The range of a log-scaled mode over the records (5th to 95th percentile), for
/// the colour ramp and its legend.
pub fn value_range(mode: ColorMode, records: &[Record]) -> (f32, f32) {
    if mode == ColorMode::Pass || records.is_empty() {
        return (0.0, 5.0);
    }
    let mut v: Vec<f32> = records.iter().map(|r| mode_value(mode, r)).filter(|v| *v > 0.0).collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_by(f32::total_cmp);
    let lo = v[v.len() / 20];
    let hi = v[(v.len() * 19 / 20).min(v.len() - 1)];
    (lo, hi.max(lo * 1.0001))
}

/// Builds the instances for a colour mode. Each ellipse is drawn where the record is
/// used at the current K (or a): its [`semi_axes`], `reach` × the radii (at least its
/// pixel), so moving K grows or shrinks the ellipses as the cache sees them.
pub fn instances(mode: ColorMode, records: &[Record], reach: f32) -> (Vec<Instance>, (f32, f32)) {
    let range = value_range(mode, records);
    let (llo, lhi) = (range.0.max(1e-30).ln(), range.1.max(1e-30).ln());
    let inst = records
        .iter()
        .map(|r| {
            let v = mode_value(mode, r);
            let c = match mode {
                ColorMode::Pass => PASS_COLORS[(r.pass as usize).min(5)],
                _ => ramp(if v > 0.0 { (v.ln() - llo) / (lhi - llo).max(1e-6) } else { 0.0 }),
            };
            let (n, a, _) = frame(r);
            let (s1, s2) = semi_axes(reach, r);
            Instance {
                p_s1: [r.p.x, r.p.y, r.p.z, s1],
                n_s2: [n.x, n.y, n.z, s2],
                axis: [a.x, a.y, a.z, 0.0],
                color: [c[0], c[1], c[2], 1.0],
            }
        })
        .collect();
    (inst, range)
}

/// The distance from the eye to the primary hit through raster pixel (x, y).
fn depth_at(camera: &Camera, depth: &[f32], raster: glam::Vec2) -> Option<f32> {
    let (w, h) = (camera.width as i64, camera.height as i64);
    let (x, y) = (raster.x.floor() as i64, raster.y.floor() as i64);
    if x < 0 || y < 0 || x >= w || y >= h || depth.len() != (w * h) as usize {
        return None;
    }
    Some(depth[(y * w + x) as usize])
}

/// Whether a record's centre is visible (not behind the primary-hit surface), with
/// the same tolerance as the shader.
fn visible(camera: &Camera, depth: &[f32], r: &Record) -> Option<glam::Vec2> {
    let q = camera.project(r.p)?;
    let d = depth_at(camera, depth, q)?;
    let dist = (r.p - camera.eye).length();
    (dist <= d + 0.15 * r.radius + 2e-3 * dist).then_some(q)
}

/// The visible record whose centre projects nearest to `raster`, within `max_px`
/// raster pixels.
pub fn pick(records: &[Record], camera: &Camera, depth: &[f32], raster: glam::Vec2, max_px: f32) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, r) in records.iter().enumerate() {
        let Some(q) = camera.project(r.p) else { continue };
        let d2 = q.distance_squared(raster);
        if d2 > max_px * max_px || best.is_some_and(|(_, b)| d2 >= b) {
            continue;
        }
        if visible(camera, depth, r).is_some() {
            best = Some((i, d2));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    fn record(p: Vec3A, radius: f32, pass: u8) -> Record {
        Record {
            grad_t: [Vec3A::X; 3],
            pass,
            axis: Vec3A::X,
            ..Record::isotropic(p, Vec3A::Z, Vec3A::ONE, radius, 0.01)
        }
    }

    fn camera() -> Camera {
        Camera::new(Vec3A::new(0.0, 0.0, 3.9), Vec3A::ZERO, Vec3A::Y, 39.3077, 64, 64)
    }

    /// The primary-hit depth of [`camera`] looking at a wall at z = 0 filling the view:
    /// the distance to the plane through each pixel centre.
    fn wall_depth(cam: &Camera) -> Vec<f32> {
        (0..64 * 64)
            .map(|i| {
                let d = cam.direction(glam::Vec2::new((i % 64) as f32 + 0.5, (i / 64) as f32 + 0.5));
                3.9 / -d.z
            })
            .collect()
    }

    #[test]
    fn pick_finds_the_visible_record_under_the_cursor() {
        let cam = camera();
        let depth = wall_depth(&cam);
        let recs = [record(Vec3A::ZERO, 0.1, 0), record(Vec3A::new(0.5, 0.0, 0.0), 0.1, 1)];
        let q = cam.project(recs[1].p).unwrap();
        assert_eq!(pick(&recs, &cam, &depth, q + glam::Vec2::new(1.0, 0.0), 4.0), Some(1));
        // A record behind the wall is neither visible nor picked.
        let hidden = [record(Vec3A::new(0.0, 0.0, -1.0), 0.1, 0)];
        assert_eq!(pick(&hidden, &cam, &depth, glam::Vec2::new(32.0, 32.0), 4.0), None);
    }

    /// A Hessian-style record: an ellipse with its major axis at 30° in the z = 0 wall.
    fn ellipse_record() -> Record {
        let mut r = record(Vec3A::new(0.1, -0.2, 0.0), 0.4, 5);
        r.radius2 = 0.1;
        let phi = 30f32.to_radians();
        // Stored with a component along n: the overlay must drop it.
        r.axis = Vec3A::new(phi.cos(), phi.sin(), 0.3).normalize();
        r
    }

    #[test]
    fn ellipse_semi_axes_lie_along_the_axis_and_across_it() {
        let r = ellipse_record();
        let reach = 0.5;
        let (inst, _) = instances(ColorMode::Radius, &[r], reach);
        let inst = inst[0];
        assert_eq!((inst.p_s1[3], inst.n_s2[3]), (0.2, 0.05));
        let phi = 30f32.to_radians();
        let major = Vec3A::new(phi.cos(), phi.sin(), 0.0);
        let minor = Vec3A::Z.cross(major);
        let axis = Vec3A::new(inst.axis[0], inst.axis[1], inst.axis[2]);
        assert!((axis - major).length() < 1e-5, "axis {axis} re-orthogonalised against n");
        // The rim: radius·reach along the axis, radius2·reach across it, in the plane.
        let tip = rim_point(&inst, 0.0) - r.p;
        let side = rim_point(&inst, std::f32::consts::FRAC_PI_2) - r.p;
        assert!((tip - 0.2 * major).length() < 1e-5, "tip {tip}");
        assert!((side - 0.05 * minor).length() < 1e-5, "side {side}");
        // The drawn rim is the lookup's: the record's ellipse distance is 1 on it
        // (with the axis in the tangent plane, as the engine makes it).
        let in_plane = Record { axis: major, ..r };
        for k in 0..16 {
            let q = rim_point(&inst, k as f32 * 0.4);
            assert!((in_plane.ellipse_distance(reach, q) - 1.0).abs() < 1e-4);
            assert!(q.z.abs() < 1e-6);
        }
        // Projected with the camera, the ellipse is long along the axis and thin across.
        let cam = camera();
        let c = cam.project(r.p).unwrap();
        let (long, short) = (cam.project(r.p + tip).unwrap() - c, cam.project(r.p + side).unwrap() - c);
        assert!(long.length() > 3.5 * short.length(), "{long} vs {short} px");
    }

    #[test]
    fn colours_stay_finite_and_passes_get_their_colour() {
        let mut recs = vec![record(Vec3A::ZERO, 0.1, 2), record(Vec3A::X, 0.2, 5)];
        recs[0].pixel_size = 0.0;
        recs[1].grad_t[0] = Vec3A::NAN;
        for mode in ColorMode::ALL {
            let (inst, range) = instances(mode, &recs, 1.0);
            assert!(range.0.is_finite() && range.1.is_finite());
            assert!(inst.iter().all(|i| i.color.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c))));
        }
        let (inst, _) = instances(ColorMode::Pass, &recs, 1.0);
        assert_eq!(inst[0].color[..3], PASS_COLORS[2]);
        assert_eq!(inst[1].color[..3], PASS_COLORS[5]);
    }
}
