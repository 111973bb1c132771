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
//! 2. [`ScaleGrid::fill_scale`] / [`ScaleGrid::fill_line_width`] expand plain
//!    cells by bilinear interpolation in integer arithmetic only: per row a
//!    fixed-point start value and step, per pixel one add, shift and store.
//!    Refined cells (those that straddle the horizon or where distortion bends
//!    the map too much) are split in four, recursively, with the same test,
//!    down to single pixels, which are then exact. Sky cells get the sentinel.
//!
//! ## Fixed-point formats
//! - S: `u32`, Q16.16 pixels per metre (resolution 1/65536 px/m, at most
//!   [`MAX_SCALE_PX_PER_M`]); [`NO_GROUND_SCALE`] (`u32::MAX`) above the horizon.
//! - L: `u16`, Q10.6 pixels (resolution 1/64 px, at most
//!   [`MAX_LINE_WIDTH_PX`]); [`NO_GROUND_LINE_WIDTH`] (`u16::MAX`) above the horizon.
//!
//! A node value beyond its format is an error ([`ScaleMapError::ScaleOutOfRange`],
//! [`ScaleMapError::LineWidthOutOfRange`]), never a silent clamp. Interpolated
//! values are convex combinations of node values and so stay in range. Worst
//! case error of a plain cell: the refinement tolerance at the cell centre
//! (measured over the image in the README's accuracy table) plus half a unit
//! of the output format from rounding.
//!
//! A map can be produced at another resolution than the camera's (a network
//! input, say) through a [`MapTransform`]; its values are then in map pixels.

use core::ops::Range;

use glam::Vec2;

use crate::camera::CameraModel;
use crate::frame::Point2;
use crate::image::Image;
use crate::projection::{CameraGeometry, LocalScale};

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

/// Version tag of [`s_channel_value`], written into network metadata.
pub const S_CHANNEL_VERSION: &str = "s-linear-512-v1";
/// S value (px/m, in network-input pixels) that maps to 1.0 in the S channel.
pub const S_CHANNEL_PX_PER_M: f32 = 512.0;

/// The one normalisation of S into a network input channel, used by training
/// and inference alike: `S / 512 px/m`, and `0.0` where the pixel sees no
/// ground. Version [`S_CHANNEL_VERSION`].
///
/// ```
/// use pitchvision_core::scale_map::{s_channel_value, NO_GROUND_SCALE};
/// assert_eq!(s_channel_value(256 << 16), 0.5);
/// assert_eq!(s_channel_value(NO_GROUND_SCALE), 0.0);
/// ```
pub fn s_channel_value(scale_q16: u32) -> f32 {
    if scale_q16 == NO_GROUND_SCALE {
        0.0
    } else {
        scale_q16 as f32 * (1.0 / ((1u32 << SCALE_FRAC_BITS) as f32 * S_CHANNEL_PX_PER_M))
    }
}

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
    pub fn camera_pixel(&self, x: u32, y: u32) -> Point2<crate::frame::Pixel> {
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
    fn scale(self) -> bool {
        self != Self::LineWidth
    }

    fn line_width(self) -> bool {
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

/// Exact S and L at one sample point, in map units; `scale < 0` marks a
/// point that sees no ground. `normalised` (the undistorted ray) seeds the
/// undistortion of nearby samples.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    scale: f32,
    line_width: f32,
    normalised: Vec2,
}

impl Sample {
    const NO_GROUND: Self = Self {
        scale: -1.0,
        line_width: -1.0,
        normalised: Vec2::NAN,
    };

    fn sees_ground(&self) -> bool {
        self.scale >= 0.0
    }
}

/// How the cells of a computed grid are expanded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellCounts {
    /// Cells expanded by integer bilinear interpolation alone.
    pub plain: u32,
    /// Cells split further (horizon, strong distortion).
    pub refined: u32,
    /// Cells that see no ground.
    pub sky: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CellKind {
    Plain,
    Sky,
    Refined,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    sample: Sample,
    /// Kind of the cell whose top-left corner this node is.
    cell: CellKind,
    /// The node pixel's ray (normalised coordinates), kept from frame to
    /// frame: it depends on the camera model alone, not on the pose, and
    /// undistortion is most of a sample's cost.
    ray: Option<Vec2>,
    /// The ray of the centre of the cell whose top-left corner this node is,
    /// where all four corners have one.
    centre_ray: Option<Vec2>,
}

/// What the kept rays were computed for.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RayKey {
    model: CameraModel,
    transform: MapTransform,
    width: u32,
    height: u32,
}

/// Number of grid nodes along an axis of `size` pixels.
const fn node_count(size: u32) -> u32 {
    if size <= 1 {
        1
    } else {
        (size - 1).div_ceil(GRID_STRIDE_PX) + 1
    }
}

/// Pixel position of node `index` along an axis of `size` pixels.
fn node_position(index: u32, size: u32) -> u32 {
    (index * GRID_STRIDE_PX).min(size - 1)
}

/// The exact-grid workspace for maps of up to `NODES` grid nodes, in static
/// storage: `ScaleGrid::<1610>` covers 1440×1088, `ScaleGrid::<80>` 320×240
/// (see [`ScaleGrid::nodes_needed`]). It holds no heap memory; on a
/// microcontroller put it in a `static`.
pub struct ScaleGrid<const NODES: usize> {
    nodes: [Node; NODES],
    geometry: Option<CameraGeometry>,
    /// The camera and map the nodes' rays belong to.
    rays_for: Option<RayKey>,
    transform: MapTransform,
    config: ScaleGridConfig,
    width: u32,
    height: u32,
    columns: u32,
    rows: u32,
}

/// One fixed-point output map: how node samples become stored values.
trait MapFormat {
    type Value: Copy;
    const FRAC_BITS: u32;
    const NO_GROUND: Self::Value;
    fn sample_value(sample: &Sample) -> f32;
    /// From a raw fixed-point number with `FRAC_BITS` fractional bits, below
    /// the sentinel.
    fn from_raw(raw: i64) -> Self::Value;
}

struct ScaleFormat;
struct LineWidthFormat;

impl MapFormat for ScaleFormat {
    type Value = u32;
    const FRAC_BITS: u32 = SCALE_FRAC_BITS;
    const NO_GROUND: u32 = NO_GROUND_SCALE;
    fn sample_value(sample: &Sample) -> f32 {
        sample.scale
    }
    #[inline(always)]
    fn from_raw(raw: i64) -> u32 {
        raw.clamp(0, (NO_GROUND_SCALE - 1) as i64) as u32
    }
}

impl MapFormat for LineWidthFormat {
    type Value = u16;
    const FRAC_BITS: u32 = LINE_WIDTH_FRAC_BITS;
    const NO_GROUND: u16 = NO_GROUND_LINE_WIDTH;
    fn sample_value(sample: &Sample) -> f32 {
        sample.line_width
    }
    #[inline(always)]
    fn from_raw(raw: i64) -> u16 {
        raw.clamp(0, (NO_GROUND_LINE_WIDTH - 1) as i64) as u16
    }
}

/// Extra fractional bits carried through interpolation, dropped (rounded) on store.
const EXTRA_BITS: u32 = 16;

fn to_fixed<F: MapFormat>(sample: &Sample) -> i64 {
    (F::sample_value(sample) * (1u64 << (F::FRAC_BITS + EXTRA_BITS)) as f32) as i64
}

/// A rectangle of pixels `x0 ..= x1`, `y0 ..= y1` with its corner samples
/// (top-left, top-right, bottom-left, bottom-right).
#[derive(Clone, Copy)]
struct Cell {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    corners: [Sample; 4],
}

impl Cell {
    fn all_ground(&self) -> bool {
        self.corners.iter().all(Sample::sees_ground)
    }

    fn any_ground(&self) -> bool {
        self.corners.iter().any(Sample::sees_ground)
    }

    /// The split point: the middle, rounded down.
    fn middle(&self) -> (u32, u32) {
        (
            self.x0 + (self.x1 - self.x0) / 2,
            self.y0 + (self.y1 - self.y0) / 2,
        )
    }

