//! Projection between the image and the field plane, the horizon, and the
//! local ground-to-image scale at a pixel.
//!
//! A pixel's ray is intersected with the plane `z = h` of the ground frame
//! (`h = 0` for the field, the ball radius for ball centres). A ray at or above
//! the horizon, or a plane not below the camera, is an error value, never a
//! panic or a point at infinity.
//!
//! The local scale is the Jacobian `J = ∂(u, v) / ∂(x, y)` of the ground → pixel
//! mapping at the ground point a pixel sees, distortion included. From it:
//! `S = sqrt(|det J|)` pixels per metre (the scale map) and `σmax(J)`, the most
//! a ground length is stretched in the image (the line-width map uses
//! `L = w · σmax`).

use glam::{Mat2, Vec2, Vec3};

use crate::camera::CameraModel;
pub use crate::camera::ProjectionError;
use crate::coords::{Camera, Ground, Isometry, Pixel, Point2, Point3};
use crate::pose::CameraPose;

/// A ray whose downward component is below this fraction of its length is
/// treated as at the horizon (it would meet the field more than about 10⁶
/// camera heights away).
const HORIZON_EPSILON: f32 = 1e-6;

/// The local ground-to-image scale at one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalScale {
    /// `∂(u, v) / ∂(x, y)` of the ground → pixel mapping, pixels per metre.
    pub jacobian: Mat2,
    /// `S = sqrt(|det J|)`, pixels per metre.
    pub scale_px_per_m: f32,
    /// `σmax(J)`: the largest image length of one metre on the ground, pixels.
    pub max_stretch_px_per_m: f32,
    /// The ground point the pixel sees.
    pub ground: Point3<Ground>,
    /// The pixel's undistorted normalised coordinates `(X/Z, Y/Z)`.
    pub normalised: Vec2,
}

/// Where the horizon crosses one image column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HorizonCrossing {
    /// Every pixel of the column sees the ground.
    AllGround,
    /// No pixel of the column sees the ground.
    NoGround,
    /// Pixels below row `v` (larger `v`) see the ground, those above do not.
    GroundBelow(f32),
    /// Pixels above row `v` see the ground (a camera upside down).
    GroundAbove(f32),
}

/// A camera model together with its pose: everything needed to map between
/// pixels and the field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraGeometry {
    model: CameraModel,
    pose: CameraPose,
    ground_to_camera: Isometry<Ground, Camera>,
}

impl CameraGeometry {
    /// Combines a camera model and a pose.
    pub fn new(model: CameraModel, pose: CameraPose) -> Self {
        Self {
            model,
            pose,
            ground_to_camera: pose.camera_to_ground().inverse(),
        }
    }

    /// The camera model.
    pub fn model(&self) -> &CameraModel {
        &self.model
    }

    /// The pose.
    pub fn pose(&self) -> &CameraPose {
        &self.pose
    }

    /// The ground point (on `z = 0`) a pixel sees.
    ///
    /// ```
    /// use pitchvision_core::*;
    /// let intrinsics = Intrinsics { fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };
    /// let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
    /// let pose = CameraPose::from_height_and_angles(0.5, 0.0, 45f32.to_radians(), 0.0).unwrap();
    /// let geometry = CameraGeometry::new(camera, pose);
    /// // The image centre looks 45° down from 0.5 m: the ground 0.5 m ahead.
    /// let ground = geometry.pixel_to_ground(Point2::new(319.5, 239.5)).unwrap();
    /// assert!((ground.x() - 0.5).abs() < 1e-5 && ground.y().abs() < 1e-5);
    /// // The top row of a level camera is above the horizon.
    /// let level = CameraGeometry::new(camera, CameraPose::from_height_and_angles(0.5, 0.0, 0.0, 0.0).unwrap());
    /// assert_eq!(level.pixel_to_ground(Point2::new(0.0, 0.0)), Err(ProjectionError::AboveHorizon));
    /// ```
    pub fn pixel_to_ground(&self, pixel: Point2<Pixel>) -> Result<Point3<Ground>, ProjectionError> {
        self.pixel_to_plane(pixel, 0.0)
    }

    /// The point on the horizontal plane `z = plane_height_m` that a pixel sees
    /// (for example a ball centre, with the ball radius).
    pub fn pixel_to_plane(
        &self,
        pixel: Point2<Pixel>,
        plane_height_m: f32,
    ) -> Result<Point3<Ground>, ProjectionError> {
        self.intersect(self.model.ray(pixel)?, plane_height_m)
            .map(|(point, _)| point)
    }

