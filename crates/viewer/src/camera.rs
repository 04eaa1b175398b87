//! Orbit camera: rotate about a target, zoom along the view direction, pan
//! in the view plane.
//!
//! Conventions: right-handed world, `+y` up; `yaw` about `+y`, `pitch`
//! about the camera's right axis (radians, clamped short of the poles);
//! the projection maps depth to wgpu's clip range `[0, 1]`.

use nalgebra::{Matrix4, Point3, Vector3};

/// An orbit camera with its home view (for "reset view").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at.
    pub target: Point3<f32>,
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about `+y` (radians).
    pub yaw: f32,
    /// Elevation (radians).
    pub pitch: f32,
    /// Vertical field of view (radians).
    pub fov_y: f32,
    home: (Point3<f32>, f32, f32, f32),
}

const MAX_PITCH: f32 = 1.55;

impl OrbitCamera {
    /// A camera framing the box `[lo, hi]` from the front, slightly above.
    pub fn framing(lo: [f64; 3], hi: [f64; 3]) -> Self {
        let c = Point3::new(
            0.5 * (lo[0] + hi[0]) as f32,
            0.5 * (lo[1] + hi[1]) as f32,
            0.5 * (lo[2] + hi[2]) as f32,
        );
        let diag = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2))
            .sqrt()
            .max(1e-9) as f32;
        let fov_y = 0.7f32;
        // The bounding sphere (radius diag/2) fits the view vertically.
        let distance = 0.5 * diag / (0.5 * fov_y).sin() * 1.05;
        let (yaw, pitch) = (0.5, 0.3);
        Self {
            target: c,
            distance,
            yaw,
            pitch,
            fov_y,
            home: (c, distance, yaw, pitch),
        }
    }

    /// The same camera looking at `target + offset` (side-by-side views of
    /// models that sit in different places share orientation and zoom).
    pub fn shifted(&self, offset: Vector3<f32>) -> Self {
        let mut c = *self;
        c.target += offset;
        c
    }

    /// Back to the view of [`Self::framing`].
    pub fn reset(&mut self) {
        (self.target, self.distance, self.yaw, self.pitch) = self.home;
    }

    /// Unit vector from the target to the eye.
    fn back(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// The eye position.
    pub fn eye(&self) -> Point3<f32> {
        self.target + self.back() * self.distance
    }

    /// Rotates by a drag of `(dx, dy)` points.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target by a drag of `(dx, dy)` points in a view
    /// `height` points high (the surface under the cursor follows it).
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let back = self.back();
        let right = Vector3::y().cross(&back).normalize();
        let up = back.cross(&right);
        let per_point = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * per_point;
    }

    /// Zooms by `steps` (positive = closer; one step = 10%).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).max(1e-6);
    }

    /// World-to-view matrix.
    pub fn view(&self) -> Matrix4<f32> {
        Matrix4::look_at_rh(&self.eye(), &self.target, &Vector3::y())
    }

    /// View-to-clip matrix for `aspect = width / height`, depth in `[0, 1]`.
    pub fn projection(&self, aspect: f32) -> Matrix4<f32> {
        let near = self.distance * 0.01;
        let far = self.distance * 100.0;
        let aspect = aspect.max(1e-3);
        // In a view narrower than it is high, widen the vertical field of
        // view so the horizontal one is `fov_y`: what fits one fits both.
        let fov_y = if aspect < 1.0 {
            2.0 * ((0.5 * self.fov_y).tan() / aspect).atan()
        } else {
            self.fov_y
        };
        let gl = Matrix4::new_perspective(aspect, fov_y, near, far);
        // OpenGL's z in [-1, 1] to wgpu's [0, 1].
        let depth = Matrix4::new(
            1.0, 0.0, 0.0, 0.0, //
            0.0, 1.0, 0.0, 0.0, //
            0.0, 0.0, 0.5, 0.5, //
            0.0, 0.0, 0.0, 1.0,
        );
        depth * gl
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip(cam: &OrbitCamera, p: Point3<f32>) -> Vector3<f32> {
        clip_at(cam, p, 1.0)
    }

    fn clip_at(cam: &OrbitCamera, p: Point3<f32>, aspect: f32) -> Vector3<f32> {
        let q = cam.projection(aspect) * cam.view() * p.to_homogeneous();
        q.xyz() / q.w
    }

    #[test]
    fn narrow_views_keep_the_box_in_view() {
        let cam = OrbitCamera::framing([-1.0; 3], [1.0; 3]);
        for aspect in [0.3f32, 0.6, 1.0, 2.5] {
            for corner in 0..8 {
                let p = Point3::new(
                    if corner & 1 == 0 { -1.0 } else { 1.0 },
                    if corner & 2 == 0 { -1.0 } else { 1.0 },
                    if corner & 4 == 0 { -1.0 } else { 1.0 },
                );
                let q = clip_at(&cam, p, aspect);
                assert!(
                    q.x.abs() <= 1.0 && q.y.abs() <= 1.0,
                    "aspect {aspect}: {q:?}"
                );
            }
        }
        let moved = cam.shifted(Vector3::new(5.0, 0.0, 0.0));
        let c = clip(&moved, Point3::new(5.0, 0.0, 0.0));
        assert!(c.x.abs() < 1e-5 && c.y.abs() < 1e-5);
    }

    #[test]
    fn framed_box_is_in_view_with_depth_in_unit_range() {
        let cam = OrbitCamera::framing([-1.0, -2.0, -0.5], [3.0, 2.0, 0.5]);
        let c = clip(&cam, cam.target);
        assert!(c.x.abs() < 1e-5 && c.y.abs() < 1e-5 && c.z > 0.0 && c.z < 1.0);
        for corner in 0..8 {
            let p = Point3::new(
                if corner & 1 == 0 { -1.0 } else { 3.0 },
                if corner & 2 == 0 { -2.0 } else { 2.0 },
                if corner & 4 == 0 { -0.5 } else { 0.5 },
            );
            let q = clip(&cam, p);
            assert!(
                q.x.abs() <= 1.0 && q.y.abs() <= 1.0,
                "corner {corner}: {q:?}"
            );
            assert!(q.z > 0.0 && q.z < 1.0, "corner {corner} depth {}", q.z);
        }
    }

    #[test]
    fn orbit_keeps_distance_zoom_shrinks_it_and_reset_restores() {
        let mut cam = OrbitCamera::framing([0.0; 3], [1.0; 3]);
        let home = cam;
        cam.orbit(120.0, -40.0);
        assert!(((cam.eye() - cam.target).norm() - cam.distance).abs() < 1e-4);
        cam.zoom(1.0);
        assert!((cam.distance - 0.9 * home.distance).abs() < 1e-5);
        cam.pan(10.0, 5.0, 400.0);
        assert_ne!(cam.target, home.target);
        cam.orbit(0.0, 1e6);
        assert!(cam.pitch <= MAX_PITCH);
        cam.reset();
        assert_eq!(cam, home);
    }
}
