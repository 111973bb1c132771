//! Two-pass chamfer distance transform: for every non-green pixel, the
//! distance to the nearest green pixel.
//!
//! Weights 5-7-11 on the 5×5 neighbourhood (Borgefors): axial step 5, diagonal
//! 7, knight's move 11, so one pixel is [`UNITS_PER_PX`] = 5 units. The 3-4
//! mask would be cheaper but deviates up to 8 % from the Euclidean distance;
//! 5-7-11 stays within about 2 % (the test holds it to 2.1 %), which matters
//! because the line-removal threshold compares this distance with half a line
//! width. A forward raster pass takes the minimum over the causal half of the
//! mask, a backward pass over the other half.
//!
//! Output: `u16` in units of 1/5 px, saturating at `u16::MAX` (13107 px, or
//! "no green pixel reachable"). Green pixels are 0. Pixels outside the image
//! are not green: the border is no source, so an object that touches the
//! border keeps large distances there and is not eroded away from that side.
//!
//! **Bounded distance**, for the drivers that keep no whole-frame distance
//! buffer (strips, rows):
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

use crate::image::Image;
use crate::obstacle::{Buffer, ObstacleError};

/// Distance units per pixel (the axial weight).
pub const UNITS_PER_PX: u16 = 5;
const DIAGONAL: u16 = 7;
const KNIGHT: u16 = 11;

/// `(dx, dy, weight)` of the forward pass: the neighbours already visited in
/// a top-left to bottom-right raster scan. The backward pass uses the negations.
const FORWARD: [(i32, i32, u16); 8] = [
    (-1, 0, UNITS_PER_PX),
    (-1, -1, DIAGONAL),
    (0, -1, UNITS_PER_PX),
    (1, -1, DIAGONAL),
    (-2, -1, KNIGHT),
    (2, -1, KNIGHT),
    (-1, -2, KNIGHT),
    (1, -2, KNIGHT),
];

/// Distance from every pixel to the nearest pixel where `mask` is non-zero
/// (green), in units of 1/5 px.
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::stages::distance::{distance_transform, UNITS_PER_PX};
/// // One green pixel at the left end of a 4×1 strip.
/// let mask = [255, 0, 0, 0u8];
/// let mut out = [0u16; 4];
/// distance_transform(&Image::new(&mask[..], 4, 1).unwrap(), &mut Image::new(&mut out[..], 4, 1).unwrap()).unwrap();
/// assert_eq!(out, [0, UNITS_PER_PX, 2 * UNITS_PER_PX, 3 * UNITS_PER_PX]);
/// ```
pub fn distance_transform<CM, CD>(
    mask: &Image<CM, u8>,
    out: &mut Image<CD, u16>,
) -> Result<(), ObstacleError>
where
    CM: AsRef<[u8]>,
    CD: AsRef<[u16]> + AsMut<[u16]>,
{
    let (width, height) = (mask.width(), mask.height());
    if out.width() != width || out.height() != height || mask.channels() != 1 || out.channels() != 1
    {
        return Err(ObstacleError::SizeMismatch { width, height });
    }
    let (w, h) = (width as i32, height as i32);
    let stride = out.stride();
    let data = out_data(out);
    // Interior pixels (two from every border) run on row slices
    // ([`forward_row`], [`backward_row`]); the border ring takes this
    // checked path.
    let checked = |data: &[u16], x: i32, y: i32, sign: i32| -> u16 {
        let index = y as usize * stride + x as usize;
        let mut best = data[index];
        for &(dx, dy, weight) in &FORWARD {
            let (nx, ny) = (x + sign * dx, y + sign * dy);
            if nx >= 0 && nx < w && ny >= 0 && ny < h {
                best = best.min(data[ny as usize * stride + nx as usize].saturating_add(weight));
            }
        }
        best
    };
    for y in 0..h {
        // The row's start values (the forward mask reads only rows above and
        // the pixels to the left, so each row is set just before its pass).
        let start = y as usize * stride;
        if let Some(row) = data.get_mut(start..start + w as usize) {
            for (d, m) in row.iter_mut().zip(mask.row(y as u32)) {
                *d = if *m != 0 { 0 } else { u16::MAX };
            }
        }
        if y >= 2 && y < h - 2 && w >= 5 {
            // Raster order within the row: the two left border pixels, the
            // interior, the two right border pixels.
            for x in [0, 1] {
                let index = y as usize * stride + x as usize;
                if data[index] != 0 {
                    data[index] = checked(data, x, y, 1);
                }
            }
            forward_row(data, y as usize, stride, w as usize);
            for x in [w - 2, w - 1] {
                let index = y as usize * stride + x as usize;
                if data[index] != 0 {
                    data[index] = checked(data, x, y, 1);
                }
            }
            continue;
        }
        for x in 0..w {
            let index = y as usize * stride + x as usize;
            if data[index] != 0 {
                data[index] = checked(data, x, y, 1);
            }
        }
    }
    for y in (0..h).rev() {
        if y >= 2 && y < h - 2 && w >= 5 {
            for x in [w - 1, w - 2] {
                let index = y as usize * stride + x as usize;
                if data[index] != 0 {
                    data[index] = checked(data, x, y, -1);
                }
            }
            backward_row(data, y as usize, stride, w as usize);
            for x in [1, 0] {
                let index = y as usize * stride + x as usize;
                if data[index] != 0 {
                    data[index] = checked(data, x, y, -1);
                }
            }
            continue;
        }
        for x in (0..w).rev() {
            let index = y as usize * stride + x as usize;
            if data[index] != 0 {
                data[index] = checked(data, x, y, -1);
            }
        }
    }
    Ok(())
}

