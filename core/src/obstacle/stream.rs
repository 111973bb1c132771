//! The detector on a stream of rows: a co-processor takes the frame row by
//! row from the camera interface ([`LineSource`]) and keeps no frame buffer,
//! only windows of rows, the labelling's carried state and the output.
//!
//! The distance saturates at a bound `B` (1/5 px) that the caller chooses
//! for its camera ([`StreamLayout::bound`]); the saturated distance of a row
//! needs the opened mask only [`guard_rows`]`(B)` = `G` rows around it
//! ([`super::strips`]). The rows run in strips of
//! [`StreamLayout::strip_rows`]:
//! 1. each incoming row goes through the green filter into a window of raw
//!    mask rows; the opening runs on that window (its reach, `2 · radius`
//!    rows, overlaps the next chunk) and appends opened rows to a window of
//!    the opened mask, which runs `2G + 2` rows ahead of the strip;
//! 2. the strip's distance comes from the opened window, the strip's rows
//!    and `G` rows on each side (exact below `B`, [`super::strips`]);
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
//! [`super::detect`], and the distance at a cluster's lowest pixel above the
//! last row is below `B` (the pixel under it is dead, and a step down costs
//! 5), so its foot walk is the whole frame's. A frame with a wider line is
//! refused ([`StreamError::Saturated`]), never answered inexactly. A
//! property test holds the points, clusters and objects to [`super::detect`]
//! on random frames, poses and layouts.
//!
//! The distance window is `u16`, the transform's type: the host's bounds
//! (up to 80 px, 400 in 1/5 px) need it; the co-processor's 16 px would fit
//! a byte, which would halve the largest window (not done: the transform has
//! one, 16-bit, implementation).
//!
//! The green filter runs with the configured thresholds
//! ([`GreenMode::Fixed`]): estimating the field colour needs the whole frame
//! before its first row is filtered.

use super::boundary::{add_foot, walk_down};
use super::distance::{distance_transform, UNITS_PER_PX};
use super::field_colour::FieldColour;
use super::hsv::{GreenLut, GREEN};
use super::morphology::MorphologyScratch;
use super::streaming::{ColumnEnds, RowLabeller, StreamError, MAX_COLUMN_ENDS};
use super::strips::{guard_rows, window_len};
use super::survivors::{take_green_cell, SurvivorTest};
use super::{
    green_filter, objects, opening, Buffer, GreenMode, ObstacleConfig, ObstacleError, Obstacles,
};
use crate::image::{Image, ImageError};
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

/// Why [`detect_streamed`] failed: the source, or the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StreamedError<E> {
    /// The line source failed.
    Source(E),
    /// The detector refused the frame.
    Detector(ObstacleError),
}

impl<E> From<ObstacleError> for StreamedError<E> {
    fn from(error: ObstacleError) -> Self {
        Self::Detector(error)
    }
}

impl<E> From<StreamError> for StreamedError<E> {
    fn from(error: StreamError) -> Self {
        Self::Detector(ObstacleError::Stream(error))
    }
}

impl<E: core::fmt::Display> core::fmt::Display for StreamedError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Source(error) => write!(f, "line source: {error}"),
            Self::Detector(error) => write!(f, "{error}"),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> core::error::Error for StreamedError<E> {}

/// The shape of the streaming detector's windows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamLayout {
    /// Rows of a strip (at least 1): more rows, less recomputation of the
    /// guard rows, more memory.
    pub strip_rows: u32,
    /// Where the distance saturates, 1/5 px: above every dead threshold of
    /// the frames plus 5 ([`LAYOUT_320X240`] says what that means for a
    /// head camera).
    pub bound: u16,
}

impl StreamLayout {
    /// Rows the opened window runs ahead of a strip's last row: the foot
    /// walk's reach.
    pub const fn lookahead(&self) -> u32 {
        2 * guard_rows(self.bound) + 2
    }

