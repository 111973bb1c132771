//! The grid itself: exact samples at the nodes every [`GRID_STRIDE_PX`]
//! pixels, each cell classified as plain, refined or sky, and the nodes' and
//! cell centres' rays kept from frame to frame.

use glam::Vec2;

use super::rays::{RayKey, RayTable};
use super::{
    MapTransform, ScaleGridConfig, ScaleMapError, GRID_STRIDE_PX, MAX_LINE_WIDTH_PX,
    MAX_SCALE_PX_PER_M,
};
use crate::coords::{Pixel, Point2};
use crate::projection::{CameraGeometry, LocalScale, ProjectionError};

/// Exact S and L at one sample point, in map units; `scale < 0` marks a
/// point that sees no ground. `normalised` (the undistorted ray) seeds the
/// undistortion of nearby samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub(crate) scale: f32,
    pub(crate) line_width: f32,
    pub(crate) normalised: Vec2,
}

impl Sample {
    pub(crate) const NO_GROUND: Self = Self {
        scale: -1.0,
        line_width: -1.0,
        normalised: Vec2::NAN,
    };

    pub(crate) fn sees_ground(&self) -> bool {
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
pub(crate) enum CellKind {
    Plain,
    Sky,
    Refined,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub(crate) sample: Sample,
    /// Kind of the cell whose top-left corner this node is.
    pub(crate) cell: CellKind,
    /// The node pixel's ray (normalised coordinates), kept from frame to
    /// frame: it depends on the camera model alone, not on the pose, and
    /// undistortion is most of a sample's cost.
    pub(crate) ray: Option<Vec2>,
    /// The ray of the centre of the cell whose top-left corner this node is,
    /// where all four corners have one.
    pub(crate) centre_ray: Option<Vec2>,
}

/// Number of grid nodes along an axis of `size` pixels.
pub(crate) const fn node_count(size: u32) -> u32 {
    if size <= 1 {
        1
    } else {
        (size - 1).div_ceil(GRID_STRIDE_PX) + 1
    }
}

/// Pixel position of node `index` along an axis of `size` pixels.
pub(crate) fn node_position(index: u32, size: u32) -> u32 {
    (index * GRID_STRIDE_PX).min(size - 1)
}

/// The exact-grid workspace for maps of up to `NODES` grid nodes, in static
/// storage: `ScaleGrid::<1610>` covers 1440×1088, `ScaleGrid::<80>` 320×240
/// (see [`ScaleGrid::nodes_needed`]). It holds no heap memory; on a
/// microcontroller put it in a `static`.
pub struct ScaleGrid<const NODES: usize> {
    pub(crate) nodes: [Node; NODES],
    pub(crate) geometry: Option<CameraGeometry>,
    /// The camera and map the nodes' rays belong to.
    pub(crate) rays_for: Option<RayKey>,
    pub(crate) transform: MapTransform,
    pub(crate) config: ScaleGridConfig,
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) columns: u32,
    pub(crate) rows: u32,
}

/// A rectangle of pixels `x0 ..= x1`, `y0 ..= y1` with its corner samples
/// (top-left, top-right, bottom-left, bottom-right).
#[derive(Clone, Copy)]
pub struct Cell {
    pub(crate) x0: u32,
    pub(crate) y0: u32,
    pub(crate) x1: u32,
    pub(crate) y1: u32,
    pub(crate) corners: [Sample; 4],
}

impl Cell {
    pub(crate) fn all_ground(&self) -> bool {
        self.corners.iter().all(Sample::sees_ground)
    }

    pub(crate) fn any_ground(&self) -> bool {
        self.corners.iter().any(Sample::sees_ground)
    }

    /// The split point: the middle, rounded down.
    pub(crate) fn middle(&self) -> (u32, u32) {
        (
            self.x0 + (self.x1 - self.x0) / 2,
            self.y0 + (self.y1 - self.y0) / 2,
        )
    }

    /// Where `(x, y)` lies between the corners, per axis, 0 to 1.
    pub(crate) fn fractions(&self, x: u32, y: u32) -> (f32, f32) {
        (
            fraction(x - self.x0, self.x1 - self.x0),
            fraction(y - self.y0, self.y1 - self.y0),
        )
    }

    /// Bilinear prediction of both values at `(x, y)` inside the cell.
    pub(crate) fn predict(&self, x: u32, y: u32) -> Sample {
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

pub(crate) fn fraction(offset: u32, span: u32) -> f32 {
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
                // A node out of range fails the whole grid: it is left
                // uncomputed, so that no fill reads the nodes before it.
                if sample.scale > MAX_SCALE_PX_PER_M {
                    self.geometry = None;
                    return Err(ScaleMapError::ScaleOutOfRange {
                        x,
                        y,
                        px_per_m: sample.scale,
                    });
                }
                if sample.line_width > MAX_LINE_WIDTH_PX {
                    self.geometry = None;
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
    pub(crate) fn sample(&self, x: u32, y: u32) -> Sample {
        self.sample_near(x, y, None)
    }

    /// The camera-pixel of map pixel `(x, y)`, if it lies in the image.
    fn camera_pixel(&self, x: u32, y: u32) -> Option<Point2<Pixel>> {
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
    fn sample_from(&self, local: Result<LocalScale, ProjectionError>) -> Sample {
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
    pub(crate) fn sample_in(
        &self,
        cell: &Cell,
        x: u32,
        y: u32,
        rays: Option<&RayTable<&[Vec2]>>,
    ) -> Sample {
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
    pub(crate) fn cell(&self, column: u32, row: u32) -> Cell {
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
    pub(crate) fn predicts(&self, predicted: &Sample, exact: &Sample) -> bool {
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

    /// Exact S (px/m) and L (px) at one map pixel, or `None` if it sees no ground.
    pub fn exact_at(&self, x: u32, y: u32) -> Option<(f32, f32)> {
        let sample = self.sample(x, y);
        sample
            .sees_ground()
            .then_some((sample.scale, sample.line_width))
    }

    /// The first map row that may see the ground: the top row of the first
    /// row of cells with a cell that is not all sky. Every row above it is
    /// sky in the maps (and [`LineWidthRow::Sky`](super::LineWidthRow::Sky) to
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
}
