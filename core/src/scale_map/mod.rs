//! The scale map S and the line-width map L, computed exactly on a sparse grid
//! and expanded to full resolution in fixed point.
//!
//! - `S(u, v) = sqrt(|det J|)`, pixels per metre, where `J` is the Jacobian of
//!   the ground → pixel mapping at the ground point pixel `(u, v)` sees
//!   ([`crate::CameraGeometry::local_scale`]).
//! - `L(u, v) = w · σmax(J)`: the widest a field line of width `w` (default
//!   0.05 m) can appear at that pixel, in pixels.
//!
//! ## Algorithm
//! 1. [`ScaleGrid::compute`] evaluates S and L exactly (f32) at grid nodes every
//!    [`GRID_STRIDE_PX`] pixels, the last row and column included, and marks
//!    each 32×32 cell as *plain* (all four corners see the ground and the
//!    bilinear prediction at the cell centre is within `refine_tolerance` of
//!    the exact value), *sky* (no corner sees the ground) or *refined*.
//!    The refinement test looks at both maps, or only at the one a caller
//!    uses ([`GridMaps`]): S and L bend in different places near the horizon.
//!    The nodes' and cell centres' rays (undistortion, most of a sample's
//!    cost) depend on the camera alone and are kept from frame to frame.
//! 2. [`ScaleGrid::fill`] expands plain cells by bilinear interpolation in
//!    integer arithmetic only: per row a fixed-point start value and step,
//!    per pixel one add, shift and store. Refined cells (those that straddle
//!    the horizon or where distortion bends the map too much) are split,
//!    recursively and along the axis that bends, with the same test, down to
//!    single pixels, which are then exact. Sky cells get the sentinel.
//!    [`ScaleGrid::visit_line_width`] walks the same cells and hands L to
//!    the caller span by span instead of storing it.
//!
//! The files: `grid.rs` (nodes, cells, compute, refinement test),
//! `expand.rs` (the expansion), `sink.rs` (the map outputs it writes), `rays.rs` (the ray table);
//! this one holds the formats, the errors and the settings.
//!
//! ## Fixed-point formats
//! - S: `u32`, Q16.16 pixels per metre (resolution 1/65536 px/m, at most
//!   [`MAX_SCALE_PX_PER_M`]); [`NO_GROUND_SCALE`] (`u32::MAX`) above the horizon.
//! - L: `u16`, Q10.6 pixels (resolution 1/64 px, at most
//!   [`MAX_LINE_WIDTH_PX`]); [`NO_GROUND_LINE_WIDTH`] (`u16::MAX`) above the horizon.
//!
//! A node value beyond its format is an error ([`ScaleMapError::ScaleOutOfRange`],
//! [`ScaleMapError::LineWidthOutOfRange`]), never a silent clamp. Interpolated
//! values are convex combinations of node values and so stay in range. An
//! exact pixel (of a refined cell, or of [`Evaluation::Exact`]) that no node
//! bounds, beyond the format, stores the format's largest value. Worst
//! case error of a plain cell: the refinement tolerance at the cell centre
//! (measured over the image by `make accuracy`, `docs/performance.md`) plus
//! half a unit
//! of the output format from rounding.
//!
//! A map can be produced at another resolution than the camera's (a network
//! input, say) through a [`MapTransform`]; its values are then in map pixels.

mod expand;
mod format;
mod grid;
mod rays;
mod sink;
#[cfg(test)]
mod tests;

use crate::coords::{Pixel, Point2};

pub use expand::{Evaluation, LineWidthRow, LinearRow, MapOutput};
pub use grid::{CellCounts, ScaleGrid};
pub use rays::RayTable;

