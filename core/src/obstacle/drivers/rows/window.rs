//! The opened-mask window of the row driver and the raw rows that feed it:
//! each source row through the green filter, each chunk of rows through
//! the opening, as far ahead as the foot walk reaches.

use super::{read_row, LineSource};
use crate::image::Image;
use crate::obstacle::stages::colour::GREEN;
use crate::obstacle::stages::field_model::Sampler;
use crate::obstacle::stages::opening::MorphologyScratch;
use crate::obstacle::stages::{green_filter, open, GreenFilter};
use crate::obstacle::{ObstacleConfig, ObstacleError, RowsError};

/// Moves `buffer[from..from + len]` to its front.
fn shift_down(buffer: &mut [u8], from: usize, len: usize) -> Result<(), ObstacleError> {
    if from.checked_add(len).is_none_or(|end| end > buffer.len()) {
        return Err(ObstacleError::RowWidth);
    }
    buffer.copy_within(from..from + len, 0);
    Ok(())
}

/// The byte windows of [`super::RowsBuffers`] and the morphology's rows.
pub(super) struct MaskBuffers<'a> {
    pub(super) opened: &'a mut [u8],
    pub(super) raw: &'a mut [u8],
    pub(super) work: &'a mut [u8],
    pub(super) temp: &'a mut [u8],
    pub(super) counts: &'a mut [u16],
    pub(super) row: &'a mut [u8],
}

/// What each incoming row meets: stage 1 (with the last frame's field
/// model in [`crate::obstacle::GreenMode::Auto`]), and the sampler of this
/// frame's model.
pub(super) struct RowGreen<'a> {
    pub(super) filter: GreenFilter<'a>,
    pub(super) sampler: Option<Sampler<'a>>,
}

/// The opened-mask window and the raw rows that feed it.
pub(super) struct OpenedWindow<'a> {
    pub(super) buffers: MaskBuffers<'a>,
    pub(super) width: usize,
    pub(super) height: u32,
    /// Rows the opened window holds: `opened_lo..opened_hi`.
    pub(super) opened_lo: u32,
    pub(super) opened_hi: u32,
    /// Raw rows held: `raw_lo..raw_hi`; the next source row is `raw_hi`.
    pub(super) raw_lo: u32,
    pub(super) raw_hi: u32,
    /// The first raw row of the frame the window reads.
    pub(super) raw_start: u32,
}

impl OpenedWindow<'_> {
    /// Drops the opened rows above `row`.
    pub(super) fn drop_above(&mut self, row: u32) -> Result<(), ObstacleError> {
        let row = row.clamp(self.opened_lo, self.opened_hi);
        let dropped = (row - self.opened_lo) as usize * self.width;
        let kept = (self.opened_hi - row) as usize * self.width;
        shift_down(self.buffers.opened, dropped, kept)?;
        self.opened_lo = row;
        Ok(())
    }

    /// Opens rows up to `target` (reading the source as far as the
    /// opening's reach beyond them).
    pub(super) fn extend<S: LineSource>(
        &mut self,
        target: u32,
        source: &mut S,
        config: &ObstacleConfig,
        green: &mut RowGreen<'_>,
        strip_rows: u32,
    ) -> Result<(), RowsError<S::Error>> {
        let width = self.width;
        let reach = 2 * config.opening_radius;
        let target = target.min(self.height);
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
                let row = read_row(source, width as u32, self.height)?;
                if let Some(sampler) = green.sampler.as_mut() {
                    sampler.sample_row(self.raw_hi, row, config.channel_order);
                }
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
                    .ok_or(ObstacleError::RowWidth)?;
                let mut mask = Image::new(mask, width as u32, 1)?;
                green_filter(&frame, self.raw_hi, &green.filter, &mut mask)?;
                self.raw_hi += 1;
            }
            let rows = self.raw_hi - self.raw_lo;
            let len = rows as usize * width;
            let at = (self.opened_hi - self.opened_lo) as usize * width;
            let count = (chunk_end - self.opened_hi) as usize * width;
            let from = (self.opened_hi - self.raw_lo) as usize * width;
            // Every window was checked against the layout; a slice it does
            // not hold is an error, not a panic.
            let short = || ObstacleError::RowWidth;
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
                let mut work = Image::new(work, width as u32, rows)?;
                let temp = self.buffers.temp.get_mut(..len).ok_or_else(short)?;
                let mut temp = Image::new(temp, width as u32, rows)?;
                let scratch = MorphologyScratch {
                    counts: &mut *self.buffers.counts,
                    row: &mut *self.buffers.row,
                };
                open(config, &mut work, &mut temp, scratch)?;
                let result = work.as_slice().get(from..from + count).ok_or_else(short)?;
                opened.copy_from_slice(result);
            }
            self.opened_hi = chunk_end;
        }
        Ok(())
    }

    /// Reads the source's remaining rows.
    pub(super) fn drain<S: LineSource>(
        &mut self,
        source: &mut S,
        config: &ObstacleConfig,
        green: &mut RowGreen<'_>,
    ) -> Result<(), RowsError<S::Error>> {
        while self.raw_hi < self.height {
            let row = read_row(source, self.width as u32, self.height)?;
            if let Some(sampler) = green.sampler.as_mut() {
                sampler.sample_row(self.raw_hi, row, config.channel_order);
            }
            self.raw_hi += 1;
        }
        Ok(())
    }

    /// Whether the opened mask is green at `(x, y)`; an error for a row the
    /// window does not hold (a layout that does not reach).
    pub(super) fn is_green(&self, x: u32, y: u32) -> Result<bool, ObstacleError> {
        if y < self.opened_lo || y >= self.opened_hi {
            return Err(ObstacleError::RowWidth);
        }
        let at = (y - self.opened_lo) as usize * self.width + x as usize;
        self.buffers
            .opened
            .get(at)
            .map(|&value| value == GREEN)
            .ok_or(ObstacleError::RowWidth)
    }
}
