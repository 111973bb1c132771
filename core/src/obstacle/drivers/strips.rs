//! The strips driver: the pixel stages (green filter, opening, bounded
//! distance) and the line removal on strips of the band's rows that a
//! [`StripRunner`] may run at the same time (the host's threads), then the
//! shared back half (`super::pass`). The distance saturates at [`STRIP_BOUND`]
//! ([`crate::obstacle::stages::distance::bounded_distance`]); a frame whose
//! line removal or foot walk could see the saturation runs again serially
//! (`super::pass::next_schedule`), so the result is always the frame driver's.

use core::ops::Range;

use super::band::Band;
use super::pass::{self, BandStages, LineJob, PixelInputs};
use super::Buffers;
use crate::image::Image;
use crate::obstacle::stages::colour::NOT_GREEN;
use crate::obstacle::stages::distance::{bounded_distance, guard_rows, window_len, UNITS_PER_PX};
use crate::obstacle::stages::opening::MorphologyScratch;
use crate::obstacle::stages::{green_filter, open};
use crate::obstacle::{Buffer, ObstacleConfig, ObstacleError, Obstacles, Stage};
use crate::projection::CameraGeometry;
use crate::scale_map::ScaleGrid;

/// Strips [`detect_in_strips`] splits the band into at most.
pub const MAX_STRIPS: usize = 16;

/// The bound of the strip engine's distances, 1/5 px (64 px): above the
/// dead threshold of lines up to about 85 px wide. A frame with a wider line
/// (the line removal checks every span) runs again on the whole frame.
pub const STRIP_BOUND: u16 = 64 * UNITS_PER_PX;

/// One strip's scratch for [`detect_in_strips`]: windows of the green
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

/// One strip of the pixel stages and the line removal: its rows of the
/// opened mask, of the distance and of the survivors, and its scratch.
pub struct StripTask<'t, 's> {
    /// Rows of the opened mask this strip writes.
    pub(crate) rows: Range<u32>,
    /// Rows of the distance and the survivors it writes (those of `rows`
    /// the distance covers).
    pub(crate) distance_rows: Range<u32>,
    pub(crate) mask: &'t mut [u8],
    pub(crate) distance: &'t mut [u16],
    pub(crate) labels: &'t mut [u16],
    /// Whether its line removal decided every span as on the whole frame.
    pub(crate) decided: bool,
    pub(crate) scratch: &'t mut StripScratch<'s>,
}

impl StripTask<'_, '_> {
    /// Rows of the opened mask this strip writes.
    pub fn rows(&self) -> Range<u32> {
        self.rows.clone()
    }
}

/// The job [`StripRunner::run`] calls for every strip.
pub type StripJob<'j> = dyn Fn(&mut StripTask<'_, '_>) -> Result<(), ObstacleError> + Sync + 'j;

/// Runs the strips of the pixel stages, one after the other or at the same
/// time: the strips' outputs and scratch are disjoint, so any order and any
/// number of threads give the same result.
pub trait StripRunner {
    /// Calls `job` once for each task; the first error is returned.
    fn run(
        &mut self,
        tasks: &mut [StripTask<'_, '_>],
        job: &StripJob<'_>,
    ) -> Result<(), ObstacleError>;
}

/// Runs the strips one after the other.
pub struct Sequential;

impl StripRunner for Sequential {
    fn run(
        &mut self,
        tasks: &mut [StripTask<'_, '_>],
        job: &StripJob<'_>,
    ) -> Result<(), ObstacleError> {
        tasks.iter_mut().try_for_each(job)
    }
}

