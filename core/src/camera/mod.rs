//! The camera model: pinhole intrinsics plus lens distortion, with forward
//! projection and iterative undistortion.
//!
//! Distortion follows OpenCV exactly, on normalised coordinates
//! `(x, y) = (X / Z, Y / Z)` of a point in the [`Camera`] frame:
//!
//! - `plumb_bob` (radial-tangential, `k1 k2 p1 p2 k3`):
//!   `x_d = x·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²)`, likewise `y_d`;
//! - `equidistant` (OpenCV fisheye, `k1..k4`): `θ = atan r`,
//!   `θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)`, `(x_d, y_d) = θ_d / r · (x, y)`.
//!
//! Pixels are `u = fx·x_d + cx`, `v = fy·y_d + cy` (no skew).
//!
//! A polynomial lens model folds back on itself far enough from the centre.
//! Both directions check that the point lies where the model is one-to-one
//! (positive radial derivative and Jacobian determinant) and return
//! [`ProjectionError::OutsideLensDomain`] otherwise, so a point outside the
//! lens's field of view never wraps into the image. Undistortion is damped
//! Newton iteration and reports [`ProjectionError::NoConvergence`] rather than
//! returning an unconverged value.

use glam::{Mat2, Vec2, Vec3};

use crate::coords::{Camera, Pixel, Point2, Point3};

/// Pinhole intrinsics in pixels, and the image size they belong to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along `u`, pixels.
    pub fx: f32,
    /// Focal length along `v`, pixels.
    pub fy: f32,
    /// Principal point `u`, pixels.
    pub cx: f32,
    /// Principal point `v`, pixels.
    pub cy: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

/// Lens distortion, with OpenCV's coefficient names and order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distortion {
    /// An ideal pinhole.
    None,
    /// Radial-tangential (`plumb_bob` in ROS, OpenCV's default model).
    PlumbBob {
        /// Radial, r².
        k1: f32,
        /// Radial, r⁴.
        k2: f32,
        /// Tangential.
        p1: f32,
        /// Tangential.
        p2: f32,
        /// Radial, r⁶.
        k3: f32,
    },
    /// Equidistant fisheye (`equidistant` in ROS, OpenCV's `cv::fisheye`).
    Equidistant {
        /// θ³ term.
        k1: f32,
        /// θ⁵ term.
        k2: f32,
        /// θ⁷ term.
        k3: f32,
        /// θ⁹ term.
        k4: f32,
    },
}

/// Why a projection (camera point → pixel, pixel → ray, pixel → ground)
/// has no answer. Defined with the lens model, whose projection and
/// undistortion are the first to refuse a point; [`crate::projection`]
/// adds the horizon and the plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ProjectionError {
    /// An input coordinate is NaN or infinite.
    NonFinite,
    /// The point is at or behind the camera plane (`z ≤ 0` in the camera frame).
    BehindCamera,
    /// The pixel's ray is at or above the horizon: it never meets the plane.
    AboveHorizon,
    /// The requested plane is not below the camera.
    PlaneNotBelowCamera,
    /// The point lies outside the region where the lens model is one-to-one.
    OutsideLensDomain,
    /// Iterative undistortion did not converge.
    NoConvergence,
}

impl core::fmt::Display for ProjectionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "coordinates are not finite",
            Self::BehindCamera => "the point is behind the camera",
            Self::AboveHorizon => "the pixel is at or above the horizon",
            Self::PlaneNotBelowCamera => "the plane is not below the camera",
            Self::OutsideLensDomain => "the point is outside the lens model's valid domain",
            Self::NoConvergence => "undistortion did not converge",
        })
    }
}

impl core::error::Error for ProjectionError {}

/// Why camera parameters were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CameraError {
    /// An intrinsic or distortion parameter is NaN or infinite.
    NonFiniteParameter,
    /// `fx` or `fy` is not positive.
    NonPositiveFocalLength,
    /// The image width or height is zero.
    ZeroImageSize,
}

impl core::fmt::Display for CameraError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonFiniteParameter => "a camera parameter is not a finite number",
            Self::NonPositiveFocalLength => "focal lengths fx and fy must be positive",
            Self::ZeroImageSize => "image width and height must be non-zero",
        })
    }
}

impl core::error::Error for CameraError {}

