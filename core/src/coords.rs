//! Coordinate frames carried in the types, so that a pixel can never be passed
//! where a ground point is expected.
//!
//! - [`Pixel`]: image coordinates `(u, v)` in pixels, origin at the centre of the
//!   top-left pixel, `u` to the right, `v` down (OpenCV's convention).
//! - [`Camera`]: the camera's optical frame in metres: `x` right, `y` down,
//!   `z` forward along the optical axis.
//! - [`Ground`]: the robot's ground frame in metres: `x` forward, `y` left,
//!   `z` up, origin on the field plane under the robot.

use core::marker::PhantomData;

use glam::{Mat3, Vec2, Vec3};

/// Image frame tag: pixels, `u` right, `v` down.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pixel;

/// Camera optical frame tag: metres, `x` right, `y` down, `z` forward.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Camera;

/// Robot ground frame tag: metres, `x` forward, `y` left, `z` up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ground;

/// A 2D point in frame `F`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point2<F> {
    /// The coordinates in frame `F`.
    pub coords: Vec2,
    frame: PhantomData<F>,
}

impl<F> Point2<F> {
    /// A point from its two coordinates.
    ///
    /// ```
    /// use pitchvision_core::{Pixel, Point2};
    /// let p: Point2<Pixel> = Point2::new(320.0, 240.0);
    /// assert_eq!(p.x(), 320.0);
    /// ```
    pub const fn new(x: f32, y: f32) -> Self {
        Self {
            coords: Vec2::new(x, y),
            frame: PhantomData,
        }
    }

    /// The first coordinate (`u` for pixels).
    pub fn x(&self) -> f32 {
        self.coords.x
    }

    /// The second coordinate (`v` for pixels).
    pub fn y(&self) -> f32 {
        self.coords.y
    }

    /// Whether both coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.coords.is_finite()
    }
}

/// A ground point seen from the robot: distance and bearing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polar {
    /// Distance from the origin (the point on the field under the camera), metres.
    pub distance_m: f32,
    /// Bearing, radians: 0 straight ahead (`x`), positive to the left (`y`).
    pub bearing_rad: f32,
}

impl Point2<Ground> {
    /// The point's distance and bearing from the ground frame's origin.
    ///
    /// ```
    /// use pitchvision_core::{Ground, Point2};
    /// let polar = Point2::<Ground>::new(1.0, 1.0).polar();
    /// assert!((polar.distance_m - 2f32.sqrt()).abs() < 1e-6);
    /// assert!((polar.bearing_rad - core::f32::consts::FRAC_PI_4).abs() < 1e-6);
    /// ```
    pub fn polar(&self) -> Polar {
        Polar {
            distance_m: libm::hypotf(self.x(), self.y()),
            bearing_rad: libm::atan2f(self.y(), self.x()),
        }
    }
}

/// A 3D point in frame `F`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point3<F> {
    /// The coordinates in frame `F`.
    pub coords: Vec3,
    frame: PhantomData<F>,
}

impl<F> Point3<F> {
    /// A point from its three coordinates.
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self::from_vec(Vec3::new(x, y, z))
    }

    /// A point from a glam vector.
    pub const fn from_vec(coords: Vec3) -> Self {
        Self {
            coords,
            frame: PhantomData,
        }
    }

    /// The `x` coordinate.
    pub fn x(&self) -> f32 {
        self.coords.x
    }

    /// The `y` coordinate.
    pub fn y(&self) -> f32 {
        self.coords.y
    }

    /// The `z` coordinate.
    pub fn z(&self) -> f32 {
        self.coords.z
    }

    /// Whether all coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.coords.is_finite()
    }
}

/// A rigid transform taking points of frame `From` into frame `To`:
/// `p_to = rotation · p_from + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Isometry<From, To> {
    rotation: Mat3,
    translation: Vec3,
    frames: PhantomData<(From, To)>,
}

impl<From, To> Isometry<From, To> {
    /// A transform from a rotation matrix and a translation. The caller
    /// guarantees `rotation` is orthonormal; [`crate::CameraPose`] checks it for
    /// user input.
    pub const fn from_parts(rotation: Mat3, translation: Vec3) -> Self {
        Self {
            rotation,
            translation,
            frames: PhantomData,
        }
    }

    /// The rotation part.
    pub fn rotation(&self) -> Mat3 {
        self.rotation
    }

    /// The translation part: the origin of `From` expressed in `To`.
    pub fn translation(&self) -> Vec3 {
        self.translation
    }

    /// Transforms a point.
    pub fn transform(&self, point: Point3<From>) -> Point3<To> {
        Point3::from_vec(self.rotation * point.coords + self.translation)
    }

    /// Rotates a direction (no translation).
    pub fn rotate(&self, direction: Vec3) -> Vec3 {
        self.rotation * direction
    }

    /// The inverse transform, from `To` back into `From`.
    pub fn inverse(&self) -> Isometry<To, From> {
        let rotation = self.rotation.transpose();
        Isometry::from_parts(rotation, -(rotation * self.translation))
    }
}
