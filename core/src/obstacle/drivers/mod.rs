//! The schedules that run the stages ([`super::stages`]) on a frame. Each
//! driver calls the same kernels; none re-implements a stage, and no
//! driver imports another:
//! - [`frame`]: the whole frame in memory, one pass on one thread;
//! - [`strips`]: the pixel stages on strips of rows that a runner may put
//!   on threads (the host's path);
//! - [`rows`]: a frame delivered row by row, with windows of rows only (the
//!   co-processor's path).
//!
//! The frame and strips drivers share one back half (`pass`: the checks,
//! the scale grid, the field colour, the line removal, the labelling, the
//! boundary scan and the objects) and one retry policy
//! (`pass::next_schedule`): a pass that the band or the strips' bounded
//! distance could have changed runs again on a schedule that cannot. The
//! rows driver shares the stage kernels and the point and object stages.

mod band;
pub mod frame;
mod pass;
pub mod rows;
pub mod strips;

pub use band::BAND_GUARD_ROWS;

use glam::Vec2;

use super::stages::colour::{GreenLut, HsTable};
use super::stages::field_colour::FieldColourTracker;
use super::stages::field_model::{FieldLut, FieldModelParts};
use super::{Buffer, ObstacleError};
use crate::scale_map::RayTable;

/// The scratch memory of the frame and strips drivers as a caller hands it
/// over: any lengths, checked once by [`Buffers::new`].
pub struct BufferSlices<'a> {
    /// The green mask, opened in place: `width · height` bytes.
    pub mask: &'a mut [u8],
    /// Second mask for the opening: `width · height` bytes.
    pub temp: &'a mut [u8],
    /// Distance transform, 1/5 px: `width · height` entries.
    pub distance: &'a mut [u16],
    /// Survivors (1) of the line removal, then the cluster labels:
    /// `width · height` entries.
    pub labels: &'a mut [u16],
    /// The opening's column counts, `width` entries.
    pub counts: &'a mut [u16],
    /// The opening's row copy, `width` bytes.
    pub row: &'a mut [u8],
    /// Union-find table of the labelling; its length bounds the clusters.
    pub parents: &'a mut [u16],
    /// Per label, the last column that reported it (scan bookkeeping), at
    /// least as long as `parents`.
    pub seen: &'a mut [u16],
}

/// Scratch of the frame and strips drivers, checked for one frame size:
/// made once by [`Buffers::new`] (or [`super::ObstacleWorkspace::buffers`]),
/// each buffer cut to the length that size needs, so a detection only
/// checks that the frame is of that size. The optional tables stay public:
/// set them on a checked value.
pub struct Buffers<'a> {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) mask: &'a mut [u8],
    pub(crate) temp: &'a mut [u8],
    pub(crate) distance: &'a mut [u16],
    pub(crate) labels: &'a mut [u16],
    pub(crate) counts: &'a mut [u16],
    pub(crate) row: &'a mut [u8],
    pub(crate) parents: &'a mut [u16],
    pub(crate) seen: &'a mut [u16],
    /// A green lookup table for the configured thresholds: one bit lookup
    /// per pixel instead of the HSV conversion (same result).
    pub green_lut: Option<GreenLut<&'a [u32]>>,
    /// Every colour's hue and saturation: thresholds the lookup table was
    /// not built for (an estimated field colour) are tested with one lookup
    /// per pixel instead of the HSV conversion (same result).
    pub hs_table: Option<HsTable<&'a [u16]>>,
    /// The camera's [`RayTable`]: refined cells of the line-width map look
    /// their rays up instead of undistorting them (the L map agrees within
    /// the undistortion tolerance).
    pub rays: Option<RayTable<&'a [Vec2]>>,
    /// In [`super::GreenMode::Auto`], smooths the estimate over a stream of
    /// frames (`pitchvision run`); without it each frame stands alone.
    pub field_colour: Option<&'a mut FieldColourTracker>,
    /// The field model's storage, which [`super::GreenMode::Auto`] needs.
    pub field_model: Option<FieldModelParts<'a>>,
    /// With `green_lut` in [`super::GreenMode::Auto`]: the table that
    /// decides a pixel beside field in one lookup (the seed's table with
    /// the frame's field colours set, kept in step by each frame; the same
    /// mask as without it, 2 MiB).
    pub field_lut: Option<FieldLut<'a>>,
}

impl<'a> Buffers<'a> {
    /// Checks `slices` for a `width × height` frame and cuts each to its
    /// length; [`ObstacleError::BuffersTooSmall`] names the first short one.
    /// No table is set.
    pub fn new(width: u32, height: u32, slices: BufferSlices<'a>) -> Result<Self, ObstacleError> {
        let BufferSlices {
            mask,
            temp,
            distance,
            labels,
            counts,
            row,
            parents,
            seen,
        } = slices;
        // Saturating: a size that does not fit `usize` (a 32-bit board)
        // fails the check instead of wrapping.
        let pixels = (width as usize).saturating_mul(height as usize);
        let row_len = width as usize;
        let sizes = [
            (Buffer::Mask, mask.len(), pixels),
            (Buffer::Temp, temp.len(), pixels),
            (Buffer::Distance, distance.len(), pixels),
            (Buffer::Labels, labels.len(), pixels),
            (Buffer::Counts, counts.len(), row_len),
            (Buffer::Row, row.len(), row_len),
            (Buffer::Seen, seen.len(), parents.len()),
        ];
        if let Some(&(buffer, _, needed)) = sizes.iter().find(|(_, len, needed)| len < needed) {
            return Err(ObstacleError::BuffersTooSmall { buffer, needed });
        }
        let parents_len = parents.len();
        Ok(Self {
            width,
            height,
            mask: &mut mask[..pixels],
            temp: &mut temp[..pixels],
            distance: &mut distance[..pixels],
            labels: &mut labels[..pixels],
            counts: &mut counts[..row_len],
            row: &mut row[..row_len],
            parents,
            seen: &mut seen[..parents_len],
            green_lut: None,
            hs_table: None,
            rays: None,
            field_colour: None,
            field_model: None,
            field_lut: None,
        })
    }

    /// The frame size the buffers were checked for: (width, height).
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
}