    /// Where `(x, y)` lies between the corners, per axis, 0 to 1.
    fn fractions(&self, x: u32, y: u32) -> (f32, f32) {
        (
            fraction(x - self.x0, self.x1 - self.x0),
            fraction(y - self.y0, self.y1 - self.y0),
        )
    }

    /// Bilinear prediction of both values at `(x, y)` inside the cell.
    fn predict(&self, x: u32, y: u32) -> Sample {
        let (tx, ty) = self.fractions(x, y);
        let [a, b, c, d] = self.corners;
        let lerp2 = |a: f32, b: f32, c: f32, d: f32| {
            let top = a + (b - a) * tx;
            let bottom = c + (d - c) * tx;
            top + (bottom - top) * ty
        };
        Sample {
            scale: lerp2(a.scale, b.scale, c.scale, d.scale),
            line_width: lerp2(a.line_width, b.line_width, c.line_width, d.line_width),
            normalised: predict_normalised(
                [a.normalised, b.normalised, c.normalised, d.normalised],
                tx,
                ty,
            ),
        }
    }
}

/// Bilinear interpolation of the corners' normalised coordinates: the seed
/// of an undistortion inside a cell.
fn predict_normalised([a, b, c, d]: [Vec2; 4], tx: f32, ty: f32) -> Vec2 {
    a.lerp(b, tx).lerp(c.lerp(d, tx), ty)
}

fn fraction(offset: u32, span: u32) -> f32 {
    if span == 0 {
        0.0
    } else {
        offset as f32 / span as f32
    }
}

