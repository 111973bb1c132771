//! The field model: which pixels are field, decided per frame from colour
//! *and* position, where a per-pixel colour rule cannot (sunlit carpet
//! washed out to the white of the robots standing on it).
//!
//! The frame is sampled on a grid of cells below the first ground row
//! ([`Layout`]: one pixel every `step` columns and rows, about
//! [`field_colour::SAMPLE_COLUMNS`] a row; the thumbnail). On the thumbnail:
//! 1. **Seed**: the hue estimate ([`field_colour::estimate_from_samples`])
//!    gives thresholds; cells they call green are seeds.
//! 2. **Regions** (`regions`): union-find over 4-neighbour cells, seeds with
//!    seeds, other cells with others of a colour within
//!    [`MERGE_DISTANCE`]. Seed regions of at least a fiftieth of the largest
//!    one are field, and those that reach the bottom row (the ground
//!    nearest the robot, which a band of light may cut off). Another region
//!    is admitted as field where the ground plane and the light say it is
//!    carpet:
//!    - it borders field ([`MIN_BORDER_EDGES`]);
//!    - it does not reach the horizon in more than a tenth of its columns
//!      (the cell above it still sees the ground): a body standing on the
//!      field and taller than the camera crosses it, carpet never does;
//!    - it is [`MIN_WIDTH_M`] wide between the feet of its outer columns (a
//!      robot is 0.3 m wide) and [`MIN_DEPTH_M`] deep on the ground in at
//!      least half of its columns (a line is 5 cm);
//!    - its mean colour is the carpet's under other light: the seed's hue
//!      within [`HUE_MARGIN`] (shade), or unsaturated and at least halfway
//!      from the seed field's brightness to white (sunlight washes carpet
//!      out); black, grey (a wall, a board) and other hues are not carpet.
//! 3. **Colours** (`table`): the colours of the field cells, 5 bits a
//!    channel, widened by one step where a colour was seen twice.
//! 4. **The mask** ([`FieldModel::apply`]): a pixel green by the seed
//!    thresholds stays green where one of the four cells around it is seed
//!    or field (a green speck on a robot does not), or where its row joins
//!    it through such pixels to a green pixel of a square that has one (a
//!    band of carpet thinner than the cells, between a body and a line);
//!    another pixel becomes green where one of them is field and its
//!    colour is one of the field's. Above the first ground row nothing is
//!    green.
//!
//! So carpet of any colour joins the field only where it touches field and
//! lies flat on the ground, and a field colour counts only next to field: a
//! white robot is not carpet because a sunlit patch is white.
//!
//! Anchors: B-Human's scan-line regions merged with union-find, Bit-Bots'
//! dynamic colour table (a colour counts where it is surrounded by field,
//! below the field boundary). The constants are round and few; they were
//! set on half of the masked real frames and checked on the other half
//! (`tests/it/real_frames.rs`).
//!
//! Memory: [`FieldModelStorage`], 8 bytes a cell plus 8 KiB, a `static` on a
//! board. No heap, no panic: every index is bounded by the layout, which
//! never holds more cells than the storage. Where the seed has a lookup
//! table (the host), a [`FieldLutStorage`] of 2 MiB more holds the seed's
//! table with the field's colours set, so that the filter looks a pixel up
//! once ([`FieldModel::filter_with_table`]).

mod filter;
mod lut;
mod regions;
mod storage;
mod table;

use super::colour::{check_sizes, green_mask, GreenThresholds, GREEN, NOT_GREEN};
use super::field_colour::{self, FieldColour};
use crate::image::{ChannelOrder, Image};
use crate::obstacle::ObstacleError;

pub use lut::{FieldLut, FieldLutStorage};
pub use storage::{FieldModelParts, FieldModelStorage, Sampler};
pub use table::TABLE_WORDS;