    /// Rows of the opened-mask window.
    pub const fn opened_rows(&self) -> u32 {
        self.strip_rows + guard_rows(self.bound) + self.lookahead()
    }

    /// Rows of each raw-mask window for an opening of `opening_radius`.
    pub const fn raw_rows(&self, opening_radius: u32) -> u32 {
        self.strip_rows + 4 * opening_radius
    }

    /// Bytes of [`StreamBuffers`]' byte windows and row for `width`-pixel
    /// rows (saturating, so a size that cannot exist fails the buffer check).
    pub const fn bytes(&self, width: u32, opening_radius: u32) -> usize {
        let rows = self.opened_rows() as usize + 3 * self.raw_rows(opening_radius) as usize + 1;
        (width as usize).saturating_mul(rows)
    }

    /// 16-bit words of [`StreamBuffers`]' windows and rows for
    /// `width`-pixel rows and `labels` provisional labels (saturating).
    pub const fn words(&self, width: u32, labels: usize) -> usize {
        let rows = self.strip_rows as usize + 4;
        window_len(width, self.strip_rows, self.bound)
            .saturating_add((width as usize).saturating_mul(rows))
            .saturating_add(labels.saturating_mul(2))
    }
}

/// The co-processor's layout at 320×240: strips of 8 rows; the distance
/// saturates at 16 px (80 in 1/5 px), above the dead threshold of any field
/// line its camera (`fixtures/cameras/wide_320x240.yaml`) sees from 0.4 m
/// or higher, at most about 19 px wide.
pub const LAYOUT_320X240: StreamLayout = StreamLayout {
    strip_rows: 8,
    bound: 80,
};

/// Provisional cluster labels of the 320×240 buffers.
pub const LABELS_320X240: usize = 2048;

/// Clusters one column may meet in the 320×240 buffers (more is an error,
/// [`StreamError::TooManyEnds`], not a wrong result).
pub const COLUMN_ENDS_320X240: usize = 8;

/// Bytes of the 320×240 buffers, for an opening of radius 1 (the default).
pub const BYTES_320X240: usize = LAYOUT_320X240.bytes(320, 1);

/// 16-bit words of the 320×240 buffers.
pub const WORDS_320X240: usize = LAYOUT_320X240.words(320, LABELS_320X240);

/// Every buffer of the streaming detector in one owned workspace, generic
/// over its storage as [`super::ObstacleWorkspace`] is: arrays on the
/// co-processor ([`StreamWorkspace320x240`], all zeros when new, so a
/// `static` of it lands in `.bss`), `Vec`s on the host.
pub struct StreamWorkspace<B, W, N, const E: usize> {
    layout: StreamLayout,
    bytes: B,
    words: W,
    ends: N,
}

/// The co-processor's workspace at 320×240 ([`LAYOUT_320X240`]).
pub type StreamWorkspace320x240 = StreamWorkspace<
    [u8; BYTES_320X240],
    [u16; WORDS_320X240],
    [ColumnEnds<COLUMN_ENDS_320X240>; 320],
    COLUMN_ENDS_320X240,
>;

impl StreamWorkspace320x240 {
    /// A zeroed workspace (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self::with_storage(
            LAYOUT_320X240,
            [0; BYTES_320X240],
            [0; WORDS_320X240],
            [const { ColumnEnds::new() }; 320],
        )
    }
}

impl Default for StreamWorkspace320x240 {
    fn default() -> Self {
        Self::new()
    }
}

impl<B, W, N, const E: usize> StreamWorkspace<B, W, N, E> {
    /// A workspace of `layout` on the caller's storage: `bytes` and `words`
    /// of at least [`StreamLayout::bytes`] and [`StreamLayout::words`], and
    /// one [`ColumnEnds`] per column.
    pub const fn with_storage(layout: StreamLayout, bytes: B, words: W, ends: N) -> Self {
        Self {
            layout,
            bytes,
            words,
            ends,
        }
    }

    /// The layout the buffers are cut for.
    pub fn layout(&self) -> &StreamLayout {
        &self.layout
    }
}