/// `|predicted - exact| ≤ relative · |exact| + floor`.
fn within_tolerance(predicted: f32, exact: f32, relative: f32, floor: f32) -> bool {
    libm::fabsf(predicted - exact) <= relative * libm::fabsf(exact) + floor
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
    fn ray(&self, x: u32, y: u32) -> Option<Vec2> {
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

impl<const NODES: usize> Default for ScaleGrid<NODES> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const NODES: usize> ScaleGrid<NODES> {
    /// An empty grid (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self {
            nodes: [Node {
                sample: Sample::NO_GROUND,
                cell: CellKind::Sky,
                ray: None,
                centre_ray: None,
            }; NODES],
            geometry: None,
            rays_for: None,
            transform: MapTransform::IDENTITY,
            config: ScaleGridConfig::DEFAULT,
            width: 0,
            height: 0,
            columns: 0,
            rows: 0,
        }
    }

    /// Grid nodes needed for a `width × height` map.
    pub const fn nodes_needed(width: u32, height: u32) -> usize {
        node_count(width) as usize * node_count(height) as usize
    }

    /// Evaluates the grid for a camera geometry and a `width × height` map
    /// (the camera image itself with [`MapTransform::IDENTITY`]).
    pub fn compute(
        &mut self,
        geometry: &CameraGeometry,
        width: u32,
        height: u32,
        transform: MapTransform,
        config: ScaleGridConfig,
    ) -> Result<(), ScaleMapError> {
        self.geometry = None;
        if width == 0 || height == 0 {
            return Err(ScaleMapError::ZeroSize);
        }
        let valid = |v: f32| v.is_finite() && v > 0.0;
        let floor = |v: f32| v.is_finite() && v >= 0.0;
        if !valid(config.line_width_m)
            || !valid(config.refine_tolerance)
            || !floor(config.scale_floor_px_per_m)
            || !floor(config.line_width_floor_px)
        {
            return Err(ScaleMapError::InvalidConfig);
        }
        let needed = Self::nodes_needed(width, height);
        if needed > NODES {
            return Err(ScaleMapError::GridTooSmall { needed });
        }
        let (columns, rows) = (node_count(width), node_count(height));
        // Field by field: the grid is too large to rebuild on the stack.
        self.geometry = Some(*geometry);
        self.transform = transform;
        self.config = config;
        self.width = width;
        self.height = height;
        self.columns = columns;
        self.rows = rows;
        self.keep_rays();
        for row in 0..rows {
            for column in 0..columns {
                let (x, y) = (node_position(column, width), node_position(row, height));
                let node = self.nodes[(row * columns + column) as usize];
                let sample = self.sample_of_ray(node.ray);
                if sample.scale > MAX_SCALE_PX_PER_M {
                    return Err(ScaleMapError::ScaleOutOfRange {
                        x,
                        y,
                        px_per_m: sample.scale,
                    });
                }
                if sample.line_width > MAX_LINE_WIDTH_PX {
                    return Err(ScaleMapError::LineWidthOutOfRange {
                        x,
                        y,
                        px: sample.line_width,
                    });
                }
                self.nodes[(row * columns + column) as usize].sample = sample;
            }
        }
        let (mut plain, mut refined) = (0u32, 0u32);
        for row in 0..rows.saturating_sub(1).max(1) {
            for column in 0..columns.saturating_sub(1).max(1) {
                let cell = self.cell(column, row);
                let centre_ray = self.nodes[(row * columns + column) as usize].centre_ray;
                let kind = if !cell.any_ground() {
                    CellKind::Sky
                } else if self.is_accurate(&cell, centre_ray) {
                    plain += 1;
                    CellKind::Plain
                } else {
                    refined += 1;
                    CellKind::Refined
                };
                self.nodes[(row * columns + column) as usize].cell = kind;
            }
        }
        log::debug!("scale grid {width}x{height}: {plain} plain cells, {refined} refined");
        Ok(())
    }

    /// Exact S and L at map pixel `(x, y)`, in map units.
    fn sample(&self, x: u32, y: u32) -> Sample {
        self.sample_near(x, y, None)
    }

    /// The camera-pixel of map pixel `(x, y)`, if it lies in the image.
    fn camera_pixel(&self, x: u32, y: u32) -> Option<Point2<crate::frame::Pixel>> {
        let geometry = self.geometry.as_ref()?;
        let pixel = self.transform.camera_pixel(x, y);
        geometry.model().contains(pixel).then_some(pixel)
    }

    /// The ray of map pixel `(x, y)`, undistorted from `guess`: what
    /// [`Self::sample_near`] computes before it looks at the pose.
    fn ray_near(&self, x: u32, y: u32, guess: Option<Vec2>) -> Option<Vec2> {
        let model = self.geometry.as_ref()?.model();
        model.undistort_near(self.camera_pixel(x, y)?, guess).ok()
    }

    /// Recomputes the rays of the nodes and cell centres when the camera or
    /// the map changed since they were computed. The centre ray is seeded as
    /// [`Self::is_accurate`] seeds it (from the corners' rays, which are the
    /// corners' `normalised` whenever all four see the ground), so a kept
    /// ray is the one a fresh evaluation finds.
    fn keep_rays(&mut self) {
        let Some(geometry) = self.geometry else {
            return;
        };
        let key = RayKey {
            model: *geometry.model(),
            transform: self.transform,
            width: self.width,
            height: self.height,
        };
        if self.rays_for == Some(key) {
            return;
        }
        let (columns, rows) = (self.columns, self.rows);
        for row in 0..rows {
            for column in 0..columns {
                let (x, y) = (
                    node_position(column, self.width),
                    node_position(row, self.height),
                );
                self.nodes[(row * columns + column) as usize].ray = self.ray_near(x, y, None);
            }
        }
        for row in 0..rows.saturating_sub(1).max(1) {
            for column in 0..columns.saturating_sub(1).max(1) {
                let cell = self.cell(column, row);
                let centre_ray = match self.corner_nodes(column, row).map(|node| node.ray) {
                    [Some(a), Some(b), Some(c), Some(d)] => {
                        let (x, y) = cell.middle();
                        let (tx, ty) = cell.fractions(x, y);
                        let guess = predict_normalised([a, b, c, d], tx, ty);
                        self.ray_near(x, y, Some(guess))
                    }
                    _ => None,
                };
                self.nodes[(row * columns + column) as usize].centre_ray = centre_ray;
            }
        }
        self.rays_for = Some(key);
    }

    /// The sample of a kept ray under the current pose (the lens Jacobian
    /// is cheap next to undistortion, so it is not kept).
    fn sample_of_ray(&self, ray: Option<Vec2>) -> Sample {
        let (Some(geometry), Some(normalised)) = (&self.geometry, ray) else {
            return Sample::NO_GROUND;
        };
        let local = geometry
            .model()
            .distort(normalised)
            .and_then(|(_, lens)| geometry.local_scale_of_ray(normalised, lens));
        self.sample_from(local)
    }

    /// A sample from the geometry's answer, in map units.
    fn sample_from(&self, local: Result<LocalScale, crate::ProjectionError>) -> Sample {
        let t = &self.transform;
        match local {
            Ok(local) => Sample {
                scale: local.scale_px_per_m / t.scale,
                line_width: self.config.line_width_m * local.max_stretch_px_per_m / t.scale,
                normalised: local.normalised,
            },
            Err(_) => Sample::NO_GROUND,
        }
    }

    /// A sample inside a cell: from the ray table when there is one, else
    /// undistorted from the interpolated rays of the cell's corners.
    fn sample_in(&self, cell: &Cell, x: u32, y: u32, rays: Option<&RayTable<&[Vec2]>>) -> Sample {
        match rays {
            Some(table) => self.sample_of_ray(table.ray(x, y)),
            None => self.sample_near(x, y, Some(cell.predict(x, y).normalised)),
        }
    }

    /// [`Self::sample`], seeded with the normalised ray of a nearby sample.
    fn sample_near(&self, x: u32, y: u32, guess: Option<Vec2>) -> Sample {
        let (Some(geometry), Some(pixel)) = (&self.geometry, self.camera_pixel(x, y)) else {
            return Sample::NO_GROUND;
        };
        self.sample_from(geometry.local_scale_near(pixel, guess))
    }

    /// The grid cell whose top-left node is `(column, row)`.
    fn cell(&self, column: u32, row: u32) -> Cell {
        let next_column = (column + 1).min(self.columns - 1);
        let next_row = (row + 1).min(self.rows - 1);
        Cell {
            x0: node_position(column, self.width),
            y0: node_position(row, self.height),
            x1: node_position(next_column, self.width),
            y1: node_position(next_row, self.height),
            corners: self.corner_nodes(column, row).map(|node| node.sample),
        }
    }

    /// The nodes at the corners of the cell whose top-left node is
    /// `(column, row)`: top-left, top-right, bottom-left, bottom-right.
    fn corner_nodes(&self, column: u32, row: u32) -> [Node; 4] {
        let next_column = (column + 1).min(self.columns - 1);
        let next_row = (row + 1).min(self.rows - 1);
        let node = |c: u32, r: u32| self.nodes[(r * self.columns + c) as usize];
        [
            node(column, row),
            node(next_column, row),
            node(column, next_row),
            node(next_column, next_row),
        ]
    }

    /// Whether bilinear interpolation of the cell is within tolerance at its
    /// centre (all corners must see the ground).
    fn is_accurate(&self, cell: &Cell, centre_ray: Option<Vec2>) -> bool {
        if !cell.all_ground() {
            return false;
        }
        if cell.x1 - cell.x0 <= 1 && cell.y1 - cell.y0 <= 1 {
            return true;
        }
        let (x, y) = cell.middle();
        self.predicts(&cell.predict(x, y), &self.sample_of_ray(centre_ray))
    }

    /// Whether a prediction is within the refinement tolerance of the exact
    /// sample, for the maps the grid serves, with the configured absolute
    /// floors (by default a quarter unit of each format).
    fn predicts(&self, predicted: &Sample, exact: &Sample) -> bool {
        let tolerance = self.config.refine_tolerance;
        let maps = self.config.maps;
        exact.sees_ground()
            && predicted.sees_ground()
            && (!maps.scale()
                || within_tolerance(
                    predicted.scale,
                    exact.scale,
                    tolerance,
                    self.config.scale_floor_px_per_m,
                ))
            && (!maps.line_width()
                || within_tolerance(
                    predicted.line_width,
                    exact.line_width,
                    tolerance,
                    self.config.line_width_floor_px,
                ))
    }

    fn check_refined_for(&self, scale: bool, line_width: bool) -> Result<(), ScaleMapError> {
        let maps = self.config.maps;
        if (scale && !maps.scale()) || (line_width && !maps.line_width()) {
            return Err(ScaleMapError::NotRefinedFor);
        }
        Ok(())
    }

    fn check_output<C: AsRef<[T]>, T>(&self, out: &Image<C, T>) -> Result<(), ScaleMapError> {
        if self.geometry.is_none() {
            return Err(ScaleMapError::NotComputed);
        }
        if out.width() != self.width || out.height() != self.height || out.channels() != 1 {
            return Err(ScaleMapError::SizeMismatch {
                width: self.width,
                height: self.height,
            });
        }
        Ok(())
    }

    /// Expands the S map (Q16.16 px/m) into `out`, which must be the grid's size.
    pub fn fill_scale<C: AsRef<[u32]> + AsMut<[u32]>>(
        &self,
        out: &mut Image<C, u32>,
    ) -> Result<(), ScaleMapError> {
        self.fill_scale_from(out, None)
    }

    /// [`ScaleGrid::fill_scale`] with the rays of refined cells' samples
    /// taken from a [`RayTable`] of this camera and map instead of undistorted
    /// (most of the cost of a cell on the horizon). The rays agree within the
    /// undistortion tolerance; S agrees with the undistorting fill within
    /// 1e-4 of its value (tested).
    pub fn fill_scale_with_rays<C: AsRef<[u32]> + AsMut<[u32]>>(
        &self,
        out: &mut Image<C, u32>,
        rays: &RayTable<&[Vec2]>,
    ) -> Result<(), ScaleMapError> {
        self.fill_scale_from(out, Some(rays))
    }

    fn fill_scale_from<C: AsRef<[u32]> + AsMut<[u32]>>(
        &self,
        out: &mut Image<C, u32>,
        rays: Option<&RayTable<&[Vec2]>>,
    ) -> Result<(), ScaleMapError> {
        self.check_output(out)?;
        self.check_refined_for(true, false)?;
        self.check_rays(rays)?;
        self.expand(&mut MapSink::<ScaleFormat, C>::new(out), rays);
        Ok(())
    }

    fn check_rays(&self, rays: Option<&RayTable<&[Vec2]>>) -> Result<(), ScaleMapError> {
        match (rays, &self.geometry) {
            (Some(table), Some(geometry))
                if !table.is_for(geometry.model(), self.width, self.height, self.transform) =>
            {
                Err(ScaleMapError::RaysForOtherMap)
            }
            _ => Ok(()),
        }
    }

    /// Expands the L map (Q10.6 px) into `out`, which must be the grid's size.
    pub fn fill_line_width<C: AsRef<[u16]> + AsMut<[u16]>>(
        &self,
        out: &mut Image<C, u16>,
    ) -> Result<(), ScaleMapError> {
        self.check_output(out)?;
        self.check_refined_for(false, true)?;
        self.expand(&mut MapSink::<LineWidthFormat, C>::new(out), None);
        Ok(())
    }

    /// The L map row span by row span, without storing what a caller can
    /// compute itself: `visit(span, y, x_start, row)` is called once for every
    /// pixel of the map, in spans of one row, where `span` is `out`'s row `y`
    /// from `x_start` on. A [`LineWidthRow::Linear`] span has not been
    /// written (its values are an arithmetic sequence in fixed point), a
    /// [`LineWidthRow::Stored`] one holds its values, as
    /// [`ScaleGrid::fill_line_width`] would have written them; a
    /// [`LineWidthRow::Sky`] span sees no ground. Whatever `visit` writes into
    /// its span stays: every pixel is visited after anything the expansion
    /// writes there; a `Linear` span holds stale values until `visit` writes
    /// it. The obstacle detector thresholds against L this way without
    /// filling the map.
    ///
    /// Cell by cell (in raster order of the grid's cells), `take_cell(out,
    /// columns, rows)` is asked first whether it takes the pixels the cell
    /// owns itself: when it returns `true` it has written them (the caller
    /// needs no L there: the obstacle detector's all-green cells), and the
    /// cell is neither expanded nor visited.
    ///
    /// With `rays` (a [`RayTable`] of this camera and map), refined cells
    /// take their samples' rays from the table instead of undistorting them.
    #[inline(never)] // its own frame in profiles (benches/callgrind_obstacles.py)
    pub fn visit_line_width<C: AsRef<[u16]> + AsMut<[u16]>>(
        &self,
        out: &mut Image<C, u16>,
        rays: Option<&RayTable<&[Vec2]>>,
        mut take_cell: impl FnMut(&mut Image<C, u16>, Range<u32>, Range<u32>) -> bool,
        mut visit: impl FnMut(&mut [u16], u32, u32, LineWidthRow),
    ) -> Result<(), ScaleMapError> {
        self.check_output(out)?;
        self.check_refined_for(false, true)?;
        self.check_rays(rays)?;
        let cell_rows = self.rows.saturating_sub(1).max(1);
        let cell_columns = self.columns.saturating_sub(1).max(1);
        for row in 0..cell_rows {
            for column in 0..cell_columns {
                let cell = self.cell(column, row);
                // A cell owns its pixels up to, not including, its right and
                // bottom edges, which belong to the next cell (the last cell
                // of a row or column owns its edge): the fill writes cells in
                // this order, so the owner's value is the one that stays.
                let x_end = if column + 1 == cell_columns {
                    cell.x1 + 1
                } else {
                    cell.x1
                };
                let y_end = if row + 1 == cell_rows {
                    cell.y1 + 1
                } else {
                    cell.y1
                };
                if take_cell(out, cell.x0..x_end, cell.y0..y_end) {
                    continue;
                }
                let kind = self.nodes[(row * self.columns + column) as usize].cell;
                if kind == CellKind::Refined {
                    self.expand_refined(&mut MapSink::<LineWidthFormat, C>::new(out), &cell, rays);
                }
                let linear = LinearCell::<LineWidthFormat>::new(&cell);
                for y in cell.y0..y_end {
                    let line = match kind {
                        CellKind::Sky => LineWidthRow::Sky,
                        CellKind::Refined => LineWidthRow::Stored,
                        CellKind::Plain => LineWidthRow::Linear(linear.row(y - cell.y0)),
                    };
                    if let Some(span) = out.row_mut(y).get_mut(cell.x0 as usize..x_end as usize) {
                        visit(span, y, cell.x0, line);
                    }
                }
            }
        }
        Ok(())
    }

    /// Expands both maps in one pass, so refined cells are evaluated once.
    pub fn fill_maps<CS, CL>(
        &self,
        scale: &mut Image<CS, u32>,
        line_width: &mut Image<CL, u16>,
    ) -> Result<(), ScaleMapError>
    where
        CS: AsRef<[u32]> + AsMut<[u32]>,
        CL: AsRef<[u16]> + AsMut<[u16]>,
    {
        self.check_output(scale)?;
        self.check_output(line_width)?;
        self.check_refined_for(true, true)?;
        self.expand(
            &mut (
                MapSink::<ScaleFormat, CS>::new(scale),
                MapSink::<LineWidthFormat, CL>::new(line_width),
            ),
            None,
        );
        Ok(())
    }

    /// The exact per-pixel S map (f32 evaluation at every pixel), in the same
    /// format as [`ScaleGrid::fill_scale`]: the reference that measures the
    /// interpolation, and the baseline of the benchmarks.
    pub fn fill_scale_exact<C: AsRef<[u32]> + AsMut<[u32]>>(
        &self,
        out: &mut Image<C, u32>,
    ) -> Result<(), ScaleMapError> {
        self.check_output(out)?;
        self.expand_exact(&mut MapSink::<ScaleFormat, C>::new(out));
        Ok(())
    }

    /// The exact per-pixel L map, in the format of [`ScaleGrid::fill_line_width`].
    pub fn fill_line_width_exact<C: AsRef<[u16]> + AsMut<[u16]>>(
        &self,
        out: &mut Image<C, u16>,
    ) -> Result<(), ScaleMapError> {
        self.check_output(out)?;
        self.expand_exact(&mut MapSink::<LineWidthFormat, C>::new(out));
        Ok(())
    }

    /// Both exact per-pixel maps in one pass (one evaluation per pixel).
    pub fn fill_maps_exact<CS, CL>(
        &self,
        scale: &mut Image<CS, u32>,
        line_width: &mut Image<CL, u16>,
    ) -> Result<(), ScaleMapError>
    where
        CS: AsRef<[u32]> + AsMut<[u32]>,
        CL: AsRef<[u16]> + AsMut<[u16]>,
    {
        self.check_output(scale)?;
        self.check_output(line_width)?;
        self.expand_exact(&mut (
            MapSink::<ScaleFormat, CS>::new(scale),
            MapSink::<LineWidthFormat, CL>::new(line_width),
        ));
        Ok(())
    }

    /// Exact S (px/m) and L (px) at one map pixel, or `None` if it sees no ground.
    pub fn exact_at(&self, x: u32, y: u32) -> Option<(f32, f32)> {
        let sample = self.sample(x, y);
        sample
            .sees_ground()
            .then_some((sample.scale, sample.line_width))
    }

    /// The first map row that may see the ground: the top row of the first
    /// row of cells with a cell that is not all sky. Every row above it is
    /// sky in the maps (and [`LineWidthRow::Sky`] to
    /// [`ScaleGrid::visit_line_width`]); `None` before the first
    /// [`ScaleGrid::compute`] or when no cell sees the ground.
    pub fn first_ground_row(&self) -> Option<u32> {
        self.geometry?;
        (0..self.rows.saturating_sub(1).max(1))
            .find(|&row| {
                (0..self.columns.saturating_sub(1).max(1)).any(|column| {
                    self.nodes
                        .get((row * self.columns + column) as usize)
                        .is_some_and(|node| node.cell != CellKind::Sky)
                })
            })
            .map(|row| node_position(row, self.height))
    }

    /// How many grid cells are plain, refined and sky.
    pub fn cell_counts(&self) -> CellCounts {
        let mut counts = CellCounts::default();
        if self.geometry.is_none() {
            return counts;
        }
        for row in 0..self.rows.saturating_sub(1).max(1) {
            for column in 0..self.columns.saturating_sub(1).max(1) {
                match self.nodes[(row * self.columns + column) as usize].cell {
                    CellKind::Plain => counts.plain += 1,
                    CellKind::Refined => counts.refined += 1,
                    CellKind::Sky => counts.sky += 1,
                }
            }
        }
        counts
    }

    /// Number of grid nodes that see the ground.
    pub fn ground_nodes(&self) -> usize {
        let used = (self.columns * self.rows) as usize;
        self.nodes[..used.min(NODES)]
            .iter()
            .filter(|node| node.sample.sees_ground())
            .count()
    }

    fn expand_exact(&self, sink: &mut impl Sink) {
        for y in 0..self.height {
            for x in 0..self.width {
                sink.pixel(x, y, &self.sample(x, y));
            }
        }
    }

    fn expand(&self, sink: &mut impl Sink, rays: Option<&RayTable<&[Vec2]>>) {
        for row in 0..self.rows.saturating_sub(1).max(1) {
            for column in 0..self.columns.saturating_sub(1).max(1) {
                let cell = self.cell(column, row);
                match self.nodes[(row * self.columns + column) as usize].cell {
                    CellKind::Plain => sink.bilinear(&cell),
                    CellKind::Sky => sink.sky(&cell),
                    CellKind::Refined => self.expand_refined(sink, &cell, rays),
                }
            }
        }
    }

    /// Splits a cell until each part is accurate, sky, or a single pixel.
    ///
    /// The split is anisotropic: along the axis whose edge midpoints are
    /// mispredicted, or, for a cell that straddles the horizon, across the
    /// horizon only. So the band under a level horizon becomes thin full-width
    /// rows rather than a quadtree of small squares. A span of two pixels is
    /// split into its two lines. Depth is bounded by 2·(log2(32) + 1).
    fn expand_refined(&self, sink: &mut impl Sink, cell: &Cell, rays: Option<&RayTable<&[Vec2]>>) {
        let (w, h) = (cell.x1 - cell.x0, cell.y1 - cell.y0);
        if !cell.any_ground() {
            sink.sky(cell);
            return;
        }
        if w == 0 && h == 0 {
            sink.pixel(cell.x0, cell.y0, &cell.corners[0]);
            return;
        }
        let (xm, ym) = cell.middle();
        let [tl, tr, bl, br] = cell.corners;
        let (x0, y0, x1, y1) = (cell.x0, cell.y0, cell.x1, cell.y1);
        // Exact samples at the centre and the edge midpoints, kept once
        // evaluated: the tests below and the split share them.
        let (mut centre, mut top, mut bottom, mut left, mut right) = (None, None, None, None, None);
        let (split_x, split_y) = if cell.all_ground() {
            if w <= 1 && h <= 1 {
                (w == 1, h == 1)
            } else if self.predicts(
                &cell.predict(xm, ym),
                centre.insert(self.sample_in(cell, xm, ym, rays)),
            ) {
                sink.bilinear(cell);
                return;
            } else {
                // Which direction bends: test the edge midpoints.
                let along = |a: &Sample, b: &Sample, t: f32, exact: &Sample| {
                    let predicted = Sample {
                        scale: a.scale + (b.scale - a.scale) * t,
                        line_width: a.line_width + (b.line_width - a.line_width) * t,
                        normalised: a.normalised.lerp(b.normalised, t),
                    };
                    self.predicts(&predicted, exact)
                };
                let tx = fraction(xm - x0, w);
                let ty = fraction(ym - y0, h);
                let x_bad = w >= 2
                    && (!along(&tl, &tr, tx, top.insert(self.sample_in(cell, xm, y0, rays)))
                        || !along(
                            &bl,
                            &br,
                            tx,
                            bottom.insert(self.sample_in(cell, xm, y1, rays)),
                        ));
                let y_bad = h >= 2
                    && (!along(
                        &tl,
                        &bl,
                        ty,
                        left.insert(self.sample_in(cell, x0, ym, rays)),
                    ) || !along(
                        &tr,
                        &br,
                        ty,
                        right.insert(self.sample_in(cell, x1, ym, rays)),
                    ));
                if x_bad || y_bad {
                    (x_bad || w == 1, y_bad || h == 1)
                } else {
                    (w >= 1, h >= 1)
                }
            }
        } else {
            let g = cell.corners.map(|c| c.sees_ground());
            if g[0] == g[1] && g[2] == g[3] {
                (false, true)
            } else if g[0] == g[2] && g[1] == g[3] {
                (true, false)
            } else {
                (w >= 1, h >= 1)
            }
        };
        let top = || top.unwrap_or_else(|| self.sample_in(cell, xm, y0, rays));
        let bottom = || bottom.unwrap_or_else(|| self.sample_in(cell, xm, y1, rays));
        let left = || left.unwrap_or_else(|| self.sample_in(cell, x0, ym, rays));
        let right = || right.unwrap_or_else(|| self.sample_in(cell, x1, ym, rays));
        let part = |x0, y0, x1, y1, corners| Cell {
            x0,
            y0,
            x1,
            y1,
            corners,
        };
        if split_x && split_y && w >= 2 && h >= 2 {
            let (top, left, right, bottom) = (top(), left(), right(), bottom());
            let centre = centre.unwrap_or_else(|| self.sample_in(cell, xm, ym, rays));
            self.expand_refined(sink, &part(x0, y0, xm, ym, [tl, top, left, centre]), rays);
            self.expand_refined(sink, &part(xm, y0, x1, ym, [top, tr, centre, right]), rays);
            self.expand_refined(
                sink,
                &part(x0, ym, xm, y1, [left, centre, bl, bottom]),
                rays,
            );
            self.expand_refined(
                sink,
                &part(xm, ym, x1, y1, [centre, right, bottom, br]),
                rays,
            );
        } else if split_y && h >= 2 {
            let (left, right) = (left(), right());
            self.expand_refined(sink, &part(x0, y0, x1, ym, [tl, tr, left, right]), rays);
            self.expand_refined(sink, &part(x0, ym, x1, y1, [left, right, bl, br]), rays);
        } else if split_y && h == 1 {
            // Two rows: each its own line.
            self.expand_refined(sink, &part(x0, y0, x1, y0, [tl, tr, tl, tr]), rays);
            self.expand_refined(sink, &part(x0, y1, x1, y1, [bl, br, bl, br]), rays);
        } else if split_x && w >= 2 {
            let top = top();
            let bottom = if h == 0 { top } else { bottom() };
            self.expand_refined(sink, &part(x0, y0, xm, y1, [tl, top, bl, bottom]), rays);
            self.expand_refined(sink, &part(xm, y0, x1, y1, [top, tr, bottom, br]), rays);
        } else {
            // Two columns (w == 1), each its own line.
            self.expand_refined(sink, &part(x0, y0, x0, y1, [tl, tl, bl, bl]), rays);
            self.expand_refined(sink, &part(x1, y0, x1, y1, [tr, tr, br, br]), rays);
        }
    }
}

