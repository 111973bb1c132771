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
//! 4. line removal: a non-green pixel survives when its distance exceeds
//!    `√2 · L/2 + margin` (√2 for line crossings), where `L` is the
//!    line-width map of the geometry core, so
//!    field lines of any orientation and distance vanish while thicker things
//!    stay; pixels above the horizon never survive. L is not stored: the
//!    test runs span by span on the grid's expansion
//!    ([`ScaleGrid::visit_line_width`]), where L is linear along a span
//!    two distance thresholds decide every pixel, and grid cells with no
//!    distance above 0 are written without their L;
//! 5. [`clusters`]: 8-connected clusters of the survivors, and for each
//!    cluster its lowest pixel in each scanned column, moved down through
//!    non-green pixels to the object's real boundary (the survivors lie
//!    `L/2 + margin` inside it);
//! 6. the obstacle filter: those foot points projected to the ground, kept
//!    within range, with a polar free-space summary.
//!
//! [`ObstacleWorkspace`] owns every buffer in static storage sized by const
//! generics (a microcontroller puts it in a `static`); [`detect`] runs the
//! same code on caller-provided slices of any size ([`Buffers`]). Nothing
//! allocates, and no input panics.

pub mod clusters;
pub mod distance;
pub mod hsv;
pub mod morphology;

use glam::Vec2;

use crate::coords::{Ground, Pixel, Point2};
use crate::image::{Image, ImageError};
use crate::projection::CameraGeometry;
use crate::scale_map::{
    Evaluation, GridMaps, LineWidthRow, MapTransform, RayTable, ScaleGrid, ScaleGridConfig,
    ScaleMapError, GRID_STRIDE_PX, NO_GROUND_LINE_WIDTH,
};
use clusters::{label_clusters, ClusterError};
use distance::{distance_transform, UNITS_PER_PX};
use hsv::{ChannelOrder, GreenLut, GreenThresholds, GREEN};
use morphology::{Element, MorphologyScratch};

/// Refinement tolerance of the detector's line-width map: 3 % of L, a
/// fraction of a pixel for any line closer than about 20 px wide, well inside
/// the default margin of 1.5 px. The grid is refined for L alone
/// ([`GridMaps::LineWidth`]): S is not used here.
pub const LINE_WIDTH_TOLERANCE: f32 = 0.03;

/// Absolute error of L the detector's grid accepts: 1/16 px, next to the
/// 1.5 px default margin (near the horizon, where L tends to 0, 3 % alone
/// would split cells down to single pixels).
pub const LINE_WIDTH_FLOOR_PX: f32 = 1.0 / 16.0;

/// Settings of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleConfig {
    /// What counts as green.
    pub thresholds: GreenThresholds,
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
    /// The first row the distance transform covered: the scale grid's first
    /// ground row less [`BAND_GUARD_ROWS`], or 0 where the frame ran whole.
    /// Above it the stage buffers hold no result (mask not green, distance
    /// `u16::MAX`, no survivors); the height of the frame when no pixel sees
    /// the ground.
    pub band_start_row: u32,
}

impl<const N: usize, const K: usize> Obstacles<N, K> {
    /// No obstacles yet (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self {
            points: heapless::Vec::new(),
            dropped_points: 0,
            free_space: FreeSpace::clear(),
            clusters: 0,
            band_start_row: 0,
        }
    }
}

impl<const N: usize, const K: usize> Default for Obstacles<N, K> {
    fn default() -> Self {
        Self::new()
    }
}

/// Why a frame could not be processed.
#[derive(Clone, Copy, Debug, PartialEq)]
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
        /// Pixels needed.
        pixels: usize,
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
            Self::BuffersTooSmall { pixels } => write!(f, "scratch buffers need {pixels} pixels"),
            Self::InvalidConfig => write!(f, "invalid obstacle detector settings"),
            Self::LutMismatch => write!(f, "the green lookup table was built for other thresholds"),
            Self::ScaleMap(error) => write!(f, "line-width map: {error}"),
            Self::TooManyClusters { capacity } => {
                write!(
                    f,
                    "more than {capacity} provisional clusters: raise the label table"
                )
            }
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
    /// The camera's [`RayTable`]: refined cells of the line-width map look
    /// their rays up instead of undistorting them (the L map agrees within
    /// the undistortion tolerance).
    pub rays: Option<RayTable<&'a [Vec2]>>,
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
    /// Boundary scan, projection and range filter.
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
    CF: AsRef<[u8]>,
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
    mut stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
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
    let pixels = width as usize * height as usize;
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
        rays,
    } = buffers;
    let too_small = mask.len() < pixels
        || temp.len() < pixels
        || distance.len() < pixels
        || labels.len() < pixels
        || counts.len() < width as usize
        || row.len() < width as usize
        || seen.len() < parents.len();
    if too_small {
        return Err(ObstacleError::BuffersTooSmall { pixels });
    }
    let image = |e: ImageError| ObstacleError::Image(e);
    let mut labels = Image::new(&mut labels[..pixels], width, height).map_err(image)?;

    // 0. The scale grid: where the ground starts, and the line-width map.
    let grid_config = config.grid_config();
    grid.compute(geometry, width, height, MapTransform::IDENTITY, grid_config)?;
    stage_done(Stage::ScaleGrid);
    // The band of rows the pixel stages process (see `Band`): a guess from
    // the first ground row, proved by the line removal, else the whole frame.
    let mut band = Band::below(grid.first_ground_row(), height, config);
    let test = SurvivorTest::new(config);
    loop {
        let buffers = PixelBuffers {
            mask: &mut mask[..pixels],
            temp: &mut temp[..pixels],
            distance: &mut distance[..pixels],
            counts: &mut *counts,
            row: &mut *row,
            green_lut: green_lut.as_ref(),
        };
        pixel_stages(frame, config, band, buffers, &mut stage_done)?;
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
            let columns = columns.start as usize..columns.end as usize;
            let green = |y: u32| {
                distance
                    .row(y)
                    .get(columns.clone())
                    .is_some_and(|row| fold_or(row) == 0)
            };
            if !rows.clone().all(green) {
                return false;
            }
            for y in rows {
                if let Some(row) = labels.row_mut(y).get_mut(columns.clone()) {
                    fill_zero(row);
                }
            }
            true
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
                proved &= band.decides(y, test.apply(span, distances, line));
            },
        )?;
        stage_done(Stage::LineRemoval);
        if proved || band == Band::WHOLE_FRAME {
            break;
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
    scan_boundaries(
        &labels,
        labelling.rows,
        &distance,
        geometry,
        config,
        seen,
        out,
    );
    stage_done(Stage::BoundaryScan);
    Ok(())
}