/// Distance between grid nodes, pixels.
pub const GRID_STRIDE_PX: u32 = 32;
/// Fractional bits of the S map (`u32`, Q16.16 px/m).
pub const SCALE_FRAC_BITS: u32 = 16;
/// Fractional bits of the L map (`u16`, Q10.6 px).
pub const LINE_WIDTH_FRAC_BITS: u32 = 6;
/// S map value of a pixel that sees no ground.
pub const NO_GROUND_SCALE: u32 = u32::MAX;
/// L map value of a pixel that sees no ground.
pub const NO_GROUND_LINE_WIDTH: u16 = u16::MAX;
/// Largest S the Q16.16 format holds, px/m.
pub const MAX_SCALE_PX_PER_M: f32 = (NO_GROUND_SCALE - 1) as f32 / (1u32 << SCALE_FRAC_BITS) as f32;
/// Largest L the Q10.6 format holds, px.
pub const MAX_LINE_WIDTH_PX: f32 =
    (NO_GROUND_LINE_WIDTH - 1) as f32 / (1u32 << LINE_WIDTH_FRAC_BITS) as f32;

/// An S map value in px/m, or `None` for the no-ground sentinel.
pub fn scale_px_per_m(scale_q16: u32) -> Option<f32> {
    (scale_q16 != NO_GROUND_SCALE).then(|| scale_q16 as f32 / (1u32 << SCALE_FRAC_BITS) as f32)
}

/// An L map value in pixels, or `None` for the no-ground sentinel.
pub fn line_width_px(line_width_q6: u16) -> Option<f32> {
    (line_width_q6 != NO_GROUND_LINE_WIDTH)
        .then(|| line_width_q6 as f32 / (1u32 << LINE_WIDTH_FRAC_BITS) as f32)
}

/// Why a scale map could not be produced.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ScaleMapError {
    /// The map's width or height is zero.
    ZeroSize,
    /// The grid storage holds fewer nodes than this map size needs.
    GridTooSmall {
        /// Nodes needed ([`ScaleGrid::nodes_needed`]).
        needed: usize,
    },
    /// The line width or refinement tolerance is not a positive finite
    /// number, or a floor is negative or not finite.
    InvalidConfig,
    /// The map transform's scale is not positive or a value is not finite.
    InvalidTransform,
    /// S at a grid node exceeds [`MAX_SCALE_PX_PER_M`].
    ScaleOutOfRange {
        /// Node column, map pixels.
        x: u32,
        /// Node row, map pixels.
        y: u32,
        /// The exact value, px/m.
        px_per_m: f32,
    },
    /// L at a grid node exceeds [`MAX_LINE_WIDTH_PX`].
    LineWidthOutOfRange {
        /// Node column, map pixels.
        x: u32,
        /// Node row, map pixels.
        y: u32,
        /// The exact value, px.
        px: f32,
    },
    /// The output image is not the grid's size, or has more than one channel.
    SizeMismatch {
        /// The grid's width.
        width: u32,
        /// The grid's height.
        height: u32,
    },
    /// [`ScaleGrid::compute`] has not succeeded yet.
    NotComputed,
    /// The grid was refined for the other map only ([`GridMaps`]), so this
    /// map would not keep its accuracy.
    NotRefinedFor,
    /// The ray table was built for another camera, map size or transform.
    RaysForOtherMap,
    /// The ray table's storage holds fewer entries than the map has pixels.
    RayStorageTooSmall {
        /// Entries needed (`width · height`).
        needed: usize,
    },
}