/// Where expanded values go: one map, or two at once.
trait Sink {
    /// Bilinear expansion of a cell whose corners all see the ground.
    fn bilinear(&mut self, cell: &Cell);
    /// A cell that sees no ground.
    fn sky(&mut self, cell: &Cell);
    /// One exactly evaluated pixel.
    fn pixel(&mut self, x: u32, y: u32, sample: &Sample);
}

struct MapSink<'a, F: MapFormat, C> {
    out: &'a mut Image<C, F::Value>,
}

impl<'a, F: MapFormat, C> MapSink<'a, F, C> {
    fn new(out: &'a mut Image<C, F::Value>) -> Self {
        Self { out }
    }
}

impl<F: MapFormat, C: AsRef<[F::Value]> + AsMut<[F::Value]>> Sink for MapSink<'_, F, C> {
    fn bilinear(&mut self, cell: &Cell) {
        fill_bilinear::<F, C>(self.out, cell);
    }

    fn sky(&mut self, cell: &Cell) {
        for y in cell.y0..=cell.y1 {
            if let Some(span) = self
                .out
                .row_mut(y)
                .get_mut(cell.x0 as usize..=cell.x1 as usize)
            {
                span.fill(F::NO_GROUND);
            }
        }
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        let value = if sample.sees_ground() {
            F::from_raw((to_fixed::<F>(sample) + (1 << (EXTRA_BITS - 1))) >> EXTRA_BITS)
        } else {
            F::NO_GROUND
        };
        if let Some(pixel) = self.out.row_mut(y).get_mut(x as usize) {
            *pixel = value;
        }
    }
}