/// Largest L1 distance of RGB colours (0..=765) at which two neighbouring
/// non-seed cells join one region.
pub const MERGE_DISTANCE: u16 = 32;
/// Fewest cells of a region that can be admitted, or of a seed region that
/// counts as field.
pub const MIN_REGION_CELLS: u16 = 4;
/// A seed region is field when it holds at least 1/this of the largest.
pub const SEED_REGION_FRACTION: u16 = 50;
/// Least width on the ground of an admitted region, between the lowest
/// cells of its leftmost and rightmost columns, metres.
pub const MIN_WIDTH_M: f32 = 1.0;
/// Least depth on the ground of an admitted region in at least half of its
/// columns, metres.
pub const MIN_DEPTH_M: f32 = 0.4;
/// Most columns of an admitted region, in tenths, that may reach the
/// horizon (the cell above sees no ground, or the frame's top cuts it).
pub const MAX_TOP_TENTHS: u16 = 1;
/// How far, OpenCV hue units, an admitted region's hue may lie outside the
/// seed's window (shaded carpet keeps its hue).
pub const HUE_MARGIN: u8 = 10;
/// Fewest cell edges an admitted region shares with seed field.
pub const MIN_BORDER_EDGES: u16 = 3;
/// Regions (of at least [`MIN_REGION_CELLS`]) examined per frame; further
/// ones are counted in [`FieldModelSummary::unexamined_regions`] and not
/// admitted.
pub const MAX_CANDIDATES: usize = 128;

/// Cells of the host's storage: a 4:3 frame whose ground starts at its top
/// needs 65 × 49 = 3,185 (68 × 51 at 800 × 600).
pub const HOST_CELLS: usize = 4096;

/// Most cells any storage uses: region sizes keep their top two bits as
/// marks.
pub const MAX_CELLS: usize = (1 << 14) - 1;

/// Flag of a cell: the seed thresholds call it green.
const SEED: u8 = 1;
/// Flag of a cell: it is field.
const FIELD: u8 = 2;

/// Where the cells lie in the frame: cell `(column, row)` is the pixel
/// `(column · step, first_row + row · step)`, the last column and row moved
/// onto the frame's last column and row, so that every pixel from the
/// first row down lies within a square of four cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Pixels between cells, both ways.
    pub step: u32,
    /// The frame row of the first cell row (the first ground row).
    pub first_row: u32,
    /// Cells a row.
    pub columns: u32,
    /// Cell rows.
    pub rows: u32,
    /// The frame's size.
    pub width: u32,
    /// The frame's height.
    pub height: u32,
}

impl Layout {
    /// The cells of a `width × height` frame whose ground starts at
    /// `first_row`: a step of `width / SAMPLE_COLUMNS` (the hue estimate's),
    /// grown until at most `capacity` cells; `None` when no row sees the
    /// ground or no step fits.
    pub fn new(width: u32, height: u32, first_row: u32, capacity: usize) -> Option<Self> {
        if width == 0 || first_row >= height {
            return None;
        }
        let mut step = field_colour::sample_step(width);
        loop {
            let columns = (width - 1).div_ceil(step) + 1;
            let rows = (height - 1 - first_row).div_ceil(step) + 1;
            if (columns as usize).saturating_mul(rows as usize) <= capacity {
                return Some(Self {
                    step,
                    first_row,
                    columns,
                    rows,
                    width,
                    height,
                });
            }
            if step >= width.max(height) {
                return None;
            }
            step += 1;
        }
    }

    /// Cells in all.
    pub fn cells(&self) -> usize {
        self.columns as usize * self.rows as usize
    }

    /// The cell row that frame row `y` samples, if it is one.
    pub fn sample_row(&self, y: u32) -> Option<u32> {
        if y >= self.height {
            return None;
        }
        let offset = y.checked_sub(self.first_row)?;
        if offset % self.step == 0 && offset / self.step < self.rows {
            Some(offset / self.step)
        } else {
            (y + 1 == self.height).then_some(self.rows - 1)
        }
    }

    /// The frame pixel of a cell.
    fn pixel(&self, column: u32, row: u32) -> (u32, u32) {
        (
            (column * self.step).min(self.width - 1),
            (self.first_row + row * self.step).min(self.height - 1),
        )
    }

