//! The obstacle detector on the host: heap-allocated buffers of the frame's
//! size around the core's [`detect`], reused frame after frame, with the
//! green lookup tables, the camera's ray table and the field colour tracked
//! from frame to frame.

use std::sync::OnceLock;

use pitchvision_core::obstacle::field_colour::FieldColourTracker;
use pitchvision_core::obstacle::hsv::{
    GreenLut, GreenThresholds, HsTable, HS_TABLE_ENTRIES, LUT_WORDS,
};
use pitchvision_core::obstacle::{
    detect_observed, workspace_bytes, workspace_words, GreenMode, ObstacleConfig, ObstacleError,
    ObstacleWorkspace, Obstacles, Stage,
};
use pitchvision_core::{CameraGeometry, Image, MapTransform};

use crate::maps::{HostScaleGrid, RayTableCache};

/// Obstacle points kept per frame on the host.
pub const HOST_MAX_POINTS: usize = 4096;
/// Bearing bins of the free-space summary on the host (5° each).
pub const HOST_BEARING_BINS: usize = 72;
/// Provisional cluster labels on the host.
pub const HOST_MAX_LABELS: usize = 16384;

/// What one frame yields on the host.
pub type HostObstacles = Obstacles<HOST_MAX_POINTS, HOST_BEARING_BINS>;

/// The hue–saturation table, built on first use and shared by every runner
/// of the process (it does not depend on the camera or the thresholds).
pub fn hs_table() -> Option<&'static HsTable<Vec<u16>>> {
    static TABLE: OnceLock<Option<HsTable<Vec<u16>>>> = OnceLock::new();
    TABLE
        .get_or_init(|| HsTable::build(vec![0u16; HS_TABLE_ENTRIES]))
        .as_ref()
}

/// The core's workspace on `Vec`s.
pub type HostWorkspace = ObstacleWorkspace<Vec<u8>, Vec<u16>>;

/// Detector buffers sized for one camera, allocated once: the core's
/// workspace on `Vec`s, the scale grid, the green lookup table and the
/// camera's ray table.
pub struct ObstacleRunner {
    width: u32,
    height: u32,
    workspace: HostWorkspace,
    grid: Box<HostScaleGrid>,
    lut: Option<GreenLut<Vec<u32>>>,
    /// Every colour's hue and saturation, for estimated thresholds (one
    /// table for the process, [`hs_table`]).
    hs: Option<&'static HsTable<Vec<u16>>>,
    /// Every pixel's ray, for the last two cameras of this size.
    rays: RayTableCache,
    /// The field colour of the frames so far (`[green] mode = "auto"`).
    field_colour: FieldColourTracker,
}

impl ObstacleRunner {
    /// Buffers for `width × height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            workspace: ObstacleWorkspace::with_storage(
                vec![0; workspace_bytes(width, height)],
                vec![0; workspace_words(width, height, HOST_MAX_LABELS)],
            ),
            grid: Box::default(),
            lut: None,
            hs: None,
            rays: RayTableCache::new(2),
            field_colour: FieldColourTracker::new(),
        }
    }

    /// Builds the 2 MiB green lookup table for `thresholds`, so
    /// that frames with these thresholds skip the HSV conversion.
    pub fn use_lookup_table(&mut self, thresholds: &GreenThresholds) {
        self.lut = match self.hs {
            Some(hs) => GreenLut::build_from(hs, thresholds, vec![0u32; LUT_WORDS]),
            None => GreenLut::build(thresholds, vec![0u32; LUT_WORDS]),
        };
    }

    /// The tables `config` needs to skip the HSV conversion: the green
    /// lookup table for its thresholds, and in `[green] mode = "auto"` the
    /// 32 MiB hue–saturation table for the estimated ones (built first, so
    /// the lookup table is built from it).
    pub fn use_tables(&mut self, config: &ObstacleConfig) {
        if config.green_mode == GreenMode::Auto {
            self.hs = hs_table();
        }
        self.use_lookup_table(&config.thresholds);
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
        // The camera's ray table, built on its first frame: the line-width
        // map's refined cells on the horizon then undistort nothing.
        let model = geometry.model();
        let (width, height) = (model.intrinsics().width, model.intrinsics().height);
        let rays = self
            .rays
            .get(model, width, height, MapTransform::IDENTITY)?;
        let mut buffers = self.workspace.buffers(width, height)?;
        buffers.green_lut = self.lut.as_ref().map(GreenLut::view);
        buffers.hs_table = self.hs.map(HsTable::view);
        buffers.rays = Some(rays.view());
        buffers.field_colour = Some(&mut self.field_colour);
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

    /// The workspace: the stage images of the last frame (opened mask,
    /// distance, labels).
    pub fn workspace(&self) -> &HostWorkspace {
        &self.workspace
    }
}
