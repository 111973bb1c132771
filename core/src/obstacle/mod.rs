//! The classical obstacle detector (the paper's distance-transform method):
//! an obstacle is any part of the field that is neither green nor a field line.
//!
//! Stages, each its own module and usable alone, after the scale grid has
//! been computed for the pose (it gives L and the first row that can see the
//! ground: stages 1 to 3 run on the band of rows from a little above it, see
//! [`BAND_GUARD_ROWS`]; rows above are sky and never survive):
//! 1. [`hsv`]: RGB → HSV (OpenCV's 8-bit convention) → inclusive thresholds →
//!    green mask;
//! 2. [`morphology`]: opening (erode, then dilate) of the green mask, which
//!    removes specks of fake green on objects;
//! 3. [`distance`]: two-pass 5-7-11 chamfer distance from every non-green
//!    pixel to the nearest green one;
//! 4. [`survivors`], line removal: a non-green pixel survives when its distance exceeds
//!    `√2 · L/2 + margin` (√2 for line crossings), where `L` is the
//!    line-width map of the geometry core, so
//!    field lines of any orientation and distance vanish while thicker things
//!    stay; pixels above the horizon never survive. L is not stored: the
//!    test runs span by span on the grid's expansion
//!    ([`ScaleGrid::visit_line_width`]), where L is linear along a span
//!    two distance thresholds decide every pixel, and grid cells with no
//!    distance above 0 are written without their L;
//! 5. [`clusters`]: 8-connected clusters of the survivors;
//! 6. [`boundary`]: for each cluster its lowest pixel in each scanned
//!    column, moved down through non-green pixels to the object's real
//!    boundary (the survivors lie `L/2 + margin` inside it); those foot
//!    points projected to the ground, kept within range, with a polar
//!    free-space summary; then [`objects`]: shadow points (parts that
//!    overhang the carpet) and one object per cluster.
//!
//! This module holds the settings, results and errors, and the driver
//! ([`detect`]) that runs the stages on the band ([`band`]).
//! [`ObstacleWorkspace`] owns every buffer, in fixed-size arrays (a
//! microcontroller puts it in a `static`) or in `Vec`s on the host; [`detect`]
//! runs the same code on caller-provided slices of any size ([`Buffers`]).
//! Nothing allocates, and no input panics.

pub mod band;
pub mod boundary;
pub mod clusters;
pub mod distance;
pub mod field_colour;
pub mod hsv;
pub mod morphology;
pub mod objects;
pub mod stream;
pub mod streaming;
pub mod strips;
pub mod survivors;
#[cfg(test)]
pub(crate) mod test_masks;
#[cfg(test)]
mod tests;
mod workspace;

pub use band::BAND_GUARD_ROWS;
pub use workspace::{
    workspace_bytes, workspace_words, Grid320x240, ObstacleWorkspace, Workspace320x240,
    WORKSPACE_320X240_LABELS,
};

use glam::Vec2;

use band::Band;
use boundary::scan_boundaries;
use clusters::{label_clusters, ClusterError};
use distance::{distance_transform, DistanceError};
use field_colour::{FieldColour, FieldColourTracker, GreenSource};
use hsv::{GreenLut, GreenMaskError, GreenThresholds, HsTable, GREEN};
use morphology::{Element, MorphologyError, MorphologyScratch};
use objects::{ObstacleObject, MAX_OBJECTS};
use strips::{StripRunner, StripScratch, StripTask};
use survivors::{take_green_cell, SurvivorTest};

use crate::coords::{Ground, Pixel, Point2};
use crate::image::{ChannelOrder, Image, ImageError};
use crate::projection::CameraGeometry;
use crate::scale_map::{
    GridMaps, MapTransform, RayTable, ScaleGrid, ScaleGridConfig, ScaleMapError,
};

/// Refinement tolerance of the detector's line-width map: 3 % of L, a
/// fraction of a pixel for any line closer than about 20 px wide, well inside
/// the default margin of 1.5 px. The grid is refined for L alone
/// ([`GridMaps::LineWidth`]): S is not used here.
pub const LINE_WIDTH_TOLERANCE: f32 = 0.03;

/// Absolute error of L the detector's grid accepts: 1/16 px, next to the
/// 1.5 px default margin (near the horizon, where L tends to 0, 3 % alone
/// would split cells down to single pixels).
pub const LINE_WIDTH_FLOOR_PX: f32 = 1.0 / 16.0;

/// How the green filter's thresholds are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GreenMode {
    /// The configured thresholds, on every frame.
    #[default]
    Fixed,
    /// Estimated from each frame below the horizon
    /// ([`field_colour::estimate`]); the configured thresholds where a frame
    /// shows no field colour.
    Auto,
}