impl core::fmt::Display for ScaleMapError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ZeroSize => write!(f, "scale map width and height must be non-zero"),
            Self::GridTooSmall { needed } => write!(f, "scale grid storage too small: {needed} nodes needed"),
            Self::InvalidConfig => write!(f, "line width and refinement tolerance must be positive and finite"),
            Self::InvalidTransform => write!(f, "map transform scale must be positive and finite"),
            Self::ScaleOutOfRange { x, y, px_per_m } => write!(
                f,
                "scale {px_per_m} px/m at ({x}, {y}) exceeds the Q16.16 range ({MAX_SCALE_PX_PER_M})"
            ),
            Self::LineWidthOutOfRange { x, y, px } => write!(
                f,
                "line width {px} px at ({x}, {y}) exceeds the Q10.6 range ({MAX_LINE_WIDTH_PX})"
            ),
            Self::SizeMismatch { width, height } => {
                write!(f, "output must be a single-channel {width}×{height} image")
            }
            Self::NotComputed => write!(f, "the scale grid has not been computed"),
            Self::NotRefinedFor => write!(f, "the scale grid was refined for the other map only"),
            Self::RaysForOtherMap => {
                write!(f, "the ray table belongs to another camera or map")
            }
            Self::RayStorageTooSmall { needed } => {
                write!(f, "the ray table needs storage for {needed} rays")
            }
        }
    }
}

impl core::error::Error for ScaleMapError {}

/// Maps pixels of the output map to camera pixels:
/// `camera = map · scale + offset`, per axis. Map values are in map pixels,
/// so S and L are divided by `scale`. Use it to build S directly at a network
/// input resolution (resize or letterbox) instead of resizing a full map.
/// Map pixels whose camera pixel lies outside the camera image see no ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapTransform {
    scale: f32,
    offset_x: f32,
    offset_y: f32,
}

impl MapTransform {
    /// The map is the camera image.
    pub const IDENTITY: Self = Self {
        scale: 1.0,
        offset_x: 0.0,
        offset_y: 0.0,
    };

    /// A transform with `scale` camera pixels per map pixel.
    pub fn new(scale: f32, offset_x: f32, offset_y: f32) -> Result<Self, ScaleMapError> {
        if !(scale.is_finite() && scale > 0.0 && offset_x.is_finite() && offset_y.is_finite()) {
            return Err(ScaleMapError::InvalidTransform);
        }
        Ok(Self {
            scale,
            offset_x,
            offset_y,
        })
    }

    /// Camera pixels per map pixel.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The camera pixel of map pixel `(x, y)`.
    pub fn camera_pixel(&self, x: u32, y: u32) -> Point2<Pixel> {
        Point2::new(
            x as f32 * self.scale + self.offset_x,
            y as f32 * self.scale + self.offset_y,
        )
    }
}

/// The maps a grid is refined for. Near the horizon S and L bend in
/// different places, so a grid that serves one map only refines fewer cells;
/// filling the other map from it is refused ([`ScaleMapError::NotRefinedFor`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GridMaps {
    /// S and L.
    #[default]
    Both,
    /// S only (the network's S channel).
    Scale,
    /// L only (the obstacle detector).
    LineWidth,
}

impl GridMaps {
    pub(crate) fn scale(self) -> bool {
        self != Self::LineWidth
    }

    pub(crate) fn line_width(self) -> bool {
        self != Self::Scale
    }
}

/// Settings of the scale grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleGridConfig {
    /// Field line width `w`, metres.
    pub line_width_m: f32,
    /// Largest relative error of the bilinear prediction at a cell centre
    /// before the cell is refined.
    pub refine_tolerance: f32,
    /// The maps whose accuracy the refinement keeps.
    pub maps: GridMaps,
    /// Absolute error of S that is always accepted, px/m (added to the
    /// relative tolerance; near the horizon S tends to 0, and a relative
    /// bound alone splits cells down to single pixels there).
    pub scale_floor_px_per_m: f32,
    /// Absolute error of L that is always accepted, pixels.
    pub line_width_floor_px: f32,
}

impl ScaleGridConfig {
    /// 5 cm lines (the RoboCup humanoid field), 1 % refinement tolerance,
    /// both maps.
    pub const DEFAULT: Self = Self {
        line_width_m: 0.05,
        refine_tolerance: 1e-2,
        maps: GridMaps::Both,
        scale_floor_px_per_m: 0.25 / 65536.0,
        line_width_floor_px: 0.25 / 64.0,
    };
}

impl Default for ScaleGridConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}