/// The strip driver's part of [`detect_in_strips`]: one scratch per strip
/// (sized by [`strip_scratch_bytes`] and
/// [`strip_scratch_words`] for the strip height
/// `(height − band start) / strips`, at most the frame's height, or for the
/// largest strip `shares` can give), the runner that runs the strips, one
/// after the other or on threads, and how the band's rows are shared.
pub struct Strips<'a, 's> {
    /// One scratch per strip.
    pub scratch: &'a mut [StripScratch<'s>],
    /// Runs the strips.
    pub runner: &'a mut dyn StripRunner,
    /// Each strip's share of the band's rows, in any unit ([`strip_rows`]):
    /// a runner on threads gives the strips that cost more a row (near the
    /// horizon) fewer rows. `None`, or shares that would give a strip more
    /// rows than its scratch holds: equal strips. Any shares give the same
    /// result.
    pub shares: Option<&'a [u32]>,
}

/// The rows of strip `k` of `count` over `rows` with `shares`
/// ([`Strips::shares`]): strip `k` ends at the row `rows.start +
/// rows.len() · (shares[0] + … + shares[k]) / total`, rounded down, the last
/// at `rows.end`; equal strips (`len.div_ceil(count)` rows each, the last
/// shorter) where the shares are `None`, fewer than `count`, or all zero.
pub fn strip_rows(rows: Range<u32>, count: u32, k: u32, shares: Option<&[u32]>) -> Range<u32> {
    let len = rows.end.saturating_sub(rows.start) as u64;
    let shares = shares
        .and_then(|shares| shares.get(..count as usize))
        .filter(|shares| shares.iter().any(|&share| share > 0));
    let end_of = |k: u32| -> u32 {
        if k + 1 >= count {
            return rows.end;
        }
        let offset = match shares {
            Some(shares) => {
                // In u128: rows times a sum of up to 16 shares of 32 bits.
                let total: u128 = shares.iter().map(|&share| share as u128).sum();
                let before: u128 = shares.iter().take(k as usize + 1).map(|&s| s as u128).sum();
                (len as u128 * before / total) as u64
            }
            None => (len.div_ceil(count.max(1) as u64) * (k as u64 + 1)).min(len),
        };
        rows.start + offset as u32
    };
    let start = match k {
        0 => rows.start,
        _ => end_of(k - 1),
    };
    start..end_of(k).max(start)
}

impl<CF: AsRef<[u8]> + Sync> BandStages<CF> for Strips<'_, '_> {
    fn saturation(&self) -> u16 {
        STRIP_BOUND
    }

    fn run(
        &mut self,
        inputs: &PixelInputs<'_, CF>,
        band: Band,
        buffers: (&mut [u8], &mut [u16], &mut [u16]),
        lines: &LineJob<'_>,
    ) -> Result<bool, ObstacleError> {
        strip_pixel_stages(inputs, band, buffers, lines, self)
    }
}

/// [`super::frame::detect_observed`] with the green filter, the opening, the distance
/// transform and the line removal run in strips of rows, which the runner may run at
/// the same time; the distance is saturated at [`STRIP_BOUND`].
/// The result is the frame driver's: a frame whose line removal or boundary scan
/// would see the saturation (a line wider than the bound allows, or a
/// cluster's lowest pixel that far from green) runs again as the frame
/// driver does. The three pixel stages are reported together, after the last
/// strip; the distance image in `buffers` is the saturated one.
#[allow(clippy::too_many_arguments)]
pub fn detect_in_strips<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    mut strips: Strips<'_, '_>,
    out: &mut Obstacles<N, K>,
    stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    pass::run(
        frame,
        geometry,
        config,
        grid,
        buffers,
        Some(&mut strips),
        out,
        stage_done,
    )
}