/// Settings of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleConfig {
    /// What counts as green (in [`GreenMode::Auto`], where the estimate
    /// falls back).
    pub thresholds: GreenThresholds,
    /// Fixed thresholds, or estimated per frame.
    pub green_mode: GreenMode,
    /// Byte order of the frame.
    pub channel_order: ChannelOrder,
    /// Structuring element of the opening.
    pub opening_element: Element,
    /// Radius of the opening, pixels (0 disables it).
    pub opening_radius: u32,
    /// Field line width `w`, metres.
    pub line_width_m: f32,
    /// Extra distance beyond half the line width that a pixel needs to
    /// survive, pixels: covers blur, anti-aliasing and worn line edges.
    pub line_margin_px: f32,
    /// Factor on the half line width: where two lines cross at right angles
    /// (the penalty mark, area corners, the halfway line through the circle)
    /// the pixel farthest from green is `√2 · w/2` away, not `w/2`.
    pub junction_factor: f32,
    /// Obstacles farther than this from the robot are dropped, metres.
    pub max_range_m: f32,
    /// Scan every n-th image column in the boundary scan.
    pub column_step: u32,
}

impl Default for ObstacleConfig {
    fn default() -> Self {
        Self {
            thresholds: GreenThresholds::default(),
            green_mode: GreenMode::Fixed,
            channel_order: ChannelOrder::Rgb,
            opening_element: Element::Square,
            opening_radius: 1,
            line_width_m: 0.05,
            line_margin_px: 1.5,
            junction_factor: core::f32::consts::SQRT_2,
            max_range_m: 3.0,
            column_step: 1,
        }
    }
}

impl ObstacleConfig {
    /// The scale grid the detector computes: refined for L alone, to
    /// [`LINE_WIDTH_TOLERANCE`] and [`LINE_WIDTH_FLOOR_PX`].
    pub fn grid_config(&self) -> ScaleGridConfig {
        ScaleGridConfig {
            line_width_m: self.line_width_m,
            refine_tolerance: LINE_WIDTH_TOLERANCE,
            maps: GridMaps::LineWidth,
            line_width_floor_px: LINE_WIDTH_FLOOR_PX,
            ..ScaleGridConfig::DEFAULT
        }
    }

    fn is_valid(&self) -> bool {
        self.thresholds.is_valid()
            && self.line_width_m.is_finite()
            && self.line_width_m > 0.0
            && self.line_margin_px.is_finite()
            && (0.0..=512.0).contains(&self.line_margin_px)
            && self.junction_factor.is_finite()
            && (1.0..=4.0).contains(&self.junction_factor)
            && self.max_range_m.is_finite()
            && self.max_range_m > 0.0
            && self.column_step >= 1
            && self.opening_radius <= 64
    }
}

/// One obstacle point: where a cluster meets the field, nearest the robot, in
/// one image column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstaclePoint {
    /// The foot pixel.
    pub pixel: Point2<Pixel>,
    /// The ground point under it, robot frame, metres.
    pub ground: Point2<Ground>,
    /// Distance from the robot's origin, metres.
    pub distance_m: f32,
    /// Bearing, radians, counter-clockwise from the robot's forward axis.
    pub bearing_rad: f32,
    /// Cluster number, 1-based.
    pub cluster: u16,
    /// The pixel lies on a part that overhangs the carpet, so the point is
    /// behind the object, not on it ([`objects`]).
    pub shadow: bool,
}

/// Distance to the nearest obstacle in each of `K` bearing bins. Bin `i`
/// covers bearings `[-π + 2π·i/K, -π + 2π·(i+1)/K)`; `f32::INFINITY` means no
/// obstacle was seen in that bin (within range).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeSpace<const K: usize> {
    /// Nearest obstacle per bin, metres.
    pub nearest_m: [f32; K],
}

impl<const K: usize> FreeSpace<K> {
    /// All bins free.
    pub const fn clear() -> Self {
        Self {
            nearest_m: [f32::INFINITY; K],
        }
    }

    /// The bin of a bearing.
    pub fn bin(bearing_rad: f32) -> usize {
        let turn = (bearing_rad + core::f32::consts::PI) / core::f32::consts::TAU;
        ((turn * K as f32) as usize).min(K.saturating_sub(1))
    }

    fn add(&mut self, bearing_rad: f32, distance_m: f32) {
        if let Some(nearest) = self.nearest_m.get_mut(Self::bin(bearing_rad)) {
            *nearest = nearest.min(distance_m);
        }
    }
}

