//! Perspective camera with look-at placement, an explicit field-of-view axis and
//! an optional thin lens.
//!
//! Camera space: `+z` looks at `to`, `+y` is towards `up`, `+x` is towards the
//! image's right. Raster `x` grows to the right and raster `y` downwards, as in
//! an image file; pixel `(i, j)` covers `[i, i+1) × [j, j+1)`.

use crate::math::sample_concentric_disk;
use crate::scene::desc::FovAxis;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Camera {
    pub origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// Half-extent of the image plane at distance 1.
    half: Vec2,
    /// `2 / width`, `2 / height`: raster to `[−1, 1]` with a multiply.
    inv_size2: Vec2,
    lens_radius: f32,
    focus_distance: f32,
    /// Angle subtended by one pixel (for ray footprints).
    pub pixel_spread: f32,
}

/// Reasons a camera cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraError {
    FromEqualsTo,
    UpParallel,
    Fov(f32),
    Lens(f32),
    Focus(f32),
    NonFinite,
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CameraError::FromEqualsTo => write!(
                f,
                "`from` and `to` coincide: the view direction is undefined"
            ),
            CameraError::UpParallel => {
                write!(f, "`up` is parallel to the view direction (or zero)")
            }
            CameraError::Fov(v) => write!(f, "fov must be in (0, 180) degrees, got {v}"),
            CameraError::Lens(v) => write!(f, "lens_radius must be >= 0, got {v}"),
            CameraError::Focus(v) => write!(f, "focus_distance must be > 0, got {v}"),
            CameraError::NonFinite => write!(f, "camera values must be finite"),
        }
    }
}

/// A camera ray: origin, unit direction.
#[derive(Clone, Copy, Debug)]
pub struct CameraRay {
    pub o: Vec3,
    pub d: Vec3,
}

