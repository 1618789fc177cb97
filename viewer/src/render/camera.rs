//! The orbit camera: a point of interest, yaw and pitch about it, a distance; perspective with
//! wgpu's depth range `[0, 1]`. World frame: +z up (REP-103).

use nalgebra::{Matrix4, Point3, Vector3, Vector4};

/// An orbit camera around `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at, world frame, metres.
    pub target: Vector3<f32>,
    /// Azimuth of the eye about +z, radians (0: the eye on +x looking back at the target).
    pub yaw_rad: f32,
    /// Elevation of the eye above the ground plane, radians.
    pub pitch_rad: f32,
    /// Eye-to-target distance, metres.
    pub distance_m: f32,
    /// Vertical field of view, radians.
    pub fov_y_rad: f32,
}

/// Near clipping distance, metres.
pub const NEAR_M: f32 = 0.01;
/// Far clipping distance, metres.
pub const FAR_M: f32 = 100.0;

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vector3::new(0.0, 0.0, 0.1),
            yaw_rad: -2.3,
            pitch_rad: 0.45,
            distance_m: 0.9,
            fov_y_rad: 45f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// The eye position, world frame.
    pub fn eye(&self) -> Vector3<f32> {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target + Vector3::new(cp * cy, cp * sy, sp) * self.distance_m
    }

    /// World → clip space for a viewport of aspect ratio `aspect` (width / height).
    pub fn view_proj(&self, aspect: f32) -> Matrix4<f32> {
        let view = Matrix4::look_at_rh(
            &Point3::from(self.eye()),
            &Point3::from(self.target),
            &Vector3::z(),
        );
        perspective(self.fov_y_rad, aspect.max(1e-3), NEAR_M, FAR_M) * view
    }

    /// The pixel (x right, y down, from the viewport's top-left corner) where world point `p`
    /// lands in a `width` × `height` viewport; `None` behind the camera.
    pub fn project(&self, p: &Vector3<f32>, width: u32, height: u32) -> Option<[f32; 2]> {
        let clip =
            self.view_proj(width as f32 / height.max(1) as f32) * Vector4::new(p.x, p.y, p.z, 1.0);
        if clip.w <= NEAR_M {
            return None;
        }
        let ndc = clip.xy() / clip.w;
        Some([
            (ndc.x + 1.0) * 0.5 * width as f32,
            (1.0 - ndc.y) * 0.5 * height as f32,
        ])
    }

    /// Orbits by a mouse drag of `dx`, `dy` pixels.
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32) {
        self.yaw_rad -= dx_px * 0.008;
        self.pitch_rad = (self.pitch_rad + dy_px * 0.008).clamp(-0.2, 1.55);
    }

    /// Zooms by `steps` wheel steps (positive: closer).
    pub fn zoom(&mut self, steps: f32) {
        self.distance_m = (self.distance_m * 0.9f32.powf(steps)).clamp(0.15, 20.0);
    }

    /// Pans the target in the ground plane by a drag of `dx`, `dy` pixels.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32) {
        let (sy, cy) = self.yaw_rad.sin_cos();
        // Right and forward directions of the view, on the ground.
        let right = Vector3::new(sy, -cy, 0.0);
        let forward = Vector3::new(-cy, -sy, 0.0);
        let scale = self.distance_m * 0.0015;
        self.target += (right * -dx_px + forward * dy_px) * scale;
    }
}

/// A right-handed perspective projection onto wgpu's clip space (depth `[0, 1]`).
pub fn perspective(fov_y_rad: f32, aspect: f32, near: f32, far: f32) -> Matrix4<f32> {
    let f = 1.0 / (0.5 * fov_y_rad).tan();
    Matrix4::new(
        f / aspect,
        0.0,
        0.0,
        0.0,
        0.0,
        f,
        0.0,
        0.0,
        0.0,
        0.0,
        far / (near - far),
        near * far / (near - far),
        0.0,
        0.0,
        -1.0,
        0.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_centre() {
        let c = OrbitCamera::default();
        let p = c.project(&c.target, 800, 600).unwrap();
        assert!(
            (p[0] - 400.0).abs() < 1e-3 && (p[1] - 300.0).abs() < 1e-3,
            "{p:?}"
        );
    }

    #[test]
    fn up_is_up_on_screen() {
        let c = OrbitCamera::default();
        let above = c.target + Vector3::new(0.0, 0.0, 0.05);
        let p = c.project(&above, 800, 600).unwrap();
        assert!(p[1] < 300.0);
    }

    #[test]
    fn points_behind_the_eye_do_not_project() {
        let c = OrbitCamera::default();
        let behind = c.eye() + (c.eye() - c.target);
        assert_eq!(c.project(&behind, 800, 600), None);
    }

    #[test]
    fn depth_is_in_zero_one() {
        let m = perspective(1.0, 1.0, NEAR_M, FAR_M);
        let near = m * Vector4::new(0.0, 0.0, -NEAR_M, 1.0);
        let far = m * Vector4::new(0.0, 0.0, -FAR_M, 1.0);
        assert!((near.z / near.w).abs() < 1e-5);
        assert!((far.z / far.w - 1.0).abs() < 1e-5);
    }

    #[test]
    fn orbit_zoom_and_pan_stay_bounded() {
        let mut c = OrbitCamera::default();
        c.orbit(0.0, 1e6);
        assert!(c.pitch_rad <= 1.55);
        c.zoom(1000.0);
        assert!(c.distance_m >= 0.15);
        let before = c.target;
        c.pan(10.0, 0.0);
        assert!((c.target - before).z == 0.0 && c.target != before);
    }
}
