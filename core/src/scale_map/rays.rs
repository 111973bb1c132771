//! The ray table: every map pixel's undistorted ray for one camera, map size
//! and transform, built once so refined cells look rays up instead of
//! undistorting them.

use glam::Vec2;

use super::{MapTransform, ScaleMapError};
use crate::camera::CameraModel;

/// What the kept rays were computed for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RayKey {
    pub(crate) model: CameraModel,
    pub(crate) transform: MapTransform,
    pub(crate) width: u32,
    pub(crate) height: u32,
}

/// Every map pixel's ray (its normalised coordinates; NaN where the pixel
/// has none) for one camera, map size and transform: what undistortion gives,
/// computed once. With it, the samples a refined cell needs cost a table
/// lookup and the pose's arithmetic instead of an undistortion each. The
/// storage (`width · height` entries, 8 bytes each) is the caller's: a `Vec`
/// on the host. Each ray is undistorted from its left neighbour's, so the
/// table is the same on every build.
pub struct RayTable<C> {
    rays: C,
    key: RayKey,
}

impl<C: AsRef<[Vec2]> + AsMut<[Vec2]>> RayTable<C> {
    /// Undistorts every pixel of the `width × height` map (camera pixel =
    /// map pixel · transform) into `storage`.
    pub fn build(
        model: &CameraModel,
        width: u32,
        height: u32,
        transform: MapTransform,
        mut storage: C,
    ) -> Result<Self, ScaleMapError> {
        let needed = (width as usize)
            .checked_mul(height as usize)
            .ok_or(ScaleMapError::RayStorageTooSmall { needed: usize::MAX })?;
        let rays = storage
            .as_mut()
            .get_mut(..needed)
            .ok_or(ScaleMapError::RayStorageTooSmall { needed })?;
        for (y, row) in rays.chunks_exact_mut(width.max(1) as usize).enumerate() {
            let mut previous: Option<Vec2> = None;
            for (x, ray) in row.iter_mut().enumerate() {
                let pixel = transform.camera_pixel(x as u32, y as u32);
                let found = if model.contains(pixel) {
                    model.undistort_near(pixel, previous).ok()
                } else {
                    None
                };
                *ray = found.unwrap_or(Vec2::NAN);
                previous = found;
            }
        }
        Ok(Self {
            rays: storage,
            key: RayKey {
                model: *model,
                transform,
                width,
                height,
            },
        })
    }
}

impl<C: AsRef<[Vec2]>> RayTable<C> {
    /// A borrowed view of the table.
    pub fn view(&self) -> RayTable<&[Vec2]> {
        RayTable {
            rays: self.rays.as_ref(),
            key: self.key,
        }
    }

    /// Whether the table belongs to this camera, map size and transform.
    pub fn is_for(
        &self,
        model: &CameraModel,
        width: u32,
        height: u32,
        transform: MapTransform,
    ) -> bool {
        self.key
            == RayKey {
                model: *model,
                transform,
                width,
                height,
            }
    }

    /// The ray of map pixel `(x, y)`, if it has one.
    pub(crate) fn ray(&self, x: u32, y: u32) -> Option<Vec2> {
        let index = (y as usize)
            .checked_mul(self.key.width as usize)?
            .checked_add(x as usize)?;
        self.rays
            .as_ref()
            .get(index)
            .copied()
            .filter(|ray| ray.is_finite())
    }
}
