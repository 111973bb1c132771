//! The obstacle detector on the host: heap-allocated buffers of the frame's
//! size around the core's [`detect`], reused frame after frame, with the
//! green lookup table and the camera's ray table.

use pitchvision_core::obstacle::hsv::{GreenLut, GreenThresholds, LUT_WORDS};
use pitchvision_core::obstacle::{
    detect_observed, Buffers, ObstacleConfig, ObstacleError, Obstacles, Stage,
};
use pitchvision_core::{CameraGeometry, Image, MapTransform, RayTable};

use crate::maps::{keep_ray_table, HostRayTable, HostScaleGrid};

/// Obstacle points kept per frame on the host.
pub const HOST_MAX_POINTS: usize = 4096;
/// Bearing bins of the free-space summary on the host (5° each).
pub const HOST_BEARING_BINS: usize = 72;
/// Provisional cluster labels on the host.
pub const HOST_MAX_LABELS: usize = 16384;

/// What one frame yields on the host.
pub type HostObstacles = Obstacles<HOST_MAX_POINTS, HOST_BEARING_BINS>;

/// Detector buffers sized for one camera, allocated once.
pub struct ObstacleRunner {
    width: u32,
    height: u32,
    mask: Vec<u8>,
    temp: Vec<u8>,
    distance: Vec<u16>,
    labels: Vec<u16>,
    counts: Vec<u16>,
    row: Vec<u8>,
    parents: Vec<u16>,
    seen: Vec<u16>,
    grid: Box<HostScaleGrid>,
    lut: Option<GreenLut<Vec<u32>>>,
    /// Every pixel's ray, for the camera of the last frame.
    rays: Option<HostRayTable>,
}

impl ObstacleRunner {
    /// Buffers for `width × height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        let pixels = width as usize * height as usize;
        Self {
            width,
            height,
            mask: vec![0; pixels],
            temp: vec![0; pixels],
            distance: vec![0; pixels],
            labels: vec![0; pixels],
            counts: vec![0; width as usize],
            row: vec![0; width as usize],
            parents: vec![0; HOST_MAX_LABELS],
            seen: vec![0; HOST_MAX_LABELS],
            grid: Box::default(),
            lut: None,
            rays: None,
        }
    }

    /// Builds the 2 MiB green lookup table for `thresholds` (about 0.2 s), so
    /// that frames with these thresholds skip the HSV conversion.
    pub fn use_lookup_table(&mut self, thresholds: &GreenThresholds) {
        self.lut = GreenLut::build(thresholds, vec![0u32; LUT_WORDS]);
    }

    /// Runs the detector on an RGB (or BGR, per `config`) frame.
    pub fn detect(
        &mut self,
        frame: &Image<&[u8], u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
    ) -> Result<HostObstacles, ObstacleError> {
        self.detect_observed(frame, geometry, config, |_| {})
    }

    /// [`Self::detect`], calling `stage_done` after each stage.
    pub fn detect_observed(
        &mut self,
        frame: &Image<&[u8], u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        stage_done: impl FnMut(Stage),
    ) -> Result<HostObstacles, ObstacleError> {
        let mut out = HostObstacles::default();
        // The camera's ray table, built on its first frame (12.5 MB at
        // 1440×1088): the line-width map's refined cells on the horizon then
        // undistort nothing (0.4 ms a frame less on the 1440×1088 fixture
        // frame).
        let model = geometry.model();
        let (width, height) = (model.intrinsics().width, model.intrinsics().height);
        keep_ray_table(&mut self.rays, model, width, height, MapTransform::IDENTITY)?;
        let buffers = Buffers {
            mask: &mut self.mask,
            temp: &mut self.temp,
            distance: &mut self.distance,
            labels: &mut self.labels,
            counts: &mut self.counts,
            row: &mut self.row,
            parents: &mut self.parents,
            seen: &mut self.seen,
            green_lut: self.lut.as_ref().map(GreenLut::view),
            rays: self.rays.as_ref().map(RayTable::view),
        };
        detect_observed(
            frame,
            geometry,
            config,
            &mut self.grid,
            buffers,
            &mut out,
            stage_done,
        )?;
        Ok(out)
    }

    /// Frame size the buffers were made for.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The opened green mask of the last frame.
    pub fn mask(&self) -> &[u8] {
        &self.mask
    }

    /// The distance transform of the last frame, 1/5 px.
    pub fn distance(&self) -> &[u16] {
        &self.distance
    }

    /// The cluster labels of the last frame.
    pub fn labels(&self) -> &[u16] {
        &self.labels
    }
}