/// Stages 1 to 3 of one strip: the green filter and the opening over the
/// strip's rows and the reach of its guards, the distance transform
/// saturated at [`STRIP_BOUND`] over its distance rows and their guard,
/// clipped where the band's whole-frame stages start, so that its rows
/// equal those of the serial pixel stages (the distance saturated); then
/// stage 4, `lines`, on its distance rows.
fn strip_stages<CF: AsRef<[u8]>>(
    inputs: &PixelInputs<'_, CF>,
    band: Band,
    lines: &LineJob<'_>,
    task: &mut StripTask<'_, '_>,
) -> Result<(), ObstacleError> {
    let PixelInputs { frame, filter } = inputs;
    let config = filter.config;
    let (width, height) = (frame.width(), frame.height());
    let guard = guard_rows(STRIP_BOUND);
    let reach = 2 * config.opening_radius;
    let rows = task.rows.clone();
    let distance_rows = task.distance_rows.clone();
    // Distance window: the distance rows and their guard, from the band's
    // distance start. Opened rows: those and the strip's own rows. Mask
    // rows: those and the opening's reach, from the band's mask start.
    let (window_start, window_end) = if distance_rows.is_empty() {
        (rows.start, rows.start)
    } else {
        (
            distance_rows
                .start
                .saturating_sub(guard)
                .max(band.distance_start),
            distance_rows.end.saturating_add(guard).min(height),
        )
    };
    let opened_start = rows.start.min(window_start);
    let opened_end = rows.end.max(window_end);
    let mask_start = opened_start.saturating_sub(reach).max(band.mask_start);
    let mask_end = opened_end.saturating_add(reach).min(height);
    let mask_rows = mask_end - mask_start;
    let needed = width as usize * mask_rows as usize;
    let StripScratch {
        mask,
        temp,
        distance,
        counts,
        row,
    } = &mut *task.scratch;
    let (Some(mask), Some(temp)) = (mask.get_mut(..needed), temp.get_mut(..needed)) else {
        return Err(ObstacleError::BuffersTooSmall {
            buffer: Buffer::StripMask,
            needed,
        });
    };
    let source = frame
        .row_range(mask_start..mask_end)
        .ok_or(ObstacleError::FrameMismatch { width, height })?;
    let mut window = Image::new(&mut *mask, width, mask_rows)?;
    green_filter(&source, mask_start, filter, &mut window)?;
    if config.opening_radius > 0 {
        let mut temp = Image::new(temp, width, mask_rows)?;
        open(
            config,
            &mut window,
            &mut temp,
            MorphologyScratch { counts, row },
        )?;
    }
    let row_bytes = width as usize;
    for (y, out) in rows.clone().zip(task.mask.chunks_exact_mut(row_bytes)) {
        out.copy_from_slice(window.row(y - mask_start));
    }
    if distance_rows.is_empty() {
        return Ok(());
    }
    let opened = window
        .row_range(window_start - mask_start..window_end - mask_start)
        .ok_or(ObstacleError::FrameMismatch { width, height })?;
    let local = distance_rows.start - window_start..distance_rows.end - window_start;
    let mut out = Image::new(&mut *task.distance, width, local.end - local.start)?;
    bounded_distance(&opened, local, STRIP_BOUND, distance, &mut out)?;
    task.decided = lines(distance_rows, task.distance, task.labels)?;
    Ok(())
}