/// Rows of the guard band above the first ground row that the distance
/// transform covers: a source of green up to this far above the ground still
/// counts. Any number gives exact survivors (the line removal proves the band
/// or the frame is run whole); 16 rows hold on every fixture and pose.
pub const BAND_GUARD_ROWS: u32 = 16;

/// The rows the pixel stages process. Pixels above the horizon never
/// survive, so the green filter, the opening and the distance transform run
/// from a little above the scale grid's first ground row down:
/// `distance_start` is that row less [`BAND_GUARD_ROWS`], `mask_start` lies
/// another opening reach (2 × radius) above it, so the opened mask is the
/// whole frame's from `distance_start` on.
///
/// Within the band a distance is the one to the nearest green pixel in the
/// band. It equals the whole frame's wherever the nearest green lies in the
/// band, and is larger otherwise; then the whole frame's distance is at least
/// 5 units per row between the pixel and the band's first row (every chamfer
/// step costs at least 5 a row). So a pixel's survival is the whole frame's
/// when its dead threshold (the largest distance that does not survive) is
/// below that: [`Band::decides`]. The line removal checks it span by span;
/// where it fails, the frame runs again whole. Survivors, clusters and
/// obstacles are therefore exactly those of the whole frame (the boundary
/// scan's foot walk is bounded by the band's distance, which can only be
/// longer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Band {
    mask_start: u32,
    distance_start: u32,
}

impl Band {
    const WHOLE_FRAME: Band = Band {
        mask_start: 0,
        distance_start: 0,
    };

    /// The band for a first ground row (`None`: no ground, no rows).
    fn below(first_ground_row: Option<u32>, height: u32, config: &ObstacleConfig) -> Self {
        let distance_start = first_ground_row.map_or(height, |row| {
            row.min(height).saturating_sub(BAND_GUARD_ROWS)
        });
        Band {
            mask_start: distance_start.saturating_sub(2 * config.opening_radius),
            distance_start,
        }
    }

    /// Whether a span of row `y` whose largest dead distance is
    /// `largest_dead` (`None`: no ground) is decided as on the whole frame.
    fn decides(&self, y: u32, largest_dead: Option<u32>) -> bool {
        let Some(largest_dead) = largest_dead else {
            return true;
        };
        self.distance_start == 0
            || (y >= self.distance_start
                && largest_dead < (UNITS_PER_PX as u32).saturating_mul(y + 1 - self.distance_start))
    }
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
}

/// Stages 1 to 3 over the band: green filter, opening, distance transform.
/// Above the band the mask is [`hsv::NOT_GREEN`] and the distance
/// `u16::MAX` (not computed).
fn pixel_stages<CF: AsRef<[u8]>>(
    frame: &Image<CF, u8>,
    config: &ObstacleConfig,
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
    let thresholds = config.thresholds;
    match green_lut {
        Some(lut) if *lut.thresholds() == thresholds => {
            hsv::green_mask_lut(&frame, lut, config.channel_order, &mut mask)
        }
        Some(_) => return Err(ObstacleError::LutMismatch),
        None => hsv::green_mask(&frame, &thresholds, config.channel_order, &mut mask),
    }
    stage_done(Stage::GreenFilter);
    // 2. Opening.
    if config.opening_radius > 0 {
        let band_pixels = mask.as_slice().len();
        let temp = temp
            .get_mut(..band_pixels)
            .ok_or(ObstacleError::BuffersTooSmall {
                pixels: band_pixels,
            })?;
        let mut temp = Image::new(temp, width, rows).map_err(image)?;
        let scratch = MorphologyScratch { counts, row };
        // Sizes were checked by the caller, so this cannot fail.
        let _ = morphology::open(
            &mut mask,
            &mut temp,
            config.opening_element,
            config.opening_radius,
            GREEN,
            scratch,
        );
    }
    stage_done(Stage::Opening);
    // 3. Distance transform, from the band's distance start.
    let opened = mask.as_slice();
    let offset = (band.distance_start - band.mask_start) as usize * width as usize;
    if let Some(opened) = opened.get(offset..).filter(|rest| !rest.is_empty()) {
        let rows = height - band.distance_start;
        let opened = Image::new(opened, width, rows).map_err(image)?;
        let mut distance = Image::new(distance, width, rows).map_err(image)?;
        let _ = distance_transform(&opened, &mut distance);
    }
    stage_done(Stage::DistanceTransform);
    Ok(())
}