impl<B, W, N, const E: usize> StreamWorkspace<B, W, N, E>
where
    B: AsMut<[u8]>,
    W: AsMut<[u16]>,
    N: AsMut<[ColumnEnds<E>]>,
{
    /// Runs [`detect_streamed`] on the frame `source` delivers, with this
    /// workspace's buffers (cut for the camera's width and the config's
    /// opening).
    pub fn detect<S: LineSource, const NODES: usize, const P: usize, const K: usize>(
        &mut self,
        grid: &mut ScaleGrid<NODES>,
        source: &mut S,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        out: &mut Obstacles<P, K>,
    ) -> Result<(), StreamedError<S::Error>> {
        let width = geometry.model().intrinsics().width;
        let buffers = StreamBuffers::split(
            &self.layout,
            width,
            config.opening_radius,
            self.bytes.as_mut(),
            self.words.as_mut(),
            self.ends.as_mut(),
        )?;
        detect_streamed(
            source,
            geometry,
            config,
            &self.layout,
            grid,
            buffers,
            None,
            out,
        )
    }
}

/// The streaming detector's scratch, cut from caller storage with
/// [`StreamBuffers::split`] (a `static` on the co-processor); each column
/// holds up to `E` run ends (clusters it meets).
pub struct StreamBuffers<'a, const E: usize = MAX_COLUMN_ENDS> {
    /// The opened mask, [`StreamLayout::opened_rows`] rows.
    pub opened: &'a mut [u8],
    /// Raw mask rows, [`StreamLayout::raw_rows`].
    pub raw: &'a mut [u8],
    /// The opening's copy of them, as long.
    pub work: &'a mut [u8],
    /// The opening's second mask, as long.
    pub temp: &'a mut [u8],
    /// The distance of a strip and its guard rows
    /// ([`super::strips::window_len`]).
    pub window: &'a mut [u16],
    /// The strip's survivors, `strip_rows` rows.
    pub survivors: &'a mut [u16],
    /// The distance row above the strip.
    pub previous: &'a mut [u16],
    /// One row of provisional labels.
    pub labels: &'a mut [u16],
    /// The labeller's row of labels above.
    pub above: &'a mut [u16],
    /// Morphology column counts, one row.
    pub counts: &'a mut [u16],
    /// Union-find table.
    pub parents: &'a mut [u16],
    /// Cluster numbers, then scan marks; as long as `parents`.
    pub numbers: &'a mut [u16],
    /// Per column, the run ends met so far.
    pub ends: &'a mut [ColumnEnds<E>],
    /// Morphology row copy, one row.
    pub row: &'a mut [u8],
}

impl<'a, const E: usize> StreamBuffers<'a, E> {
    /// Cuts the buffers for `width`-pixel rows from `bytes` (at least
    /// [`StreamLayout::bytes`]), `words` (at least
    /// [`StreamLayout::words`]; the rest is the label tables, half each)
    /// and `ends` (at least `width`).
    pub fn split(
        layout: &StreamLayout,
        width: u32,
        opening_radius: u32,
        bytes: &'a mut [u8],
        words: &'a mut [u16],
        ends: &'a mut [ColumnEnds<E>],
    ) -> Result<Self, ObstacleError> {
        let row = width as usize;
        let opened_len = row.saturating_mul(layout.opened_rows() as usize);
        let raw_len = row.saturating_mul(layout.raw_rows(opening_radius) as usize);
        let needed = layout.bytes(width, opening_radius);
        if bytes.len() < needed {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::StreamBytes,
                needed,
            });
        }
        let strip = row.saturating_mul(layout.strip_rows as usize);
        let window = window_len(width, layout.strip_rows, layout.bound);
        let fixed = window.saturating_add(strip + row * 4);
        // At least two entries per table: label 0 and one cluster.
        if words.len() < fixed.saturating_add(4) {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::StreamWords,
                needed: fixed.saturating_add(4),
            });
        }
        if ends.len() < row {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::ColumnEnds,
                needed: row,
            });
        }
        let (opened, bytes) = bytes.split_at_mut(opened_len);
        let (raw, bytes) = bytes.split_at_mut(raw_len);
        let (work, bytes) = bytes.split_at_mut(raw_len);
        let (temp, bytes) = bytes.split_at_mut(raw_len);
        let (row_copy, _) = bytes.split_at_mut(row);
        let (window, words) = words.split_at_mut(window);
        let (survivors, words) = words.split_at_mut(strip);
        let (previous, words) = words.split_at_mut(row);
        let (labels, words) = words.split_at_mut(row);
        let (above, words) = words.split_at_mut(row);
        let (counts, words) = words.split_at_mut(row);
        let (parents, numbers) = words.split_at_mut(words.len() / 2);
        Ok(Self {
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
            ends: &mut ends[..row],
            row: row_copy,
        })
    }
}