/// The result of one frame. `N` bounds the stored points; points beyond it are
/// counted in `dropped_points` (and still shape `free_space`), never lost
/// silently.
#[derive(Clone, Debug)]
pub struct Obstacles<const N: usize, const K: usize> {
    /// Obstacle points within range, column by column.
    pub points: heapless::Vec<ObstaclePoint, N>,
    /// Points within range that did not fit in `points`.
    pub dropped_points: u32,
    /// Nearest obstacle per bearing bin, from every point within range.
    pub free_space: FreeSpace<K>,
    /// Clusters found (within range or not).
    pub clusters: u16,
    /// One object per cluster with a point that is not a shadow, in order
    /// of their first point.
    pub objects: heapless::Vec<ObstacleObject, MAX_OBJECTS>,
    /// Objects that did not fit in `objects`.
    pub dropped_objects: u32,
    /// The first row the distance transform covered: the scale grid's first
    /// ground row less [`BAND_GUARD_ROWS`], or 0 where the frame ran whole.
    /// Above it the stage buffers hold no result (mask not green, distance
    /// `u16::MAX`, no survivors); the height of the frame when no pixel sees
    /// the ground.
    pub band_start_row: u32,
    /// The green filter's thresholds and where they came from.
    pub green: FieldColour,
}

impl<const N: usize, const K: usize> Obstacles<N, K> {
    /// No obstacles yet (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self {
            points: heapless::Vec::new(),
            dropped_points: 0,
            free_space: FreeSpace::clear(),
            clusters: 0,
            objects: heapless::Vec::new(),
            dropped_objects: 0,
            band_start_row: 0,
            green: FieldColour::fixed(GreenThresholds::DEFAULT),
        }
    }
}

impl<const N: usize, const K: usize> Default for Obstacles<N, K> {
    fn default() -> Self {
        Self::new()
    }
}

/// A buffer of [`Buffers`] (or of the workspace's storage), as named in
/// [`ObstacleError::BuffersTooSmall`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Buffer {
    /// [`Buffers::mask`], `width · height` bytes.
    Mask,
    /// [`Buffers::temp`], `width · height` bytes.
    Temp,
    /// [`Buffers::distance`], `width · height` entries.
    Distance,
    /// [`Buffers::labels`], `width · height` entries.
    Labels,
    /// [`Buffers::counts`], `width` entries.
    Counts,
    /// [`Buffers::row`], `width` bytes.
    Row,
    /// [`Buffers::seen`], as long as [`Buffers::parents`].
    Seen,
    /// The workspace's byte storage ([`workspace_bytes`]).
    WorkspaceBytes,
    /// The workspace's 16-bit storage ([`workspace_words`]).
    WorkspaceWords,
    /// A strip's mask windows ([`strips::strip_scratch_bytes`]).
    StripMask,
    /// The streaming detector's byte windows ([`stream::StreamLayout::bytes`]).
    StreamBytes,
    /// Its 16-bit windows, rows and tables ([`stream::StreamLayout::words`]).
    StreamWords,
    /// Its run ends, one entry per column.
    ColumnEnds,
}

impl Buffer {
    /// The buffer's name as in [`Buffers`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Mask => "mask",
            Self::Temp => "temp",
            Self::Distance => "distance",
            Self::Labels => "labels",
            Self::Counts => "counts",
            Self::Row => "row",
            Self::Seen => "seen",
            Self::WorkspaceBytes => "workspace bytes",
            Self::WorkspaceWords => "workspace words",
            Self::StripMask => "strip mask",
            Self::StreamBytes => "stream bytes",
            Self::StreamWords => "stream words",
            Self::ColumnEnds => "column ends",
        }
    }
}

/// Why a frame could not be processed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ObstacleError {
    /// The frame is not a 3-channel image of the camera's size.
    FrameMismatch {
        /// The camera's width.
        width: u32,
        /// The camera's height.
        height: u32,
    },
    /// The frame's layout is invalid.
    Image(ImageError),
    /// A scratch buffer is smaller than the frame needs.
    BuffersTooSmall {
        /// The buffer that is short.
        buffer: Buffer,
        /// Elements it needs.
        needed: usize,
    },
    /// A setting is out of range (thresholds out of order, a negative range…).
    InvalidConfig,
    /// The green lookup table was built for other thresholds than the config's.
    LutMismatch,
    /// The scale grid failed.
    ScaleMap(ScaleMapError),
    /// More clusters than the label table holds.
    TooManyClusters {
        /// Entries of the table.
        capacity: usize,
    },
    /// The green filter refused its buffers.
    GreenMask(GreenMaskError),
    /// The opening refused its buffers.
    Morphology(MorphologyError),
    /// The distance transform refused its buffers.
    Distance(DistanceError),
    /// A strip of the strip engine refused its buffers.
    Strip(strips::StripError),
    /// [`detect_in_strips`] was given no strip scratch.
    NoStrips,
    /// The streaming detector refused a row ([`stream`]).
    Stream(streaming::StreamError),
}