    /// The cell column of the square that holds pixel column `x`, and the
    /// next one (the same at the last).
    fn columns_around(&self, x: u32) -> (u32, u32) {
        let column = (x / self.step).min(self.columns - 1);
        (column, (column + 1).min(self.columns - 1))
    }
}

/// What the model found on a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FieldModelSummary {
    /// Pixels between cells.
    pub step: u16,
    /// Cells in all.
    pub cells: u16,
    /// Cells that are field.
    pub field_cells: u16,
    /// Regions of other colour than the seed admitted as field.
    pub admitted_regions: u16,
    /// Regions beyond [`MAX_CANDIDATES`], not examined.
    pub unexamined_regions: u16,
    /// The seed field's mean brightness (HSV value, 0..255).
    pub field_value: u8,
}

/// A built model, read-only: the field cells and the field's colours.
#[derive(Clone, Copy)]
pub struct FieldModel<'a> {
    layout: Layout,
    flags: &'a [u8],
    colours: &'a [u32; TABLE_WORDS],
    summary: FieldModelSummary,
    seed: FieldColour,
}

impl<'a> FieldModel<'a> {
    /// The model of storage holding `layout`, if any.
    fn of(
        layout: Option<Layout>,
        flags: &'a [u8],
        colours: &'a [u32; TABLE_WORDS],
        summary: FieldModelSummary,
        seed: FieldColour,
    ) -> Option<Self> {
        let layout = layout?;
        Some(Self {
            layout,
            flags: flags.get(..layout.cells())?,
            colours,
            summary,
            seed,
        })
    }

    /// The seed thresholds it was built with.
    pub fn seed(&self) -> FieldColour {
        self.seed
    }

    /// Where its cells lie.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// What it found.
    pub fn summary(&self) -> FieldModelSummary {
        self.summary
    }

    /// Whether cell `(column, row)` is field (`false` outside).
    pub fn is_field_cell(&self, column: u32, row: u32) -> bool {
        self.flags_of(column, row) & FIELD != 0
    }

    /// Whether a colour is one of the field's (its cells' colours, the
    /// table).
    pub fn is_field_colour(&self, r: u8, g: u8, b: u8) -> bool {
        table::contains(self.colours, r, g, b)
    }