impl Camera {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        from: Vec3,
        to: Vec3,
        up: Vec3,
        fov_deg: f32,
        axis: FovAxis,
        width: u32,
        height: u32,
        lens_radius: f32,
        focus_distance: Option<f32>,
    ) -> Result<Camera, CameraError> {
        if !(from.is_finite() && to.is_finite() && up.is_finite() && fov_deg.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        let fwd = to - from;
        if fwd.length() < 1e-9 {
            return Err(CameraError::FromEqualsTo);
        }
        let forward = fwd.normalize();
        let right = forward.cross(up);
        if right.length() < 1e-6 * up.length().max(1e-30) || up.length() < 1e-12 {
            return Err(CameraError::UpParallel);
        }
        let right = right.normalize();
        let upv = right.cross(forward);
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(CameraError::Fov(fov_deg));
        }
        if lens_radius.is_nan() || lens_radius < 0.0 {
            return Err(CameraError::Lens(lens_radius));
        }
        let focus = focus_distance.unwrap_or(fwd.length());
        if !(focus > 0.0 && focus.is_finite()) {
            return Err(CameraError::Focus(focus));
        }
        let t = (fov_deg.to_radians() * 0.5).tan();
        let (w, h) = (width.max(1) as f32, height.max(1) as f32);
        let along_x = match axis {
            FovAxis::X => true,
            FovAxis::Y => false,
            FovAxis::Smaller => w <= h,
            FovAxis::Larger => w >= h,
        };
        let half = if along_x {
            Vec2::new(t, t * h / w)
        } else {
            Vec2::new(t * w / h, t)
        };
        Ok(Camera {
            origin: from,
            right,
            up: upv,
            forward,
            half,
            inv_size2: Vec2::new(2.0 / w, 2.0 / h),
            lens_radius,
            focus_distance: focus,
            pixel_spread: 2.0 * half.x / w,
        })
    }

    /// Whether rays start on a lens (and so read their `lens` sample).
    pub fn has_lens(&self) -> bool {
        self.lens_radius > 0.0
    }

    /// The ray through raster position `(x, y)` (pixels, `y` down); `lens` in `[0,1)²`.
    #[inline(always)]
    pub fn ray(&self, x: f32, y: f32, lens: [f32; 2]) -> CameraRay {
        let sx = (x * self.inv_size2.x - 1.0) * self.half.x;
        let sy = (1.0 - y * self.inv_size2.y) * self.half.y;
        let dir_cam = Vec3::new(sx, sy, 1.0);
        if self.lens_radius > 0.0 {
            let l = sample_concentric_disk(lens) * self.lens_radius;
            let focus = dir_cam * self.focus_distance;
            let o_cam = Vec3::new(l.x, l.y, 0.0);
            let d = (focus - o_cam).normalize();
            CameraRay {
                o: self.to_world_point(o_cam),
                d: self.to_world_dir(d),
            }
        } else {
            CameraRay {
                o: self.origin,
                d: self.to_world_dir(dir_cam),
            }
        }
    }

    /// The raster position `(x, y)` (pixels, `y` down) where the pinhole camera images the
    /// world point `p`, or `None` when `p` is not in front of the camera. The inverse of
    /// [`Camera::ray`] for the ray through the lens centre.
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let q = p - self.origin;
        let z = q.dot(self.forward);
        if !z.is_finite() || z <= 1e-9 * q.length() {
            return None;
        }
        let sx = q.dot(self.right) / z / self.half.x;
        let sy = q.dot(self.up) / z / self.half.y;
        let r = Vec2::new((sx + 1.0) / self.inv_size2.x, (1.0 - sy) / self.inv_size2.y);
        r.is_finite().then_some(r)
    }

    #[inline(always)]
    fn to_world_dir(&self, v: Vec3) -> Vec3 {
        (self.right * v.x + self.up * v.y + self.forward * v.z).normalize()
    }

    fn to_world_point(&self, v: Vec3) -> Vec3 {
        self.origin + self.right * v.x + self.up * v.y + self.forward * v.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(axis: FovAxis, w: u32, h: u32) -> Camera {
        Camera::new(Vec3::ZERO, -Vec3::Z, Vec3::Y, 90.0, axis, w, h, 0.0, None).unwrap()
    }

    #[test]
    fn project_inverts_ray() {
        let c = Camera::new(
            Vec3::new(0.3, 1.0, 2.0),
            Vec3::new(0.0, 0.4, 0.0),
            Vec3::Y,
            37.0,
            FovAxis::Smaller,
            320,
            200,
            0.0,
            None,
        )
        .unwrap();
        for &(x, y) in &[(0.0, 0.0), (160.0, 100.0), (319.5, 12.25), (3.0, 199.0)] {
            let r = c.ray(x, y, [0.5, 0.5]);
            let p = c.project(r.o + r.d * 2.7).unwrap();
            assert!(
                (p.x - x).abs() < 1e-3 && (p.y - y).abs() < 1e-3,
                "{p} vs ({x}, {y})"
            );
        }
        // Behind the camera, or at its centre: not imaged.
        assert!(c.project(c.origin - (c.forward * 1.0)).is_none());
        assert!(c.project(c.origin).is_none());
    }

    #[test]
    fn centre_and_edges() {
        let c = cam(FovAxis::X, 200, 100);
        let r = c.ray(100.0, 50.0, [0.5, 0.5]);
        assert!((r.d - -Vec3::Z).length() < 1e-6);
        // Right edge at 45 degrees for a 90 degree horizontal fov; +x is image right.
        let r = c.ray(200.0, 50.0, [0.5, 0.5]);
        assert!(
            (r.d - Vec3::new(1.0, 0.0, -1.0).normalize()).length() < 1e-6,
            "{}",
            r.d
        );
        // Top of the image is +y.
        let r = c.ray(100.0, 0.0, [0.5, 0.5]);
        assert!(r.d.y > 0.0);
        let c = cam(FovAxis::Y, 200, 100);
        let r = c.ray(100.0, 0.0, [0.5, 0.5]);
        assert!((r.d - Vec3::new(0.0, 1.0, -1.0).normalize()).length() < 1e-6);
        let c = cam(FovAxis::Smaller, 200, 100);
        assert!((c.ray(100.0, 0.0, [0.5; 2]).d.y - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    }

    #[test]
    fn thin_lens_focuses() {
        let c = Camera::new(
            Vec3::ZERO,
            -Vec3::Z,
            Vec3::Y,
            40.0,
            FovAxis::X,
            64,
            64,
            0.5,
            Some(3.0),
        )
        .unwrap();
        let a = c.ray(10.0, 20.0, [0.1, 0.9]);
        let b = c.ray(10.0, 20.0, [0.8, 0.3]);
        let ta = -3.0 / a.d.z;
        let tb = -3.0 / b.d.z;
        assert!(((a.o + a.d * ta) - (b.o + b.d * tb)).length() < 1e-4);
    }

    #[test]
    fn degenerate_cameras_rejected() {
        let e = Camera::new(
            Vec3::ONE,
            Vec3::ONE,
            Vec3::Y,
            40.0,
            FovAxis::X,
            8,
            8,
            0.0,
            None,
        );
        assert_eq!(e.unwrap_err(), CameraError::FromEqualsTo);
        let e = Camera::new(
            Vec3::ZERO,
            Vec3::Y,
            Vec3::Y,
            40.0,
            FovAxis::X,
            8,
            8,
            0.0,
            None,
        );
        assert_eq!(e.unwrap_err(), CameraError::UpParallel);
        let e = Camera::new(
            Vec3::ZERO,
            Vec3::Z,
            Vec3::Y,
            180.0,
            FovAxis::X,
            8,
            8,
            0.0,
            None,
        );
        assert_eq!(e.unwrap_err(), CameraError::Fov(180.0));
    }
}