impl core::fmt::Display for ObstacleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::FrameMismatch { width, height } => {
                write!(
                    f,
                    "the frame must be a {width}×{height} RGB image (the camera's size)"
                )
            }
            Self::Image(error) => write!(f, "frame: {error}"),
            Self::BuffersTooSmall { buffer, needed } => {
                write!(f, "the {} buffer needs {needed} entries", buffer.name())
            }
            Self::InvalidConfig => write!(f, "invalid obstacle detector settings"),
            Self::LutMismatch => write!(f, "the green lookup table was built for other thresholds"),
            Self::ScaleMap(error) => write!(f, "line-width map: {error}"),
            Self::TooManyClusters { capacity } => {
                write!(
                    f,
                    "more than {capacity} provisional clusters: raise the label table"
                )
            }
            Self::GreenMask(error) => write!(f, "green filter: {error}"),
            Self::Morphology(error) => write!(f, "opening: {error}"),
            Self::Distance(error) => write!(f, "distance transform: {error}"),
            Self::Strip(error) => write!(f, "strip: {error}"),
            Self::NoStrips => write!(f, "the strip engine needs at least one strip's scratch"),
            Self::Stream(error) => write!(f, "streaming: {error}"),
        }
    }
}

impl core::error::Error for ObstacleError {}

impl From<ScaleMapError> for ObstacleError {
    fn from(error: ScaleMapError) -> Self {
        Self::ScaleMap(error)
    }
}

/// Caller-provided scratch, each at least `width · height` elements (the
/// morphology lines at least `width`).
pub struct Buffers<'a> {
    /// The green mask, opened in place.
    pub mask: &'a mut [u8],
    /// Second mask for the opening.
    pub temp: &'a mut [u8],
    /// Distance transform, 1/5 px.
    pub distance: &'a mut [u16],
    /// Survivors (1) of the line removal, then the cluster labels.
    pub labels: &'a mut [u16],
    /// Morphology column counts, `width` entries.
    pub counts: &'a mut [u16],
    /// Morphology row copy, `width` bytes.
    pub row: &'a mut [u8],
    /// Union-find table of the labelling.
    pub parents: &'a mut [u16],
    /// Per label, the last column that reported it (scan bookkeeping), as
    /// long as `parents`.
    pub seen: &'a mut [u16],
    /// A green lookup table for the configured thresholds: one bit lookup
    /// per pixel instead of the HSV conversion (same result).
    pub green_lut: Option<GreenLut<&'a [u32]>>,
    /// Every colour's hue and saturation: thresholds the lookup table was
    /// not built for (an estimated field colour) are tested with one lookup
    /// per pixel instead of the HSV conversion (same result).
    pub hs_table: Option<HsTable<&'a [u16]>>,
    /// The camera's [`RayTable`]: refined cells of the line-width map look
    /// their rays up instead of undistorting them (the L map agrees within
    /// the undistortion tolerance).
    pub rays: Option<RayTable<&'a [Vec2]>>,
    /// In [`GreenMode::Auto`], smooths the estimate over a stream of frames
    /// (`pitchvision run`); without it each frame stands alone.
    pub field_colour: Option<&'a mut FieldColourTracker>,
}

/// The pipeline's stages, in order, as reported to a stage observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The scale grid: the first ground row (so the band of rows the pixel
    /// stages process) and the line-width map.
    ScaleGrid,
    /// RGB → HSV → thresholds.
    GreenFilter,
    /// Erode, then dilate.
    Opening,
    /// Two-pass chamfer distance.
    DistanceTransform,
    /// The survivor test against the line-width map.
    LineRemoval,
    /// 8-connected labelling of the survivors.
    Clusters,
    /// Boundary scan, projection, range filter, shadows and objects.
    BoundaryScan,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 7] = [
        Self::ScaleGrid,
        Self::GreenFilter,
        Self::Opening,
        Self::DistanceTransform,
        Self::LineRemoval,
        Self::Clusters,
        Self::BoundaryScan,
    ];

    /// A short snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::ScaleGrid => "scale_grid",
            Self::GreenFilter => "green_filter",
            Self::Opening => "opening",
            Self::DistanceTransform => "distance_transform",
            Self::LineRemoval => "line_removal",
            Self::Clusters => "clusters",
            Self::BoundaryScan => "boundary_scan",
        }
    }
}

/// Runs the whole pipeline on one frame. `grid` is the scale-grid workspace
/// that produces the line-width map. The stage images stay in `buffers`
/// afterwards (opened mask, distance, labels).
pub fn detect<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    out: &mut Obstacles<N, K>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    detect_observed(frame, geometry, config, grid, buffers, out, |_| {})
}

/// [`detect`], calling `stage_done` as each stage finishes (the host times
/// stages with it; the core has no clock). A frame the band cannot decide
/// runs again whole, so the green filter to the line removal are then
/// reported twice.
pub fn detect_observed<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    out: &mut Obstacles<N, K>,
    stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    detect_with(
        frame, geometry, config, grid, buffers, None, out, stage_done,
    )
}