impl<A: Sink, B: Sink> Sink for (A, B) {
    fn bilinear(&mut self, cell: &Cell) {
        self.0.bilinear(cell);
        self.1.bilinear(cell);
    }

    fn sky(&mut self, cell: &Cell) {
        self.0.sky(cell);
        self.1.sky(cell);
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        self.0.pixel(x, y, sample);
        self.1.pixel(x, y, sample);
    }
}

/// How [`ScaleGrid::visit_line_width`] hands over one row span of L.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineWidthRow {
    /// No ground: every value is [`NO_GROUND_LINE_WIDTH`].
    Sky,
    /// The span holds its values.
    Stored,
    /// The values follow [`LinearRow::value`]; the span was not written.
    Linear(LinearRow),
}

/// One row of a bilinear cell in fixed point: the value of pixel `j` of the
/// row is `(start + j · step) >> 16`, clamped below the sentinel, which is
/// monotonic in `j`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LinearRow {
    start: i64,
    step: i64,
}

impl LinearRow {
    /// Value of pixel `j` of the row, Q10.6 px (what the fill stores).
    #[inline(always)]
    pub fn value(&self, j: u32) -> u16 {
        LineWidthFormat::from_raw((self.start + j as i64 * self.step) >> EXTRA_BITS)
    }

    /// The smallest and largest value of pixels `0 .. len` (`len` ≥ 1).
    pub fn bounds(&self, len: u32) -> (u16, u16) {
        let (first, last) = (self.value(0), self.value(len.saturating_sub(1)));
        (first.min(last), first.max(last))
    }
}