    /// Intersects a camera-frame ray with `z = plane_height_m`; also returns
    /// the ray parameter (the camera-frame depth when the ray has `z = 1`).
    fn intersect(
        &self,
        ray_camera: Vec3,
        plane_height_m: f32,
    ) -> Result<(Point3<Ground>, f32), ProjectionError> {
        if !plane_height_m.is_finite() {
            return Err(ProjectionError::NonFinite);
        }
        let camera_to_ground = self.pose.camera_to_ground();
        let origin = camera_to_ground.translation();
        if plane_height_m >= origin.z {
            return Err(ProjectionError::PlaneNotBelowCamera);
        }
        let direction = camera_to_ground.rotate(ray_camera);
        if direction.z >= -HORIZON_EPSILON * direction.length() {
            return Err(ProjectionError::AboveHorizon);
        }
        let depth = (plane_height_m - origin.z) / direction.z;
        Ok((Point3::from_vec(origin + direction * depth), depth))
    }

    /// The pixel at which a ground-frame point appears (it may lie outside
    /// the image).
    pub fn ground_to_pixel(&self, point: Point3<Ground>) -> Result<Point2<Pixel>, ProjectionError> {
        self.model.project(self.ground_to_camera.transform(point))
    }

    /// The up direction of the ground frame, in the camera frame. A camera ray
    /// `d` sees the ground exactly when `up · d < 0`.
    pub fn up_in_camera(&self) -> Vec3 {
        self.ground_to_camera.rotate(Vec3::Z)
    }

    /// Whether a pixel's ray points below the horizon.
    pub fn sees_ground(&self, pixel: Point2<Pixel>) -> bool {
        match self.model.ray(pixel) {
            Ok(ray) => self.up_in_camera().dot(ray) < -HORIZON_EPSILON * ray.length(),
            Err(_) => false,
        }
    }

    /// Where the horizon crosses image column `u` (rows `0 ..= height - 1`),
    /// found by bisection to 10⁻³ px. With distortion the horizon is a curve,
    /// so each column is solved on its own.
    pub fn horizon_crossing(&self, u: f32) -> HorizonCrossing {
        let last_row = (self.model.intrinsics().height - 1) as f32;
        let (top, bottom) = (
            self.sees_ground(Point2::new(u, 0.0)),
            self.sees_ground(Point2::new(u, last_row)),
        );
        if top == bottom {
            return if top {
                HorizonCrossing::AllGround
            } else {
                HorizonCrossing::NoGround
            };
        }
        // Invariant: sees_ground(low) == top, sees_ground(high) == bottom.
        let (mut low, mut high) = (0.0f32, last_row);
        while high - low > 1e-3 {
            let middle = 0.5 * (low + high);
            if self.sees_ground(Point2::new(u, middle)) == top {
                low = middle;
            } else {
                high = middle;
            }
        }
        let row = 0.5 * (low + high);
        if bottom {
            HorizonCrossing::GroundBelow(row)
        } else {
            HorizonCrossing::GroundAbove(row)
        }
    }

    /// The local scale at a pixel: the Jacobian of ground → pixel at the ground
    /// point the pixel sees, and the derived `S` and `σmax`.
    pub fn local_scale(&self, pixel: Point2<Pixel>) -> Result<LocalScale, ProjectionError> {
        self.local_scale_near(pixel, None)
    }

    /// [`CameraGeometry::local_scale`] with a guess of the pixel's normalised
    /// coordinates, which speeds up undistortion (see
    /// [`CameraModel::undistort_near`]).
    pub fn local_scale_near(
        &self,
        pixel: Point2<Pixel>,
        guess: Option<Vec2>,
    ) -> Result<LocalScale, ProjectionError> {
        let normalised = self.model.undistort_near(pixel, guess)?;
        let (_, lens) = self.model.distort(normalised)?;
        self.local_scale_of_ray(normalised, lens)
    }