/// The bitwise or of a row piece: 0 when all of it is 0. Most pieces are one
/// grid cell wide, where the compiler knows the length.
#[inline(always)]
fn fold_or(values: &[u16]) -> u16 {
    match <&[u16; GRID_STRIDE_PX as usize]>::try_from(values) {
        Ok(cell_wide) => cell_wide.iter().fold(0, |any, &v| any | v),
        Err(_) => values.iter().fold(0, |any, &v| any | v),
    }
}

/// Zeroes a row piece ([`fold_or`]'s fast length too).
#[inline(always)]
fn fill_zero(values: &mut [u16]) {
    match <&mut [u16; GRID_STRIDE_PX as usize]>::try_from(&mut *values) {
        Ok(cell_wide) => *cell_wide = [0; GRID_STRIDE_PX as usize],
        Err(_) => values.fill(0),
    }
}

/// The line-removal test: a pixel survives when `d / 5 px > factor · L / 2 +
/// margin`, with `d` in 1/5 px and `L` in Q10.6 px. In integers (factor in
/// Q8, margin in Q6): `128 · 256 · d > 5 · (factor · L + 512 · margin)`, all
/// within `u32`.
struct SurvivorTest {
    factor_q8: u32,
    margin_q6: u32,
}

impl SurvivorTest {
    fn new(config: &ObstacleConfig) -> Self {
        Self {
            factor_q8: (config.junction_factor * 256.0) as u32,
            margin_q6: (config.line_margin_px * 64.0) as u32,
        }
    }

    /// The right-hand side for a line width `L` (Q10.6, below the sentinel).
    fn bound(&self, line_width_q6: u16) -> u32 {
        UNITS_PER_PX as u32 * (self.factor_q8 * line_width_q6 as u32 + 512 * self.margin_q6)
    }

    fn survives(&self, distance: u16, line_width_q6: u16) -> bool {
        (line_width_q6 != NO_GROUND_LINE_WIDTH)
            & (128 * 256 * distance as u32 > self.bound(line_width_q6))
    }

    /// Writes 1 for the survivors of one span, 0 for the rest; returns the
    /// largest distance in the span that does not survive (`None`: the span
    /// sees no ground or is all green), which [`Band::decides`] needs.
    #[inline(always)]
    fn apply(&self, span: &mut [u16], distances: &[u16], line: LineWidthRow) -> Option<u32> {
        // An all-green span has no survivors, whatever L, and its distances
        // are exact in any band: nothing to prove.
        if fold_or(distances) == 0 {
            fill_zero(span);
            return None;
        }
        match line {
            LineWidthRow::Sky => {
                span.fill(0);
                None
            }
            LineWidthRow::Stored => {
                let widest = span
                    .iter()
                    .copied()
                    .filter(|&value| value != NO_GROUND_LINE_WIDTH)
                    .max();
                // Branch-free, so it vectorises.
                for (value, &d) in span.iter_mut().zip(distances) {
                    *value = self.survives(d, *value) as u16;
                }
                widest.map(|widest| self.bound(widest) / (128 * 256))
            }
            LineWidthRow::Linear(row) => {
                // L is monotonic along the span: every distance above the
                // bound of the widest L survives, none at or below the bound of
                // the narrowest; only distances in between need L itself.
                // Both thresholds are below 2¹⁴ (the bound is below 2²⁹), so
                // the comparisons run on u16 lanes.
                let (narrowest, widest) = row.bounds(span.len() as u32);
                let dead_up_to = (self.bound(narrowest) / (128 * 256)) as u16;
                let largest_dead = self.bound(widest) / (128 * 256);
                let sure_from = (largest_dead + 1) as u16;
                for (value, &d) in span.iter_mut().zip(distances) {
                    *value = (d >= sure_from) as u16;
                }
                let undecided = |d: u16| (d > dead_up_to) & (d < sure_from);
                if distances.iter().fold(false, |any, &d| any | undecided(d)) {
                    for (j, (value, &d)) in span.iter_mut().zip(distances).enumerate() {
                        if undecided(d) {
                            *value = self.survives(d, row.value(j as u32)) as u16;
                        }
                    }
                }
                Some(largest_dead)
            }
        }
    }
}

/// Scanned columns a group of the boundary scan reads side by side.
const SCAN_LANES: usize = 8;

/// New clusters a column of a group may meet before the group is scanned
/// column by column instead.
const SCAN_LANE_EVENTS: usize = 16;

/// The clusters one column of a group met: `(row, label)` of each one's
/// lowest pixel, bottom to top.
type LaneEvents = heapless::Vec<(u32, u16), SCAN_LANE_EVENTS>;