/// The strip engine's part of [`detect_in_strips`]: one scratch per strip
/// (sized by [`strips::strip_scratch_bytes`] and
/// [`strips::strip_scratch_words`] for the strip height
/// `(height − band start) / strips`, at most the frame's height), and the
/// runner that runs the strips, one after the other or on threads.
pub struct Strips<'a, 's> {
    /// One scratch per strip.
    pub scratch: &'a mut [StripScratch<'s>],
    /// Runs the strips.
    pub runner: &'a mut dyn StripRunner,
}

/// [`detect_observed`] with the green filter, the opening and the distance
/// transform run in strips of rows ([`strips`]), which the runner may run at
/// the same time; the distance is saturated at [`strips::STRIP_BOUND`].
/// The result is [`detect`]'s: a frame whose line removal or boundary scan
/// would see the saturation (a line wider than the bound allows, or a
/// cluster's lowest pixel that far from green) runs again as [`detect`]
/// does. The three pixel stages are reported together, after the last
/// strip; the distance image in `buffers` is the saturated one.
#[allow(clippy::too_many_arguments)]
pub fn detect_in_strips<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    strips: Strips<'_, '_>,
    out: &mut Obstacles<N, K>,
    stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    detect_with(
        frame,
        geometry,
        config,
        grid,
        buffers,
        Some(strips),
        out,
        stage_done,
    )
}

#[allow(clippy::too_many_arguments)]
fn detect_with<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    mut strips: Option<Strips<'_, '_>>,
    out: &mut Obstacles<N, K>,
    mut stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    *out = Obstacles::default();
    if !config.is_valid() {
        return Err(ObstacleError::InvalidConfig);
    }
    let intrinsics = geometry.model().intrinsics();
    let (width, height) = (intrinsics.width, intrinsics.height);
    if frame.width() != width || frame.height() != height || frame.channels() != 3 {
        return Err(ObstacleError::FrameMismatch { width, height });
    }
    // Saturating: a size that does not fit `usize` (a 32-bit board) fails
    // the buffer check below instead of wrapping.
    let pixels = (width as usize).saturating_mul(height as usize);
    let Buffers {
        mask,
        temp,
        distance,
        labels,
        counts,
        row,
        parents,
        seen,
        green_lut,
        hs_table,
        rays,
        field_colour,
    } = buffers;
    let row_len = width as usize;
    let sizes = [
        (Buffer::Mask, mask.len(), pixels),
        (Buffer::Temp, temp.len(), pixels),
        (Buffer::Distance, distance.len(), pixels),
        (Buffer::Labels, labels.len(), pixels),
        (Buffer::Counts, counts.len(), row_len),
        (Buffer::Row, row.len(), row_len),
        (Buffer::Seen, seen.len(), parents.len()),
    ];
    if let Some(&(buffer, _, needed)) = sizes.iter().find(|(_, len, needed)| len < needed) {
        return Err(ObstacleError::BuffersTooSmall { buffer, needed });
    }
    let image = |e: ImageError| ObstacleError::Image(e);
    let mut labels = Image::new(&mut labels[..pixels], width, height).map_err(image)?;

    // 0. The scale grid: where the ground starts, and the line-width map.
    let grid_config = config.grid_config();
    grid.compute(geometry, width, height, MapTransform::IDENTITY, grid_config)?;
    stage_done(Stage::ScaleGrid);
    // The band of rows the pixel stages process (see `Band`): a guess from
    // the first ground row, proved by the line removal, else the whole frame.
    let first_band = Band::below(grid.first_ground_row(), height, config);
    let mut band = first_band;
    // The green filter's thresholds: configured, or estimated below the
    // horizon.
    let green = match config.green_mode {
        GreenMode::Fixed => FieldColour::fixed(config.thresholds),
        GreenMode::Auto => {
            let estimate = field_colour::estimate(
                frame,
                config.channel_order,
                grid.first_ground_row().unwrap_or(height),
                &config.thresholds,
            );
            match field_colour {
                Some(tracker) => tracker.update(estimate),
                None => estimate,
            }
        }
    };
    out.green = green;
    let test = SurvivorTest::new(config);
    // Each pass runs the pixel stages and the line removal; a pass in
    // strips that the saturation could have changed runs again serially.
    'passes: loop {
        loop {
            match strips.as_mut() {
                Some(strips) => {
                    let tables = (green_lut.as_ref(), hs_table.as_ref());
                    strip_pixel_stages(
                        frame,
                        config,
                        &green,
                        tables,
                        band,
                        &mut mask[..pixels],
                        &mut distance[..pixels],
                        strips,
                    )?;
                    stage_done(Stage::GreenFilter);
                    stage_done(Stage::Opening);
                    stage_done(Stage::DistanceTransform);
                }
                None => {
                    let buffers = PixelBuffers {
                        mask: &mut mask[..pixels],
                        temp: &mut temp[..pixels],
                        distance: &mut distance[..pixels],
                        counts: &mut *counts,
                        row: &mut *row,
                        green_lut: green_lut.as_ref(),
                        hs_table: hs_table.as_ref(),
                    };
                    pixel_stages(frame, config, &green, band, buffers, &mut stage_done)?;
                }
            }
            // In strips, every dead threshold must lie below the saturation.
            let saturation = strips.as_ref().map(|_| strips::STRIP_BOUND as u32);
            // 4. Line removal: the survivor test against the line-width map span
            // by span, into the label buffer (survivors 1, the rest 0). Plain
            // spans are never stored: the test needs only two distance
            // thresholds per span.
            let distance = Image::new(&distance[..pixels], width, height).map_err(image)?;
            let mut proved = true;
            // A cell with no distance above 0 (all green, most of the field)
            // has no survivors whatever L: it is written without its L.
            let take_green_cell = |labels: &mut Image<&mut [u16], u16>,
                                   columns: core::ops::Range<u32>,
                                   rows: core::ops::Range<u32>| {
                take_green_cell(&distance, labels, 0, columns, rows)
            };
            grid.visit_line_width(
                &mut labels,
                rays.as_ref(),
                take_green_cell,
                |span, y, x_start, line| {
                    let x_start = x_start as usize;
                    let Some(distances) = distance.row(y).get(x_start..x_start + span.len()) else {
                        span.fill(0);
                        return;
                    };
                    let largest_dead = test.apply(span, distances, line);
                    proved &= band.decides(y, largest_dead)
                        & saturation.is_none_or(|bound| largest_dead.is_none_or(|d| d < bound));
                },
            )?;
            stage_done(Stage::LineRemoval);
            if proved || (band == Band::WHOLE_FRAME && strips.is_none()) {
                break;
            }
            if strips.is_some() {
                log::debug!("obstacles: a line too wide for the strips; again serially");
                strips = None;
                band = first_band;
                continue;
            }
            log::debug!(
                "obstacles: a line too wide for the band from row {}; again on the whole frame",
                band.distance_start
            );
            band = Band::WHOLE_FRAME;
        }
        out.band_start_row = band.distance_start;
        let distance = Image::new(&distance[..pixels], width, height).map_err(image)?;
        let labelling = label_clusters(&mut labels, parents).map_err(
            |ClusterError::TooManyLabels { capacity }| ObstacleError::TooManyClusters { capacity },
        )?;
        out.clusters = labelling.clusters;
        stage_done(Stage::Clusters);
        // 5 + 6. Boundary scan, foot compensation, projection, range filter.
        let saturated = scan_boundaries(
            &labels,
            labelling.rows,
            &distance,
            strips.as_ref().map(|_| strips::STRIP_BOUND),
            geometry,
            config,
            seen,
            out,
        );
        if saturated {
            // A cluster's lowest pixel as far from green as the saturation:
            // its foot walk needs the true distance.
            log::debug!("obstacles: a foot beyond the strips' saturation; again serially");
            strips = None;
            band = first_band;
            *out = Obstacles::default();
            out.green = green;
            continue 'passes;
        }
        objects::find_objects(config, seen, out);
        stage_done(Stage::BoundaryScan);
        return Ok(());
    }
}

