//! The one-pass filter of the field model ([`FieldModel::filter`]): the
//! seed's colour test and the model's colours over rows of the frame.

use super::{FieldModel, FIELD, SEED};
use crate::image::{ChannelOrder, Image};
use crate::obstacle::stages::colour::{colour_span, ColourTest, LutTest, GREEN, NOT_GREEN};

impl FieldModel<'_> {
    /// Stage 1 with the model in one pass over rows of the frame from
    /// `first_y` down: the mask [`Self::apply`] makes of `seed`'s mask.
    /// A row's squares between the cells come in runs: a run of squares
    /// with no seed or field corner is not green without a test unless a
    /// pixel beside it is green (then its seed pixels joined to that one
    /// are); a run of the others goes through the seed's test as one span,
    /// the loop of the lookup-table path. The run's mask, still in cache, is then read in
    /// blocks of 32 bytes: a block with a non-green pixel within squares
    /// with a field corner has every pixel looked up in the field's colours
    /// (without a branch a pixel, which lines and robots would mispredict),
    /// a block across other squares pixel by pixel. The frame must be the
    /// model's size. Out of line (one call a frame or strip), so that a
    /// profile counts the stage by it (`benches/callgrind_obstacles.py`).
    #[inline(never)]
    pub fn filter<CF, CM, T>(
        &self,
        frame: &Image<CF, u8>,
        first_y: u32,
        order: ChannelOrder,
        seed: &T,
        mask: &mut Image<CM, u8>,
    ) where
        CF: AsRef<[u8]>,
        CM: AsRef<[u8]> + AsMut<[u8]>,
        T: ColourTest,
    {
        self.filter_rows(frame, first_y, order, seed, None, mask);
    }

    /// [`Self::filter`] with `field`, the seed's table with this model's
    /// colours set ([`super::FieldLut::update`]): a run of squares with a
    /// field corner goes through it as one span, and no pixel is looked up
    /// twice. The same mask. Out of line, as [`Self::filter`].
    #[inline(never)]
    pub fn filter_with_table<CF, CM>(
        &self,
        frame: &Image<CF, u8>,
        first_y: u32,
        order: ChannelOrder,
        seed: &LutTest<'_>,
        field: &LutTest<'_>,
        mask: &mut Image<CM, u8>,
    ) where
        CF: AsRef<[u8]>,
        CM: AsRef<[u8]> + AsMut<[u8]>,
    {
        self.filter_rows(frame, first_y, order, seed, Some(field), mask);
    }

    #[inline(always)]
    fn filter_rows<CF, CM, T>(
        &self,
        frame: &Image<CF, u8>,
        first_y: u32,
        order: ChannelOrder,
        seed: &T,
        field: Option<&LutTest<'_>>,
        mask: &mut Image<CM, u8>,
    ) where
        CF: AsRef<[u8]>,
        CM: AsRef<[u8]> + AsMut<[u8]>,
        T: ColourTest,
    {
        let layout = self.layout;
        let (step, columns) = (layout.step as usize, layout.columns as usize);
        let cell_row = |row: u32| {
            self.flags
                .get(row as usize * columns..)
                .and_then(|flags| flags.get(..columns))
                .unwrap_or_default()
        };
        // The squares' flags, once a cell row (a layout has at most
        // `ROW_SQUARES` columns; one with more is read cell by cell).
        let (mut kinds, mut kinds_row) = ([0u8; ROW_SQUARES], None);
        for y in 0..mask.height().min(frame.height()) {
            let frame_y = first_y + y;
            let out = mask.row_mut(y);
            if frame_y < layout.first_row || columns == 0 {
                out.fill(NOT_GREEN);
                continue;
            }
            let source = frame.row(y);
            let row = ((frame_y - layout.first_row) / layout.step).min(layout.rows - 1);
            let (above, below) = (cell_row(row), cell_row((row + 1).min(layout.rows - 1)));
            // Square `column` lies between cell columns `column` and
            // `column + 1` (the last one is its own right side).
            let corner = |column: usize| {
                above.get(column).copied().unwrap_or(0) | below.get(column).copied().unwrap_or(0)
            };
            if kinds_row != Some(row) {
                kinds_row = Some(row);
                for (column, kind) in kinds.iter_mut().enumerate().take(columns) {
                    *kind = corner(column) | corner((column + 1).min(columns - 1));
                }
            }
            let square = |column: usize| match kinds.get(column) {
                Some(&kind) if columns <= ROW_SQUARES => kind,
                _ => corner(column) | corner((column + 1).min(columns - 1)),
            };
            // Runs of squares with a seed or field corner go through the
            // seed's test as one span (the row loop of the lookup-table
            // path); a square with neither is not green without a test.
            let squares = out.len().div_ceil(step);
            let mut column = 0;
            while column < squares {
                let start = column * step;
                if square(column) & (FIELD | SEED) == 0 {
                    if let Some(span) = out.get_mut(start..(start + step).min(out.len())) {
                        span.fill(NOT_GREEN);
                    }
                    column += 1;
                    continue;
                }
                let mut end_column = column + 1;
                while end_column < squares && square(end_column) & (FIELD | SEED) != 0 {
                    end_column += 1;
                }
                if let Some(field) = field {
                    // Runs of squares with a field corner through the
                    // field's table, the others through the seed's.
                    while column < end_column {
                        let with_field = square(column) & FIELD != 0;
                        let mut to = column + 1;
                        while to < end_column && (square(to) & FIELD != 0) == with_field {
                            to += 1;
                        }
                        let span = column * step..(to * step).min(out.len());
                        match with_field {
                            true => test_span(source, out, span, order, field),
                            false => test_span(source, out, span, order, seed),
                        }
                        column = to;
                    }
                    continue;
                }
                test_span(
                    source,
                    out,
                    start..(end_column * step).min(out.len()),
                    order,
                    seed,
                );
                // Next to field, a pixel the seed calls non-green is green
                // in the field's colours, looked up while the run is in
                // cache. Most of the run is green throughout: it is read
                // in blocks of 32, eight bytes at a time, and only a block
                // with a non-green pixel is looked up.
                let run_end = (end_column * step).min(out.len());
                let mut block = start;
                let mut kind = (usize::MAX, 0);
                while block < run_end {
                    let block_end = (block + 32).min(run_end);
                    if out.get(block..block_end).is_none_or(all_green) {
                        block = block_end;
                        continue;
                    }
                    // A block within field squares: every pixel looked up,
                    // no branch on what the line or robot pixels are.
                    let (first, last) = (block / step, (block_end - 1) / step);
                    let all_field = (first..=last).all(|column| square(column) & FIELD != 0);
                    if let (true, Some(mask), Some(pixels)) = (
                        all_field,
                        out.get_mut(block..block_end),
                        source.get(3 * block..3 * block_end),
                    ) {
                        for (mask, pixel) in mask.iter_mut().zip(pixels.chunks_exact(3)) {
                            let (r, g, b) = order.split(pixel);
                            *mask |= 0u8.wrapping_sub(self.is_field_colour(r, g, b) as u8);
                        }
                        block = block_end;
                        continue;
                    }
                    for x in block..block_end {
                        let (Some(mask), Some(pixel)) =
                            (out.get_mut(x), source.get(3 * x..3 * x + 3))
                        else {
                            break;
                        };
                        if *mask == GREEN {
                            continue;
                        }
                        let column = x / step;
                        if kind.0 != column {
                            kind = (column, square(column));
                        }
                        if kind.1 & FIELD != 0 {
                            let (r, g, b) = order.split(pixel);
                            if self.is_field_colour(r, g, b) {
                                *mask = GREEN;
                            }
                        }
                    }
                    block = block_end;
                }
                column = end_column;
            }
            // Runs of squares with neither corner: their seed pixels joined
            // to the green of the squares on either side, tested pixel by
            // pixel from a green side until one is not green.
            let bare = |column: usize| square(column) & (FIELD | SEED) == 0;
            let mut column = 0;
            while column < squares {
                if !bare(column) {
                    column += 1;
                    continue;
                }
                let mut end_column = column + 1;
                while end_column < squares && bare(end_column) {
                    end_column += 1;
                }
                join_ends(
                    source,
                    out,
                    column * step..(end_column * step).min(out.len()),
                    order,
                    seed,
                );
                column = end_column;
            }
        }
    }
}