/// For each scanned column, bottom to top, the lowest pixel of each cluster;
/// moved down through non-green pixels to the object's boundary, projected,
/// and kept within range. Points come out column by column, each column
/// bottom to top.
///
/// Adjacent columns go in groups of [`SCAN_LANES`], read a row of the group
/// at a time: a row whose labels all equal the row below's, the common case
/// inside clusters and on the field, costs one comparison. Each lane notes
/// the clusters it meets, bottom to top; the points are then made lane by
/// lane, so the order is the column-by-column order. A group with a column that meets more than [`SCAN_LANE_EVENTS`]
/// clusters, the last columns that make no whole group, and every column
/// when `column_step` > 1 are scanned a column at a time (`seen` marks the
/// clusters a column has met).
fn scan_boundaries<CL, CD, const N: usize, const K: usize>(
    labels: &Image<CL, u16>,
    rows: core::ops::Range<u32>,
    distance: &Image<CD, u16>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    seen: &mut [u16],
    out: &mut Obstacles<N, K>,
) where
    CL: AsRef<[u16]>,
    CD: AsRef<[u16]>,
{
    let (width, height) = (labels.width(), labels.height());
    seen.fill(0);
    // Outside `rows` every label is 0.
    let (stride, data) = (labels.stride(), labels.as_slice());
    let rows = rows.start..rows.end.min(height);
    let step = config.column_step.max(1);
    let scanned = width.div_ceil(step);
    let foot = FootWalk {
        distance,
        geometry,
        max_range_m: config.max_range_m,
        height,
    };
    // Groups read adjacent columns: with a column step, one column at a time.
    let whole_groups = if step == 1 {
        scanned / SCAN_LANES as u32
    } else {
        0
    };
    for group in 0..whole_groups {
        let first = group * SCAN_LANES as u32;
        let lane_x = |lane: usize| first + lane as u32;
        match group_events(data, stride, rows.clone(), first) {
            Some(lanes) => {
                for (lane, events) in lanes.iter().enumerate() {
                    for &(y, label) in events {
                        foot.add_point(lane_x(lane), y, label, out);
                    }
                }
            }
            None => {
                for lane in 0..SCAN_LANES {
                    scan_column(data, stride, rows.clone(), lane_x(lane), seen, &foot, out);
                }
            }
        }
    }
    for column in whole_groups * SCAN_LANES as u32..scanned {
        scan_column(data, stride, rows.clone(), column * step, seen, &foot, out);
    }
}

/// The clusters each column of a group meets, bottom to top, as `(row,
/// label)` of their lowest pixel; `None` when a column meets more than
/// [`SCAN_LANE_EVENTS`] (or the group leaves the buffer).
fn group_events(
    data: &[u16],
    stride: usize,
    rows: core::ops::Range<u32>,
    first: u32,
) -> Option<[LaneEvents; SCAN_LANES]> {
    let mut lanes: [LaneEvents; SCAN_LANES] = core::array::from_fn(|_| heapless::Vec::new());
    // Below the scanned rows every label is 0.
    let mut below: &[u16; SCAN_LANES] = &[0; SCAN_LANES];
    for y in rows.rev() {
        let start = y as usize * stride + first as usize;
        let row: &[u16; SCAN_LANES] = data.get(start..start + SCAN_LANES)?.try_into().ok()?;
        if row != below {
            for ((events, &label), &under) in lanes.iter_mut().zip(row).zip(below) {
                if label != under && label != 0 && events.iter().all(|&(_, met)| met != label) {
                    events.push((y, label)).ok()?;
                }
            }
        }
        below = row;
    }
    Some(lanes)
}

/// One column bottom to top: the lowest pixel of each cluster it meets.
fn scan_column<CD: AsRef<[u16]>, const N: usize, const K: usize>(
    data: &[u16],
    stride: usize,
    rows: core::ops::Range<u32>,
    x: u32,
    seen: &mut [u16],
    foot: &FootWalk<'_, CD>,
    out: &mut Obstacles<N, K>,
) {
    // Columns are remembered as x + 1 (0 = never), modulo 2¹⁶.
    let column_mark = (x as u16).wrapping_add(1);
    let column = data.get(x as usize..).unwrap_or_default();
    let label_at = |y: u32| column.get(y as usize * stride).copied().unwrap_or(0);
    let mut below = 0;
    for y in rows.rev() {
        let label = label_at(y);
        let same_as_below = label == below;
        below = label;
        if label == 0 || same_as_below {
            continue;
        }
        let Some(mark) = seen.get_mut(label as usize) else {
            continue;
        };
        if *mark == column_mark {
            continue;
        }
        *mark = column_mark;
        foot.add_point(x, y, label, out);
    }
}

/// From a cluster's lowest pixel in a column to an obstacle point.
struct FootWalk<'a, CD> {
    distance: &'a Image<CD, u16>,
    geometry: &'a CameraGeometry,
    max_range_m: f32,
    height: u32,
}