/// `row[x] = min(row[x], near[x] + 5, near[x ± 1] + 7, near[x ± 2] + 11,
/// far[x ± 1] + 11)` over the interior `2 ≤ x < w - 2`: the neighbours in the
/// rows already done, which do not depend on each other, so this loop
/// vectorises. Green pixels stay 0 (a minimum with 0).
fn from_done_rows(row: &mut [u16], near: &[u16], far: &[u16]) {
    let w = row.len().min(near.len()).min(far.len());
    if w < 5 {
        return;
    }
    // Chunks of the interior; an all-green chunk (all 0) stays as it is.
    const CHUNK: usize = 64;
    let mut start = 2;
    while start < w - 2 {
        let end = (start + CHUNK).min(w - 2);
        if row[start..end].iter().fold(0, |any, &v| any | v) != 0 {
            from_done_rows_window(
                &mut row[start..end],
                &near[start - 2..end + 2],
                &far[start - 2..end + 2],
            );
        }
        start = end;
    }
}

/// [`from_done_rows`] on one stretch: `near` and `far` start two pixels
/// left of `row` and end two pixels right of it.
fn from_done_rows_window(row: &mut [u16], near: &[u16], far: &[u16]) {
    let n = row
        .len()
        .min(near.len().saturating_sub(4))
        .min(far.len().saturating_sub(4));
    let near_terms = near[..n]
        .iter()
        .zip(&near[1..n + 1])
        .zip(&near[2..n + 2])
        .zip(&near[3..n + 3])
        .zip(&near[4..n + 4]);
    let far_terms = far[1..n + 1].iter().zip(&far[3..n + 3]);
    for ((value, ((((n_2, n_1), n0), n1), n2)), (f_1, f1)) in
        row[..n].iter_mut().zip(near_terms).zip(far_terms)
    {
        // Terms of one weight share their add: min(a + w, b + w) = min(a, b) + w,
        // saturating too.
        let diagonal = (*n_1).min(*n1).saturating_add(DIAGONAL);
        let knight = (*n_2).min(*n2).min(*f_1).min(*f1).saturating_add(KNIGHT);
        *value = (*value)
            .min(n0.saturating_add(UNITS_PER_PX))
            .min(diagonal)
            .min(knight);
    }
}

