//! Full-resolution S and L maps of a camera pose, through the core's
//! [`ScaleGrid`], for the CLI and the file writers.

use anyhow::Context;
use pitchvision_core::scale_map::{line_width_px, scale_px_per_m};
use pitchvision_core::{
    CameraGeometry, CameraModel, Evaluation, Image, MapTransform, RayTable, ScaleGrid,
    ScaleGridConfig, ScaleMapError,
};

/// Grid capacity of the host: 16384 nodes cover 4096×4096 maps.
pub const HOST_GRID_NODES: usize = 16384;

/// The grid workspace on the heap (it is too large for small thread stacks).
pub type HostScaleGrid = ScaleGrid<HOST_GRID_NODES>;

/// A ray table kept on the heap from frame to frame.
pub type HostRayTable = RayTable<Vec<glam::Vec2>>;

/// Makes `table` the ray table of this camera and map, building it only when
/// there is none yet or it belongs to another camera, size or transform (one
/// undistortion a pixel, once per camera).
pub fn keep_ray_table(
    table: &mut Option<HostRayTable>,
    model: &CameraModel,
    width: u32,
    height: u32,
    transform: MapTransform,
) -> Result<(), ScaleMapError> {
    if table
        .as_ref()
        .is_some_and(|rays| rays.is_for(model, width, height, transform))
    {
        return Ok(());
    }
    let start = std::time::Instant::now();
    let storage = vec![glam::Vec2::ZERO; width as usize * height as usize];
    *table = Some(RayTable::build(model, width, height, transform, storage)?);
    log::debug!("ray table {width}x{height} in {:?}", start.elapsed());
    Ok(())
}

/// The fixed-point maps of one camera image, as core images on `Vec`s.
pub struct ScaleMaps {
    /// S, Q16.16 px/m.
    pub scale: Image<Vec<u32>, u32>,
    /// L, Q10.6 px.
    pub line_width: Image<Vec<u16>, u16>,
}

impl ScaleMaps {
    /// Computes both maps at the camera's resolution.
    pub fn compute(geometry: &CameraGeometry, config: ScaleGridConfig) -> anyhow::Result<Self> {
        let intrinsics = geometry.model().intrinsics();
        let (width, height) = (intrinsics.width, intrinsics.height);
        let mut grid: Box<HostScaleGrid> = Box::default();
        grid.compute(geometry, width, height, MapTransform::IDENTITY, config)
            .context("scale grid")?;
        anyhow::ensure!(
            grid.ground_nodes() > 0,
            "the camera sees no ground in this pose (every grid node is at or above the horizon)"
        );
        let pixels = width as usize * height as usize;
        let mut maps = (
            Image::new(vec![0u32; pixels], width, height)?,
            Image::new(vec![0u16; pixels], width, height)?,
        );
        grid.fill(&mut maps, Evaluation::Interpolated)?;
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
