//! The obstacle detector on the host: heap-allocated buffers of the frame's
//! size around the core's [`detect`](pitchvision_core::obstacle::detect), reused frame after frame, with the
//! green lookup tables, the camera's ray table and the field colour tracked
//! from frame to frame.

use std::sync::OnceLock;

use pitchvision_core::obstacle::drivers::strips::{
    strip_scratch_bytes, strip_scratch_words, StripScratch, MAX_STRIPS,
};
use pitchvision_core::obstacle::stages::colour::{
    GreenLut, GreenThresholds, HsTable, HS_TABLE_ENTRIES, LUT_WORDS,
};
use pitchvision_core::obstacle::stages::field_colour::FieldColourTracker;
use pitchvision_core::obstacle::stages::field_model::{
    FieldLutStorage, FieldModel, FieldModelStorage, HOST_CELLS,
};
use pitchvision_core::obstacle::{
    detect_in_strips, detect_observed, workspace_bytes, workspace_words, GreenMode, ObstacleConfig,
    ObstacleError, ObstacleWorkspace, Obstacles, Stage, Strips,
};
use pitchvision_core::{CameraGeometry, Image, MapTransform};

use crate::maps::{HostScaleGrid, RayTableCache};
use crate::strip_threads::{most_strip_rows, StripBalance, TimedThreads};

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
    /// The field model's storage (`[green] mode = "auto"`), holding the
    /// last frame's model.
    field_model: Box<FieldModelStorage<HOST_CELLS>>,
    /// The field model's lookup table (2 MiB), made on the first frame in
    /// `[green] mode = "auto"` that has a green table.
    field_lut: Option<FieldLutStorage<Vec<u32>>>,
    /// One scratch per strip when the pixel stages run on several threads.
    strips: Vec<StripStorage>,
    /// The strips' threads, with the times of the last frame's strips.
    threads: TimedThreads,
    /// The strips' shares of the band, balanced by those times.
    balance: StripBalance,
    /// A green table being built for estimated thresholds.
    building: Option<TableBuild>,
    /// The estimated thresholds of the last frames, and for how many frames
    /// in a row they held.
    steady: Option<(GreenThresholds, u32)>,
}

/// Frames the estimated thresholds must hold before a green table is built
/// for them (`[green] mode = "auto"`).
pub const STABLE_FRAMES: u32 = 8;

/// A green table being built on its own thread.
struct TableBuild {
    result: std::sync::mpsc::Receiver<Option<GreenLut<Vec<u32>>>>,
}

