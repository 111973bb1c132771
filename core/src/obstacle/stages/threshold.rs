//! Stage 4, line removal: a non-green pixel survives when its distance to
//! green exceeds `√2 · L/2 + margin`, decided span by span on the scale
//! grid's expansion of L ([`crate::ScaleGrid::visit_line_width`]). On a
//! plain span L is linear, so two distance thresholds from its end values
//! decide every pixel and L itself is computed only for distances between
//! them; a span with no distance above 0 (green) has no survivors whatever L.

use core::ops::Range;

use super::distance::UNITS_PER_PX;
use crate::image::Image;
use crate::obstacle::ObstacleConfig;
use crate::scale_map::{LineWidthRow, GRID_STRIDE_PX, NO_GROUND_LINE_WIDTH};

/// The bitwise or of a row piece: 0 when all of it is 0. Most pieces are one
/// grid cell wide, where the compiler knows the length.
#[inline(always)]
pub(crate) fn fold_or(values: &[u16]) -> u16 {
    match <&[u16; GRID_STRIDE_PX as usize]>::try_from(values) {
        Ok(cell_wide) => cell_wide.iter().fold(0, |any, &v| any | v),
        Err(_) => values.iter().fold(0, |any, &v| any | v),
    }
}

/// Zeroes a row piece ([`fold_or`]'s fast length too).
#[inline(always)]
pub(crate) fn fill_zero(values: &mut [u16]) {
    match <&mut [u16; GRID_STRIDE_PX as usize]>::try_from(&mut *values) {
        Ok(cell_wide) => *cell_wide = [0; GRID_STRIDE_PX as usize],
        Err(_) => values.fill(0),
    }
}

/// Takes a grid cell whose distances are all 0 (all green, most of the
/// field): it has no survivors whatever L, so its survivors are written 0
/// without its L; returns whether it was taken. `distance` and `survivors`
/// hold the map's rows from `first_row` on; `columns` and `rows` are map
/// pixels ([`crate::ScaleGrid::visit_line_width_rows`]'s `take_cell`).
#[inline(never)]
pub(crate) fn take_green_cell<CD, CS>(
    distance: &Image<CD, u16>,
    survivors: &mut Image<CS, u16>,
    first_row: u32,
    columns: Range<u32>,
    rows: Range<u32>,
) -> bool
where
    CD: AsRef<[u16]>,
    CS: AsRef<[u16]> + AsMut<[u16]>,
{
    let columns = columns.start as usize..columns.end as usize;
    let green = |y: u32| {
        distance
            .row(y - first_row)
            .get(columns.clone())
            .is_some_and(|row| fold_or(row) == 0)
    };
    if !rows.clone().all(green) {
        return false;
    }
    for y in rows {
        if let Some(row) = survivors.row_mut(y - first_row).get_mut(columns.clone()) {
            fill_zero(row);
        }
    }
    true
}

/// The line-removal test: a pixel survives when `d / 5 px > factor · L / 2 +
/// margin`, with `d` in 1/5 px and `L` in Q10.6 px. In integers (factor in
/// Q8, margin in Q6): `128 · 256 · d > 5 · (factor · L + 512 · margin)`, all
/// within `u32`.
pub(crate) struct SurvivorTest {
    factor_q8: u32,
    margin_q6: u32,
}

impl SurvivorTest {
    pub(crate) fn new(config: &ObstacleConfig) -> Self {
        Self {
            factor_q8: (config.junction_factor * 256.0) as u32,
            margin_q6: (config.line_margin_px * 64.0) as u32,
        }
    }

    /// The right-hand side for a line width `L` (Q10.6, below the sentinel).
    pub(crate) fn bound(&self, line_width_q6: u16) -> u32 {
        UNITS_PER_PX as u32 * (self.factor_q8 * line_width_q6 as u32 + 512 * self.margin_q6)
    }

    pub(crate) fn survives(&self, distance: u16, line_width_q6: u16) -> bool {
        (line_width_q6 != NO_GROUND_LINE_WIDTH)
            & (128 * 256 * distance as u32 > self.bound(line_width_q6))
    }

    /// Writes 1 for the survivors of one span, 0 for the rest; returns the
    /// largest distance in the span that does not survive (`None`: the span
    /// sees no ground or is all green), which a driver needs to tell whether its band decides.
    #[inline(always)]
    pub(crate) fn apply(
        &self,
        span: &mut [u16],
        distances: &[u16],
        line: LineWidthRow,
    ) -> Option<u32> {
        // An all-green span has no survivors, whatever L, and its distances
        // are exact in any band: nothing to prove.
        if fold_or(distances) == 0 {
            fill_zero(span);
            return None;
        }
        match line {
            LineWidthRow::Sky => {
                span.fill(0);
                None
            }
            LineWidthRow::Stored => {
                let widest = span
                    .iter()
                    .copied()
                    .filter(|&value| value != NO_GROUND_LINE_WIDTH)
                    .max();
                // Branch-free, so it vectorises.
                for (value, &d) in span.iter_mut().zip(distances) {
                    *value = self.survives(d, *value) as u16;
                }
                widest.map(|widest| self.bound(widest) / (128 * 256))
            }
            LineWidthRow::Linear(row) => {
                // L is monotonic along the span: every distance above the
                // bound of the widest L survives, none at or below the bound of
                // the narrowest; only distances in between need L itself.
                // Both thresholds are below 2¹⁴ (the bound is below 2²⁹), so
                // the comparisons run on u16 lanes.
                let (narrowest, widest) = row.bounds(span.len() as u32);
                let dead_up_to = (self.bound(narrowest) / (128 * 256)) as u16;
                let largest_dead = self.bound(widest) / (128 * 256);
                let sure_from = (largest_dead + 1) as u16;
                for (value, &d) in span.iter_mut().zip(distances) {
                    *value = (d >= sure_from) as u16;
                }
                let undecided = |d: u16| (d > dead_up_to) & (d < sure_from);
                if distances.iter().fold(false, |any, &d| any | undecided(d)) {
                    for (j, (value, &d)) in span.iter_mut().zip(distances).enumerate() {
                        if undecided(d) {
                            *value = self.survives(d, row.value(j as u32)) as u16;
                        }
                    }
                }
                Some(largest_dead)
            }
        }
    }
}