impl<CD: AsRef<[u16]>> FootWalk<'_, CD> {
    /// Walks down from survivor `(x, y)` of cluster `label` to the object's
    /// boundary, projects it, and adds the point if it lies within range.
    fn add_point<const N: usize, const K: usize>(
        &self,
        x: u32,
        y: u32,
        label: u16,
        out: &mut Obstacles<N, K>,
    ) {
        let distance_at = |x: u32, y: u32| self.distance.get(x, y).copied().unwrap_or(0);
        // The survivor lies about its distance to the nearest green inside
        // the object; walk down (at most twice that, plus 2 px) to green.
        let walk_limit = 2 * (distance_at(x, y) / UNITS_PER_PX) as u32 + 2;
        let mut foot = y as f32;
        for step in 1..=walk_limit {
            let below = y + step;
            if below >= self.height {
                break;
            }
            if distance_at(x, below) == 0 {
                // The boundary lies between the last non-green pixel and the green one.
                foot = below as f32 - 0.5;
                break;
            }
            foot = below as f32;
        }
        let pixel = Point2::new(x as f32, foot);
        let Ok(ground) = self.geometry.pixel_to_ground(pixel) else {
            return;
        };
        let distance_m = libm::hypotf(ground.x(), ground.y());
        if distance_m > self.max_range_m {
            return;
        }
        let bearing_rad = libm::atan2f(ground.y(), ground.x());
        out.free_space.add(bearing_rad, distance_m);
        let point = ObstaclePoint {
            pixel,
            ground: Point2::new(ground.x(), ground.y()),
            distance_m,
            bearing_rad,
            cluster: label,
        };
        if out.points.push(point).is_err() {
            out.dropped_points += 1;
        }
    }
}

/// Owns every pixel buffer of the detector in static storage: `PIXELS` ≥
/// width · height, `WIDTH` ≥ width, `LABELS` provisional clusters.
/// [`Workspace320x240`] is the co-processor's size. It is all zeros when new,
/// so a `static` of it lands in `.bss`; the scale grid is passed separately
/// (its empty state is not all zeros).
pub struct ObstacleWorkspace<const PIXELS: usize, const WIDTH: usize, const LABELS: usize> {
    mask: [u8; PIXELS],
    temp: [u8; PIXELS],
    distance: [u16; PIXELS],
    labels: [u16; PIXELS],
    counts: [u16; WIDTH],
    row: [u8; WIDTH],
    parents: [u16; LABELS],
    seen: [u16; LABELS],
}

/// The workspace for 320×240 frames.
pub type Workspace320x240 = ObstacleWorkspace<{ 320 * 240 }, 320, 2048>;

/// The scale grid for 320×240 frames.
pub type Grid320x240 = ScaleGrid<{ ScaleGrid::<1>::nodes_needed(320, 240) }>;

impl<const PIXELS: usize, const WIDTH: usize, const LABELS: usize> Default
    for ObstacleWorkspace<PIXELS, WIDTH, LABELS>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<const PIXELS: usize, const WIDTH: usize, const LABELS: usize>
    ObstacleWorkspace<PIXELS, WIDTH, LABELS>
{
    /// A zeroed workspace (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self {
            mask: [0; PIXELS],
            temp: [0; PIXELS],
            distance: [0; PIXELS],
            labels: [0; PIXELS],
            counts: [0; WIDTH],
            row: [0; WIDTH],
            parents: [0; LABELS],
            seen: [0; LABELS],
        }
    }

    /// Runs [`detect`] on this workspace's buffers.
    pub fn detect<CF: AsRef<[u8]>, const NODES: usize, const N: usize, const K: usize>(
        &mut self,
        grid: &mut ScaleGrid<NODES>,
        frame: &Image<CF, u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        out: &mut Obstacles<N, K>,
    ) -> Result<(), ObstacleError> {
        let buffers = Buffers {
            mask: &mut self.mask,
            temp: &mut self.temp,
            distance: &mut self.distance,
            labels: &mut self.labels,
            counts: &mut self.counts,
            row: &mut self.row,
            parents: &mut self.parents,
            seen: &mut self.seen,
            green_lut: None,
            rays: None,
        };
        detect(frame, geometry, config, grid, buffers, out)
    }

    /// The opened green mask of the last frame (row-major, `width · height`).
    pub fn mask(&self) -> &[u8] {
        &self.mask
    }

    /// The distance transform of the last frame, 1/5 px.
    pub fn distance(&self) -> &[u16] {
        &self.distance
    }

    /// The cluster labels of the last frame (0 = no survivor).
    pub fn labels(&self) -> &[u16] {
        &self.labels
    }
}

#[cfg(test)]
mod tests {
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::camera::{CameraModel, Distortion, Intrinsics};
    use crate::pose::CameraPose;

    fn camera(width: u32, height: u32, wide: bool) -> CameraModel {
        let intrinsics = Intrinsics {
            fx: width as f32 * 0.5,
            fy: width as f32 * 0.5,
            cx: (width as f32 - 1.0) / 2.0,
            cy: (height as f32 - 1.0) / 2.0,
            width,
            height,
        };
        let distortion = if wide {
            Distortion::PlumbBob {
                k1: -0.28,
                k2: 0.07,
                p1: 4e-4,
                p2: -3e-4,
                k3: -0.004,
            }
        } else {
            Distortion::None
        };
        CameraModel::new(intrinsics, distortion).unwrap()
    }

    type Small = ObstacleWorkspace<{ 48 * 36 }, 48, 256>;