    /// The part of [`CameraGeometry::local_scale_near`] that depends on the
    /// pose: from a pixel's normalised coordinates and the lens Jacobian
    /// there, which depend on the camera model alone
    /// ([`CameraModel::undistort_near`], [`CameraModel::distort`]), so a
    /// caller that sees the same pixels every frame can keep them.
    pub fn local_scale_of_ray(
        &self,
        normalised: Vec2,
        lens: Mat2,
    ) -> Result<LocalScale, ProjectionError> {
        let ray = Vec3::new(normalised.x, normalised.y, 1.0);
        let (ground, depth) = self.intersect(ray, 0.0)?;
        // Camera point P = depth · (x, y, 1); n = (X/Z, Y/Z).
        // ∂n/∂P = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]]; ∂P/∂(ground x, y) = columns
        // of the ground → camera rotation.
        let rotation = self.ground_to_camera.rotation();
        let d_normalised = |axis: Vec3| -> Vec2 {
            Vec2::new(
                (axis.x - normalised.x * axis.z) / depth,
                (axis.y - normalised.y * axis.z) / depth,
            )
        };
        let ground_to_normalised =
            Mat2::from_cols(d_normalised(rotation.x_axis), d_normalised(rotation.y_axis));
        let intrinsics = self.model.intrinsics();
        let focal = Mat2::from_diagonal(Vec2::new(intrinsics.fx, intrinsics.fy));
        let jacobian = focal * lens * ground_to_normalised;
        let (scale_px_per_m, max_stretch_px_per_m) = scale_and_stretch(jacobian);
        Ok(LocalScale {
            jacobian,
            scale_px_per_m,
            max_stretch_px_per_m,
            ground,
            normalised,
        })
    }
}

