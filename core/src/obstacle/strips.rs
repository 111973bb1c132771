//! The distance transform on strips of rows: the first piece of a streaming
//! pipeline that needs no whole-frame distance buffer.
//!
//! The survivor test only asks whether a pixel's distance exceeds its dead
//! threshold (the largest distance that does not survive, at most
//! the survivor test's value for the widest line of the frame). So the
//! distance may saturate at a `bound` above every dead threshold:
//! `min(d, bound) > dead ⟺ d > dead`.
//!
//! The saturated distance of a pixel depends only on the mask rows within
//! [`guard_rows`]`(bound)` of it. The chamfer distance to a green pixel is the
//! cost of the cheapest path of mask steps, and every step costs at least
//! [`UNITS_PER_PX`] per row it crosses (axial 5 per row, diagonal 7, knight's
//! moves 11 per two rows or per one), so a green pixel `k` rows away is at
//! least `5k` away; beyond `bound / 5` rows it is beyond the bound. The
//! cheapest path to a nearer green pixel can be taken monotone, inside the
//! two pixels' bounding box, so the two-pass transform of a window of rows
//! finds it as the whole frame's transform does.
//!
//! [`bounded_distance`] runs the unchanged two-pass transform
//! ([`distance_transform`]) on each strip's window, rows `start − guard` to
//! `end + guard`, and keeps the strip's rows saturated at the bound; the
//! result equals the whole frame's transform saturated at the bound, for
//! any strip height (tested against it on random masks). The distance stays
//! `u16`: a bound in 1/5 px above 255 (lines wider than about 70 px, which
//! the 1440×1088 camera sees close up) does not fit a byte.

use core::ops::Range;

use super::distance::{distance_transform, DistanceError, UNITS_PER_PX};
use crate::image::Image;

/// Rows above and below a strip whose mask a distance saturated at `bound`
/// (1/5 px) can depend on: a green pixel farther away in rows is at least
/// `bound + 1` away.
pub const fn guard_rows(bound: u16) -> u32 {
    bound as u32 / UNITS_PER_PX as u32
}

/// Elements of the window buffer [`bounded_distance`] needs for strips of
/// `strip_rows` rows of a `width`-pixel mask saturated at `bound`
/// (saturating, so a size that cannot exist fails the buffer check).
pub const fn window_len(width: u32, strip_rows: u32, bound: u16) -> usize {
    let rows = strip_rows.saturating_add(guard_rows(bound).saturating_mul(2));
    (width as usize).saturating_mul(rows as usize)
}

/// Why a strip was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum StripError {
    /// The rows are empty or pass the mask's last row.
    Rows,
    /// The output is not a single-channel image of the mask's width and the
    /// strip's rows.
    OutputSize,
    /// The window buffer is shorter than [`window_len`].
    WindowTooSmall {
        /// Elements it must hold.
        needed: usize,
    },
    /// The distance transform refused the window.
    Distance(DistanceError),
}

impl core::fmt::Display for StripError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Rows => write!(f, "the strip's rows must be within the mask"),
            Self::OutputSize => write!(
                f,
                "the output must be a single-channel image of the mask's width and the strip's rows"
            ),
            Self::WindowTooSmall { needed } => {
                write!(f, "the window buffer must hold {needed} elements")
            }
            Self::Distance(_) => write!(f, "distance transform of the window"),
        }
    }
}

impl core::error::Error for StripError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Distance(error) => Some(error),
            _ => None,
        }
    }
}