    #[test]
    fn span_thresholds_equal_the_per_pixel_test() {
        // Every linear span of a real map, with distances sweeping through
        // each span's thresholds: the two-threshold shortcut must give what
        // the test gives with L pixel by pixel. A small margin and a large
        // factor widen the band where L itself is needed.
        let geometry = CameraGeometry::new(
            camera(640, 480, true),
            CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.05).unwrap(),
        );
        let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(640, 480) }>::new();
        let grid_config = ScaleGridConfig {
            line_width_m: 0.4,
            refine_tolerance: LINE_WIDTH_TOLERANCE,
            maps: GridMaps::LineWidth,
            ..ScaleGridConfig::DEFAULT
        };
        grid.compute(&geometry, 640, 480, MapTransform::IDENTITY, grid_config)
            .unwrap();
        for config in [
            ObstacleConfig::default(),
            ObstacleConfig {
                line_margin_px: 0.0,
                junction_factor: 4.0,
                ..ObstacleConfig::default()
            },
        ] {
            let test = SurvivorTest::new(&config);
            let mut buffer = vec![0u16; 640 * 480];
            let mut image = Image::new(&mut buffer[..], 640, 480).unwrap();
            let (mut spans, mut in_band) = (0, 0);
            grid.visit_line_width(
                &mut image,
                None,
                |_, _, _| false,
                |span, y, _, line| {
                    let LineWidthRow::Linear(row) = line else {
                        return;
                    };
                    spans += 1;
                    let centre = test.bound(row.value(0)) / (128 * 256);
                    let distances: Vec<u16> = (0..span.len() as u32)
                        .map(|j| (centre + (j * 7 + y) % 9).saturating_sub(4) as u16)
                        .collect();
                    test.apply(span, &distances, line);
                    for (j, (&result, &d)) in span.iter().zip(&distances).enumerate() {
                        let expected = test.survives(d, row.value(j as u32));
                        assert_eq!(result != 0, expected, "y {y} j {j} d {d}");
                    }
                    let (low, high) = row.bounds(span.len() as u32);
                    in_band += (test.bound(high) / 32768 > test.bound(low) / 32768) as u32;
                },
            )
            .unwrap();
            assert!(
                spans > 100 && in_band > 0,
                "{spans} spans, {in_band} with a band"
            );
        }
    }

    #[test]
    fn wrong_frames_and_settings_are_errors() {
        let geometry = CameraGeometry::new(
            camera(48, 36, false),
            CameraPose::from_height_and_angles(0.5, 0.0, 0.6, 0.0).unwrap(),
        );
        let mut workspace = Small::new();
        let mut out = Obstacles::<16, 8>::default();
        let frame = vec![0u8; 40 * 36 * 3];
        let image = Image::with_layout(&frame[..], 40, 36, 3, 120).unwrap();
        assert_eq!(
            workspace.detect(
                &mut ScaleGrid::<16>::new(),
                &image,
                &geometry,
                &ObstacleConfig::default(),
                &mut out
            ),
            Err(ObstacleError::FrameMismatch {
                width: 48,
                height: 36
            })
        );
        let frame = vec![0u8; 48 * 36 * 3];
        let image = Image::with_layout(&frame[..], 48, 36, 3, 144).unwrap();
        let bad = ObstacleConfig {
            max_range_m: f32::NAN,
            ..ObstacleConfig::default()
        };
        assert_eq!(
            workspace.detect(
                &mut ScaleGrid::<16>::new(),
                &image,
                &geometry,
                &bad,
                &mut out
            ),
            Err(ObstacleError::InvalidConfig)
        );
        // An all-black frame: one big cluster below the horizon, nothing green.
        workspace
            .detect(
                &mut ScaleGrid::<16>::new(),
                &image,
                &geometry,
                &ObstacleConfig::default(),
                &mut out,
            )
            .unwrap();
        assert_eq!(out.clusters, 1);
        assert!(out.dropped_points > 0 || out.points.len() <= 16);
        let mut buffers_too_small = vec![0u8; 10];
        let result = detect(
            &image,
            &geometry,
            &ObstacleConfig::default(),
            &mut ScaleGrid::<16>::new(),
            Buffers {
                mask: &mut buffers_too_small,
                temp: &mut [],
                distance: &mut [],
                labels: &mut [],
                counts: &mut [],
                row: &mut [],
                parents: &mut [],
                seen: &mut [],
                green_lut: None,
                rays: None,
            },
            &mut out,
        );
        assert_eq!(
            result,
            Err(ObstacleError::BuffersTooSmall { pixels: 48 * 36 })
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The whole entry point on any frame, pose and settings: a result or
        /// an error, never a panic.
        #[test]
        fn any_input_never_panics(
            frame in proptest::collection::vec(proptest::num::u8::ANY, 48 * 36 * 3),
            height in 0.01f32..3.0,
            yaw in -4.0f32..4.0,
            pitch in -4.0f32..4.0,
            roll in -4.0f32..4.0,
            wide in proptest::bool::ANY,
            bounds in proptest::collection::vec(proptest::num::u8::ANY, 6),
            margin in -2.0f32..600.0,
            range in -1.0f32..50.0,
            opening_radius in 0u32..70,
            column_step in 0u32..5,
            cross in proptest::bool::ANY,
        ) {
            let geometry = CameraGeometry::new(
                camera(48, 36, wide),
                CameraPose::from_height_and_angles(height, yaw, pitch, roll).unwrap(),
            );
            let config = ObstacleConfig {
                thresholds: GreenThresholds {
                    h_min: bounds[0], h_max: bounds[1], s_min: bounds[2],
                    s_max: bounds[3], v_min: bounds[4], v_max: bounds[5],
                },
                channel_order: if cross { ChannelOrder::Bgr } else { ChannelOrder::Rgb },
                opening_element: if cross { Element::Cross } else { Element::Square },
                opening_radius,
                line_width_m: 0.05,
                line_margin_px: margin,
                junction_factor: 1.0 + (opening_radius % 4) as f32,
                max_range_m: range,
                column_step,
            };
            let mut workspace = Small::new();
            let mut out = Obstacles::<32, 8>::default();
            let image = Image::with_layout(&frame[..], 48, 36, 3, 144).unwrap();
            if workspace.detect(&mut ScaleGrid::<16>::new(), &image, &geometry, &config, &mut out).is_ok() {
                proptest::prop_assert!(out.points.iter().all(|p| p.distance_m <= range));
            }
            // The same through caller buffers with the lookup table (for the
            // default thresholds) and the camera's ray table.
            let config = ObstacleConfig { thresholds: GreenThresholds::default(), ..config };
            let rays = RayTable::build(
                geometry.model(), 48, 36, MapTransform::IDENTITY, vec![Vec2::ZERO; 48 * 36],
            ).unwrap();
            let pixels = 48 * 36;
            let (mut mask, mut temp) = (vec![0u8; pixels], vec![0u8; pixels]);
            let (mut distance, mut labels) = (vec![0u16; pixels], vec![0u16; pixels]);
            let (mut counts, mut row) = (vec![0u16; 48], vec![0u8; 48]);
            let (mut parents, mut seen) = (vec![0u16; 256], vec![0u16; 256]);
            let buffers = Buffers {
                mask: &mut mask, temp: &mut temp, distance: &mut distance, labels: &mut labels,
                counts: &mut counts, row: &mut row, parents: &mut parents, seen: &mut seen,
                green_lut: Some(default_lut().view()),
                rays: Some(rays.view()),
            };
            let mut out = Obstacles::<32, 8>::default();
            if detect(&image, &geometry, &config, &mut ScaleGrid::<16>::new(), buffers, &mut out).is_ok() {
                proptest::prop_assert!(out.points.iter().all(|p| p.distance_m <= range));
            }
        }
    }

    /// The survivors of the whole frame, pixel by pixel: green filter,
    /// opening and distance transform on every row, the filled line-width
    /// map and the per-pixel test. The reference of the band.
    fn whole_frame_survivors(
        frame: &Image<&[u8], u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
    ) -> Vec<bool> {
        let (width, height) = (frame.width(), frame.height());
        let pixels = (width * height) as usize;
        let (mut mask, mut temp) = (vec![0u8; pixels], vec![0u8; pixels]);
        let mut mask = Image::new(&mut mask[..], width, height).unwrap();
        hsv::green_mask(frame, &config.thresholds, config.channel_order, &mut mask);
        let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
        morphology::open(
            &mut mask,
            &mut Image::new(&mut temp[..], width, height).unwrap(),
            config.opening_element,
            config.opening_radius,
            GREEN,
            MorphologyScratch {
                counts: &mut counts,
                row: &mut row,
            },
        )
        .unwrap();
        let mut distance = vec![0u16; pixels];
        distance_transform(
            &mask,
            &mut Image::new(&mut distance[..], width, height).unwrap(),
        )
        .unwrap();
        let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
        grid.compute(
            geometry,
            width,
            height,
            MapTransform::IDENTITY,
            config.grid_config(),
        )
        .unwrap();
        let mut line_width = vec![0u16; pixels];
        grid.fill(
            &mut Image::new(&mut line_width[..], width, height).unwrap(),
            Evaluation::Interpolated,
        )
        .unwrap();
        let test = SurvivorTest::new(config);
        distance
            .iter()
            .zip(&line_width)
            .map(|(&d, &l)| test.survives(d, l))
            .collect()
    }

    /// A 64×96 frame of 8×8 blocks (8 a row): field green, line white or
    /// robot black.
    fn block_frame(blocks: &[u8]) -> Vec<u8> {
        let mut frame = vec![0u8; 64 * 96 * 3];
        for (i, pixel) in frame.chunks_exact_mut(3).enumerate() {
            let (x, y) = (i % 64, i / 64);
            let colour = match blocks[(y / 8) * 8 + x / 8] % 3 {
                0 => [40, 160, 50],
                1 => [240, 240, 240],
                _ => [20, 20, 20],
            };
            pixel.copy_from_slice(&colour);
        }
        frame
    }

    /// Runs the detector on the test workspace; the survivors and the band.
    fn band_survivors(
        frame: &Image<&[u8], u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
    ) -> Result<(Vec<bool>, u32), ObstacleError> {
        let mut workspace = ObstacleWorkspace::<{ 64 * 96 }, 64, 1024>::new();
        let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
        let mut out = Obstacles::<64, 8>::default();
        workspace.detect(&mut grid, frame, geometry, config, &mut out)?;
        let survivors = workspace.labels().iter().map(|&l| l != 0).collect();
        Ok((survivors, out.band_start_row))
    }

    #[test]
    fn a_line_too_wide_for_the_band_runs_the_frame_whole() {
        // Horizon at row 65 (looking up), so the grid's first ground row is
        // 64 and the band starts at 48; a 1.5 m "line" is wider near the
        // horizon than the guard band can hold, so the band fails its proof.
        let geometry = CameraGeometry::new(
            camera(64, 96, false),
            CameraPose::from_height_and_angles(0.5, 0.0, -0.5, 0.0).unwrap(),
        );
        let blocks: Vec<u8> = (0..96)
            .map(|i| if i < 64 { 2 } else { (i % 5 == 0) as u8 * 2 })
            .collect();
        let frame = block_frame(&blocks);
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        for (line_width_m, whole) in [(0.05, false), (1.5, true)] {
            let config = ObstacleConfig {
                line_width_m,
                ..ObstacleConfig::default()
            };
            let (survivors, band_start) = band_survivors(&frame, &geometry, &config).unwrap();
            assert_eq!(survivors, whole_frame_survivors(&frame, &geometry, &config));
            let expected = if whole { 0 } else { 64 - BAND_GUARD_ROWS };
            assert_eq!(band_start, expected, "{line_width_m} m");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]
        /// The band's survivors are the whole frame's, for horizons anywhere
        /// in the frame (or outside it), lines thin or far too wide.
        #[test]
        fn the_band_gives_the_survivors_of_the_whole_frame(
            blocks in proptest::collection::vec(proptest::num::u8::ANY, 96),
            height in 0.05f32..1.5,
            pitch in -0.9f32..0.9,
            roll in -0.3f32..0.3,
            wide in proptest::bool::ANY,
            line_width_m in 0.01f32..1.0,
            opening_radius in 0u32..3,
        ) {
            let geometry = CameraGeometry::new(
                camera(64, 96, wide),
                CameraPose::from_height_and_angles(height, 0.0, pitch, roll).unwrap(),
            );
            let frame = block_frame(&blocks);
            let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
            let config = ObstacleConfig {
                line_width_m,
                opening_radius,
                ..ObstacleConfig::default()
            };
            // A line wider than the map's range is an error of the grid, the
            // same for both.
            if let Ok((survivors, _)) = band_survivors(&frame, &geometry, &config) {
                proptest::prop_assert!(
                    survivors == whole_frame_survivors(&frame, &geometry, &config)
                );
            }
        }
    }

    /// Each column's clusters bottom to top, brute force: `(row, label)` of
    /// the first pixel of each label met.
    fn column_events(
        labels: &[u16],
        width: usize,
        rows: core::ops::Range<u32>,
        x: usize,
    ) -> Vec<(u32, u16)> {
        let mut events: Vec<(u32, u16)> = Vec::new();
        for y in rows.rev() {
            let label = labels[y as usize * width + x];
            if label != 0 && events.iter().all(|&(_, met)| met != label) {
                events.push((y, label));
            }
        }
        events
    }

    proptest::proptest! {
        /// A group's lanes hold each column's clusters in the order a column
        /// scan meets them, or the group gives up (a column with more than
        /// `SCAN_LANE_EVENTS` clusters).
        #[test]
        fn group_scan_meets_what_each_column_meets(
            labels in proptest::collection::vec(0u16..40, 16 * 48),
            sparse in proptest::bool::ANY,
            start in 0u32..24,
        ) {
            // Sparse: mostly background, in runs, as real labels are.
            let labels: Vec<u16> = labels
                .iter()
                .enumerate()
                .map(|(i, &l)| if sparse && (l % 5 != 0 || (i / 16) % 3 == 0) { 0 } else { l / 2 })
                .collect();
            let rows = start..48;
            for first in [0u32, 8] {
                let expected: Vec<Vec<(u32, u16)>> = (0..SCAN_LANES)
                    .map(|lane| column_events(&labels, 16, rows.clone(), first as usize + lane))
                    .collect();
                match group_events(&labels, 16, rows.clone(), first) {
                    Some(lanes) => {
                        for (lane, events) in lanes.iter().enumerate() {
                            proptest::prop_assert_eq!(&events[..], &expected[lane][..]);
                        }
                    }
                    None => proptest::prop_assert!(
                        expected.iter().any(|events| events.len() > SCAN_LANE_EVENTS)
                    ),
                }
            }
        }
    }

    /// The lookup table of the default thresholds, built once for all cases.
    fn default_lut() -> &'static GreenLut<Vec<u32>> {
        static LUT: std::sync::OnceLock<GreenLut<Vec<u32>>> = std::sync::OnceLock::new();
        LUT.get_or_init(|| {
            GreenLut::build(&GreenThresholds::default(), vec![0u32; hsv::LUT_WORDS]).unwrap()
        })
    }
}

#[cfg(test)]
pub(crate) mod test_masks {
    //! ASCII-art masks for the tests: `#` set, `.` clear, one row a line.
    use std::string::String;
    use std::vec::Vec;

    /// `(width, height, data)` with 1 for `#`.
    pub fn parse(art: &str) -> (u32, u32, Vec<u8>) {
        let rows: Vec<&str> = art
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect();
        let width = rows.first().map_or(0, |r| r.len()) as u32;
        let data = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| (b == b'#') as u8))
            .collect();
        (width, rows.len() as u32, data)
    }

    /// The mask as ASCII art, rows joined by newlines.
    pub fn draw(width: u32, data: &[u8]) -> String {
        data.chunks(width as usize)
            .map(|row| {
                row.iter()
                    .map(|v| if *v != 0 { '#' } else { '.' })
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}