/// The buffers of one strip ([`StripScratch`]).
struct StripStorage {
    mask: Vec<u8>,
    temp: Vec<u8>,
    distance: Vec<u16>,
    counts: Vec<u16>,
    row: Vec<u8>,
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
            field_model: Box::default(),
            field_lut: None,
            strips: Vec::new(),
            threads: TimedThreads::default(),
            balance: StripBalance::new(1),
            building: None,
            steady: None,
        }
    }

    /// The thresholds the green table was built for, if there is one.
    pub fn lookup_table_thresholds(&self) -> Option<GreenThresholds> {
        self.lut.as_ref().map(|lut| *lut.thresholds())
    }

    /// Takes a green table finished on its own thread.
    fn adopt_built_table(&mut self) {
        use std::sync::mpsc::TryRecvError;
        let Some(build) = &self.building else {
            return;
        };
        match build.result.try_recv() {
            Ok(lut) => {
                if let Some(lut) = lut {
                    self.lut = Some(lut);
                }
                self.building = None;
            }
            Err(TryRecvError::Disconnected) => self.building = None,
            Err(TryRecvError::Empty) => {}
        }
    }

    /// In `[green] mode = "auto"`: once the estimated thresholds have held
    /// for [`STABLE_FRAMES`] frames, builds a green table for them from the
    /// hue–saturation table on a thread of its own (about 17 M lookups), so
    /// that a steady venue costs the lookup of `fixed` mode. Every path
    /// gives the same mask, so when the table arrives changes no result.
    fn follow_thresholds(&mut self, config: &ObstacleConfig, used: &GreenThresholds) {
        let Some(hs) = self.hs else {
            return;
        };
        if config.green_mode != GreenMode::Auto || self.lookup_table_thresholds() == Some(*used) {
            self.steady = None;
            return;
        }
        let held = match self.steady {
            Some((thresholds, frames)) if thresholds == *used => frames.saturating_add(1),
            _ => 1,
        };
        self.steady = Some((*used, held));
        if held >= STABLE_FRAMES && self.building.is_none() {
            let (send, result) = std::sync::mpsc::channel();
            let thresholds = *used;
            std::thread::spawn(move || {
                // The runner may be gone by then; nothing to tell.
                let _ = send.send(GreenLut::build_from(hs, &thresholds, vec![0u32; LUT_WORDS]));
            });
            self.building = Some(TableBuild { result });
        }
    }

    /// Runs the green filter, the opening and the distance transform in
    /// `threads` strips of rows at the same time (at most [`MAX_STRIPS`];
    /// 1: the serial pipeline). The results are the serial pipeline's
    /// (`detect_in_strips`); the stored distance image is then saturated at
    /// the strip bound.
    pub fn set_threads(&mut self, threads: usize) {
        let threads = threads.clamp(1, MAX_STRIPS);
        self.strips.clear();
        self.balance = StripBalance::new(threads);
        if threads == 1 {
            return;
        }
        // Sized on the first frame, for its opening radius (`ensure_strips`).
        self.strips = (0..threads)
            .map(|_| StripStorage {
                mask: Vec::new(),
                temp: Vec::new(),
                distance: Vec::new(),
                counts: vec![0; self.width as usize],
                row: vec![0; self.width as usize],
            })
            .collect();
    }

    /// Grows the strips' scratch to what `config` needs (once, unless the
    /// opening radius grows): for the largest strip the balance can give.
    fn ensure_strips(&mut self, config: &ObstacleConfig) {
        let strip_rows = most_strip_rows(self.height, self.strips.len());
        let bytes = strip_scratch_bytes(self.width, strip_rows, config.opening_radius);
        let words = strip_scratch_words(self.width, strip_rows);
        for storage in &mut self.strips {
            for buffer in [&mut storage.mask, &mut storage.temp] {
                if buffer.len() < bytes {
                    buffer.resize(bytes, 0);
                }
            }
            if storage.distance.len() < words {
                storage.distance.resize(words, 0);
            }
        }
    }

    /// Threads of the pixel stages ([`Self::set_threads`]).
    pub fn threads(&self) -> usize {
        self.strips.len().max(1)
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
        self.adopt_built_table();
        let out = self.run_detector(frame, geometry, config, stage_done)?;
        self.follow_thresholds(config, &out.green.thresholds);
        Ok(out)
    }

    fn run_detector(
        &mut self,
        frame: &Image<&[u8], u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        stage_done: impl FnMut(Stage),
    ) -> Result<HostObstacles, ObstacleError> {
        let mut out = HostObstacles::default();
        if !self.strips.is_empty() {
            self.ensure_strips(config);
        }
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
        buffers.field_model = Some(self.field_model.parts());
        if config.green_mode == GreenMode::Auto && self.lut.is_some() && self.field_lut.is_none() {
            self.field_lut = FieldLutStorage::new(vec![0u32; LUT_WORDS]);
        }
        buffers.field_lut = self.field_lut.as_mut().map(FieldLutStorage::table);
        if self.strips.is_empty() {
            detect_observed(
                frame,
                geometry,
                config,
                &mut self.grid,
                buffers,
                &mut out,
                stage_done,
            )?;
            return Ok(out);
        }
        let mut scratch: Vec<StripScratch<'_>> = self
            .strips
            .iter_mut()
            .map(|s| StripScratch {
                mask: &mut s.mask,
                temp: &mut s.temp,
                distance: &mut s.distance,
                counts: &mut s.counts,
                row: &mut s.row,
            })
            .collect();
        self.threads.times.clear();
        let strips = Strips {
            scratch: &mut scratch,
            runner: &mut self.threads,
            shares: Some(self.balance.shares()),
        };
        detect_in_strips(
            frame,
            geometry,
            config,
            &mut self.grid,
            buffers,
            strips,
            &mut out,
            stage_done,
        )?;
        self.balance.update(&self.threads.times);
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

    /// The field model of the last frame in `[green] mode = "auto"`, if it
    /// had one (its green filter applied it).
    pub fn field_model(&self) -> Option<FieldModel<'_>> {
        self.field_model.model()
    }

    /// A copy of the field model's storage (about 50 KB), if it holds a
    /// model: for a view of the frame after the runner has moved on.
    pub fn field_model_copy(&self) -> Option<Box<FieldModelStorage<HOST_CELLS>>> {
        self.field_model
            .model()
            .is_some()
            .then(|| self.field_model.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera_info::load_camera;
    use crate::image_file::load_rgb;
    use crate::pose_file::load_pose;

    #[test]
    fn a_steady_estimate_gets_its_green_table_and_no_result_changes() {
        let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/frames");
        let sidecar = fixtures.join("robots_near_640x480.json");
        let geometry =
            CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
        let rgb = load_rgb(&fixtures.join("robots_near_640x480.png")).unwrap();
        let config = ObstacleConfig {
            green_mode: GreenMode::Auto,
            ..ObstacleConfig::default()
        };
        let mut runner = ObstacleRunner::new(640, 480);
        runner.use_tables(&config);
        assert_eq!(runner.lookup_table_thresholds(), Some(config.thresholds));
        let first = runner.detect(&rgb.view(), &geometry, &config).unwrap();
        let estimated = first.green.thresholds;
        assert_ne!(estimated, config.thresholds);
        let started = std::time::Instant::now();
        let mut frames = 1;
        while runner.lookup_table_thresholds() != Some(estimated) {
            assert!(
                started.elapsed() < std::time::Duration::from_secs(60),
                "no table after {frames} frames"
            );
            let found = runner.detect(&rgb.view(), &geometry, &config).unwrap();
            assert_eq!(found.points, first.points);
            assert_eq!(found.green.thresholds, estimated);
            frames += 1;
            if frames > STABLE_FRAMES {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        }
        assert!(frames > STABLE_FRAMES);
        // Through the new table: the same result.
        let found = runner.detect(&rgb.view(), &geometry, &config).unwrap();
        assert_eq!(found.points, first.points);
        assert_eq!(found.objects, first.objects);
    }
}
