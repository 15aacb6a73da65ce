//! Pinhole intrinsics of the colour camera, with pixel <-> ray <-> point in the camera frame.
//!
//! Conventions (OpenCV, RealSense): the camera frame is optical (x right, y down, z forward);
//! pixel `(u, v)` has its centre at integer coordinates, so column `i` of the image is sampled at
//! `u = i`, and an ideal centred camera has `cx = width / 2 - 0.5`. Depth is z-depth (distance
//! along the optical axis), not distance along the ray.

use serde::Serialize;

use crate::math::Vec3;

use super::FieldError;

/// Pinhole intrinsics in pixels (no lens distortion: the D435i colour stream is rectified).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels (pixel centres at integers).
    pub cx: f32,
    /// Principal point y, pixels (pixel centres at integers).
    pub cy: f32,
}

impl Default for Intrinsics {
    /// The D435i colour stream at 640x480 ([`Intrinsics::D435I_COLOR_640X480`]).
    fn default() -> Self {
        Self::D435I_COLOR_640X480
    }
}

impl Intrinsics {
    /// The colour stream of one real D435i at 640x480 (FACTS section 3); depth aligned to colour
    /// uses these.
    pub const D435I_COLOR_640X480: Intrinsics =
        Intrinsics { width: 640, height: 480, fx: 613.8, fy: 613.9, cx: 317.1, cy: 248.8 };

    /// Intrinsics from their six numbers.
    pub fn new(width: u32, height: u32, fx: f32, fy: f32, cx: f32, cy: f32) -> Self {
        Self { width, height, fx, fy, cx, cy }
    }

    /// A centred camera with square pixels and the given vertical field of view.
    ///
    /// `fy = (height / 2) / tan(fov / 2)`, `fx = fy`, `cx = width / 2 - 0.5`, `cy = height / 2 - 0.5`:
    /// the same camera as the peer benchmarks (pybullet, MuJoCo) use.
    ///
    /// ```
    /// use graspbench::sensor::Intrinsics;
    /// let k = Intrinsics::from_vertical_fov(640, 480, 58f32.to_radians());
    /// assert!((k.fy - 432.97).abs() < 0.01);
    /// assert_eq!(k.cx, 319.5);
    /// ```
    pub fn from_vertical_fov(width: u32, height: u32, vertical_fov_rad: f32) -> Self {
        let fy = 0.5 * height as f32 / (0.5 * vertical_fov_rad).tan();
        Self { width, height, fx: fy, fy, cx: 0.5 * width as f32 - 0.5, cy: 0.5 * height as f32 - 0.5 }
    }

    /// The same camera resampled to another resolution (the field of view is kept).
    ///
    /// With pixel centres at integers, pixel edges at `-0.5` and `width - 0.5` map onto each
    /// other: `fx' = fx * sx`, `cx' = (cx + 0.5) * sx - 0.5` with `sx = width' / width`.
    ///
    /// ```
    /// use graspbench::sensor::Intrinsics;
    /// let k = Intrinsics::default().scaled_to(320, 240);
    /// assert!((k.fx - 306.9).abs() < 1e-3 && (k.cx - 158.3).abs() < 1e-3);
    /// ```
    pub fn scaled_to(&self, width: u32, height: u32) -> Self {
        let sx = width as f32 / self.width as f32;
        let sy = height as f32 / self.height as f32;
        Self {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }

    /// The number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Vertical field of view in radians (edge to edge of the image).
    pub fn vertical_fov_rad(&self) -> f32 {
        let top = (self.cy + 0.5) / self.fy;
        let bottom = (self.height as f32 - 0.5 - self.cy) / self.fy;
        top.atan() + bottom.atan()
    }

    /// Horizontal field of view in radians (edge to edge of the image).
    pub fn horizontal_fov_rad(&self) -> f32 {
        let left = (self.cx + 0.5) / self.fx;
        let right = (self.width as f32 - 0.5 - self.cx) / self.fx;
        left.atan() + right.atan()
    }

    /// The ray through pixel `(u, v)` in the camera frame, scaled so that its z is 1: a point at
    /// z-depth `d` on it is `d * ray(u, v)`.
    pub fn ray(&self, u: f32, v: f32) -> Vec3 {
        Vec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// The camera-frame point seen at pixel `(u, v)` with z-depth `depth_m`.
    pub fn unproject(&self, u: f32, v: f32, depth_m: f32) -> Vec3 {
        self.ray(u, v) * depth_m
    }

    /// The pixel `(u, v)` of a camera-frame point, or `None` behind the camera (z <= 0). The pixel
    /// may lie outside the image; see [`Intrinsics::contains`].
    pub fn project(&self, p_camera: Vec3) -> Option<[f32; 2]> {
        (p_camera.z > 0.0)
            .then(|| [self.fx * p_camera.x / p_camera.z + self.cx, self.fy * p_camera.y / p_camera.z + self.cy])
    }

    /// Whether `(u, v)` falls on the image (within the pixel edges `-0.5 .. size - 0.5`).
    pub fn contains(&self, u: f32, v: f32) -> bool {
        u >= -0.5 && v >= -0.5 && u < self.width as f32 - 0.5 && v < self.height as f32 - 0.5
    }

    /// The image column and row whose pixel holds `(u, v)`, if on the image.
    pub fn pixel_of(&self, u: f32, v: f32) -> Option<(u32, u32)> {
        self.contains(u, v).then(|| ((u + 0.5).floor() as u32, (v + 0.5).floor() as u32))
    }

    /// Row-major index of pixel `(column, row)`.
    pub fn index(&self, column: u32, row: u32) -> usize {
        row as usize * self.width as usize + column as usize
    }

    /// Checks that the numbers describe a usable camera; the error names the number.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > 8192 {
                return Err(FieldError::new(name, format!("{v} pixels must be within 1..=8192")));
            }
        }
        for (name, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FieldError::new(name, format!("{value} must be a positive focal length in pixels")));
            }
        }
        for (name, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(FieldError::new(name, format!("{value} must be finite")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_inverts_unproject() {
        let k = Intrinsics::default();
        let p = k.unproject(100.25, 400.5, 0.7);
        let [u, v] = k.project(p).unwrap();
        assert!((u - 100.25).abs() < 1e-3 && (v - 400.5).abs() < 1e-3);
        assert!(k.project(Vec3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn scaling_keeps_the_field_of_view() {
        let k = Intrinsics::default();
        let s = k.scaled_to(1280, 960);
        assert!((k.vertical_fov_rad() - s.vertical_fov_rad()).abs() < 1e-6);
        assert!((k.horizontal_fov_rad() - s.horizontal_fov_rad()).abs() < 1e-6);
        let f = Intrinsics::from_vertical_fov(640, 480, 58f32.to_radians());
        assert!((f.vertical_fov_rad().to_degrees() - 58.0).abs() < 1e-3);
    }

    #[test]
    fn pixel_of_rounds_to_the_nearest_centre() {
        let k = Intrinsics::default();
        assert_eq!(k.pixel_of(3.49, 0.0), Some((3, 0)));
        assert_eq!(k.pixel_of(3.5, -0.5), Some((4, 0)));
        assert_eq!(k.pixel_of(639.5, 0.0), None);
    }
}
