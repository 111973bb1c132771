//! The row driver's memory: the shape of its windows ([`RowsLayout`]),
//! the 320×240 co-processor's sizes, and the buffers cut from caller
//! storage ([`RowsBuffers`]) or owned ([`RowsWorkspace`]).

use super::{detect_rows, LineSource};
use crate::obstacle::stages::distance::{guard_rows, window_len};
use crate::obstacle::stages::field_model::FieldModelParts;
use crate::obstacle::stages::row_clusters::{ColumnEnds, MAX_COLUMN_ENDS};
use crate::obstacle::{Buffer, ObstacleConfig, ObstacleError, Obstacles, RowsError};
use crate::projection::CameraGeometry;
use crate::scale_map::ScaleGrid;

/// The shape of the row driver's windows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowsLayout {
    /// Rows of a strip (at least 1): more rows, less recomputation of the
    /// guard rows, more memory.
    pub strip_rows: u32,
    /// Where the distance saturates, 1/5 px: above every dead threshold of
    /// the frames plus 5 ([`LAYOUT_320X240`] says what that means for a
    /// head camera).
    pub bound: u16,
}

impl RowsLayout {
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

    /// Bytes of [`RowsBuffers`]' byte windows and row for `width`-pixel
    /// rows (saturating, so a size that cannot exist fails the buffer check).
    pub const fn bytes(&self, width: u32, opening_radius: u32) -> usize {
        let rows = self.opened_rows() as usize + 3 * self.raw_rows(opening_radius) as usize + 1;
        (width as usize).saturating_mul(rows)
    }

    /// 16-bit words of [`RowsBuffers`]' windows and rows for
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
pub const LAYOUT_320X240: RowsLayout = RowsLayout {
    strip_rows: 8,
    bound: 80,
};

/// Provisional cluster labels of the 320×240 buffers.
pub const LABELS_320X240: usize = 2048;

/// Clusters one column may meet in the 320×240 buffers (more is an error,
/// [`ObstacleError::TooManyEnds`], not a wrong result).
pub const COLUMN_ENDS_320X240: usize = 8;

/// Cells of the co-processor's field model at 320×240
/// ([`crate::obstacle::stages::field_model::FieldModelStorage`]): a step of
/// 7 px, 46 × 35 cells where the ground starts at the top row, 16 KiB with
/// its colour tables.
pub const FIELD_CELLS_320X240: usize = 2048;

/// Bytes of the 320×240 buffers, for an opening of radius 1 (the default).
pub const BYTES_320X240: usize = LAYOUT_320X240.bytes(320, 1);

/// 16-bit words of the 320×240 buffers.
pub const WORDS_320X240: usize = LAYOUT_320X240.words(320, LABELS_320X240);

/// Every buffer of the row driver in one owned workspace, generic
/// over its storage as [`crate::obstacle::ObstacleWorkspace`] is: arrays on the
/// co-processor ([`RowsWorkspace320x240`], all zeros when new, so a
/// `static` of it lands in `.bss`), `Vec`s on the host.
pub struct RowsWorkspace<B, W, N, const E: usize> {
    layout: RowsLayout,
    bytes: B,
    words: W,
    ends: N,
}

/// The co-processor's workspace at 320×240 ([`LAYOUT_320X240`]).
pub type RowsWorkspace320x240 = RowsWorkspace<
    [u8; BYTES_320X240],
    [u16; WORDS_320X240],
    [ColumnEnds<COLUMN_ENDS_320X240>; 320],
    COLUMN_ENDS_320X240,
>;

impl RowsWorkspace320x240 {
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

impl Default for RowsWorkspace320x240 {
    fn default() -> Self {
        Self::new()
    }
}

impl<B, W, N, const E: usize> RowsWorkspace<B, W, N, E> {
    /// A workspace of `layout` on the caller's storage: `bytes` and `words`
    /// of at least [`RowsLayout::bytes`] and [`RowsLayout::words`], and
    /// one [`ColumnEnds`] per column.
    pub const fn with_storage(layout: RowsLayout, bytes: B, words: W, ends: N) -> Self {
        Self {
            layout,
            bytes,
            words,
            ends,
        }
    }

    /// The layout the buffers are cut for.
    pub fn layout(&self) -> &RowsLayout {
        &self.layout
    }
}

impl<B, W, N, const E: usize> RowsWorkspace<B, W, N, E>
where
    B: AsMut<[u8]>,
    W: AsMut<[u16]>,
    N: AsMut<[ColumnEnds<E>]>,
{
    /// Runs [`detect_rows`] on the frame `source` delivers, with this
    /// workspace's buffers (cut for the camera's width and the config's
    /// opening) and `field_model`'s storage, which
    /// [`crate::obstacle::GreenMode::Auto`] needs.
    #[allow(clippy::too_many_arguments)]
    pub fn detect<S: LineSource, const NODES: usize, const P: usize, const K: usize>(
        &mut self,
        grid: &mut ScaleGrid<NODES>,
        source: &mut S,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        field_model: Option<FieldModelParts<'_>>,
        out: &mut Obstacles<P, K>,
    ) -> Result<(), RowsError<S::Error>> {
        let width = geometry.model().intrinsics().width;
        let mut buffers = RowsBuffers::split(
            &self.layout,
            width,
            config.opening_radius,
            self.bytes.as_mut(),
            self.words.as_mut(),
            self.ends.as_mut(),
        )?;
        buffers.field_model = field_model;
        detect_rows(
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

/// The row driver's scratch, cut from caller storage with
/// [`RowsBuffers::split`] (a `static` on the co-processor); each column
/// holds up to `E` run ends (clusters it meets).
pub struct RowsBuffers<'a, const E: usize = MAX_COLUMN_ENDS> {
    /// The opened mask, [`RowsLayout::opened_rows`] rows.
    pub opened: &'a mut [u8],
    /// Raw mask rows, [`RowsLayout::raw_rows`].
    pub raw: &'a mut [u8],
    /// The opening's copy of them, as long.
    pub work: &'a mut [u8],
    /// The opening's second mask, as long.
    pub temp: &'a mut [u8],
    /// The distance of a strip and its guard rows
    /// ([`crate::obstacle::stages::distance::window_len`]).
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
    /// The field model's storage, which [`crate::obstacle::GreenMode::Auto`]
    /// needs; between frames it keeps the model the next frame is filtered
    /// with. [`RowsBuffers::split`] leaves it unset.
    pub field_model: Option<FieldModelParts<'a>>,
}

impl<'a, const E: usize> RowsBuffers<'a, E> {
    /// Cuts the buffers for `width`-pixel rows from `bytes` (at least
    /// [`RowsLayout::bytes`]), `words` (at least
    /// [`RowsLayout::words`]; the rest is the label tables, half each)
    /// and `ends` (at least `width`).
    pub fn split(
        layout: &RowsLayout,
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
                buffer: Buffer::RowsBytes,
                needed,
            });
        }
        let strip = row.saturating_mul(layout.strip_rows as usize);
        let window = window_len(width, layout.strip_rows, layout.bound);
        let fixed = window.saturating_add(strip + row * 4);
        // At least two entries per table: label 0 and one cluster.
        if words.len() < fixed.saturating_add(4) {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::RowsWords,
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
            field_model: None,
        })
    }
}
