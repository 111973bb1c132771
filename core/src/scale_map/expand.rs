//! The expansion of a computed grid into full-resolution maps: plain cells
//! by integer bilinear interpolation, refined cells split down to exact
//! pixels, sky cells the sentinel. One walk over the cells serves every
//! output: S, L or both ([`MapOutput`]), interpolated or exact
//! ([`Evaluation`]), stored or visited span by span
//! ([`ScaleGrid::visit_line_width`]).

use core::ops::Range;

use glam::Vec2;

use super::format::{to_fixed, LineWidthFormat, MapFormat, EXTRA_BITS};
use super::grid::{fraction, Cell, CellKind, Sample, ScaleGrid};
use super::sink::{rows_held, RowWindow, Sink};
use super::{RayTable, ScaleMapError, GRID_STRIDE_PX};
use crate::image::Image;

/// How a fill evaluates the maps.
#[derive(Clone, Copy)]
pub enum Evaluation<'a> {
    /// Plain cells by integer bilinear interpolation, refined cells split
    /// down to exact pixels (their samples undistorted): the maps the grid
    /// was refined for.
    Interpolated,
    /// [`Evaluation::Interpolated`], with the rays of refined cells' samples
    /// taken from a [`RayTable`] of this camera and map instead of
    /// undistorted (most of the cost of a cell on the horizon). The rays
    /// agree within the undistortion tolerance; S and L agree with the
    /// undistorting fill within 1e-4 of their value (tested).
    InterpolatedWithRays(&'a RayTable<&'a [Vec2]>),
    /// Every pixel evaluated exactly in f32, undistortion from scratch: the
    /// reference that measures the interpolation, and the baseline of the
    /// benchmarks. Valid on a grid refined for either map.
    Exact,
}

/// An output of [`ScaleGrid::fill`]: an S map (`Image<_, u32>`, Q16.16
/// px/m), an L map (`Image<_, u16>`, Q10.6 px), or a pair of them filled in
/// one pass (so refined cells are evaluated once). Sealed: the fixed-point
/// formats are the core's.
pub trait MapOutput: Sink {}

impl<T: Sink + ?Sized> MapOutput for T {}

impl<const NODES: usize> ScaleGrid<NODES> {
    /// Expands the maps of `out`, each of which must be the grid's size.
    ///
    /// ```
    /// use pitchvision_core::scale_map::{Evaluation, ScaleGrid};
    /// use pitchvision_core::{
    ///     CameraGeometry, CameraModel, CameraPose, Distortion, Image, Intrinsics, MapTransform,
    /// };
    /// let intrinsics = Intrinsics { fx: 100.0, fy: 100.0, cx: 31.5, cy: 23.5, width: 64, height: 48 };
    /// let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
    /// let pose = CameraPose::from_height_and_angles(0.5, 0.0, 1.2, 0.0).unwrap();
    /// let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 48) }>::new();
    /// let geometry = CameraGeometry::new(camera, pose);
    /// grid.compute(&geometry, 64, 48, MapTransform::IDENTITY, Default::default()).unwrap();
    /// let (mut scale, mut line_width) = ([0u32; 64 * 48], [0u16; 64 * 48]);
    /// let mut scale = Image::new(&mut scale[..], 64, 48).unwrap();
    /// let mut line_width = Image::new(&mut line_width[..], 64, 48).unwrap();
    /// grid.fill(&mut (&mut scale, &mut line_width), Evaluation::Interpolated).unwrap();
    /// grid.fill(&mut scale, Evaluation::Exact).unwrap();
    /// ```
    pub fn fill(
        &self,
        out: &mut impl MapOutput,
        evaluation: Evaluation<'_>,
    ) -> Result<(), ScaleMapError> {
        match evaluation {
            Evaluation::Exact => {
                self.check_size(&*out)?;
                self.expand_exact(out);
            }
            Evaluation::Interpolated => {
                self.check_fill(&*out, None)?;
                self.expand(out, None);
            }
            Evaluation::InterpolatedWithRays(rays) => {
                self.check_fill(&*out, Some(rays))?;
                self.expand(out, Some(rays));
            }
        }
        Ok(())
    }

    fn check_size(&self, out: &impl Sink) -> Result<(), ScaleMapError> {
        if self.geometry.is_none() {
            return Err(ScaleMapError::NotComputed);
        }
        if !out.fits(self.width, self.height) {
            return Err(ScaleMapError::SizeMismatch {
                width: self.width,
                height: self.height,
            });
        }
        Ok(())
    }

    /// The checks of an interpolated fill: size, the maps the grid was
    /// refined for, and the ray table's camera and map.
    fn check_fill(
        &self,
        out: &impl Sink,
        rays: Option<&RayTable<&[Vec2]>>,
    ) -> Result<(), ScaleMapError> {
        self.check_size(out)?;
        self.check_maps(out.maps(), rays)
    }

    /// The maps an output holds, `(S, L)`, against those the grid was
    /// refined for, and the ray table's camera and map.
    fn check_maps(
        &self,
        (scale, line_width): (bool, bool),
        rays: Option<&RayTable<&[Vec2]>>,
    ) -> Result<(), ScaleMapError> {
        let maps = self.config.maps;
        if (scale && !maps.scale()) || (line_width && !maps.line_width()) {
            return Err(ScaleMapError::NotRefinedFor);
        }
        match (rays, &self.geometry) {
            (Some(table), Some(geometry))
                if !table.is_for(geometry.model(), self.width, self.height, self.transform) =>
            {
                Err(ScaleMapError::RaysForOtherMap)
            }
            _ => Ok(()),
        }
    }