/// Stages 1 to 4 over the band in strips ([`strip_stages`]), run by the
/// caller's [`StripRunner`]: the band's rows split into one strip per
/// scratch (at most [`MAX_STRIPS`]). `labels` holds the frame's rows from
/// the band's distance start; returns whether every strip's line removal
/// decided every span.
fn strip_pixel_stages<CF: AsRef<[u8]> + Sync>(
    inputs: &PixelInputs<'_, CF>,
    band: Band,
    (mask, distance, labels): (&mut [u8], &mut [u16], &mut [u16]),
    lines: &LineJob<'_>,
    strips: &mut Strips<'_, '_>,
) -> Result<bool, ObstacleError> {
    let (width, height) = (inputs.frame.width(), inputs.frame.height());
    let row_len = width as usize;
    let pixels = mask.len().min(distance.len());
    let row_start = |y: u32| (y as usize * row_len).min(pixels);
    let (mask_above, mut mask_rest) = mask.split_at_mut(row_start(band.mask_start));
    mask_above.fill(NOT_GREEN);
    let (distance_above, mut distance_rest) = distance.split_at_mut(row_start(band.distance_start));
    distance_above.fill(u16::MAX);
    let mut labels_rest = labels;
    if band.mask_start >= height {
        return Ok(true);
    }
    // Every band row must belong to a strip: no scratch, no strips.
    if strips.scratch.is_empty() {
        return Err(ObstacleError::NoStrips);
    }
    let count = strips.scratch.len().min(MAX_STRIPS) as u32;
    let radius = inputs.filter.config.opening_radius;
    let band_rows = band.mask_start..height;
    // Shares whose strips would not fit their scratch give way to equal
    // strips (the scratch's sizes are the caller's promise for those).
    let fits = |scratch: &StripScratch<'_>, rows: Range<u32>| {
        let rows = rows.end - rows.start;
        scratch.mask.len().min(scratch.temp.len()) >= strip_scratch_bytes(width, rows, radius)
            && scratch.distance.len() >= strip_scratch_words(width, rows)
    };
    let shares = strips.shares.filter(|&shares| {
        (0..count).zip(strips.scratch.iter()).all(|(k, scratch)| {
            fits(
                scratch,
                strip_rows(band_rows.clone(), count, k, Some(shares)),
            )
        })
    });
    let mut tasks: heapless::Vec<StripTask<'_, '_>, { MAX_STRIPS }> = heapless::Vec::new();
    for (k, scratch) in (0..count).zip(strips.scratch.iter_mut()) {
        let Range { start, end } = strip_rows(band_rows.clone(), count, k, shares);
        if start >= end {
            continue;
        }
        let distance_start = start.max(band.distance_start).min(end);
        let mask_len = ((end - start) as usize * row_len).min(mask_rest.len());
        let (mask, rest) = core::mem::take(&mut mask_rest).split_at_mut(mask_len);
        mask_rest = rest;
        let distance_len = ((end - distance_start) as usize * row_len).min(distance_rest.len());
        let (distance, rest) = core::mem::take(&mut distance_rest).split_at_mut(distance_len);
        distance_rest = rest;
        let labels_len = distance_len.min(labels_rest.len());
        let (labels, rest) = core::mem::take(&mut labels_rest).split_at_mut(labels_len);
        labels_rest = rest;
        let task = StripTask {
            rows: start..end,
            distance_rows: distance_start..end,
            mask,
            distance,
            labels,
            decided: true,
            scratch,
        };
        // At most `MAX_STRIPS` tasks (`count`): never full.
        let _ = tasks.push(task);
    }
    let job = |task: &mut StripTask<'_, '_>| strip_stages(inputs, band, lines, task);
    strips.runner.run(&mut tasks, &job)?;
    Ok(tasks.iter().all(|task| task.decided))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_cover_the_rows_in_order_by_their_shares() {
        let all = |count: u32, shares: Option<&[u32]>| {
            (0..count)
                .map(|k| strip_rows(10..110, count, k, shares))
                .collect::<std::vec::Vec<_>>()
        };
        // Equal strips, the last shorter, as without shares.
        assert_eq!(all(3, None), [10..44, 44..78, 78..110]);
        assert_eq!(all(3, Some(&[0, 0, 0])), all(3, None));
        assert_eq!(all(3, Some(&[1, 1])), all(3, None));
        // By share: a quarter, then three quarters.
        assert_eq!(all(2, Some(&[1, 3])), [10..35, 35..110]);
        // A zero share is an empty strip; the rows stay covered in order.
        assert_eq!(all(3, Some(&[2, 0, 2])), [10..60, 60..60, 60..110]);
        // More strips than rows.
        assert_eq!(all(4, None)[3], 85..110);
        assert_eq!(strip_rows(5..7, 4, 3, None), 7..7);
    }
}