/// Forward pass over the interior of row `y` (`2 ≤ x < w - 2`), reading rows
/// `y - 1` and `y - 2` and the already updated left neighbour: first the
/// vectorised minimum over the rows above, then the sequential left-to-right
/// minimum with the left neighbour (the same result as one combined pass).
fn forward_row(data: &mut [u16], y: usize, stride: usize, w: usize) {
    let (before, rest) = data.split_at_mut(y * stride);
    let (Some(above), Some(above2), Some(row)) = (
        before.get((y - 1) * stride..(y - 1) * stride + w),
        before.get((y - 2) * stride..(y - 2) * stride + w),
        rest.get_mut(..w),
    ) else {
        return;
    };
    from_done_rows(row, above, above2);
    let mut left = row[1] as u32;
    let mut blocks = row[2..w - 2].chunks_exact_mut(8);
    for block in &mut blocks {
        // A green block (all 0) stays green and resets the chain.
        if *block == [0; 8] {
            left = 0;
            continue;
        }
        for value in block {
            left = chain_step(*value, left);
            *value = left as u16;
        }
    }
    for value in blocks.into_remainder() {
        left = chain_step(*value, left);
        *value = left as u16;
    }
}

/// One step of the sequential chain, `min(value, neighbour + 5)`, in `u32`:
/// the result is at most `value` ≤ `u16::MAX`, so the sum needs no
/// saturation (a dependent add and minimum a pixel, without the saturating
/// add's extra select; about 10 % off the transform).
#[inline(always)]
fn chain_step(value: u16, neighbour: u32) -> u32 {
    (value as u32).min(neighbour + UNITS_PER_PX as u32)
}

/// Backward pass over the interior of row `y`, reading rows `y + 1`, `y + 2`
/// and the already updated right neighbour (the mirror of [`forward_row`]).
fn backward_row(data: &mut [u16], y: usize, stride: usize, w: usize) {
    let (head, after) = data.split_at_mut((y + 1) * stride);
    let (Some(row), Some(below), Some(below2)) = (
        head.get_mut(y * stride..y * stride + w),
        after.get(..w),
        after.get(stride..stride + w),
    ) else {
        return;
    };
    from_done_rows(row, below, below2);
    let mut right = row[w - 2] as u32;
    let mut blocks = row[2..w - 2].rchunks_exact_mut(8);
    for block in &mut blocks {
        if *block == [0; 8] {
            right = 0;
            continue;
        }
        for value in block.iter_mut().rev() {
            right = chain_step(*value, right);
            *value = right as u16;
        }
    }
    for value in blocks.into_remainder().iter_mut().rev() {
        right = chain_step(*value, right);
        *value = right as u16;
    }
}

/// The whole backing slice of a validated image (rows `stride` apart).
fn out_data<CD: AsRef<[u16]> + AsMut<[u16]>>(out: &mut Image<CD, u16>) -> &mut [u16] {
    let len = out.stride() * (out.height() as usize - 1) + out.width() as usize;
    let all = out.as_mut_slice();
    let end = len.min(all.len());
    &mut all[..end]
}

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