/// Moves `buffer[from..from + len]` to its front.
fn shift_down(buffer: &mut [u8], from: usize, len: usize) -> Result<(), StreamError> {
    if from.checked_add(len).is_none_or(|end| end > buffer.len()) {
        return Err(StreamError::Width);
    }
    buffer.copy_within(from..from + len, 0);
    Ok(())
}

/// The byte windows of [`StreamBuffers`] and the morphology's rows.
struct MaskBuffers<'a> {
    opened: &'a mut [u8],
    raw: &'a mut [u8],
    work: &'a mut [u8],
    temp: &'a mut [u8],
    counts: &'a mut [u16],
    row: &'a mut [u8],
}

/// The opened-mask window and the raw rows that feed it.
struct OpenedWindow<'a> {
    buffers: MaskBuffers<'a>,
    width: usize,
    height: u32,
    /// Rows the opened window holds: `opened_lo..opened_hi`.
    opened_lo: u32,
    opened_hi: u32,
    /// Raw rows held: `raw_lo..raw_hi`; the next source row is `raw_hi`.
    raw_lo: u32,
    raw_hi: u32,
    /// The first raw row of the frame the window reads.
    raw_start: u32,
}

impl OpenedWindow<'_> {
    /// Drops the opened rows above `row`.
    fn drop_above(&mut self, row: u32) -> Result<(), StreamError> {
        let row = row.clamp(self.opened_lo, self.opened_hi);
        let dropped = (row - self.opened_lo) as usize * self.width;
        let kept = (self.opened_hi - row) as usize * self.width;
        shift_down(self.buffers.opened, dropped, kept)?;
        self.opened_lo = row;
        Ok(())
    }

    /// Opens rows up to `target` (reading the source as far as the
    /// opening's reach beyond them).
    fn extend<S: LineSource>(
        &mut self,
        target: u32,
        source: &mut S,
        config: &ObstacleConfig,
        green: &FieldColour,
        green_lut: Option<&GreenLut<&[u32]>>,
        strip_rows: u32,
    ) -> Result<(), StreamedError<S::Error>> {
        let width = self.width;
        let reach = 2 * config.opening_radius;
        let target = target.min(self.height);
        let image = |e: ImageError| ObstacleError::Image(e);
        while self.opened_hi < target {
            let chunk_end = (self.opened_hi + strip_rows).min(target);
            let need_lo = self.opened_hi.saturating_sub(reach).max(self.raw_start);
            let need_hi = (chunk_end + reach).min(self.height);
            // Keep the raw rows the chunk shares with the last one.
            let keep_lo = need_lo.clamp(self.raw_lo, self.raw_hi);
            let shift = (keep_lo - self.raw_lo) as usize * width;
            let kept = (self.raw_hi - keep_lo) as usize * width;
            shift_down(self.buffers.raw, shift, kept)?;
            self.raw_lo = keep_lo;
            while self.raw_hi < need_hi {
                let at = (self.raw_hi - self.raw_lo) as usize * width;
                let row = source.next_row().map_err(StreamedError::Source)?;
                let frame =
                    Image::with_layout(row, width as u32, 1, 3, width * 3).map_err(|_| {
                        ObstacleError::FrameMismatch {
                            width: width as u32,
                            height: self.height,
                        }
                    })?;
                let mask = self
                    .buffers
                    .raw
                    .get_mut(at..at + width)
                    .ok_or(StreamError::Width)?;
                let mut mask = Image::new(mask, width as u32, 1).map_err(image)?;
                green_filter(&frame, config, green, green_lut, None, &mut mask)?;
                self.raw_hi += 1;
            }
            let rows = self.raw_hi - self.raw_lo;
            let len = rows as usize * width;
            let at = (self.opened_hi - self.opened_lo) as usize * width;
            let count = (chunk_end - self.opened_hi) as usize * width;
            let from = (self.opened_hi - self.raw_lo) as usize * width;
            // Every window was checked against the layout; a slice it does
            // not hold is an error, not a panic.
            let short = || StreamError::Width;
            let opened = self
                .buffers
                .opened
                .get_mut(at..at + count)
                .ok_or_else(short)?;
            let raw = self.buffers.raw.get(..len).ok_or_else(short)?;
            if config.opening_radius == 0 {
                opened.copy_from_slice(raw.get(from..from + count).ok_or_else(short)?);
            } else {
                let work = self.buffers.work.get_mut(..len).ok_or_else(short)?;
                work.copy_from_slice(raw);
                let mut work = Image::new(work, width as u32, rows).map_err(image)?;
                let temp = self.buffers.temp.get_mut(..len).ok_or_else(short)?;
                let mut temp = Image::new(temp, width as u32, rows).map_err(image)?;
                let scratch = MorphologyScratch {
                    counts: &mut *self.buffers.counts,
                    row: &mut *self.buffers.row,
                };
                opening(config, &mut work, &mut temp, scratch)?;
                let result = work.as_slice().get(from..from + count).ok_or_else(short)?;
                opened.copy_from_slice(result);
            }
            self.opened_hi = chunk_end;
        }
        Ok(())
    }

    /// Reads the source's remaining rows.
    fn drain<S: LineSource>(&mut self, source: &mut S) -> Result<(), StreamedError<S::Error>> {
        while self.raw_hi < self.height {
            source.next_row().map_err(StreamedError::Source)?;
            self.raw_hi += 1;
        }
        Ok(())
    }

    /// Whether the opened mask is green at `(x, y)`; an error for a row the
    /// window does not hold (a layout that does not reach).
    fn is_green(&self, x: u32, y: u32) -> Result<bool, StreamError> {
        if y < self.opened_lo || y >= self.opened_hi {
            return Err(StreamError::Width);
        }
        let at = (y - self.opened_lo) as usize * self.width + x as usize;
        self.buffers
            .opened
            .get(at)
            .map(|&value| value == GREEN)
            .ok_or(StreamError::Width)
    }
}