    /// The field's colours ([`FieldLut::update`] sets them in a table).
    pub fn colours(&self) -> &'a [u32; TABLE_WORDS] {
        self.colours
    }

    /// A cell's flags (none outside).
    fn flags_of(&self, column: u32, row: u32) -> u8 {
        if column >= self.layout.columns || row >= self.layout.rows {
            return 0;
        }
        self.flags
            .get((row * self.layout.columns + column) as usize)
            .copied()
            .unwrap_or(0)
    }

    /// The flags of the four cells around pixel `(x, y)`, together (none
    /// above the first row).
    fn corners(&self, x: u32, y: u32) -> u8 {
        let Some(offset) = y.checked_sub(self.layout.first_row) else {
            return 0;
        };
        let last = self.layout.rows - 1;
        let row = (offset / self.layout.step).min(last);
        let (left, right) = self.layout.columns_around(x);
        [row, (row + 1).min(last)]
            .into_iter()
            .fold(0, |flags, row| {
                flags | self.flags_of(left, row) | self.flags_of(right, row)
            })
    }

    /// Whether pixel `(x, y)` lies next to field: one of the four cells
    /// around it is field. Only there can a field colour make it green.
    pub fn near_field(&self, x: u32, y: u32) -> bool {
        self.corners(x, y) & FIELD != 0
    }

    /// Whether pixel `(x, y)` lies next to field or seed: one of the four
    /// cells around it is either. Only there does a pixel green by the seed
    /// thresholds stay green (a seed region too small to be field, such as
    /// carpet seen between two robots, keeps its green).
    pub fn near_seed(&self, x: u32, y: u32) -> bool {
        self.corners(x, y) & (FIELD | SEED) != 0
    }

    /// Draws the cells into `out` (the frame's size): each pixel
    /// [`GREEN`] where the cell nearest it is field (ties to the later
    /// cell), [`NOT_GREEN`] elsewhere and above the first row
    /// (`--dump-stages`' `field_model.png`).
    pub fn draw_cells<C: AsRef<[u8]> + AsMut<[u8]>>(&self, out: &mut Image<C, u8>) {
        let layout = self.layout;
        // Between the cells of the square that holds `v`, the nearer.
        let nearest = |v: u32, origin: u32, cells: u32, at: &dyn Fn(u32) -> u32| {
            let before = ((v - origin) / layout.step).min(cells - 1);
            let after = (before + 1).min(cells - 1);
            if at(after).abs_diff(v) <= at(before).abs_diff(v) {
                after
            } else {
                before
            }
        };
        let column_x = |c: u32| layout.pixel(c, 0).0;
        let row_y = |r: u32| layout.pixel(0, r).1;
        for y in 0..out.height() {
            let row = out.row_mut(y);
            if y < layout.first_row {
                row.fill(NOT_GREEN);
                continue;
            }
            let cell_row = nearest(y, layout.first_row, layout.rows, &row_y);
            for (x, pixel) in row.iter_mut().enumerate() {
                let column = nearest(x as u32, 0, layout.columns, &column_x);
                let field = self.is_field_cell(column, cell_row);
                *pixel = if field { GREEN } else { NOT_GREEN };
            }
        }
    }

    /// Applies the model to a seed mask of frame rows from `first_y` down
    /// (`mask` holds the seed thresholds' result for `frame`): a seed pixel
    /// stays green next to seed or field ([`Self::near_seed`]), another
    /// becomes green next to field where its colour is the field's
    /// ([`Self::near_field`]); above the first row nothing is green. The
    /// frame must be the model's size.
    ///
    /// A seed pixel in a square with no seed or field corner is green where
    /// its row joins it, through seed pixels only, to a green pixel of a
    /// square with one ([`keep_joined`]): a band of carpet thinner than the
    /// cell step between a body and a line (a contact shadow under a box)
    /// has no cell of its own, but runs along its rows into the field
    /// beside the body. A green speck on a robot joins nothing.
    ///
    /// ```
    /// use pitchvision_core::obstacle::stages::colour::{GreenThresholds, GREEN, NOT_GREEN};
    /// use pitchvision_core::obstacle::stages::field_model::FieldModelStorage;
    /// use pitchvision_core::*;
    /// // A level camera 0.5 m up: the lower half of the frame is ground.
    /// let intrinsics = Intrinsics { fx: 100.0, fy: 100.0, cx: 63.5, cy: 47.5, width: 128, height: 96 };
    /// let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
    /// let pose = CameraPose::from_height_and_angles(0.5, 0.0, 0.3, 0.0).unwrap();
    /// let geometry = CameraGeometry::new(camera, pose);
    /// // Carpet, and one grey pixel on it.
    /// let mut frame = [40u8, 140, 50].repeat(128 * 96);
    /// frame[3 * (80 * 128 + 64)..][..3].copy_from_slice(&[128, 128, 128]);
    /// let image = Image::with_layout(&frame[..], 128, 96, 3, 3 * 128).unwrap();
    /// let mut storage = Box::new(FieldModelStorage::<1024>::new());
    /// let mut parts = storage.parts();
    /// parts.start(128, 96, Some(20));
    /// parts.sample_frame(&image, ChannelOrder::Rgb);
    /// parts.build(&geometry, &GreenThresholds::default(), |seed| seed);
    /// let model = parts.model().unwrap();
    /// let mut mask = [GREEN; 128 * 96];
    /// mask[80 * 128 + 64] = NOT_GREEN;
    /// let mut view = Image::new(&mut mask[..], 128, 96).unwrap();
    /// model.apply(&image, 0, ChannelOrder::Rgb, &mut view);
    /// assert_eq!(mask[10 * 128], NOT_GREEN); // above the first ground row
    /// assert_eq!(mask[50 * 128], GREEN); // carpet
    /// assert_eq!(mask[80 * 128 + 64], NOT_GREEN); // grey is not the field's
    /// ```
    pub fn apply<CF, CM>(
        &self,
        frame: &Image<CF, u8>,
        first_y: u32,
        order: ChannelOrder,
        mask: &mut Image<CM, u8>,
    ) where
        CF: AsRef<[u8]>,
        CM: AsRef<[u8]> + AsMut<[u8]>,
    {
        let layout = self.layout;
        let step = layout.step as usize;
        for y in 0..mask.height().min(frame.height()) {
            let frame_y = first_y + y;
            let out = mask.row_mut(y);
            if frame_y < layout.first_row || layout.columns == 0 {
                out.fill(NOT_GREEN);
                continue;
            }
            let source = frame.row(y);
            let row = ((frame_y - layout.first_row) / layout.step).min(layout.rows - 1);
            let below = (row + 1).min(layout.rows - 1);
            let corners = |column: u32| self.flags_of(column, row) | self.flags_of(column, below);
            // Square by square: pixels `column · step ..` lie between cell
            // columns `column` and `column + 1`.
            let mut previous = corners(0);
            for column in 0..layout.columns {
                let next = corners((column + 1).min(layout.columns - 1));
                let square = previous | next;
                previous = next;
                let start = column as usize * step;
                let end = (start + step).min(out.len());
                let Some(span) = out.get_mut(start..end) else {
                    break;
                };
                if square & (FIELD | SEED) == 0 {
                    // Decided once the squares around it are (below).
                    continue;
                }
                // Most of the field's squares are green throughout: one
                // comparison a pixel, which vectorises, skips them.
                if square & FIELD == 0 || !span.contains(&NOT_GREEN) {
                    continue;
                }
                let pixels = source.get(3 * start..3 * end).unwrap_or_default();
                for (out, pixel) in span.iter_mut().zip(pixels.chunks_exact(3)) {
                    if *out != GREEN {
                        let (r, g, b) = order.split(pixel);
                        if self.is_field_colour(r, g, b) {
                            *out = GREEN;
                        }
                    }
                }
            }
            // Runs of squares with neither corner: their seed pixels joined
            // to the green of the squares on either side.
            let bare = |column: u32| {
                (corners(column) | corners((column + 1).min(layout.columns - 1))) & (FIELD | SEED)
                    == 0
            };
            let mut column = 0;
            while column < layout.columns {
                if !bare(column) {
                    column += 1;
                    continue;
                }
                let mut end = column + 1;
                while end < layout.columns && bare(end) {
                    end += 1;
                }
                keep_joined(
                    out,
                    column as usize * step..(end as usize * step).min(out.len()),
                );
                column = end;
            }
        }
    }
}