/// Stage 1 on some rows of the frame. The lookup table serves the
/// thresholds it was built for; estimated ones that differ take the
/// hue–saturation table, else the direct conversion (all three give the
/// same mask).
fn green_filter<CF: AsRef<[u8]>, CM: AsRef<[u8]> + AsMut<[u8]>>(
    frame: &Image<CF, u8>,
    config: &ObstacleConfig,
    green: &FieldColour,
    green_lut: Option<&GreenLut<&[u32]>>,
    hs_table: Option<&HsTable<&[u16]>>,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError> {
    let thresholds = green.thresholds;
    match (green_lut, hs_table) {
        (Some(lut), _) if *lut.thresholds() == thresholds => {
            hsv::green_mask_lut(frame, lut, config.channel_order, mask)
        }
        (Some(_), _) if green.source == GreenSource::Fixed => {
            return Err(ObstacleError::LutMismatch)
        }
        (_, Some(table)) => {
            hsv::green_mask_hs(frame, table, &thresholds, config.channel_order, mask)
        }
        _ => hsv::green_mask(frame, &thresholds, config.channel_order, mask),
    }
    .map_err(ObstacleError::GreenMask)
}

/// Stage 2 on a mask: the configured opening, with `temp` as its second mask.
fn opening<CM, CT>(
    config: &ObstacleConfig,
    mask: &mut Image<CM, u8>,
    temp: &mut Image<CT, u8>,
    scratch: MorphologyScratch<'_>,
) -> Result<(), ObstacleError>
where
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CT: AsRef<[u8]> + AsMut<[u8]>,
{
    morphology::open(
        mask,
        temp,
        config.opening_element,
        config.opening_radius,
        GREEN,
        scratch,
    )
    .map_err(ObstacleError::Morphology)
}

/// The green filter's tables: the lookup table and the hue–saturation table.
type GreenTables<'t> = (
    Option<&'t GreenLut<&'t [u32]>>,
    Option<&'t HsTable<&'t [u16]>>,
);

