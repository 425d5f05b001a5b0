//! The pinhole camera.
//!
//! Convention (shared with the reference renders, `references/README.md`): for a
//! raster position (x, y) ∈ [0,W]×[0,H] with y pointing down,
//! u = 2x/W − 1, v = 1 − 2y/H and
//! d = normalize(f + u·tan(hfov/2)·r + v·tan(vfov/2)·up′),
//! with f = normalize(target − eye), r = normalize(f × up), up′ = r × f.
//! Pixels are square, so tan(hfov/2) = tan(vfov/2)·W/H. Row 0 is the top row and
//! pixel (i, j) covers [i, i+1] × [j, j+1].

use glam::{Vec2, Vec3A};

/// The largest image side accepted (a 16k image is ~3 GB of f32 RGB film).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// A pinhole look-at camera with its image size.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3A,
    pub target: Vec3A,
    pub up: Vec3A,
    /// Full vertical field of view in degrees.
    pub vfov_deg: f32,
    pub width: u32,
    pub height: u32,
    forward: Vec3A,
    right: Vec3A,
    up_ortho: Vec3A,
    tan_half_h: f32,
    tan_half_v: f32,
}

impl Camera {
    /// Builds a camera; the caller has validated the inputs (finite, eye ≠ target,
    /// up not parallel to the view direction, 0 < vfov < 180, non-zero size).
    pub fn new(eye: Vec3A, target: Vec3A, up: Vec3A, vfov_deg: f32, width: u32, height: u32) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let up_ortho = right.cross(forward);
        let tan_half_v = (0.5 * vfov_deg.to_radians()).tan();
        let tan_half_h = tan_half_v * width as f32 / height as f32;
        Self { eye, target, up, vfov_deg, width, height, forward, right, up_ortho, tan_half_h, tan_half_v }
    }

    /// The same camera with another image size (the vertical field of view is kept).
    /// The camera as a camera file in the scene format (`camera.json`), which
    /// [`crate::scene::Scene::camera_from_file`] reads back.
    pub fn to_json(&self) -> String {
        let v = serde_json::json!({
            "eye": self.eye.to_array(),
            "target": self.target.to_array(),
            "up": self.up.to_array(),
            "vfov_deg": self.vfov_deg,
            "width": self.width,
            "height": self.height,
        });
        serde_json::to_string_pretty(&v).unwrap_or_default()
    }

    pub fn with_size(&self, width: u32, height: u32) -> Self {
        Self::new(self.eye, self.target, self.up, self.vfov_deg, width, height)
    }

    /// The unit direction of the primary ray through raster position `raster`.
    #[inline]
    pub fn direction(&self, raster: Vec2) -> Vec3A {
        let u = 2.0 * raster.x / self.width as f32 - 1.0;
        let v = 1.0 - 2.0 * raster.y / self.height as f32;
        (self.forward + u * self.tan_half_h * self.right + v * self.tan_half_v * self.up_ortho).normalize()
    }

    /// Projects a world point to raster coordinates, `None` behind the camera.
    /// Inverse of [`Camera::direction`].
    pub fn project(&self, p: Vec3A) -> Option<Vec2> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let u = d.dot(self.right) / (z * self.tan_half_h);
        let v = d.dot(self.up_ortho) / (z * self.tan_half_v);
        Some(Vec2::new(0.5 * (u + 1.0) * self.width as f32, 0.5 * (1.0 - v) * self.height as f32))
    }

    /// The unit view direction.
    pub fn forward(&self) -> Vec3A {
        self.forward
    }

    /// World-space width of one pixel at distance `depth` along the view axis
    /// (the pixel footprint the irradiance cache clamps radii with).
    pub fn pixel_size_at(&self, depth: f32) -> f32 {
        2.0 * self.tan_half_v * depth / self.height as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cornell() -> Camera {
        Camera::new(Vec3A::new(0.0, 0.0, 3.9), Vec3A::ZERO, Vec3A::Y, 39.3077, 256, 256)
    }

    #[test]
    fn centre_ray_looks_at_target_and_red_wall_is_left() {
        let c = cornell();
        let d = c.direction(Vec2::new(128.0, 128.0));
        assert!((d - Vec3A::new(0.0, 0.0, -1.0)).length() < 1e-6);
        // Left edge of the image points towards −x (the red wall at x = −1).
        assert!(c.direction(Vec2::new(0.0, 128.0)).x < 0.0);
        // Row 0 is on top: y positive.
        assert!(c.direction(Vec2::new(128.0, 0.0)).y > 0.0);
        // The top edge is at exactly half the vertical field of view.
        let top = c.direction(Vec2::new(128.0, 0.0));
        let angle = top.dot(c.forward()).acos().to_degrees();
        assert!((angle - 39.3077 / 2.0).abs() < 1e-3, "{angle}");
    }

    #[test]
    fn project_inverts_direction() {
        let c = cornell().with_size(400, 300);
        for &(x, y) in &[(0.5, 0.5), (399.5, 10.0), (200.0, 150.0), (17.25, 299.0)] {
            let p = c.eye + c.direction(Vec2::new(x, y)) * 2.7;
            let r = c.project(p).unwrap();
            assert!((r - Vec2::new(x, y)).length() < 1e-3, "{r} vs {x},{y}");
        }
        assert!(c.project(c.eye - c.forward()).is_none());
    }
}