/// Squares of a row whose flags [`FieldModel::filter`] keeps at hand: a
/// layout's step is at least the larger of 1 and a 64th of the width
/// (rounded down), so that it has at most 127 columns.
const ROW_SQUARES: usize = 160;

/// Whether every byte of a mask span is [`GREEN`]: eight at a time, a
/// span of 8 or more ending on eight that overlap the ones before.
#[inline(always)]
fn all_green(span: &[u8]) -> bool {
    let word = |bytes: &[u8]| u64::from_ne_bytes(bytes.try_into().unwrap_or([0; 8]));
    let Some(last) = span.len().checked_sub(8) else {
        return span.iter().all(|&m| m == GREEN);
    };
    let words = span
        .chunks_exact(8)
        .fold(u64::MAX, |all, bytes| all & word(bytes));
    words & word(span.get(last..).unwrap_or_default()) == u64::MAX
}

/// [`super::keep_joined`] on the seed's mask of `span`, a span of a row
/// that is not green yet: the seed's run at each end, where the pixel
/// beside that end is green, tested from that end until a pixel is not
/// green.
#[inline(always)]
fn join_ends<T: ColourTest>(
    source: &[u8],
    out: &mut [u8],
    span: core::ops::Range<usize>,
    order: ChannelOrder,
    seed: &T,
) {
    let is_seed = |x: usize| {
        source.get(3 * x..3 * x + 3).is_some_and(|pixel| {
            let (r, g, b) = order.split(pixel);
            seed.test(r as u32 | (g as u32) << 8 | (b as u32) << 16) == GREEN
        })
    };
    let left = span.start.checked_sub(1).and_then(|x| out.get(x)) == Some(&GREEN);
    let right = out.get(span.end) == Some(&GREEN);
    let mut head = span.start;
    if left {
        while head < span.end && is_seed(head) {
            if let Some(mask) = out.get_mut(head) {
                *mask = GREEN;
            }
            head += 1;
        }
    }
    if right {
        let mut tail = span.end;
        while tail > head && is_seed(tail - 1) {
            tail -= 1;
            if let Some(mask) = out.get_mut(tail) {
                *mask = GREEN;
            }
        }
    }
}

/// The seed's test on pixels `span` of a row (`source`: its RGB bytes,
/// `out`: its mask).
#[inline(always)]
fn test_span<T: ColourTest>(
    source: &[u8],
    out: &mut [u8],
    span: core::ops::Range<usize>,
    order: ChannelOrder,
    seed: &T,
) {
    let pixels = source.get(3 * span.start..3 * span.end).unwrap_or_default();
    let Some(out) = out.get_mut(span) else {
        return;
    };
    match order {
        ChannelOrder::Rgb => colour_span::<false, T>(pixels, out, seed),
        ChannelOrder::Bgr => colour_span::<true, T>(pixels, out, seed),
    }
}
