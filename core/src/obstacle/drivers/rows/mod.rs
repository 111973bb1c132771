//! The rows driver: a co-processor takes the frame row by
//! row from the camera interface ([`LineSource`]) and keeps no frame buffer,
//! only windows of rows, the labelling's carried state and the output.
//!
//! The distance saturates at a bound `B` (1/5 px) that the caller chooses
//! for its camera ([`RowsLayout::bound`]); the saturated distance of a row
//! needs the opened mask only [`guard_rows`]`(B)` = `G` rows around it
//! ([`crate::obstacle::stages::distance`]). The rows run in strips of
//! [`RowsLayout::strip_rows`]:
//! 1. each incoming row goes through the green filter into a window of raw
//!    mask rows; the opening runs on that window (its reach, `2 · radius`
//!    rows, overlaps the next chunk) and appends opened rows to a window of
//!    the opened mask, which runs `2G + 2` rows ahead of the strip;
//! 2. the strip's distance comes from the opened window, the strip's rows
//!    and `G` rows on each side (exact below `B`, [`crate::obstacle::stages::distance`]);
//! 3. the survivor test runs against the line-width map of the strip's rows
//!    ([`crate::ScaleGrid::visit_line_width_rows`]);
//! 4. the rows go to the [`RowLabeller`]; when a run of a cluster ends, its
//!    foot walk (at most `2G + 2` rows down, since the distance there is
//!    below `B`) reads the opened window ahead and tags the end;
//! 5. at the end of the frame each column's events become points, projected
//!    and filtered as the whole-frame scan does, then shadows and objects.
//!
//! Rows above the scale grid's first ground row less `G` and the opening's
//! reach are read and dropped: they never survive and no distance within
//! the bound reaches below them.
//!
//! Exactness: every dead threshold (the largest distance that does not
//! survive) of the frame must lie below `B − 5`. Then survivors are those of
//! [`crate::obstacle::detect`], and the distance at a cluster's lowest pixel above the
//! last row is below `B` (the pixel under it is dead, and a step down costs
//! 5), so its foot walk is the whole frame's. A frame with a wider line is
//! refused ([`ObstacleError::Saturated`]), never answered inexactly. A
//! property test holds the points, clusters and objects to [`crate::obstacle::detect`]
//! on random frames, poses and layouts.
//!
//! The distance window is `u16`, the transform's type: the host's bounds
//! (up to 80 px, 400 in 1/5 px) need it; the co-processor's 16 px would fit
//! a byte, which would halve the largest window (not done: the transform has
//! one, 16-bit, implementation).
//!
//! The field model ([`GreenMode::Auto`]) needs the whole frame below the
//! horizon before its first row is filtered, which this driver never holds.
//! So each frame is filtered with the model of the frame before
//! ([`RowsBuffers::field_model`] keeps it), while its own rows are sampled
//! for the next; the first frame is filtered with the configured
//! thresholds. That is the co-processor's price: one frame of lag in the
//! field colour, and a model whose cells lie where the last frame's field
//! was (a head turning 90° a second moves it 3° at 30 frames a second). The
//! other drivers equal this one on a frame repeated twice.

mod layout;
mod window;

pub use layout::{
    RowsBuffers, RowsLayout, RowsWorkspace, RowsWorkspace320x240, BYTES_320X240,
    COLUMN_ENDS_320X240, FIELD_CELLS_320X240, LABELS_320X240, LAYOUT_320X240, WORDS_320X240,
};

use window::{MaskBuffers, OpenedWindow, RowGreen};

use crate::image::Image;
use crate::obstacle::stages::colour::GreenLut;
use crate::obstacle::stages::distance::{distance_transform, guard_rows, window_len, UNITS_PER_PX};
use crate::obstacle::stages::field_colour::FieldColour;
use crate::obstacle::stages::objects;
use crate::obstacle::stages::points::{add_foot, foot_off_line, walk_down};
use crate::obstacle::stages::row_clusters::RowLabeller;
use crate::obstacle::stages::threshold::{take_green_cell, SurvivorTest};
use crate::obstacle::stages::GreenFilter;
use crate::obstacle::{Buffer, GreenMode, ObstacleConfig, ObstacleError, Obstacles, RowsError};
use crate::projection::CameraGeometry;
use crate::scale_map::{MapTransform, ScaleGrid};