/// The distance transform of `mask` (non-zero: green) for its rows `rows`,
/// saturated at `bound`, written to `out` (`rows.len()` rows of the mask's
/// width), from the mask rows within [`guard_rows`]`(bound)` of them only;
/// `window` is scratch of at least [`window_len`]`(width, rows.len(), bound)`.
/// Equals `min(distance_transform(mask), bound)` on those rows.
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::strips::{bounded_distance, window_len};
/// // A green column at x = 0 of a 6×4 mask; rows 1..3, bound 12 (2.4 px).
/// let mask: Vec<u8> = (0..24).map(|i| if i % 6 == 0 { 255 } else { 0 }).collect();
/// let mask = Image::new(&mask[..], 6, 4).unwrap();
/// let mut out = [0u16; 12];
/// let mut window = vec![0u16; window_len(6, 2, 12)];
/// bounded_distance(&mask, 1..3, 12, &mut window, &mut Image::new(&mut out[..], 6, 2).unwrap()).unwrap();
/// assert_eq!(out[..6], [0, 5, 10, 12, 12, 12]);
/// ```
pub fn bounded_distance<CM, CD>(
    mask: &Image<CM, u8>,
    rows: Range<u32>,
    bound: u16,
    window: &mut [u16],
    out: &mut Image<CD, u16>,
) -> Result<(), StripError>
where
    CM: AsRef<[u8]>,
    CD: AsRef<[u16]> + AsMut<[u16]>,
{
    if rows.start >= rows.end || rows.end > mask.height() {
        return Err(StripError::Rows);
    }
    let width = mask.width();
    if out.width() != width || out.height() != rows.end - rows.start || out.channels() != 1 {
        return Err(StripError::OutputSize);
    }
    let guard = guard_rows(bound);
    let first = rows.start.saturating_sub(guard);
    let last = rows.end.saturating_add(guard).min(mask.height());
    let needed = window_len(width, rows.end - rows.start, bound);
    let window_rows = last - first;
    if window.len() < needed {
        return Err(StripError::WindowTooSmall { needed });
    }
    let window = window
        .get_mut(..width as usize * window_rows as usize)
        .ok_or(StripError::WindowTooSmall { needed })?;
    let source = mask.row_range(first..last).ok_or(StripError::Rows)?;
    let mut distances =
        Image::new(&mut *window, width, window_rows).map_err(|_| StripError::OutputSize)?;
    distance_transform(&source, &mut distances).map_err(StripError::Distance)?;
    for y in rows.clone() {
        let from = distances.row(y - first);
        for (d, &value) in out.row_mut(y - rows.start).iter_mut().zip(from) {
            *d = value.min(bound);
        }
    }
    Ok(())
}

/// Strips [`super::detect_in_strips`] splits the band into at most.
pub const MAX_STRIPS: usize = 16;

/// The bound of the strip engine's distances, 1/5 px (64 px): above the
/// dead threshold of lines up to about 85 px wide. A frame with a wider line
/// (the line removal checks every span) runs again on the whole frame.
pub const STRIP_BOUND: u16 = 64 * UNITS_PER_PX;

/// One strip's scratch for [`super::detect_in_strips`]: windows of the green
/// mask, the opening's second mask and the distance, and the opening's row
/// buffers; sized by [`strip_scratch_bytes`] and [`strip_scratch_words`].
pub struct StripScratch<'a> {
    /// Green mask window, opened in place.
    pub mask: &'a mut [u8],
    /// The opening's second mask.
    pub temp: &'a mut [u8],
    /// Distance window.
    pub distance: &'a mut [u16],
    /// Morphology column counts, `width`.
    pub counts: &'a mut [u16],
    /// Morphology row copy, `width`.
    pub row: &'a mut [u8],
}

/// Rows of mask a strip of `strip_rows` output rows reads: the distance
/// guard on both sides, and the opening's reach (2 × radius) beyond it.
pub const fn strip_window_rows(strip_rows: u32, opening_radius: u32) -> u32 {
    let reach = guard_rows(STRIP_BOUND).saturating_add(opening_radius.saturating_mul(2));
    strip_rows.saturating_add(reach.saturating_mul(2))
}

/// Bytes of each of [`StripScratch::mask`] and [`StripScratch::temp`] for
/// strips of at most `strip_rows` rows (saturating).
pub const fn strip_scratch_bytes(width: u32, strip_rows: u32, opening_radius: u32) -> usize {
    (width as usize).saturating_mul(strip_window_rows(strip_rows, opening_radius) as usize)
}

/// Elements of [`StripScratch::distance`] for strips of at most `strip_rows`
/// rows (saturating).
pub const fn strip_scratch_words(width: u32, strip_rows: u32) -> usize {
    window_len(width, strip_rows, STRIP_BOUND)
}

/// One strip of the pixel stages: its rows of the opened mask and of the
/// distance, and its scratch.
pub struct StripTask<'t, 's> {
    /// Rows of the opened mask this strip writes.
    pub(crate) rows: Range<u32>,
    /// Rows of the distance it writes (those of `rows` the distance covers).
    pub(crate) distance_rows: Range<u32>,
    pub(crate) mask: &'t mut [u8],
    pub(crate) distance: &'t mut [u16],
    pub(crate) scratch: &'t mut StripScratch<'s>,
}