/// `sqrt(|det J|)` and the largest singular value of a 2×2 matrix.
fn scale_and_stretch(jacobian: Mat2) -> (f32, f32) {
    let determinant = jacobian.determinant();
    let frobenius2 = jacobian.x_axis.length_squared() + jacobian.y_axis.length_squared();
    let discriminant = (frobenius2 * frobenius2 - 4.0 * determinant * determinant).max(0.0);
    let sigma_max = libm::sqrtf(0.5 * (frobenius2 + libm::sqrtf(discriminant)));
    (libm::sqrtf(libm::fabsf(determinant)), sigma_max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::tests::{blackfly_intrinsics, fisheye, wide_plumb_bob};
    use crate::camera::{Distortion, Intrinsics};

    fn pinhole(intrinsics: Intrinsics) -> CameraModel {
        CameraModel::new(intrinsics, Distortion::None).unwrap()
    }

    fn pose(height_m: f32, yaw_deg: f32, pitch_deg: f32, roll_deg: f32) -> CameraPose {
        CameraPose::from_height_and_angles(
            height_m,
            yaw_deg.to_radians(),
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
        )
        .unwrap()
    }

    #[test]
    fn straight_down_camera_has_scale_f_over_h_everywhere() {
        let geometry =
            CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.55, 20.0, 90.0, 0.0));
        for &(u, v) in &[(0.0, 0.0), (719.5, 543.5), (1439.0, 1087.0), (100.0, 900.0)] {
            let local = geometry.local_scale(Point2::new(u, v)).unwrap();
            let expected = 700.0 / 0.55;
            assert!((local.scale_px_per_m - expected).abs() < expected * 1e-5);
            assert!((local.max_stretch_px_per_m - expected).abs() < expected * 1e-5);
        }
    }

    #[test]
    fn level_camera_horizon_is_row_cy() {
        let symmetric_lens = CameraModel::new(
            blackfly_intrinsics(),
            Distortion::PlumbBob {
                k1: -0.28,
                k2: 0.07,
                p1: 0.0,
                p2: 0.0,
                k3: 0.0,
            },
        )
        .unwrap();
        for model in [pinhole(blackfly_intrinsics()), symmetric_lens, fisheye()] {
            let geometry = CameraGeometry::new(model, pose(0.5, 30.0, 0.0, 0.0));
            for u in [0.0, 400.0, 719.5, 1439.0] {
                match geometry.horizon_crossing(u) {
                    HorizonCrossing::GroundBelow(v) => assert!((v - 543.5).abs() < 2e-3, "{v}"),
                    other => panic!("{other:?}"),
                }
            }
        }
    }

    #[test]
    fn rolled_camera_horizon_is_tilted() {
        let geometry =
            CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.5, 0.0, 0.0, 10.0));
        let (HorizonCrossing::GroundBelow(left), HorizonCrossing::GroundBelow(right)) = (
            geometry.horizon_crossing(0.0),
            geometry.horizon_crossing(1439.0),
        ) else {
            panic!("both columns cross the horizon");
        };
        // Analytic: the horizon is the line through the principal point at the
        // roll angle; positive roll lowers the right side of the camera, so
        // the horizon rises on the right of the image.
        let slope = (right - left) / 1439.0;
        assert!((slope + 10f32.to_radians().tan()).abs() < 1e-4, "{slope}");
    }

    #[test]
    fn pixel_ground_pixel_round_trip_within_a_hundredth_of_a_pixel() {
        for model in [wide_plumb_bob(), fisheye(), pinhole(blackfly_intrinsics())] {
            for camera_pose in [pose(0.35, 0.0, 60.0, 8.0), pose(0.9, -40.0, 15.0, -10.0)] {
                let geometry = CameraGeometry::new(model, camera_pose);
                let mut checked = 0;
                for v in (0..1088).step_by(31) {
                    for u in (0..1440).step_by(37) {
                        let pixel = Point2::new(u as f32, v as f32);
                        let Ok(ground) = geometry.pixel_to_ground(pixel) else {
                            continue;
                        };
                        let back = geometry.ground_to_pixel(ground).unwrap();
                        assert!(
                            (back.coords - pixel.coords).abs().max_element() < 0.01,
                            "{pixel:?} -> {ground:?} -> {back:?}"
                        );
                        checked += 1;
                    }
                }
                assert!(checked > 300, "{checked}");
            }
        }
    }

    #[test]
    fn ball_plane_and_error_cases() {
        let geometry =
            CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.5, 0.0, 45.0, 0.0));
        let centre = Point2::new(719.5, 543.5);
        let on_ball = geometry.pixel_to_plane(centre, 0.1).unwrap();
        // 45° down from 0.5 m to the plane 0.1 m: 0.4 m ahead.
        assert!((on_ball.x() - 0.4).abs() < 1e-5 && (on_ball.z() - 0.1).abs() < 1e-6);
        assert_eq!(
            geometry.pixel_to_plane(centre, 0.5),
            Err(ProjectionError::PlaneNotBelowCamera)
        );
        assert_eq!(
            geometry.pixel_to_ground(Point2::new(f32::NAN, 1.0)),
            Err(ProjectionError::NonFinite)
        );
        assert_eq!(
            geometry.ground_to_pixel(Point3::new(-3.0, 0.0, 0.0)),
            Err(ProjectionError::BehindCamera)
        );
        let level = CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.5, 0.0, 0.0, 0.0));
        assert_eq!(
            level.pixel_to_ground(Point2::new(300.0, 543.5)),
            Err(ProjectionError::AboveHorizon)
        );
        let up = CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.5, 0.0, -60.0, 0.0));
        assert_eq!(up.horizon_crossing(3.0), HorizonCrossing::NoGround);
        let down = CameraGeometry::new(pinhole(blackfly_intrinsics()), pose(0.5, 0.0, 70.0, 0.0));
        assert_eq!(down.horizon_crossing(3.0), HorizonCrossing::AllGround);
    }

    #[test]
    fn jacobian_matches_finite_differences_of_ground_to_pixel() {
        for model in [wide_plumb_bob(), fisheye()] {
            let geometry = CameraGeometry::new(model, pose(0.6, 10.0, 35.0, 5.0));
            for &(u, v) in &[(719.5, 800.0), (100.0, 1000.0), (1300.0, 700.0)] {
                let local = geometry.local_scale(Point2::new(u, v)).unwrap();
                let h = 1e-3;
                let at = |dx: f32, dy: f32| {
                    geometry
                        .ground_to_pixel(Point3::from_vec(
                            local.ground.coords + Vec3::new(dx, dy, 0.0),
                        ))
                        .unwrap()
                        .coords
                };
                let numeric = Mat2::from_cols(
                    (at(h, 0.0) - at(-h, 0.0)) / (2.0 * h),
                    (at(0.0, h) - at(0.0, -h)) / (2.0 * h),
                );
                let largest = |m: Mat2| m.abs().to_cols_array().into_iter().fold(0.0, f32::max);
                let error = largest(numeric - local.jacobian);
                let size = largest(local.jacobian);
                assert!(error < 0.01 * size, "{numeric} vs {}", local.jacobian);
            }
        }
    }
}