/// Largest ray angle off the optical axis that the fisheye model accepts.
const MAX_FISHEYE_THETA_RAD: f32 = core::f32::consts::FRAC_PI_2 - 1e-3;
/// Undistortion stops when the reprojection residual is below this, in pixels.
const UNDISTORT_TOLERANCE_PX: f32 = 1e-3;
const UNDISTORT_MAX_ITERATIONS: u32 = 40;

/// A validated camera: intrinsics and distortion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    intrinsics: Intrinsics,
    distortion: Distortion,
}

impl CameraModel {
    /// A camera model, after checking every parameter.
    ///
    /// ```
    /// use pitchvision_core::{CameraModel, Distortion, Intrinsics};
    /// let intrinsics = Intrinsics { fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };
    /// assert!(CameraModel::new(intrinsics, Distortion::None).is_ok());
    /// assert!(CameraModel::new(Intrinsics { fx: -1.0, ..intrinsics }, Distortion::None).is_err());
    /// ```
    pub fn new(intrinsics: Intrinsics, distortion: Distortion) -> Result<Self, CameraError> {
        let Intrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        } = intrinsics;
        let coefficients_finite = match distortion {
            Distortion::None => true,
            Distortion::PlumbBob { k1, k2, p1, p2, k3 } => {
                [k1, k2, p1, p2, k3].iter().all(|c| c.is_finite())
            }
            Distortion::Equidistant { k1, k2, k3, k4 } => {
                [k1, k2, k3, k4].iter().all(|c| c.is_finite())
            }
        };
        let intrinsics_finite = [fx, fy, cx, cy].iter().all(|v| v.is_finite());
        if !(intrinsics_finite && coefficients_finite) {
            return Err(CameraError::NonFiniteParameter);
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(CameraError::NonPositiveFocalLength);
        }
        if width == 0 || height == 0 {
            return Err(CameraError::ZeroImageSize);
        }
        Ok(Self {
            intrinsics,
            distortion,
        })
    }

    /// The same lens at another resolution (`width × height`, the whole
    /// sensor resampled): focal lengths scaled per axis, the principal point
    /// moved with pixel centres (`c' = (c + 0.5) · s − 0.5`), distortion
    /// unchanged (it acts on normalised coordinates).
    ///
    /// ```
    /// use pitchvision_core::{CameraModel, Distortion, Intrinsics};
    /// let intrinsics = Intrinsics { fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };
    /// let half = CameraModel::new(intrinsics, Distortion::None).unwrap().resized(320, 240).unwrap();
    /// assert_eq!((half.intrinsics().fx, half.intrinsics().cx), (300.0, 159.5));
    /// ```
    pub fn resized(&self, width: u32, height: u32) -> Result<Self, CameraError> {
        let i = self.intrinsics;
        let (sx, sy) = (
            width as f32 / i.width as f32,
            height as f32 / i.height as f32,
        );
        let intrinsics = Intrinsics {
            fx: i.fx * sx,
            fy: i.fy * sy,
            cx: (i.cx + 0.5) * sx - 0.5,
            cy: (i.cy + 0.5) * sy - 0.5,
            width,
            height,
        };
        Self::new(intrinsics, self.distortion)
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The distortion model.
    pub fn distortion(&self) -> &Distortion {
        &self.distortion
    }

    /// Whether a pixel lies inside the image (centres at integers, so the
    /// image spans `-0.5 ..= width - 0.5`).
    pub fn contains(&self, pixel: Point2<Pixel>) -> bool {
        let Intrinsics { width, height, .. } = self.intrinsics;
        pixel.x() >= -0.5
            && pixel.y() >= -0.5
            && pixel.x() <= width as f32 - 0.5
            && pixel.y() <= height as f32 - 0.5
    }

    /// Distorts normalised coordinates; also returns the 2×2 Jacobian
    /// `∂(x_d, y_d) / ∂(x, y)`.
    pub fn distort(&self, normalised: Vec2) -> Result<(Vec2, Mat2), ProjectionError> {
        if !normalised.is_finite() {
            return Err(ProjectionError::NonFinite);
        }
        let (x, y) = (normalised.x, normalised.y);
        let r2 = x * x + y * y;
        match self.distortion {
            Distortion::None => Ok((normalised, Mat2::IDENTITY)),
            Distortion::PlumbBob { k1, k2, p1, p2, k3 } => {
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                // d(radial)/d(r²) · 2, so that d(radial)/dx = radial_slope · x.
                let radial_slope = 2.0 * k1 + r2 * (4.0 * k2 + 6.0 * k3 * r2);
                // d(r · radial)/dr must stay positive up to the point: past the
                // first fold the model is no longer one-to-one.
                let radial_derivative = 1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + 7.0 * k3 * r2));
                let distorted = Vec2::new(
                    x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
                );
                let cross = radial_slope * x * y + 2.0 * p1 * x + 2.0 * p2 * y;
                let jacobian = Mat2::from_cols(
                    Vec2::new(
                        radial + radial_slope * x * x + 2.0 * p1 * y + 6.0 * p2 * x,
                        cross,
                    ),
                    Vec2::new(
                        cross,
                        radial + radial_slope * y * y + 6.0 * p1 * y + 2.0 * p2 * x,
                    ),
                );
                if radial_derivative <= 0.0 || jacobian.determinant() <= 0.0 {
                    return Err(ProjectionError::OutsideLensDomain);
                }
                Ok((distorted, jacobian))
            }
            Distortion::Equidistant { .. } => {
                let r = libm::sqrtf(r2);
                if r < 1e-7 {
                    return Ok((normalised, Mat2::IDENTITY));
                }
                let theta = libm::atanf(r);
                let (theta_d, theta_d_slope) = self.fisheye_polynomial(theta);
                if theta > MAX_FISHEYE_THETA_RAD || theta_d_slope <= 0.0 {
                    return Err(ProjectionError::OutsideLensDomain);
                }
                let gain = theta_d / r;
                // f(r) = θ_d(atan r); J = gain·I + (f'(r) - gain)/r² · n nᵀ.
                let f_slope = theta_d_slope / (1.0 + r2);
                let coupling = (f_slope - gain) / r2;
                let jacobian = Mat2::from_cols(
                    Vec2::new(gain + coupling * x * x, coupling * x * y),
                    Vec2::new(coupling * x * y, gain + coupling * y * y),
                );
                Ok((normalised * gain, jacobian))
            }
        }
    }

    /// `θ_d(θ)` and `dθ_d/dθ` of the fisheye model (zero coefficients otherwise).
    fn fisheye_polynomial(&self, theta: f32) -> (f32, f32) {
        let (k1, k2, k3, k4) = match self.distortion {
            Distortion::Equidistant { k1, k2, k3, k4 } => (k1, k2, k3, k4),
            _ => (0.0, 0.0, 0.0, 0.0),
        };
        let t2 = theta * theta;
        let value = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
        let slope = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + 9.0 * k4 * t2)));
        (value, slope)
    }

    /// Projects a point of the camera frame to a pixel. The point must be in
    /// front of the camera (`z > 0`); the pixel may fall outside the image.
    pub fn project(&self, point: Point3<Camera>) -> Result<Point2<Pixel>, ProjectionError> {
        if !point.is_finite() {
            return Err(ProjectionError::NonFinite);
        }
        if point.z() <= 0.0 {
            return Err(ProjectionError::BehindCamera);
        }
        let normalised = Vec2::new(point.x() / point.z(), point.y() / point.z());
        let (distorted, _) = self.distort(normalised)?;
        Ok(self.pixel_from_distorted(distorted))
    }

    fn pixel_from_distorted(&self, distorted: Vec2) -> Point2<Pixel> {
        let Intrinsics { fx, fy, cx, cy, .. } = self.intrinsics;
        Point2::new(fx * distorted.x + cx, fy * distorted.y + cy)
    }

    /// Undistorts a pixel to normalised coordinates `(X/Z, Y/Z)`.
    ///
    /// ```
    /// use pitchvision_core::{CameraModel, Distortion, Intrinsics, Point2};
    /// let intrinsics = Intrinsics { fx: 700.0, fy: 700.0, cx: 719.5, cy: 543.5, width: 1440, height: 1088 };
    /// let lens = Distortion::PlumbBob { k1: -0.28, k2: 0.07, p1: 0.0, p2: 0.0, k3: 0.0 };
    /// let camera = CameraModel::new(intrinsics, lens).unwrap();
    /// let n = camera.undistort(Point2::new(1400.0, 1000.0)).unwrap();
    /// let (d, _) = camera.distort(n).unwrap();
    /// assert!(((d.x * 700.0 + 719.5) - 1400.0).abs() < 1e-2);
    /// ```
    pub fn undistort(&self, pixel: Point2<Pixel>) -> Result<Vec2, ProjectionError> {
        self.undistort_near(pixel, None)
    }

    /// [`CameraModel::undistort`] starting from a guess of the answer (the
    /// undistorted neighbour of a nearby pixel, say): same result, fewer
    /// iterations.
    pub fn undistort_near(
        &self,
        pixel: Point2<Pixel>,
        guess: Option<Vec2>,
    ) -> Result<Vec2, ProjectionError> {
        if !pixel.is_finite() {
            return Err(ProjectionError::NonFinite);
        }
        let Intrinsics { fx, fy, cx, cy, .. } = self.intrinsics;
        let distorted = Vec2::new((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
        let guess = guess.filter(|g| g.is_finite());
        match self.distortion {
            Distortion::None => Ok(distorted),
            Distortion::PlumbBob { .. } => {
                self.undistort_newton(distorted, guess.unwrap_or(distorted))
            }
            Distortion::Equidistant { .. } => {
                let theta_guess = guess.map(|g| libm::atanf(g.length()));
                self.undistort_fisheye(distorted, theta_guess)
            }
        }
    }

    /// The residual `distort(n) - target` measured in pixels (max norm).
    fn residual_px(&self, residual: Vec2) -> f32 {
        let Intrinsics { fx, fy, .. } = self.intrinsics;
        libm::fabsf(residual.x * fx).max(libm::fabsf(residual.y * fy))
    }

    /// Damped 2D Newton iteration on `distort(n) = target`, from `start`
    /// (`target` itself when nothing better is known).
    fn undistort_newton(&self, target: Vec2, start: Vec2) -> Result<Vec2, ProjectionError> {
        let (mut estimate, (mut value, mut jacobian)) = match self.distort(start) {
            Ok(first) => (start, first),
            Err(_) => (target, self.distort(target)?),
        };
        let mut residual = value - target;
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            if self.residual_px(residual) < UNDISTORT_TOLERANCE_PX {
                return Ok(estimate);
            }
            let step = jacobian.inverse() * residual;
            if !step.is_finite() {
                return Err(ProjectionError::NoConvergence);
            }
            let mut damping = 1.0;
            let mut improved = false;
            for _ in 0..12 {
                let candidate = estimate - step * damping;
                if let Ok((candidate_value, candidate_jacobian)) = self.distort(candidate) {
                    let candidate_residual = candidate_value - target;
                    if candidate_residual.length_squared() < residual.length_squared() {
                        estimate = candidate;
                        value = candidate_value;
                        jacobian = candidate_jacobian;
                        residual = value - target;
                        improved = true;
                        break;
                    }
                }
                damping *= 0.5;
            }
            if !improved {
                break;
            }
        }
        if self.residual_px(residual) < UNDISTORT_TOLERANCE_PX {
            Ok(estimate)
        } else {
            Err(ProjectionError::NoConvergence)
        }
    }

    /// 1D Newton on `θ_d(θ) = |target|`, as OpenCV's `fisheye::undistortPoints`.
    fn undistort_fisheye(
        &self,
        target: Vec2,
        theta_guess: Option<f32>,
    ) -> Result<Vec2, ProjectionError> {
        let theta_d = target.length();
        if theta_d < 1e-7 {
            return Ok(target);
        }
        let focal = self.intrinsics.fx.max(self.intrinsics.fy);
        let mut theta = theta_guess.unwrap_or(theta_d).min(MAX_FISHEYE_THETA_RAD);
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            let (value, slope) = self.fisheye_polynomial(theta);
            if slope <= 0.0 {
                return Err(ProjectionError::OutsideLensDomain);
            }
            let error = value - theta_d;
            if libm::fabsf(error) * focal < UNDISTORT_TOLERANCE_PX * 0.5 {
                if theta > MAX_FISHEYE_THETA_RAD {
                    return Err(ProjectionError::OutsideLensDomain);
                }
                let r = libm::tanf(theta);
                return Ok(target * (r / theta_d));
            }
            theta = (theta - error / slope).clamp(0.0, MAX_FISHEYE_THETA_RAD + 1e-2);
        }
        Err(ProjectionError::NoConvergence)
    }

    /// The ray through a pixel, in the camera frame, scaled so that `z = 1`.
    pub fn ray(&self, pixel: Point2<Pixel>) -> Result<Vec3, ProjectionError> {
        let normalised = self.undistort(pixel)?;
        Ok(Vec3::new(normalised.x, normalised.y, 1.0))
    }
}

#[cfg(test)]
pub(crate) mod tests;