/// The rows of a frame, top to bottom, as a camera interface delivers them
/// (a DMA target of one row while the previous one is read, say).
pub trait LineSource {
    /// Why a row could not be delivered.
    type Error;

    /// The next row: `width · 3` bytes in the detector's channel order.
    fn next_row(&mut self) -> Result<&[u8], Self::Error>;
}

/// A frame already in memory as a line source (the host's tests and
/// replays).
pub struct ImageRows<'a, C> {
    image: &'a Image<C, u8>,
    next: u32,
}

impl<'a, C: AsRef<[u8]>> ImageRows<'a, C> {
    /// The rows of `image`, from the first.
    pub fn new(image: &'a Image<C, u8>) -> Self {
        Self { image, next: 0 }
    }
}

/// Asked for a row after the last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PastLastRow;

impl core::fmt::Display for PastLastRow {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "a row past the frame's last was asked for")
    }
}

impl core::error::Error for PastLastRow {}

impl<C: AsRef<[u8]>> LineSource for ImageRows<'_, C> {
    type Error = PastLastRow;

    fn next_row(&mut self) -> Result<&[u8], PastLastRow> {
        if self.next >= self.image.height() {
            return Err(PastLastRow);
        }
        let row = self.image.row(self.next);
        self.next += 1;
        Ok(row)
    }
}

/// The source's next row, which must hold `width` pixels of three bytes: a
/// row of another length (a source of another size than the camera's) is
/// refused as [`ObstacleError::FrameMismatch`], as the frame driver refuses
/// such a frame, never read in part.
pub(super) fn read_row<S: LineSource>(
    source: &mut S,
    width: u32,
    height: u32,
) -> Result<&[u8], RowsError<S::Error>> {
    let row = source.next_row().map_err(RowsError::Source)?;
    if row.len() != (width as usize).saturating_mul(3) {
        return Err(ObstacleError::FrameMismatch { width, height }.into());
    }
    Ok(row)
}

/// Runs the detector on a frame delivered row by row; the result is
/// [`crate::obstacle::detect`]'s for the same frame (see the module documentation),
/// or an error. `green_lut` (built for the configured thresholds) replaces
/// the HSV conversion by one lookup, where memory allows. In
/// [`GreenMode::Auto`] the field model is the last frame's (see the module
/// documentation).
#[allow(clippy::too_many_arguments)]
pub fn detect_rows<
    S: LineSource,
    const NODES: usize,
    const N: usize,
    const K: usize,
    const E: usize,