/// The distance transform of `mask` (non-zero: green) for its rows `rows`,
/// saturated at `bound`, written to `out` (`rows.len()` rows of the mask's
/// width), from the mask rows within [`guard_rows`]`(bound)` of them only;
/// `window` is scratch of at least [`window_len`]`(width, rows.len(), bound)`.
/// Equals `min(distance_transform(mask), bound)` on those rows.
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::stages::distance::{bounded_distance, window_len};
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
) -> Result<(), ObstacleError>
where
    CM: AsRef<[u8]>,
    CD: AsRef<[u16]> + AsMut<[u16]>,
{
    if rows.start >= rows.end || rows.end > mask.height() {
        return Err(ObstacleError::RowsOutsideMask);
    }
    let width = mask.width();
    if out.width() != width || out.height() != rows.end - rows.start || out.channels() != 1 {
        return Err(ObstacleError::SizeMismatch {
            width,
            height: rows.end - rows.start,
        });
    }
    let guard = guard_rows(bound);
    let first = rows.start.saturating_sub(guard);
    let last = rows.end.saturating_add(guard).min(mask.height());
    let needed = window_len(width, rows.end - rows.start, bound);
    let window_rows = last - first;
    let short = ObstacleError::BuffersTooSmall {
        buffer: Buffer::DistanceWindow,
        needed,
    };
    if window.len() < needed {
        return Err(short);
    }
    let window = window
        .get_mut(..width as usize * window_rows as usize)
        .ok_or(short)?;
    let source = mask
        .row_range(first..last)
        .ok_or(ObstacleError::RowsOutsideMask)?;
    let mut distances = Image::new(&mut *window, width, window_rows)?;
    distance_transform(&source, &mut distances)?;
    for y in rows.clone() {
        let from = distances.row(y - first);
        for (d, &value) in out.row_mut(y - rows.start).iter_mut().zip(from) {
            *d = value.min(bound);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::obstacle::test_masks::parse;

    fn transform(width: u32, height: u32, mask: &[u8]) -> Vec<u16> {
        let mut out = vec![0u16; mask.len()];
        distance_transform(
            &Image::new(mask, width, height).unwrap(),
            &mut Image::new(&mut out[..], width, height).unwrap(),
        )
        .unwrap();
        out
    }

    #[test]
    fn a_line_of_width_five_peaks_at_three_pixels() {
        // Green on both sides of a 5-pixel-wide non-green band.
        let (width, height, mask) = parse(
            "
            ##.....##
            ##.....##
            ##.....##",
        );
        let out = transform(width, height, &mask);
        let row: Vec<u16> = out[9..18].to_vec();
        assert_eq!(row, [0, 0, 5, 10, 15, 10, 5, 0, 0]);
    }

    #[test]
    fn no_green_saturates() {
        let out = transform(3, 2, &[0; 6]);
        assert!(out.iter().all(|d| *d == u16::MAX));
    }

    fn brute_force(width: usize, height: usize, mask: &[u8]) -> Vec<f32> {
        let sources: Vec<(usize, usize)> = (0..width * height)
            .filter(|i| mask[*i] != 0)
            .map(|i| (i % width, i / width))
            .collect();
        (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as f32, (i / width) as f32);
                sources
                    .iter()
                    .map(|(sx, sy)| libm::hypotf(x - *sx as f32, y - *sy as f32))
                    .fold(f32::INFINITY, f32::min)
            })
            .collect()
    }

    proptest::proptest! {
        /// Chamfer 5-7-11 stays within 2.1 % of the exact Euclidean distance
        /// (Borgefors' bound is 2.02 %), on random masks.
        #[test]
        fn within_two_percent_of_euclidean(
            width in 1usize..40,
            height in 1usize..40,
            density in 1u32..40,
            seed in proptest::collection::vec(0u32..1000, 40 * 40),
        ) {
            let mask: Vec<u8> = seed[..width * height].iter().map(|v| ((*v % 1000) < density) as u8).collect();
            let out = transform(width as u32, height as u32, &mask);
            let exact = brute_force(width, height, &mask);
            for (chamfer, euclid) in out.iter().zip(&exact) {
                if euclid.is_infinite() {
                    proptest::prop_assert_eq!(*chamfer, u16::MAX);
                } else {
                    let pixels = *chamfer as f32 / UNITS_PER_PX as f32;
                    proptest::prop_assert!((pixels - euclid).abs() <= 0.021 * euclid + 1e-4,
                        "chamfer {} vs euclid {}", pixels, euclid);
                }
            }
        }
    }

    /// The whole frame's transform, saturated.
    fn whole_saturated(mask: &[u8], width: u32, height: u32, bound: u16) -> Vec<u16> {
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
            let expected = whole_saturated(&mask, width, height, bound);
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
        let expected = whole_saturated(&mask, width, height, 21);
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
            Err(ObstacleError::RowsOutsideMask)
        );
        assert_eq!(
            bounded_distance(&mask, 0..1, 10, &mut window, &mut out2),
            Err(ObstacleError::SizeMismatch {
                width: 4,
                height: 1
            })
        );
        assert_eq!(
            bounded_distance(&mask, 0..2, 10, &mut window[..3], &mut out2),
            Err(ObstacleError::BuffersTooSmall {
                buffer: Buffer::DistanceWindow,
                needed: window_len(4, 2, 10)
            })
        );
    }
}