    /// The L map row span by row span, without storing what a caller can
    /// compute itself: `visit(span, y, x_start, row)` is called once for every
    /// pixel of the map, in spans of one row, where `span` is `out`'s row `y`
    /// from `x_start` on. A [`LineWidthRow::Linear`] span has not been
    /// written (its values are an arithmetic sequence in fixed point), a
    /// [`LineWidthRow::Stored`] one holds its values, as
    /// a fill of L would have written them; a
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
        take_cell: impl FnMut(&mut Image<C, u16>, Range<u32>, Range<u32>) -> bool,
        visit: impl FnMut(&mut [u16], u32, u32, LineWidthRow),
    ) -> Result<(), ScaleMapError> {
        self.check_fill(&*out, rays)?;
        self.visit_rows(0..self.height, out, rays, take_cell, visit);
        Ok(())
    }

    /// [`Self::visit_line_width`] for the map's rows `rows` only, held in
    /// `out` (row 0 of `out` is map row `rows.start`): the streaming
    /// detector's strips. `take_cell` and `visit` see map rows, clipped to
    /// `rows`; spans are those of `out`. A refined cell that reaches past
    /// `rows` is expanded whole and kept only within them, so the values are
    /// the whole map's.
    pub fn visit_line_width_rows<C: AsRef<[u16]> + AsMut<[u16]>>(
        &self,
        rows: Range<u32>,
        out: &mut Image<C, u16>,
        rays: Option<&RayTable<&[Vec2]>>,
        take_cell: impl FnMut(&mut Image<C, u16>, Range<u32>, Range<u32>) -> bool,
        visit: impl FnMut(&mut [u16], u32, u32, LineWidthRow),
    ) -> Result<(), ScaleMapError> {
        if self.geometry.is_none() {
            return Err(ScaleMapError::NotComputed);
        }
        let rows_fit = rows.start < rows.end
            && rows.end <= self.height
            && out.width() == self.width
            && out.height() == rows.end - rows.start
            && out.channels() == 1;
        if !rows_fit {
            return Err(ScaleMapError::SizeMismatch {
                width: self.width,
                height: rows.end.saturating_sub(rows.start),
            });
        }
        self.check_maps(out.maps(), rays)?;
        self.visit_rows(rows, out, rays, take_cell, visit);
        Ok(())
    }

    fn visit_rows<C: AsRef<[u16]> + AsMut<[u16]>>(
        &self,
        rows: Range<u32>,
        out: &mut Image<C, u16>,
        rays: Option<&RayTable<&[Vec2]>>,
        mut take_cell: impl FnMut(&mut Image<C, u16>, Range<u32>, Range<u32>) -> bool,
        mut visit: impl FnMut(&mut [u16], u32, u32, LineWidthRow),
    ) {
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
                let owned = cell.y0.max(rows.start)..y_end.min(rows.end);
                if owned.is_empty() {
                    break;
                }
                if take_cell(out, cell.x0..x_end, owned.clone()) {
                    continue;
                }
                let kind = self.nodes[(row * self.columns + column) as usize].cell;
                if kind == CellKind::Refined {
                    let mut window = RowWindow {
                        image: &mut *out,
                        first: rows.start,
                        element: core::marker::PhantomData,
                    };
                    self.expand_refined(&mut window, &cell, rays);
                }
                let linear = LinearCell::<LineWidthFormat>::new(&cell);
                for y in owned {
                    let line = match kind {
                        CellKind::Sky => LineWidthRow::Sky,
                        CellKind::Refined => LineWidthRow::Stored,
                        CellKind::Plain => LineWidthRow::Linear(linear.row(y - cell.y0)),
                    };
                    let span = out
                        .row_mut(y - rows.start)
                        .get_mut(cell.x0 as usize..x_end as usize);
                    if let Some(span) = span {
                        visit(span, y, cell.x0, line);
                    }
                }
            }
        }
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

/// How [`ScaleGrid::visit_line_width`] hands over one row span of L.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineWidthRow {
    /// No ground: every value is [`NO_GROUND_LINE_WIDTH`](super::NO_GROUND_LINE_WIDTH).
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
/// arithmetic: per row one division for the step, per pixel an add and a shift;
/// into the rows `out` holds, its row 0 being map row `first`.
pub(super) fn fill_bilinear<F: MapFormat, C: AsRef<[F::Value]> + AsMut<[F::Value]>>(
    out: &mut Image<C, F::Value>,
    first: u32,
    cell: &Cell,
) {
    let linear = LinearCell::<F>::new(cell);
    for y in rows_held(out, first, cell) {
        let LinearRow { start, step } = linear.row(y - cell.y0);
        let Some(span) = out
            .row_mut(y - first)
            .get_mut(cell.x0 as usize..=cell.x1 as usize)
        else {
            continue;
        };
        let mut accumulator = start;
        for pixel in span {
            *pixel = F::from_raw(accumulator >> EXTRA_BITS);
            accumulator += step;
        }
    }
}