>(
    source: &mut S,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    layout: &RowsLayout,
    grid: &mut ScaleGrid<NODES>,
    buffers: RowsBuffers<'_, E>,
    green_lut: Option<&GreenLut<&[u32]>>,
    out: &mut Obstacles<N, K>,
) -> Result<(), RowsError<S::Error>> {
    *out = Obstacles::default();
    if !config.is_valid() || layout.strip_rows == 0 || layout.bound <= UNITS_PER_PX {
        return Err(ObstacleError::InvalidConfig.into());
    }
    let auto = config.green_mode == GreenMode::Auto;
    if auto && buffers.field_model.is_none() {
        return Err(ObstacleError::NoFieldModel.into());
    }
    if !auto && green_lut.is_some_and(|lut| *lut.thresholds() != config.thresholds) {
        return Err(ObstacleError::LutMismatch.into());
    }
    let intrinsics = geometry.model().intrinsics();
    let (width, height) = (intrinsics.width, intrinsics.height);
    let row_len = width as usize;
    let strip_len = row_len * layout.strip_rows as usize;
    let sizes = [
        (
            Buffer::RowsBytes,
            buffers.opened.len(),
            row_len * layout.opened_rows() as usize,
        ),
        (
            Buffer::RowsBytes,
            buffers
                .raw
                .len()
                .min(buffers.work.len())
                .min(buffers.temp.len()),
            row_len * layout.raw_rows(config.opening_radius) as usize,
        ),
        (
            Buffer::RowsWords,
            buffers.window.len(),
            window_len(width, layout.strip_rows, layout.bound),
        ),
        (Buffer::RowsWords, buffers.survivors.len(), strip_len),
        (
            Buffer::RowsWords,
            [
                buffers.previous.len(),
                buffers.labels.len(),
                buffers.above.len(),
                buffers.counts.len(),
            ]
            .into_iter()
            .min()
            .unwrap_or(0),
            row_len,
        ),
        (Buffer::Row, buffers.row.len(), row_len),
        (Buffer::ColumnEnds, buffers.ends.len(), row_len),
        (Buffer::Seen, buffers.numbers.len(), buffers.parents.len()),
    ];
    if let Some(&(buffer, _, needed)) = sizes.iter().find(|(_, len, needed)| len < needed) {
        return Err(ObstacleError::BuffersTooSmall { buffer, needed }.into());
    }
    grid.compute(
        geometry,
        width,
        height,
        MapTransform::IDENTITY,
        config.grid_config(),
    )
    .map_err(ObstacleError::from)?;
    let guard = guard_rows(layout.bound);
    let reach = 2 * config.opening_radius;
    let first_ground = grid.first_ground_row().unwrap_or(height).min(height);
    let opened_first = first_ground.saturating_sub(guard);
    let raw_start = opened_first.saturating_sub(reach);
    out.band_start_row = if first_ground >= height {
        height
    } else {
        opened_first
    };
    // Rows above the window: read and dropped.
    for _ in 0..raw_start {
        read_row(source, width, height)?;
    }
    let RowsBuffers {
        opened,
        raw,
        work,
        temp,
        window,
        survivors,
        previous,
        labels,
        above,
        counts,
        parents,
        numbers,
        ends,
        row,
        field_model,
    } = buffers;
    // The last frame's field model filters this one, whose rows are sampled
    // for the next (the module documentation).
    let mut field_model = field_model.filter(|_| auto);
    if let Some(parts) = field_model.as_mut() {
        parts.start(width, height, grid.first_ground_row());
    }
    let (model, sampler) = match field_model.as_mut().map(|parts| parts.split()) {
        Some((model, sampler)) => (model, Some(sampler)),
        None => (None, None),
    };
    let green = model.map_or(FieldColour::fixed(config.thresholds), |model| model.seed());
    out.green = green;
    out.field_model = model.map(|model| model.summary());
    let mut row_green = RowGreen {
        filter: GreenFilter {
            config,
            green,
            green_lut,
            hs_table: None,
            model,
            field_lut: None,
        },
        sampler,
    };
    let mut labeller = RowLabeller::new(parents, above, ends)?;
    let mut mask = OpenedWindow {
        buffers: MaskBuffers {
            opened,
            raw,
            work,
            temp,
            counts,
            row,
        },
        width: row_len,
        height,
        opened_lo: opened_first,
        opened_hi: opened_first,
        raw_lo: raw_start,
        raw_hi: raw_start,
        raw_start,
    };
    // Sky rows: nothing survives.
    let labels = &mut labels[..row_len];
    survivors[..row_len].fill(0);
    for _ in 0..first_ground {
        labeller.push(&survivors[..row_len], labels)?;
    }
    let test = SurvivorTest::new(config);
    let mut strip_start = first_ground;
    while strip_start < height {
        let strip_end = (strip_start + layout.strip_rows).min(height);
        let rows = strip_end - strip_start;
        mask.drop_above(strip_start.saturating_sub(guard).max(opened_first))?;
        mask.extend(
            strip_end + layout.lookahead(),
            source,
            config,
            &mut row_green,
            layout.strip_rows,
        )?;
        // The distance of the opened rows within the guard of the strip: on
        // the strip's rows, the whole frame's wherever it is below the bound
        // ([`crate::obstacle::stages::distance`]), and at least the bound elsewhere; so the
        // survivor test and the foot walk's start (refused at the bound)
        // see what they see on the whole frame.
        let window_rows = (strip_end + guard).min(mask.opened_hi) - mask.opened_lo;
        let held = mask
            .buffers
            .opened
            .get(..window_rows as usize * row_len)
            .ok_or(ObstacleError::RowWidth)?;
        let held = Image::new(held, width, window_rows)?;
        let window = window
            .get_mut(..window_rows as usize * row_len)
            .ok_or(ObstacleError::RowWidth)?;
        let mut distances = Image::new(window, width, window_rows)?;
        distance_transform(&held, &mut distances)?;
        let local = strip_start - mask.opened_lo..strip_end - mask.opened_lo;
        let strip_distance = distances.row_range(local).ok_or(ObstacleError::RowWidth)?;
        // The survivor test against L of the strip's rows.
        let strip_survivors = survivors
            .get_mut(..rows as usize * row_len)
            .ok_or(ObstacleError::RowWidth)?;
        let mut strip_survivors = Image::new(strip_survivors, width, rows)?;
        let mut saturated = None;
        let take_green_cell = |survivors: &mut Image<&mut [u16], u16>,
                               columns: core::ops::Range<u32>,
                               cell_rows: core::ops::Range<u32>| {
            take_green_cell(&strip_distance, survivors, strip_start, columns, cell_rows)
        };
        grid.visit_line_width_rows(
            strip_start..strip_end,
            &mut strip_survivors,
            None,
            take_green_cell,
            |span, y, x_start, line| {
                let x = x_start as usize;
                let Some(distances) = strip_distance.row(y - strip_start).get(x..x + span.len())
                else {
                    span.fill(0);
                    return;
                };
                let largest_dead = test.apply(span, distances, line);
                if largest_dead
                    .is_some_and(|dead| dead + UNITS_PER_PX as u32 >= layout.bound as u32)
                {
                    saturated.get_or_insert((x_start, y));
                }
            },
        )
        .map_err(ObstacleError::from)?;
        if let Some((column, row)) = saturated {
            return Err(ObstacleError::Saturated { column, row }.into());
        }
        // Labelling, with each run end's foot walk through the window ahead.
        for y in strip_start..strip_end {
            let survivor_row = strip_survivors.row(y - strip_start);
            let distance_above = if y > strip_start {
                strip_distance.row(y - 1 - strip_start)
            } else {
                &previous[..row_len]
            };
            let foot = |column: u32, end_row: u32| -> Result<u16, ObstacleError> {
                let start = distance_above.get(column as usize).copied().unwrap_or(0);
                if start >= layout.bound {
                    return Err(ObstacleError::Saturated {
                        column,
                        row: end_row,
                    });
                }
                let mut error = None;
                // A row the window does not hold reads as green, and the
                // error is returned.
                let mut is_green = |x: u32, y: u32| {
                    mask.is_green(x, y).unwrap_or_else(|e| {
                        error = Some(e);
                        true
                    })
                };
                let foot = walk_down(end_row, start, height, |below| is_green(column, below));
                // A foot out of range stays as it is: it gives no point.
                let foot = foot_off_line(
                    geometry,
                    config,
                    column,
                    end_row,
                    start,
                    foot,
                    (width, height),
                    &mut is_green,
                )
                .unwrap_or(foot);
                if let Some(error) = error {
                    return Err(error);
                }
                // In half rows below the end: 2k or 2k − 1, at most 2 (2G + 2).
                Ok(((foot - end_row as f32) * 2.0) as u16)
            };
            labeller.push_with(survivor_row, labels, foot)?;
        }
        previous[..row_len].copy_from_slice(strip_distance.row(rows - 1));
        strip_start = strip_end;
    }
    mask.drain(source, config, &mut row_green)?;
    if let Some(parts) = field_model.as_mut() {
        parts.build(geometry, &config.thresholds, |estimate| estimate);
    }
    // Points, column by column, each bottom to top.
    let step = config.column_step.max(1);
    let clusters = labeller.events(numbers, |column, events| {
        if column % step != 0 {
            return;
        }
        for event in events {
            let foot = event.row as f32 + event.tag as f32 / 2.0;
            add_foot(
                geometry,
                config.max_range_m,
                column,
                foot,
                event.cluster,
                out,
            );
        }
    })?;
    out.clusters = clusters;
    objects::find_objects(config, numbers, out);
    Ok(())
}