/// Stages 1 to 3 of one strip ([`strips`]): the green filter and the
/// opening over the strip's rows and the reach of its guards, the distance
/// transform saturated at [`strips::STRIP_BOUND`] over its distance rows and
/// their guard, clipped where the band's whole-frame stages start, so that
/// its rows equal those of [`pixel_stages`] (the distance saturated).
fn strip_stages<CF: AsRef<[u8]>>(
    frame: &Image<CF, u8>,
    config: &ObstacleConfig,
    green: &FieldColour,
    tables: GreenTables<'_>,
    band: Band,
    task: &mut StripTask<'_, '_>,
) -> Result<(), ObstacleError> {
    let (width, height) = (frame.width(), frame.height());
    let image = |e: ImageError| ObstacleError::Image(e);
    let guard = strips::guard_rows(strips::STRIP_BOUND);
    let reach = 2 * config.opening_radius;
    let rows = task.rows.clone();
    let distance_rows = task.distance_rows.clone();
    // Distance window: the distance rows and their guard, from the band's
    // distance start. Opened rows: those and the strip's own rows. Mask
    // rows: those and the opening's reach, from the band's mask start.
    let (window_start, window_end) = if distance_rows.is_empty() {
        (rows.start, rows.start)
    } else {
        (
            distance_rows
                .start
                .saturating_sub(guard)
                .max(band.distance_start),
            distance_rows.end.saturating_add(guard).min(height),
        )
    };
    let opened_start = rows.start.min(window_start);
    let opened_end = rows.end.max(window_end);
    let mask_start = opened_start.saturating_sub(reach).max(band.mask_start);
    let mask_end = opened_end.saturating_add(reach).min(height);
    let mask_rows = mask_end - mask_start;
    let needed = width as usize * mask_rows as usize;
    let StripScratch {
        mask,
        temp,
        distance,
        counts,
        row,
    } = &mut *task.scratch;
    let (Some(mask), Some(temp)) = (mask.get_mut(..needed), temp.get_mut(..needed)) else {
        return Err(ObstacleError::BuffersTooSmall {
            buffer: Buffer::StripMask,
            needed,
        });
    };
    let source = frame
        .row_range(mask_start..mask_end)
        .ok_or(ObstacleError::FrameMismatch { width, height })?;
    let mut window = Image::new(&mut *mask, width, mask_rows).map_err(image)?;
    green_filter(&source, config, green, tables.0, tables.1, &mut window)?;
    if config.opening_radius > 0 {
        let mut temp = Image::new(temp, width, mask_rows).map_err(image)?;
        opening(
            config,
            &mut window,
            &mut temp,
            MorphologyScratch { counts, row },
        )?;
    }
    let row_bytes = width as usize;
    for (y, out) in rows.clone().zip(task.mask.chunks_exact_mut(row_bytes)) {
        out.copy_from_slice(window.row(y - mask_start));
    }
    if distance_rows.is_empty() {
        return Ok(());
    }
    let opened = window
        .row_range(window_start - mask_start..window_end - mask_start)
        .ok_or(ObstacleError::FrameMismatch { width, height })?;
    let local = distance_rows.start - window_start..distance_rows.end - window_start;
    let mut out = Image::new(&mut *task.distance, width, local.end - local.start).map_err(image)?;
    strips::bounded_distance(&opened, local, strips::STRIP_BOUND, distance, &mut out)
        .map_err(ObstacleError::Strip)
}

