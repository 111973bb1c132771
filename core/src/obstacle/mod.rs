//! The classical obstacle detector (the paper's distance-transform method):
//! an obstacle is any part of the field that is neither green nor a field
//! line.
//!
//! The code is split as algorithm and schedule:
//! - [`stages`]: the paper's stages as kernels, each usable alone: green
//!   filter, opening, distance transform, line removal against the
//!   line-width map L, 8-connected clusters, the boundary points projected
//!   to the ground, shadows and objects;
//! - [`drivers`]: the schedules that run them: [`detect`] on a whole
//!   frame, [`detect_in_strips`] with the pixel stages on strips of rows
//!   (threads on the host), [`detect_rows`] on a frame delivered row by row
//!   (the co-processor). All three give the same points, clusters and
//!   objects (property tests hold them to each other);
//! - this module: the settings, the results, the stage names and the one
//!   error type ([`ObstacleError`]).
//!
//! The scale grid is computed for the pose first: it gives L and the first
//! row that can see the ground; the pixel stages run on the band of rows
//! from a little above it ([`BAND_GUARD_ROWS`]; rows above are sky and
//! never survive). [`ObstacleWorkspace`] owns every buffer of the frame
//! driver, in fixed-size arrays (a microcontroller puts it in a `static`)
//! or in `Vec`s on the host; the drivers run the same code on
//! caller-provided slices of any size ([`Buffers`]). Nothing allocates, and
//! no input panics.

pub mod drivers;
mod error;
pub mod stages;
#[cfg(test)]
pub(crate) mod test_masks;
#[cfg(test)]
mod tests;
mod workspace;

pub use drivers::frame::{detect, detect_observed};
pub use drivers::rows::detect_rows;
pub use drivers::strips::{detect_in_strips, Strips};
pub use drivers::{BufferSlices, Buffers, BAND_GUARD_ROWS};
pub use error::{Buffer, ObstacleError, RowsError};
pub use workspace::{
    workspace_bytes, workspace_words, Grid320x240, ObstacleWorkspace, Workspace320x240,
    WORKSPACE_320X240_LABELS,
};

use stages::colour::GreenThresholds;
use stages::field_colour::FieldColour;
use stages::field_model::FieldModelSummary;
use stages::objects::{ObstacleObject, MAX_OBJECTS};
use stages::opening::Element;

use crate::coords::{Ground, Pixel, Point2};
use crate::image::ChannelOrder;
use crate::scale_map::{GridMaps, ScaleGridConfig};

/// Refinement tolerance of the detector's line-width map: 3 % of L, a
/// fraction of a pixel for any line closer than about 20 px wide, well inside
/// the default margin of 1.5 px. The grid is refined for L alone
/// ([`GridMaps::LineWidth`]): S is not used here.
pub const LINE_WIDTH_TOLERANCE: f32 = 0.03;

/// Absolute error of L the detector's grid accepts: 1/16 px, next to the
/// 1.5 px default margin (near the horizon, where L tends to 0, 3 % alone
/// would split cells down to single pixels).
pub const LINE_WIDTH_FLOOR_PX: f32 = 1.0 / 16.0;

/// What the green filter calls field.
///
/// [`ObstacleConfig::default`] is the paper's fixed filter, which equals
/// OpenCV's `cvtColor` and `inRange` exactly (the reference of the
/// equivalence tests and benchmarks); the tools (`pitchvision run`,
/// `obstacles`, the firmware) use [`GreenMode::Auto`] unless a config says
/// `mode = "fixed"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GreenMode {
    /// The configured thresholds, on every frame.
    #[default]
    Fixed,
    /// The field model of each frame ([`stages::field_model`]): thresholds
    /// estimated below the horizon ([`stages::field_colour`]) as its seed,
    /// then regions, colours and position. The configured thresholds seed
    /// it where a frame shows no field colour.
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

impl ObstacleConfig {
    /// The default of the tools and the firmware: [`Self::default`] with
    /// the field model ([`GreenMode::Auto`]).
    pub fn adaptive() -> Self {
        Self {
            green_mode: GreenMode::Auto,
            ..Self::default()
        }
    }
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

    pub(crate) fn is_valid(&self) -> bool {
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
    /// behind the object, not on it ([`stages::objects`]).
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

    pub(crate) fn add(&mut self, bearing_rad: f32, distance_m: f32) {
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
    /// The field model the green filter applied, in
    /// [`GreenMode::Auto`]; `None` where it had none (fixed thresholds,
    /// no ground, no field colour, or the first frame of the rows driver).
    pub field_model: Option<FieldModelSummary>,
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
            field_model: None,
        }
    }
}

impl<const N: usize, const K: usize> Default for Obstacles<N, K> {
    fn default() -> Self {
        Self::new()
    }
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
