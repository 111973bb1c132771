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
use crate::scale_map::RayTable;

/// Caller-provided scratch of the frame and strips drivers, each at least
/// `width · height` elements (the opening's rows at least `width`).
pub struct Buffers<'a> {
    /// The green mask, opened in place.
    pub mask: &'a mut [u8],
    /// Second mask for the opening.
    pub temp: &'a mut [u8],
    /// Distance transform, 1/5 px.
    pub distance: &'a mut [u16],
    /// Survivors (1) of the line removal, then the cluster labels.
    pub labels: &'a mut [u16],
    /// The opening's column counts, `width` entries.
    pub counts: &'a mut [u16],
    /// The opening's row copy, `width` bytes.
    pub row: &'a mut [u8],
    /// Union-find table of the labelling.
    pub parents: &'a mut [u16],
    /// Per label, the last column that reported it (scan bookkeeping), as
    /// long as `parents`.
    pub seen: &'a mut [u16],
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
}
