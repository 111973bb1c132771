//! Every pixel buffer of the detector in one owned workspace, generic over
//! its storage: fixed-size arrays on the co-processor ([`Workspace320x240`],
//! all zeros when new, so a `static` of it lands in `.bss`) and `Vec`s on
//! the host, the same type and the same code.
//!
//! Two containers hold everything, cut to the frame's size on each call:
//! bytes (the green mask, the opening's second mask, the morphology row) and
//! 16-bit words (the distance, the labels, the morphology column counts, then
//! the union-find table and the scan marks, half of the rest each). The
//! scale grid is passed separately (its empty state is not all zeros).

use super::stages::field_model::FieldModelParts;
use super::{detect, Buffer, BufferSlices, Buffers, ObstacleConfig, ObstacleError, Obstacles};
use crate::image::Image;
use crate::projection::CameraGeometry;
use crate::scale_map::ScaleGrid;

/// Provisional cluster labels of [`Workspace320x240`].
pub const WORKSPACE_320X240_LABELS: usize = 2048;

/// The workspace for 320×240 frames.
pub type Workspace320x240 = ObstacleWorkspace<
    [u8; workspace_bytes(320, 240)],
    [u16; workspace_words(320, 240, WORKSPACE_320X240_LABELS)],
>;

/// The scale grid for 320×240 frames.
pub type Grid320x240 = ScaleGrid<{ ScaleGrid::<1>::nodes_needed(320, 240) }>;

/// The detector's buffers: `bytes` and `words` of at least
/// [`workspace_bytes`] and [`workspace_words`] elements for the frames it
/// runs on.
pub struct ObstacleWorkspace<B, W> {
    bytes: B,
    words: W,
    /// The size of the last frame the buffers were cut for.
    width: u32,
    height: u32,
}

/// Bytes of workspace a `width × height` frame needs: two masks and a row.
/// Saturates at `usize::MAX` (a size no storage holds) rather than wrap.
pub const fn workspace_bytes(width: u32, height: u32) -> usize {
    (width as usize)
        .saturating_mul(height as usize)
        .saturating_mul(2)
        .saturating_add(width as usize)
}

/// 16-bit words of workspace a `width × height` frame with up to `labels`
/// provisional clusters needs: the distance and the labels, a row of column
/// counts, the union-find table and the scan marks. Saturates at
/// `usize::MAX` rather than wrap.
pub const fn workspace_words(width: u32, height: u32, labels: usize) -> usize {
    // Two planes and a row, as the bytes, then two tables of `labels`.
    workspace_bytes(width, height).saturating_add(labels.saturating_mul(2))
}

impl<B, W> ObstacleWorkspace<B, W> {
    /// A workspace on the caller's storage (`Vec`s on the host).
    pub const fn with_storage(bytes: B, words: W) -> Self {
        Self {
            bytes,
            words,
            width: 0,
            height: 0,
        }
    }
}

impl<const BYTES: usize, const WORDS: usize> ObstacleWorkspace<[u8; BYTES], [u16; WORDS]> {
    /// A zeroed workspace in arrays (usable as a `static` initialiser).
    pub const fn new() -> Self {
        Self::with_storage([0; BYTES], [0; WORDS])
    }
}

impl<const BYTES: usize, const WORDS: usize> Default
    for ObstacleWorkspace<[u8; BYTES], [u16; WORDS]>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<B, W> ObstacleWorkspace<B, W>
where
    B: AsRef<[u8]> + AsMut<[u8]>,
    W: AsRef<[u16]> + AsMut<[u16]>,
{
    /// The buffers cut for a `width × height` frame, without a green lookup
    /// table or a ray table (set them on the result to use them).
    pub fn buffers(&mut self, width: u32, height: u32) -> Result<Buffers<'_>, ObstacleError> {
        let pixels = (width as usize).saturating_mul(height as usize);
        let row = width as usize;
        let bytes_needed = workspace_bytes(width, height);
        let words_fixed = workspace_words(width, height, 0);
        let bytes = self.bytes.as_mut();
        let words = self.words.as_mut();
        if bytes.len() < bytes_needed {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::WorkspaceBytes,
                needed: bytes_needed,
            });
        }
        if words.len() < words_fixed {
            return Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::WorkspaceWords,
                needed: words_fixed,
            });
        }
        self.width = width;
        self.height = height;
        let (mask, rest) = bytes.split_at_mut(pixels);
        let (temp, rest) = rest.split_at_mut(pixels);
        let (distance, words) = words.split_at_mut(pixels);
        let (labels, words) = words.split_at_mut(pixels);
        let (counts, tables) = words.split_at_mut(row);
        let (parents, seen) = tables.split_at_mut(tables.len() / 2);
        Buffers::new(
            width,
            height,
            BufferSlices {
                mask,
                temp,
                distance,
                labels,
                counts,
                row: &mut rest[..row],
                parents,
                seen,
            },
        )
    }

    /// Runs [`detect`] on this workspace's buffers and `field_model`'s
    /// storage, which [`super::GreenMode::Auto`] needs.
    pub fn detect<CF: AsRef<[u8]> + Sync, const NODES: usize, const N: usize, const K: usize>(
        &mut self,
        grid: &mut ScaleGrid<NODES>,
        frame: &Image<CF, u8>,
        geometry: &CameraGeometry,
        config: &ObstacleConfig,
        field_model: Option<FieldModelParts<'_>>,
        out: &mut Obstacles<N, K>,
    ) -> Result<(), ObstacleError> {
        let intrinsics = geometry.model().intrinsics();
        let mut buffers = self.buffers(intrinsics.width, intrinsics.height)?;
        buffers.field_model = field_model;
        detect(frame, geometry, config, grid, buffers, out)
    }

    fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The opened green mask of the last frame (row-major, `width · height`).
    pub fn mask(&self) -> &[u8] {
        self.bytes.as_ref().get(..self.pixels()).unwrap_or_default()
    }

    /// The distance transform of the last frame, 1/5 px.
    pub fn distance(&self) -> &[u16] {
        self.words.as_ref().get(..self.pixels()).unwrap_or_default()
    }

    /// The cluster labels of the last frame (0 = no survivor).
    pub fn labels(&self) -> &[u16] {
        let pixels = self.pixels();
        self.words
            .as_ref()
            .get(pixels..2 * pixels)
            .unwrap_or_default()
    }
}