/// Of the seed's mask in `span` of a row, keeps green the run of seed
/// pixels that starts at the span's first pixel if the pixel before the
/// span is green, and the run that ends at its last pixel if the pixel
/// after it is green; every other pixel of the span becomes non-green.
pub(super) fn keep_joined(out: &mut [u8], span: core::ops::Range<usize>) {
    let left = span
        .start
        .checked_sub(1)
        .and_then(|x| out.get(x))
        .is_some_and(|&m| m == GREEN);
    let right = out.get(span.end).is_some_and(|&m| m == GREEN);
    let Some(part) = out.get_mut(span) else {
        return;
    };
    let len = part.len();
    let head = if left {
        part.iter().position(|&m| m != GREEN).unwrap_or(len)
    } else {
        0
    };
    let tail = if right {
        part.iter().rev().position(|&m| m != GREEN).unwrap_or(len)
    } else {
        0
    };
    if let Some(middle) = part.get_mut(head..len.saturating_sub(tail).max(head)) {
        middle.fill(NOT_GREEN);
    }
}

/// The whole frame's mask as the detector's green filter makes it: the
/// seed thresholds, then `model` where the frame had one (what
/// `--dump-stages` writes as `green.png`).
pub fn green_mask_with_model<CF, CM>(
    frame: &Image<CF, u8>,
    seed: &GreenThresholds,
    model: Option<&FieldModel<'_>>,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
{
    match model {
        Some(model) => {
            check_sizes(frame, mask)?;
            model.filter(frame, 0, order, seed, mask);
            Ok(())
        }
        None => green_mask(frame, seed, order, mask),
    }
}

#[cfg(test)]
mod tests;