/// Runs the detector on a frame delivered row by row; the result is
/// [`super::detect`]'s for the same frame (see the module documentation),
/// or an error. `green_lut` (built for the configured thresholds) replaces
/// the HSV conversion by one lookup, where memory allows; the field colour
/// is the configured one ([`GreenMode::Fixed`]).
#[allow(clippy::too_many_arguments)]
pub fn detect_streamed<
    S: LineSource,
    const NODES: usize,
    const N: usize,
    const K: usize,
    const E: usize,
>(
    source: &mut S,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    layout: &StreamLayout,
    grid: &mut ScaleGrid<NODES>,
    buffers: StreamBuffers<'_, E>,
    green_lut: Option<&GreenLut<&[u32]>>,
    out: &mut Obstacles<N, K>,
) -> Result<(), StreamedError<S::Error>> {
    *out = Obstacles::default();
    if !config.is_valid() || layout.strip_rows == 0 || layout.bound <= UNITS_PER_PX {
        return Err(ObstacleError::InvalidConfig.into());
    }
    if config.green_mode != GreenMode::Fixed {
        return Err(StreamError::FixedGreenOnly.into());
    }
    if green_lut.is_some_and(|lut| *lut.thresholds() != config.thresholds) {
        return Err(ObstacleError::LutMismatch.into());
    }
    let intrinsics = geometry.model().intrinsics();
    let (width, height) = (intrinsics.width, intrinsics.height);
    let row_len = width as usize;
    let strip_len = row_len * layout.strip_rows as usize;
    let sizes = [
        (
            Buffer::StreamBytes,
            buffers.opened.len(),
            row_len * layout.opened_rows() as usize,
        ),
        (
            Buffer::StreamBytes,
            buffers
                .raw
                .len()
                .min(buffers.work.len())
                .min(buffers.temp.len()),
            row_len * layout.raw_rows(config.opening_radius) as usize,
        ),
        (
            Buffer::StreamWords,
            buffers.window.len(),
            window_len(width, layout.strip_rows, layout.bound),
        ),
        (Buffer::StreamWords, buffers.survivors.len(), strip_len),
        (
            Buffer::StreamWords,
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
    let green = FieldColour::fixed(config.thresholds);
    out.green = green;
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
        source.next_row().map_err(StreamedError::Source)?;
    }
    let StreamBuffers {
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
    } = buffers;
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
    let image = |e: ImageError| ObstacleError::Image(e);
    let mut strip_start = first_ground;
    while strip_start < height {
        let strip_end = (strip_start + layout.strip_rows).min(height);
        let rows = strip_end - strip_start;
        mask.drop_above(strip_start.saturating_sub(guard).max(opened_first))?;
        mask.extend(
            strip_end + layout.lookahead(),
            source,
            config,
            &green,
            green_lut,
            layout.strip_rows,
        )?;
        // The distance of the opened rows within the guard of the strip: on
        // the strip's rows, the whole frame's wherever it is below the bound
        // ([`super::strips`]), and at least the bound elsewhere; so the
        // survivor test and the foot walk's start (refused at the bound)
        // see what they see on the whole frame.
        let window_rows = (strip_end + guard).min(mask.opened_hi) - mask.opened_lo;
        let held = mask
            .buffers
            .opened
            .get(..window_rows as usize * row_len)
            .ok_or(StreamError::Width)?;
        let held = Image::new(held, width, window_rows).map_err(image)?;
        let window = window
            .get_mut(..window_rows as usize * row_len)
            .ok_or(StreamError::Width)?;
        let mut distances = Image::new(window, width, window_rows).map_err(image)?;
        distance_transform(&held, &mut distances).map_err(ObstacleError::Distance)?;
        let local = strip_start - mask.opened_lo..strip_end - mask.opened_lo;
        let strip_distance = distances.row_range(local).ok_or(StreamError::Width)?;
        // The survivor test against L of the strip's rows.
        let strip_survivors = survivors
            .get_mut(..rows as usize * row_len)
            .ok_or(StreamError::Width)?;
        let mut strip_survivors = Image::new(strip_survivors, width, rows).map_err(image)?;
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
            return Err(StreamError::Saturated { column, row }.into());
        }
        // Labelling, with each run end's foot walk through the window ahead.
        for y in strip_start..strip_end {
            let survivor_row = strip_survivors.row(y - strip_start);
            let distance_above = if y > strip_start {
                strip_distance.row(y - 1 - strip_start)
            } else {
                &previous[..row_len]
            };
            let foot = |column: u32, end_row: u32| -> Result<u16, StreamError> {
                let start = distance_above.get(column as usize).copied().unwrap_or(0);
                if start >= layout.bound {
                    return Err(StreamError::Saturated {
                        column,
                        row: end_row,
                    });
                }
                let mut error = None;
                let foot = walk_down(end_row, start, height, |below| {
                    mask.is_green(column, below).unwrap_or_else(|e| {
                        error = Some(e);
                        true
                    })
                });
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
    mask.drain(source)?;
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