/// Stages 1 to 3 over the band in strips ([`strip_stages`]), run by the
/// caller's [`StripRunner`]: the band's rows split into one strip per
/// scratch (at most [`strips::MAX_STRIPS`]).
#[allow(clippy::too_many_arguments)]
fn strip_pixel_stages<CF: AsRef<[u8]> + Sync>(
    frame: &Image<CF, u8>,
    config: &ObstacleConfig,
    green: &FieldColour,
    tables: GreenTables<'_>,
    band: Band,
    mask: &mut [u8],
    distance: &mut [u16],
    strips: &mut Strips<'_, '_>,
) -> Result<(), ObstacleError> {
    let (width, height) = (frame.width(), frame.height());
    let row_len = width as usize;
    let pixels = mask.len().min(distance.len());
    let row_start = |y: u32| (y as usize * row_len).min(pixels);
    let (mask_above, mut mask_rest) = mask.split_at_mut(row_start(band.mask_start));
    mask_above.fill(hsv::NOT_GREEN);
    let (distance_above, mut distance_rest) = distance.split_at_mut(row_start(band.distance_start));
    distance_above.fill(u16::MAX);
    if band.mask_start >= height {
        return Ok(());
    }
    // Every band row must belong to a strip: no scratch, no strips.
    if strips.scratch.is_empty() {
        return Err(ObstacleError::NoStrips);
    }
    let count = strips.scratch.len().min(strips::MAX_STRIPS) as u32;
    let per_strip = (height - band.mask_start).div_ceil(count);
    let mut tasks: heapless::Vec<StripTask<'_, '_>, { strips::MAX_STRIPS }> = heapless::Vec::new();
    for (k, scratch) in (0..count).zip(strips.scratch.iter_mut()) {
        let start = band.mask_start + k * per_strip;
        if start >= height {
            break;
        }
        let end = (start + per_strip).min(height);
        let distance_start = start.max(band.distance_start).min(end);
        let mask_len = ((end - start) as usize * row_len).min(mask_rest.len());
        let (mask, rest) = core::mem::take(&mut mask_rest).split_at_mut(mask_len);
        mask_rest = rest;
        let distance_len = ((end - distance_start) as usize * row_len).min(distance_rest.len());
        let (distance, rest) = core::mem::take(&mut distance_rest).split_at_mut(distance_len);
        distance_rest = rest;
        let task = StripTask {
            rows: start..end,
            distance_rows: distance_start..end,
            mask,
            distance,
            scratch,
        };
        // At most `MAX_STRIPS` tasks (`count`): never full.
        let _ = tasks.push(task);
    }
    let job = |task: &mut StripTask<'_, '_>| strip_stages(frame, config, green, tables, band, task);
    strips.runner.run(&mut tasks, &job)
}

/// The buffers of the pixel stages, each `width · height` (the morphology
/// lines `width`).
struct PixelBuffers<'a, 'l> {
    mask: &'a mut [u8],
    temp: &'a mut [u8],
    distance: &'a mut [u16],
    counts: &'a mut [u16],
    row: &'a mut [u8],
    green_lut: Option<&'a GreenLut<&'l [u32]>>,
    hs_table: Option<&'a HsTable<&'l [u16]>>,
}

/// Stages 1 to 3 over the band: green filter, opening, distance transform.
/// Above the band the mask is [`hsv::NOT_GREEN`] and the distance
/// `u16::MAX` (not computed).
fn pixel_stages<CF: AsRef<[u8]>>(
    frame: &Image<CF, u8>,
    config: &ObstacleConfig,
    green: &FieldColour,
    band: Band,
    buffers: PixelBuffers<'_, '_>,
    stage_done: &mut impl FnMut(Stage),
) -> Result<(), ObstacleError> {
    let PixelBuffers {
        mask,
        temp,
        distance,
        counts,
        row,
        green_lut,
        hs_table,
    } = buffers;
    let (width, height) = (frame.width(), frame.height());
    let image = |e: ImageError| ObstacleError::Image(e);
    let pixels = mask.len().min(distance.len());
    let row_start = |y: u32| (y as usize * width as usize).min(pixels);
    let (mask_above, mask) = mask.split_at_mut(row_start(band.mask_start));
    mask_above.fill(hsv::NOT_GREEN);
    let (distance_above, distance) = distance.split_at_mut(row_start(band.distance_start));
    distance_above.fill(u16::MAX);
    let Some(frame) = frame.rows_from(band.mask_start) else {
        // No ground in the frame: nothing to process.
        stage_done(Stage::GreenFilter);
        stage_done(Stage::Opening);
        stage_done(Stage::DistanceTransform);
        return Ok(());
    };
    let rows = frame.height();
    let mut mask = Image::new(mask, width, rows).map_err(image)?;
    // 1. Green filter.
    green_filter(&frame, config, green, green_lut, hs_table, &mut mask)?;
    stage_done(Stage::GreenFilter);
    // 2. Opening.
    if config.opening_radius > 0 {
        let band_pixels = mask.as_slice().len();
        let temp = temp
            .get_mut(..band_pixels)
            .ok_or(ObstacleError::BuffersTooSmall {
                buffer: Buffer::Temp,
                needed: band_pixels,
            })?;
        let mut temp = Image::new(temp, width, rows).map_err(image)?;
        opening(
            config,
            &mut mask,
            &mut temp,
            MorphologyScratch { counts, row },
        )?;
    }
    stage_done(Stage::Opening);
    // 3. Distance transform, from the band's distance start.
    let opened = mask.as_slice();
    let offset = (band.distance_start - band.mask_start) as usize * width as usize;
    if let Some(opened) = opened.get(offset..).filter(|rest| !rest.is_empty()) {
        let rows = height - band.distance_start;
        let opened = Image::new(opened, width, rows).map_err(image)?;
        let mut distance = Image::new(distance, width, rows).map_err(image)?;
        distance_transform(&opened, &mut distance).map_err(ObstacleError::Distance)?;
    }
    stage_done(Stage::DistanceTransform);
    Ok(())
}
