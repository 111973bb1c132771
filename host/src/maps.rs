//! Full-resolution S and L maps of a camera pose, through the core's
//! [`ScaleGrid`], for the CLI and the file writers.

use pitchvision_core::scale_map::{line_width_px, scale_px_per_m};
use pitchvision_core::{
    CameraGeometry, CameraModel, Evaluation, Image, ImageError, MapTransform, RayTable, ScaleGrid,
    ScaleGridConfig, ScaleMapError,
};

/// Grid capacity of the host: 16384 nodes cover 4096×4096 maps.
pub const HOST_GRID_NODES: usize = 16384;

/// The grid workspace on the heap (it is too large for small thread stacks).
pub type HostScaleGrid = ScaleGrid<HOST_GRID_NODES>;

/// A ray table kept on the heap from frame to frame.
pub type HostRayTable = RayTable<Vec<glam::Vec2>>;

/// The ray tables of the last few cameras and maps, most recently used
/// first, so a stream that alternates cameras (a replay of two robots' logs,
/// a head with two cameras) builds each table once rather than on every
/// switch. A table costs one undistortion a pixel to build and 8 bytes a
/// pixel to keep.
pub struct RayTableCache {
    tables: Vec<HostRayTable>,
    capacity: usize,
    builds: u64,
}

impl Default for RayTableCache {
    /// Four tables.
    fn default() -> Self {
        Self::new(4)
    }
}

impl RayTableCache {
    /// A cache of at most `capacity` tables (at least one).
    pub fn new(capacity: usize) -> Self {
        Self {
            tables: Vec::new(),
            capacity: capacity.max(1),
            builds: 0,
        }
    }

    /// The table of this camera and map, built only when the cache holds
    /// none; the least recently used one makes room.
    pub fn get(
        &mut self,
        model: &CameraModel,
        width: u32,
        height: u32,
        transform: MapTransform,
    ) -> Result<&HostRayTable, ScaleMapError> {
        match self
            .tables
            .iter()
            .position(|rays| rays.is_for(model, width, height, transform))
        {
            Some(index) => self.tables[..=index].rotate_right(1),
            None => {
                let start = std::time::Instant::now();
                let storage = vec![glam::Vec2::ZERO; width as usize * height as usize];
                let table = RayTable::build(model, width, height, transform, storage)?;
                log::debug!("ray table {width}x{height} in {:?}", start.elapsed());
                self.tables.truncate(self.capacity - 1);
                self.tables.insert(0, table);
                self.builds += 1;
            }
        }
        Ok(&self.tables[0])
    }

    /// Tables built so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Tables held.
    pub fn len(&self) -> usize {
        self.tables.len()
    }

    /// Whether the cache holds no table.
    pub fn is_empty(&self) -> bool {
        self.tables.is_empty()
    }
}

/// The fixed-point maps of one camera image, as core images on `Vec`s.
pub struct ScaleMaps {
    /// S, Q16.16 px/m.
    pub scale: Image<Vec<u32>, u32>,
    /// L, Q10.6 px.
    pub line_width: Image<Vec<u16>, u16>,
}

/// Why the maps could not be computed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MapsError {
    /// The scale grid refused the camera or the pose.
    #[error("scale grid")]
    Grid(#[source] ScaleMapError),
    /// Every grid node is at or above the horizon.
    #[error("the camera sees no ground in this pose (every grid node is at or above the horizon)")]
    NoGround,
    /// The expansion refused the maps.
    #[error(transparent)]
    Fill(ScaleMapError),
    /// A camera size the image type cannot hold.
    #[error(transparent)]
    Image(#[from] ImageError),
}

impl ScaleMaps {
    /// Computes both maps at the camera's resolution.
    pub fn compute(geometry: &CameraGeometry, config: ScaleGridConfig) -> Result<Self, MapsError> {
        let intrinsics = geometry.model().intrinsics();
        let (width, height) = (intrinsics.width, intrinsics.height);
        let mut grid: Box<HostScaleGrid> = Box::default();
        grid.compute(geometry, width, height, MapTransform::IDENTITY, config)
            .map_err(MapsError::Grid)?;
        if grid.ground_nodes() == 0 {
            return Err(MapsError::NoGround);
        }
        let pixels = width as usize * height as usize;
        let mut maps = (
            Image::new(vec![0u32; pixels], width, height)?,
            Image::new(vec![0u16; pixels], width, height)?,
        );
        grid.fill(&mut maps, Evaluation::Interpolated)
            .map_err(MapsError::Fill)?;
        let (scale, line_width) = maps;
        Ok(Self { scale, line_width })
    }

    /// S in px/m as f32, NaN where the pixel sees no ground.
    pub fn scale_f32(&self) -> Vec<f32> {
        self.scale
            .as_slice()
            .iter()
            .map(|v| scale_px_per_m(*v).unwrap_or(f32::NAN))
            .collect()
    }

    /// L in pixels as f32, NaN where the pixel sees no ground.
    pub fn line_width_f32(&self) -> Vec<f32> {
        self.line_width
            .as_slice()
            .iter()
            .map(|v| line_width_px(*v).unwrap_or(f32::NAN))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use pitchvision_core::{Distortion, Intrinsics};

    use super::*;

    fn camera(f: f32) -> CameraModel {
        let intrinsics = Intrinsics {
            fx: f,
            fy: f,
            cx: 15.5,
            cy: 11.5,
            width: 32,
            height: 24,
        };
        CameraModel::new(intrinsics, Distortion::None).unwrap()
    }

    #[test]
    fn alternating_cameras_build_each_table_once() {
        let (a, b, c) = (camera(30.0), camera(40.0), camera(50.0));
        let mut cache = RayTableCache::new(2);
        let id = MapTransform::IDENTITY;
        let address = |cache: &mut RayTableCache, m: &CameraModel| {
            cache
                .get(m, 32, 24, id)
                .unwrap()
                .view()
                .is_for(m, 32, 24, id)
        };
        for _ in 0..3 {
            assert!(address(&mut cache, &a) && address(&mut cache, &b));
        }
        assert_eq!((cache.len(), cache.builds()), (2, 2));
        // A third camera evicts the least recently used one (a).
        assert!(address(&mut cache, &c));
        assert_eq!((cache.len(), cache.builds()), (2, 3));
        assert!(cache.tables.iter().all(|t| !t.is_for(&a, 32, 24, id)));
        assert!(cache.tables[1].is_for(&b, 32, 24, id));
    }
}