/// The integer bilinear interpolation of a cell whose corners all see the
/// ground: per row one division for the step; then pixel `j` of the row is
/// `start + j · step` (the fill adds the step pixel by pixel, which is the
/// same integer).
struct LinearCell<F> {
    corners: [i64; 4],
    width: i64,
    height: i64,
    format: core::marker::PhantomData<F>,
}

impl<F: MapFormat> LinearCell<F> {
    fn new(cell: &Cell) -> Self {
        Self {
            corners: cell.corners.map(|s| to_fixed::<F>(&s)),
            width: (cell.x1 - cell.x0) as i64,
            height: (cell.y1 - cell.y0) as i64,
            format: core::marker::PhantomData,
        }
    }

    /// Row `k` of the cell (0 = its top row).
    fn row(&self, k: u32) -> LinearRow {
        let [a, b, c, d] = self.corners;
        let k = k as i64;
        let (left, right) = if self.height == 0 {
            (a, b)
        } else {
            (
                a + divide((c - a) * k, self.height),
                b + divide((d - b) * k, self.height),
            )
        };
        let step = if self.width == 0 {
            0
        } else {
            divide(right - left, self.width)
        };
        LinearRow {
            start: left + (1i64 << (EXTRA_BITS - 1)),
            step,
        }
    }
}

/// `numerator / divisor` (truncating, as `/`), with the grid stride as a
/// constant: almost every cell spans 32 pixels, and a 64-bit division by a
/// constant power of two is a shift instead of a division instruction.
#[inline(always)]
fn divide(numerator: i64, divisor: i64) -> i64 {
    if divisor == GRID_STRIDE_PX as i64 {
        numerator / GRID_STRIDE_PX as i64
    } else {
        numerator / divisor
    }
}

/// Bilinear expansion of a cell whose corners all see the ground, in integer
/// arithmetic: per row one division for the step, per pixel an add and a shift.
fn fill_bilinear<F: MapFormat, C: AsRef<[F::Value]> + AsMut<[F::Value]>>(
    out: &mut Image<C, F::Value>,
    cell: &Cell,
) {
    let linear = LinearCell::<F>::new(cell);
    for (k, y) in (cell.y0..=cell.y1).enumerate() {
        let LinearRow { start, step } = linear.row(k as u32);
        let Some(span) = out.row_mut(y).get_mut(cell.x0 as usize..=cell.x1 as usize) else {
            continue;
        };
        let mut accumulator = start;
        for pixel in span {
            *pixel = F::from_raw(accumulator >> EXTRA_BITS);
            accumulator += step;
        }
    }
}

#[cfg(test)]
mod tests {
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::camera::tests::{blackfly_intrinsics, fisheye, wide_plumb_bob};
    use crate::camera::{CameraModel, Distortion, Intrinsics};
    use crate::pose::CameraPose;

    type Grid = ScaleGrid<2048>;

    fn pose(height_m: f32, pitch_deg: f32, roll_deg: f32) -> CameraPose {
        CameraPose::from_height_and_angles(
            height_m,
            0.1,
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
        )
        .unwrap()
    }

    fn small_wide_camera() -> CameraModel {
        let intrinsics = Intrinsics {
            fx: 311.0,
            fy: 311.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
        };
        CameraModel::new(intrinsics, *wide_plumb_bob().distortion()).unwrap()
    }

    fn maps(grid: &Grid, exact: bool) -> (Vec<u32>, Vec<u16>) {
        let (w, h) = (grid.width, grid.height);
        let mut scale = vec![0u32; (w * h) as usize];
        let mut line = vec![0u16; (w * h) as usize];
        let mut scale_image = Image::new(&mut scale[..], w, h).unwrap();
        let mut line_image = Image::new(&mut line[..], w, h).unwrap();
        if exact {
            grid.fill_maps_exact(&mut scale_image, &mut line_image)
                .unwrap();
        } else {
            grid.fill_maps(&mut scale_image, &mut line_image).unwrap();
        }
        (scale, line)
    }