impl StripTask<'_, '_> {
    /// Rows of the opened mask this strip writes.
    pub fn rows(&self) -> Range<u32> {
        self.rows.clone()
    }
}

/// The job [`StripRunner::run`] calls for every strip.
pub type StripJob<'j> =
    dyn Fn(&mut StripTask<'_, '_>) -> Result<(), super::ObstacleError> + Sync + 'j;

/// Runs the strips of the pixel stages, one after the other or at the same
/// time: the strips' outputs and scratch are disjoint, so any order and any
/// number of threads give the same result.
pub trait StripRunner {
    /// Calls `job` once for each task; the first error is returned.
    fn run(
        &mut self,
        tasks: &mut [StripTask<'_, '_>],
        job: &StripJob<'_>,
    ) -> Result<(), super::ObstacleError>;
}

/// Runs the strips one after the other.
pub struct Sequential;

impl StripRunner for Sequential {
    fn run(
        &mut self,
        tasks: &mut [StripTask<'_, '_>],
        job: &StripJob<'_>,
    ) -> Result<(), super::ObstacleError> {
        tasks.iter_mut().try_for_each(job)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;

    /// The whole frame's transform, saturated.
    fn whole(mask: &[u8], width: u32, height: u32, bound: u16) -> Vec<u16> {
        let mut out = vec![0u16; (width * height) as usize];
        distance_transform(
            &Image::new(mask, width, height).unwrap(),
            &mut Image::new(&mut out[..], width, height).unwrap(),
        )
        .unwrap();
        out.iter().map(|&d| d.min(bound)).collect()
    }

    fn in_strips(mask: &[u8], width: u32, height: u32, bound: u16, strip: u32) -> Vec<u16> {
        let mask = Image::new(mask, width, height).unwrap();
        let mut out = vec![0u16; (width * height) as usize];
        let mut window = vec![0u16; window_len(width, strip, bound)];
        let mut start = 0;
        while start < height {
            let end = (start + strip).min(height);
            let rows = &mut out[(start * width) as usize..(end * width) as usize];
            let mut rows = Image::new(rows, width, end - start).unwrap();
            bounded_distance(&mask, start..end, bound, &mut window, &mut rows).unwrap();
            start = end;
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// Strips of any height give the whole frame's saturated transform,
        /// on masks from sparse green (large distances) to dense.
        #[test]
        fn strips_equal_the_whole_frame(
            width in 1u32..48,
            height in 1u32..64,
            bound in 1u16..400,
            strip in 1u32..70,
            green_permille in 0u32..300,
            seed in proptest::collection::vec(0u32..1000, 48 * 64),
        ) {
            let mask: Vec<u8> = seed[..(width * height) as usize]
                .iter()
                .map(|&v| if v < green_permille { 255 } else { 0 })
                .collect();
            let expected = whole(&mask, width, height, bound);
            let got = in_strips(&mask, width, height, bound, strip.min(height));
            proptest::prop_assert_eq!(got, expected);
        }
    }

    #[test]
    fn one_row_of_guard_fewer_would_be_wrong() {
        // One green pixel 4 rows above the strip; bound 21 (4.2 px): the
        // distance 20 is below the bound, so the guard must reach it.
        let (width, height) = (3, 8);
        let mut mask = vec![0u8; 24];
        mask[1] = 255;
        assert_eq!(guard_rows(21), 4);
        let expected = whole(&mask, width, height, 21);
        assert_eq!(expected[4 * 3 + 1], 20);
        assert_eq!(in_strips(&mask, width, height, 21, 1), expected);
    }

    #[test]
    fn bad_strips_are_refused() {
        let mask = [0u8; 12];
        let mask = Image::new(&mask[..], 4, 3).unwrap();
        let mut out = [0u16; 8];
        let mut window = vec![0u16; window_len(4, 2, 10)];
        let mut out2 = Image::new(&mut out[..], 4, 2).unwrap();
        assert_eq!(
            bounded_distance(&mask, 2..4, 10, &mut window, &mut out2),
            Err(StripError::Rows)
        );
        assert_eq!(
            bounded_distance(&mask, 0..1, 10, &mut window, &mut out2),
            Err(StripError::OutputSize)
        );
        assert_eq!(
            bounded_distance(&mask, 0..2, 10, &mut window[..3], &mut out2),
            Err(StripError::WindowTooSmall {
                needed: window_len(4, 2, 10)
            })
        );
    }
}