    #[test]
    fn one_map_alone_equals_both_at_once() {
        let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 12.0, 4.0));
        let mut grid = Grid::new();
        grid.compute(
            &geometry,
            640,
            480,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        let (scale, line) = maps(&grid, false);
        let mut alone = vec![0u32; scale.len()];
        grid.fill_scale(&mut Image::new(&mut alone[..], 640, 480).unwrap())
            .unwrap();
        assert_eq!(alone, scale);
        let mut alone = vec![0u16; line.len()];
        grid.fill_line_width(&mut Image::new(&mut alone[..], 640, 480).unwrap())
            .unwrap();
        assert_eq!(alone, line);
        let mut exact = vec![0u16; line.len()];
        grid.fill_line_width_exact(&mut Image::new(&mut exact[..], 640, 480).unwrap())
            .unwrap();
        assert_eq!(exact, maps(&grid, true).1);
    }

    /// Relative errors of the interpolated maps against the exact ones, and the
    /// number of pixels where they disagree on seeing the ground.
    fn errors(grid: &Grid) -> (Vec<f32>, Vec<f32>, usize) {
        let (scale, line) = maps(grid, false);
        let (exact_scale, exact_line) = maps(grid, true);
        let mut mismatches = 0;
        let (mut scale_errors, mut line_errors) = (Vec::new(), Vec::new());
        for i in 0..scale.len() {
            match (scale_px_per_m(scale[i]), scale_px_per_m(exact_scale[i])) {
                (Some(a), Some(b)) => scale_errors.push((a - b).abs() / b),
                (None, None) => {}
                _ => mismatches += 1,
            }
            match (line_width_px(line[i]), line_width_px(exact_line[i])) {
                (Some(a), Some(b)) if b > 0.5 => line_errors.push((a - b).abs() / b),
                (Some(_), Some(_)) | (None, None) => {}
                _ => mismatches += 1,
            }
        }
        (scale_errors, line_errors, mismatches)
    }

    fn percentile(mut values: Vec<f32>, fraction: f32) -> f32 {
        values.sort_by(f32::total_cmp);
        values[((values.len() - 1) as f32 * fraction) as usize]
    }

    #[test]
    fn straight_down_pinhole_is_f_over_h_everywhere() {
        let camera = CameraModel::new(blackfly_intrinsics(), Distortion::None).unwrap();
        let geometry = CameraGeometry::new(camera, pose(0.5, 90.0, 0.0));
        let mut grid = Grid::new();
        grid.compute(
            &geometry,
            1440,
            1088,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        let (scale, line) = maps(&grid, false);
        let expected_scale = (1400.0 * 65536.0) as u32;
        let expected_line = (0.05 * 1400.0 * 64.0f32).round() as u16;
        // f32 carries 24 bits: at 1400 px/m that is 8 units of Q16.16.
        assert!(
            scale.iter().all(|s| s.abs_diff(expected_scale) <= 16),
            "{}",
            scale[0]
        );
        assert!(line.iter().all(|l| *l == expected_line));
        assert_eq!(grid.ground_nodes(), Grid::nodes_needed(1440, 1088));
    }

    #[test]
    fn interpolation_tracks_the_exact_map_across_poses_and_lenses() {
        let cameras = [
            small_wide_camera(),
            CameraModel::new(*small_wide_camera().intrinsics(), Distortion::None).unwrap(),
        ];
        for camera in cameras {
            for (height, pitch, roll) in [(0.35, 5.0, 8.0), (0.55, 35.0, -10.0), (0.9, 70.0, 3.0)] {
                let geometry = CameraGeometry::new(camera, pose(height, pitch, roll));
                let mut grid = Grid::new();
                grid.compute(
                    &geometry,
                    640,
                    480,
                    MapTransform::IDENTITY,
                    ScaleGridConfig::default(),
                )
                .unwrap();
                let (scale_errors, line_errors, mismatches) = errors(&grid);
                assert_eq!(
                    mismatches, 0,
                    "ground/sky disagreement at pose {height} {pitch} {roll}"
                );
                assert!(scale_errors.len() > 1000);
                let p99 = percentile(scale_errors.clone(), 0.99);
                let max = percentile(scale_errors, 1.0);
                assert!(
                    p99 < 0.01 && max < 0.05,
                    "S p99 {p99} max {max} at {pitch}°"
                );
                let line_p99 = percentile(line_errors, 0.99);
                assert!(line_p99 < 0.02, "L p99 {line_p99} at {pitch}°");
            }
        }
    }

    #[test]
    fn maps_at_another_resolution_are_in_map_pixels() {
        let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.6, 40.0, 0.0));
        let mut full = Grid::new();
        full.compute(
            &geometry,
            1440,
            1088,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        // A quarter-resolution map whose pixel (x, y) is camera pixel (4x + 1.5, 4y + 1.5).
        let mut quarter = ScaleGrid::<256>::new();
        let transform = MapTransform::new(4.0, 1.5, 1.5).unwrap();
        quarter
            .compute(&geometry, 360, 272, transform, ScaleGridConfig::default())
            .unwrap();
        let (s_camera, l_camera) = full.exact_at(4 * 100 + 1, 4 * 200 + 1).unwrap();
        let (s_map, l_map) = quarter.exact_at(100, 200).unwrap();
        // Camera pixel 401.5 vs 401: the maps vary slowly, 0.2 % is ample.
        assert!((s_map * 4.0 - s_camera).abs() < s_camera * 2e-3);
        assert!((l_map * 4.0 - l_camera).abs() < l_camera * 2e-3);
    }

    #[test]
    fn a_grid_for_one_map_refines_less_and_keeps_that_map() {
        let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 4.0, 3.0));
        let (w, h) = (640, 480);
        let config = |maps| ScaleGridConfig {
            refine_tolerance: 0.03,
            maps,
            ..ScaleGridConfig::default()
        };
        let mut both = Grid::new();
        both.compute(
            &geometry,
            w,
            h,
            MapTransform::IDENTITY,
            config(GridMaps::Both),
        )
        .unwrap();
        let (mut exact_scale, mut exact_line) =
            (vec![0u32; (w * h) as usize], vec![0u16; (w * h) as usize]);
        both.fill_maps_exact(
            &mut Image::new(&mut exact_scale[..], w, h).unwrap(),
            &mut Image::new(&mut exact_line[..], w, h).unwrap(),
        )
        .unwrap();
        let mut fewer = 0;
        for maps in [GridMaps::Scale, GridMaps::LineWidth] {
            let mut one = Grid::new();
            one.compute(&geometry, w, h, MapTransform::IDENTITY, config(maps))
                .unwrap();
            assert!(one.cell_counts().refined <= both.cell_counts().refined);
            fewer += (one.cell_counts().refined < both.cell_counts().refined) as u32;
            let mut scale = vec![0u32; (w * h) as usize];
            let mut line = vec![0u16; (w * h) as usize];
            let mut scale_image = Image::new(&mut scale[..], w, h).unwrap();
            let mut line_image = Image::new(&mut line[..], w, h).unwrap();
            let mut errors = Vec::new();
            if maps == GridMaps::Scale {
                one.fill_scale(&mut scale_image).unwrap();
                assert_eq!(
                    one.fill_line_width(&mut line_image),
                    Err(ScaleMapError::NotRefinedFor)
                );
                for (a, b) in scale.iter().zip(&exact_scale) {
                    if let (Some(a), Some(b)) = (scale_px_per_m(*a), scale_px_per_m(*b)) {
                        errors.push((a - b).abs() / b);
                    }
                }
            } else {
                one.fill_line_width(&mut line_image).unwrap();
                assert_eq!(
                    one.fill_scale(&mut scale_image),
                    Err(ScaleMapError::NotRefinedFor)
                );
                for (a, b) in line.iter().zip(&exact_line) {
                    if let (Some(a), Some(b)) = (line_width_px(*a), line_width_px(*b)) {
                        if b > 0.5 {
                            errors.push((a - b).abs() / b);
                        }
                    }
                }
            }
            assert!(percentile(errors, 0.99) < 0.03, "{maps:?}");
        }
        assert!(fewer > 0);
    }

    #[test]
    fn a_ray_table_gives_the_undistorted_maps() {
        // Horizon in view (refined cells), a letterbox-like transform: S and L
        // from the table agree with the undistorting fill within the
        // undistortion tolerance; a table of another map is refused.
        let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 4.0, 3.0));
        let (w, h) = (208, 160);
        let transform = MapTransform::new(640.0 / 208.0, 1.0, 2.0).unwrap();
        let model = *geometry.model();
        let table =
            RayTable::build(&model, w, h, transform, vec![Vec2::ZERO; (w * h) as usize]).unwrap();
        for maps in [GridMaps::Scale, GridMaps::LineWidth] {
            let config = ScaleGridConfig {
                maps,
                ..ScaleGridConfig::default()
            };
            let mut grid = Grid::new();
            grid.compute(&geometry, w, h, transform, config).unwrap();
            assert!(grid.cell_counts().refined > 0);
            let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * b.abs() + 1.5 / 64.0;
            if maps == GridMaps::Scale {
                let (mut with, mut without) =
                    (vec![0u32; (w * h) as usize], vec![0u32; (w * h) as usize]);
                grid.fill_scale(&mut Image::new(&mut without[..], w, h).unwrap())
                    .unwrap();
                grid.fill_scale_with_rays(
                    &mut Image::new(&mut with[..], w, h).unwrap(),
                    &table.view(),
                )
                .unwrap();
                for (a, b) in with.iter().zip(&without) {
                    match (scale_px_per_m(*a), scale_px_per_m(*b)) {
                        (Some(a), Some(b)) => assert!(close(a, b), "{a} {b}"),
                        (a, b) => assert_eq!(a.is_some(), b.is_some()),
                    }
                }
            } else {
                let mut without = vec![0u16; (w * h) as usize];
                grid.fill_line_width(&mut Image::new(&mut without[..], w, h).unwrap())
                    .unwrap();
                let mut with = vec![0u16; (w * h) as usize];
                let view = table.view();
                let mut image = Image::new(&mut with[..], w, h).unwrap();
                grid.visit_line_width(
                    &mut image,
                    Some(&view),
                    |_, _, _| false,
                    |span, _, _, line| {
                        if let LineWidthRow::Linear(row) = line {
                            for (j, value) in span.iter_mut().enumerate() {
                                *value = row.value(j as u32);
                            }
                        } else if line == LineWidthRow::Sky {
                            span.fill(NO_GROUND_LINE_WIDTH);
                        }
                    },
                )
                .unwrap();
                for (a, b) in with.iter().zip(&without) {
                    match (line_width_px(*a), line_width_px(*b)) {
                        (Some(a), Some(b)) => assert!(close(a, b), "{a} {b}"),
                        (a, b) => assert_eq!(a.is_some(), b.is_some()),
                    }
                }
            }
        }
        let other = RayTable::build(
            &model,
            w,
            h,
            MapTransform::IDENTITY,
            vec![Vec2::ZERO; (w * h) as usize],
        )
        .unwrap();
        let mut grid = Grid::new();
        let config = ScaleGridConfig {
            maps: GridMaps::Scale,
            ..ScaleGridConfig::default()
        };
        grid.compute(&geometry, w, h, transform, config).unwrap();
        let mut out = vec![0u32; (w * h) as usize];
        assert_eq!(
            grid.fill_scale_with_rays(&mut Image::new(&mut out[..], w, h).unwrap(), &other.view()),
            Err(ScaleMapError::RaysForOtherMap)
        );
        assert_eq!(
            RayTable::build(&model, w, h, transform, vec![Vec2::ZERO; 10]).err(),
            Some(ScaleMapError::RayStorageTooSmall {
                needed: (w * h) as usize
            })
        );
    }

    #[test]
    fn kept_rays_give_the_maps_of_a_fresh_grid() {
        // One grid through three poses and a camera change, against a new
        // grid for each: the maps must be the same bit for bit.
        let wide = small_wide_camera();
        let steps = [
            (wide, pose(0.5, 12.0, 4.0)),
            (wide, pose(0.45, 6.0, -3.0)),
            (fisheye(), pose(0.5, 20.0, 5.0)),
            (wide, pose(0.55, 30.0, 1.0)),
        ];
        let mut kept = Grid::new();
        for (camera, camera_pose) in steps {
            let geometry = CameraGeometry::new(camera, camera_pose);
            let config = ScaleGridConfig::default();
            let mut fresh = Grid::new();
            for grid in [&mut kept, &mut fresh] {
                grid.compute(&geometry, 640, 480, MapTransform::IDENTITY, config)
                    .unwrap();
            }
            assert_eq!(kept.cell_counts(), fresh.cell_counts());
            assert!(maps(&kept, false) == maps(&fresh, false));
        }
    }

    #[test]
    fn visiting_sees_the_filled_line_width_map() {
        // Horizon in view (plain, refined and sky cells), an odd size whose
        // last cells are partial, and a fisheye; every pixel visited once.
        let cases = [
            (small_wide_camera(), pose(0.5, 4.0, 3.0), 640, 480),
            (small_wide_camera(), pose(0.5, 12.0, -6.0), 333, 250),
            (fisheye(), pose(0.5, 20.0, 5.0), 1440, 1088),
        ];
        for (camera, camera_pose, width, height) in cases {
            let geometry = CameraGeometry::new(camera, camera_pose);
            let mut grid = Grid::new();
            let config = ScaleGridConfig::default();
            grid.compute(&geometry, width, height, MapTransform::IDENTITY, config)
                .unwrap();
            let counts = grid.cell_counts();
            let mut filled = vec![0u16; (width * height) as usize];
            grid.fill_line_width(&mut Image::new(&mut filled[..], width, height).unwrap())
                .unwrap();
            let mut visited = vec![7u16; filled.len()];
            let mut seen = vec![0u8; filled.len()];
            let mut image = Image::new(&mut visited[..], width, height).unwrap();
            // Every third cell is taken whole (its pixels marked); the rest
            // are visited span by span.
            const TAKEN: u16 = 9999;
            let mut taken = vec![false; filled.len()];
            let take = |image: &mut Image<&mut [u16], u16>, xs: Range<u32>, ys: Range<u32>| {
                if (xs.start / GRID_STRIDE_PX + ys.start / GRID_STRIDE_PX) % 3 != 0 {
                    return false;
                }
                for y in ys {
                    for x in xs.clone() {
                        image.row_mut(y)[x as usize] = TAKEN;
                        taken[(y * width + x) as usize] = true;
                    }
                }
                true
            };
            grid.visit_line_width(&mut image, None, take, |span, y, x_start, line| {
                for (j, value) in span.iter_mut().enumerate() {
                    *value = match line {
                        LineWidthRow::Sky => NO_GROUND_LINE_WIDTH,
                        LineWidthRow::Stored => *value,
                        LineWidthRow::Linear(row) => row.value(j as u32),
                    };
                    seen[(y * width + x_start) as usize + j] += 1;
                }
                if let LineWidthRow::Linear(row) = line {
                    let (low, high) = row.bounds(span.len() as u32);
                    assert!(span.iter().all(|v| (low..=high).contains(v)));
                }
            })
            .unwrap();
            // Every pixel is either taken or visited once.
            assert!(seen.iter().zip(&taken).all(|(&n, &t)| n == u8::from(!t)));
            let expected: Vec<u16> = filled
                .iter()
                .zip(&taken)
                .map(|(&value, &t)| if t { TAKEN } else { value })
                .collect();
            assert_eq!(visited, expected, "{width}x{height} {counts:?}");
        }
    }

    #[test]
    fn fisheye_maps_are_refined_where_needed() {
        let geometry = CameraGeometry::new(fisheye(), pose(0.5, 20.0, 5.0));
        let mut grid = Grid::new();
        grid.compute(
            &geometry,
            1440,
            1088,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        let (scale_errors, _, mismatches) = errors(&grid);
        assert!(mismatches < 50, "{mismatches}");
        assert!(percentile(scale_errors, 0.99) < 0.01);
    }

    #[test]
    fn bad_requests_are_errors() {
        let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.5, 30.0, 0.0));
        let mut tiny = ScaleGrid::<10>::new();
        let config = ScaleGridConfig::default();
        assert_eq!(
            tiny.compute(&geometry, 1440, 1088, MapTransform::IDENTITY, config),
            Err(ScaleMapError::GridTooSmall { needed: 46 * 35 })
        );
        let mut out = [0u32; 4];
        let mut image = Image::new(&mut out[..], 2, 2).unwrap();
        assert_eq!(tiny.fill_scale(&mut image), Err(ScaleMapError::NotComputed));
        let mut grid = Grid::new();
        assert_eq!(
            grid.compute(&geometry, 0, 10, MapTransform::IDENTITY, config),
            Err(ScaleMapError::ZeroSize)
        );
        let bad = ScaleGridConfig {
            line_width_m: f32::NAN,
            ..config
        };
        assert_eq!(
            grid.compute(&geometry, 64, 64, MapTransform::IDENTITY, bad),
            Err(ScaleMapError::InvalidConfig)
        );
        grid.compute(&geometry, 64, 64, MapTransform::IDENTITY, config)
            .unwrap();
        assert_eq!(
            grid.fill_scale(&mut image),
            Err(ScaleMapError::SizeMismatch {
                width: 64,
                height: 64
            })
        );
        assert_eq!(
            MapTransform::new(0.0, 0.0, 0.0),
            Err(ScaleMapError::InvalidTransform)
        );
        // A long lens 2 cm above the field: 250 px/m line width overflows nothing,
        // but S = 10⁶ px/m is beyond Q16.16.
        let long_lens = CameraModel::new(
            Intrinsics {
                fx: 20_000.0,
                fy: 20_000.0,
                ..blackfly_intrinsics()
            },
            Distortion::None,
        )
        .unwrap();
        let close = CameraGeometry::new(long_lens, pose(0.02, 90.0, 0.0));
        assert!(matches!(
            grid.compute(&close, 64, 64, MapTransform::IDENTITY, config),
            Err(ScaleMapError::ScaleOutOfRange { .. })
                | Err(ScaleMapError::LineWidthOutOfRange { .. })
        ));
    }

    #[test]
    fn sky_only_camera_fills_the_sentinel() {
        let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.5, -80.0, 0.0));
        let mut grid = ScaleGrid::<64>::new();
        grid.compute(
            &geometry,
            100,
            80,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        assert_eq!(grid.ground_nodes(), 0);
        let mut out = vec![0u16; 8000];
        grid.fill_line_width(&mut Image::new(&mut out[..], 100, 80).unwrap())
            .unwrap();
        assert!(out.iter().all(|v| *v == NO_GROUND_LINE_WIDTH));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// Any pose and map size: compute either succeeds or returns an error,
        /// and fill never panics or leaves a pixel unwritten.
        #[test]
        fn any_pose_fills_without_panicking(
            height in 0.01f32..5.0,
            yaw in -4.0f32..4.0,
            pitch in -4.0f32..4.0,
            roll in -4.0f32..4.0,
            width in 1u32..200,
            map_height in 1u32..150,
            fisheye_lens in proptest::bool::ANY,
        ) {
            let camera = if fisheye_lens { fisheye() } else { wide_plumb_bob() };
            let pose = CameraPose::from_height_and_angles(height, yaw, pitch, roll).unwrap();
            let geometry = CameraGeometry::new(camera, pose);
            let mut grid = ScaleGrid::<64>::new();
            let transform = MapTransform::new(1440.0 / width as f32, 0.0, 0.0).unwrap();
            if grid.compute(&geometry, width, map_height, transform, ScaleGridConfig::default()).is_ok() {
                const UNWRITTEN: u16 = 0xABCD;
                let mut out = vec![UNWRITTEN; (width * map_height) as usize];
                grid.fill_line_width(&mut Image::new(&mut out[..], width, map_height).unwrap()).unwrap();
                proptest::prop_assert!(out.iter().all(|v| *v != UNWRITTEN));
            }
        }
    }
}
