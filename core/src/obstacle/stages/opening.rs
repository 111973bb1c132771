//! Binary erosion and dilation of a mask (`0` / non-zero), with a square or
//! cross structuring element of a given radius, and the paper's opening
//! (erode, then dilate) that removes noise.
//!
//! Both elements are separable. A vertical pass keeps a running count of set
//! pixels per column over the window of rows, reading the source row-major;
//! a horizontal pass keeps a running count along the row. A square is the
//! vertical pass followed by the horizontal pass on its result; a cross is
//! the intersection (erosion) or union (dilation) of both passes on the
//! source. The cost per pixel does not depend on the radius. Radius 1, the
//! default, has a three-tap path (a minimum or maximum of three rows, then of
//! three columns) without running counts, which the compiler vectorises.
//!
//! Border: pixels outside the image are ignored, as with OpenCV's default
//! border for `erode` / `dilate`: erosion does not eat in from the edge and
//! dilation does not grow in from it.

use crate::image::Image;
use crate::obstacle::{Buffer, ObstacleError};

/// Shape of the structuring element.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Element {
    /// A `(2r + 1)²` square.
    #[default]
    Square,
    /// A plus sign with arms of length `r`.
    Cross,
}

/// Morphological operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operation {
    /// A pixel stays set only if its whole neighbourhood is set.
    Erode,
    /// A pixel becomes set if any neighbour is set.
    Dilate,
}

/// Scratch for one operation: a count per column and a copy of one row.
pub struct MorphologyScratch<'a> {
    /// At least `width` entries.
    pub counts: &'a mut [u16],
    /// At least `width` bytes.
    pub row: &'a mut [u8],
}

#[inline(always)]
fn decide(count: u32, window: u32, operation: Operation) -> bool {
    match operation {
        Operation::Erode => count == window,
        Operation::Dilate => count > 0,
    }
}

/// Number of positions of the window `[i - r, i + r]` inside `0..len`.
#[inline(always)]
fn window_len(i: usize, radius: usize, len: usize) -> u32 {
    ((i + radius).min(len - 1) + 1 - i.saturating_sub(radius)) as u32
}

/// Horizontal 1D pass: `out[i]` = the operation over `source[i - r ..= i + r]`.
fn horizontal(source: &[u8], out: &mut [u8], radius: usize, operation: Operation, set: u8) {
    let len = source.len().min(out.len());
    let mut count = 0u32;
    for value in source.iter().take(radius.min(len)) {
        count += (*value != 0) as u32;
    }
    for i in 0..len {
        if let Some(entering) = source.get(i + radius) {
            count += (*entering != 0) as u32;
        }
        if i > radius {
            count -= (source[i - radius - 1] != 0) as u32;
        }
        out[i] = if decide(count, window_len(i, radius, len), operation) {
            set
        } else {
            0
        };
    }
}

/// The three-tap operation (radius 1) on whether `a`, `b`, `c` are set.
#[inline(always)]
fn three(a: u8, b: u8, c: u8, operation: Operation, set: u8) -> u8 {
    // All set: the minimum is set; any set: the maximum is (one byte
    // instruction each on SSE2).
    let on = match operation {
        Operation::Erode => a.min(b).min(c) != 0,
        Operation::Dilate => a.max(b).max(c) != 0,
    };
    on as u8 * set
}

/// [`horizontal`] for radius 1, branch-free so it vectorises. A missing
/// neighbour at the border is replaced by the pixel itself, which for a
/// minimum or maximum is the same as leaving it out.
fn horizontal3(source: &[u8], out: &mut [u8], operation: Operation, set: u8) {
    let len = source.len().min(out.len());
    let (source, out) = (&source[..len], &mut out[..len]);
    match len {
        0 => {}
        1 => out[0] = three(source[0], source[0], source[0], operation, set),
        _ => {
            out[0] = three(source[0], source[0], source[1], operation, set);
            out[len - 1] = three(
                source[len - 2],
                source[len - 1],
                source[len - 1],
                operation,
                set,
            );
            let inner = source[..len - 2]
                .iter()
                .zip(&source[1..len - 1])
                .zip(&source[2..]);
            for (pixel, ((a, b), c)) in out[1..len - 1].iter_mut().zip(inner) {
                *pixel = three(*a, *b, *c, operation, set);
            }
        }
    }
}

/// [`vertical`] for radius 1, with the same border rule as [`horizontal3`].
fn vertical3<CS, CD>(source: &Image<CS, u8>, out: &mut Image<CD, u8>, operation: Operation, set: u8)
where
    CS: AsRef<[u8]>,
    CD: AsRef<[u8]> + AsMut<[u8]>,
{
    for y in 0..source.height() {
        vertical3_row(source, y, out.row_mut(y), operation, set);
    }
}

/// Row `y` of [`vertical3`] into `out`.
fn vertical3_row<CS: AsRef<[u8]>>(
    source: &Image<CS, u8>,
    y: u32,
    out: &mut [u8],
    operation: Operation,
    set: u8,
) {
    let here = source.row(y);
    let above = if y > 0 { source.row(y - 1) } else { here };
    let below = if y + 1 < source.height() {
        source.row(y + 1)
    } else {
        here
    };
    let rows = above.iter().zip(here).zip(below);
    for (pixel, ((a, b), c)) in out.iter_mut().zip(rows) {
        *pixel = three(*a, *b, *c, operation, set);
    }
}

/// Vertical 1D pass from `source` into `out` (both `width × height`).
fn vertical<CS, CD>(
    source: &Image<CS, u8>,
    out: &mut Image<CD, u8>,
    radius: usize,
    operation: Operation,
    set: u8,
    counts: &mut [u16],
) where
    CS: AsRef<[u8]>,
    CD: AsRef<[u8]> + AsMut<[u8]>,
{
    let (width, height) = (source.width() as usize, source.height() as usize);
    let counts = &mut counts[..width];
    counts.fill(0);
    for y in 0..radius.min(height) {
        for (count, value) in counts.iter_mut().zip(source.row(y as u32)) {
            *count += (*value != 0) as u16;
        }
    }
    for y in 0..height {
        if y + radius < height {
            for (count, value) in counts.iter_mut().zip(source.row((y + radius) as u32)) {
                *count += (*value != 0) as u16;
            }
        }
        if y > radius {
            for (count, value) in counts.iter_mut().zip(source.row((y - radius - 1) as u32)) {
                *count -= (*value != 0) as u16;
            }
        }
        let window = window_len(y, radius, height);
        for (pixel, count) in out.row_mut(y as u32).iter_mut().zip(counts.iter()) {
            *pixel = if decide(*count as u32, window, operation) {
                set
            } else {
                0
            };
        }
    }
}

/// One erosion or dilation from `source` into `out`. Set pixels are written
/// as `set`, others as 0.
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::stages::opening::*;
/// let source = [0, 0, 0, 0, 255, 0, 0, 0, 0u8];
/// let mut out = [0u8; 9];
/// let (mut counts, mut row) = ([0u16; 3], [0u8; 3]);
/// let scratch = MorphologyScratch { counts: &mut counts, row: &mut row };
/// apply(&Image::new(&source[..], 3, 3).unwrap(), &mut Image::new(&mut out[..], 3, 3).unwrap(),
///       Element::Cross, 1, Operation::Dilate, 1, scratch).unwrap();
/// assert_eq!(out, [0, 1, 0, 1, 1, 1, 0, 1, 0]);
/// ```
pub fn apply<CS, CD>(
    source: &Image<CS, u8>,
    out: &mut Image<CD, u8>,
    element: Element,
    radius: u32,
    operation: Operation,
    set: u8,
    scratch: MorphologyScratch<'_>,
) -> Result<(), ObstacleError>
where
    CS: AsRef<[u8]>,
    CD: AsRef<[u8]> + AsMut<[u8]>,
{
    let (width, height) = (source.width(), source.height());
    if out.width() != width
        || out.height() != height
        || source.channels() != 1
        || out.channels() != 1
    {
        return Err(ObstacleError::SizeMismatch { width, height });
    }
    let needed = width as usize;
    for (buffer, len) in [
        (Buffer::Counts, scratch.counts.len()),
        (Buffer::Row, scratch.row.len()),
    ] {
        if len < needed {
            return Err(ObstacleError::BuffersTooSmall { buffer, needed });
        }
    }
    let radius = radius as usize;
    let row = &mut scratch.row[..needed];
    // Radius 1 (the default opening) has a three-tap path that vectorises.
    let along_row = |source: &[u8], out: &mut [u8]| {
        if radius == 1 {
            horizontal3(source, out, operation, set);
        } else {
            horizontal(source, out, radius, operation, set);
        }
    };
    if radius == 1 && element == Element::Square {
        // Row by row: the three rows' operation into the scratch row, then
        // along it into the output, so each output row is written once.
        for y in 0..height {
            vertical3_row(source, y, row, operation, set);
            horizontal3(row, out.row_mut(y), operation, set);
        }
        return Ok(());
    }
    if radius == 1 {
        vertical3(source, out, operation, set);
    } else {
        vertical(source, out, radius, operation, set, scratch.counts);
    }
    for y in 0..height {
        match element {
            Element::Square => {
                row.copy_from_slice(out.row(y));
                along_row(row, out.row_mut(y));
            }
            Element::Cross => {
                along_row(source.row(y), row);
                for (pixel, along_row) in out.row_mut(y).iter_mut().zip(row.iter()) {
                    let on = match operation {
                        Operation::Erode => *pixel != 0 && *along_row != 0,
                        Operation::Dilate => *pixel != 0 || *along_row != 0,
                    };
                    *pixel = if on { set } else { 0 };
                }
            }
        }
    }
    Ok(())
}

/// Opening (erode, then dilate) of `mask` in place, through `temp` (same size).
#[inline(never)] // its own frame in profiles (benches/callgrind_obstacles.py)
pub fn open<CM, CT>(
    mask: &mut Image<CM, u8>,
    temp: &mut Image<CT, u8>,
    element: Element,
    radius: u32,
    set: u8,
    scratch: MorphologyScratch<'_>,
) -> Result<(), ObstacleError>
where
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CT: AsRef<[u8]> + AsMut<[u8]>,
{
    let MorphologyScratch { counts, row } = scratch;
    apply(
        mask,
        temp,
        element,
        radius,
        Operation::Erode,
        set,
        MorphologyScratch { counts, row },
    )?;
    apply(
        temp,
        mask,
        element,
        radius,
        Operation::Dilate,
        set,
        MorphologyScratch { counts, row },
    )
}

#[cfg(test)]
mod tests {
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::obstacle::test_masks::{draw, parse};

    fn run(mask: &str, element: Element, radius: u32, operation: Operation) -> std::string::String {
        let (width, height, source) = parse(mask);
        let mut out = vec![0u8; source.len()];
        let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
        apply(
            &Image::new(&source[..], width, height).unwrap(),
            &mut Image::new(&mut out[..], width, height).unwrap(),
            element,
            radius,
            operation,
            1,
            MorphologyScratch {
                counts: &mut counts,
                row: &mut row,
            },
        )
        .unwrap();
        draw(width, &out)
    }

    #[test]
    fn square_erosion_keeps_only_full_neighbourhoods() {
        let mask = "
            #####...
            #####...
            #####..#
            ........";
        let expected = "
            ####....
            ####....
            ........
            ........";
        assert_eq!(
            run(mask, Element::Square, 1, Operation::Erode),
            parse_draw(expected)
        );
    }

    #[test]
    fn cross_dilation_grows_a_plus() {
        let mask = "
            .....
            .....
            ..#..
            .....
            .....";
        let expected = "
            ..#..
            ..#..
            #####
            ..#..
            ..#..";
        assert_eq!(
            run(mask, Element::Cross, 2, Operation::Dilate),
            parse_draw(expected)
        );
        let square = "
            #####
            #####
            #####
            #####
            #####";
        assert_eq!(
            run(mask, Element::Square, 2, Operation::Dilate),
            parse_draw(square)
        );
    }

    #[test]
    fn opening_removes_specks_and_keeps_blobs() {
        let mask = "
            #.........
            ....####..
            ....####..
            .#..####..
            ..........";
        let (width, height, mut data) = parse(mask);
        let mut temp = vec![0u8; data.len()];
        let (mut counts, mut row) = (vec![0u16; 10], vec![0u8; 10]);
        open(
            &mut Image::new(&mut data[..], width, height).unwrap(),
            &mut Image::new(&mut temp[..], width, height).unwrap(),
            Element::Square,
            1,
            1,
            MorphologyScratch {
                counts: &mut counts,
                row: &mut row,
            },
        )
        .unwrap();
        let expected = "
            ..........
            ....####..
            ....####..
            ....####..
            ..........";
        assert_eq!(draw(width, &data), parse_draw(expected));
    }

    fn parse_draw(mask: &str) -> std::string::String {
        let (width, _, data) = parse(mask);
        draw(width, &data)
    }

    /// Brute force over the element's offsets, ignoring out-of-image pixels.
    fn reference(
        data: &[u8],
        width: usize,
        height: usize,
        element: Element,
        radius: i32,
        operation: Operation,
    ) -> Vec<u8> {
        let mut out = vec![0u8; data.len()];
        for y in 0..height as i32 {
            for x in 0..width as i32 {
                let mut any = false;
                let mut all = true;
                for dy in -radius..=radius {
                    for dx in -radius..=radius {
                        if element == Element::Cross && dx != 0 && dy != 0 {
                            continue;
                        }
                        let (sx, sy) = (x + dx, y + dy);
                        if sx < 0 || sy < 0 || sx >= width as i32 || sy >= height as i32 {
                            continue;
                        }
                        let on = data[sy as usize * width + sx as usize] != 0;
                        any |= on;
                        all &= on;
                    }
                }
                let on = match operation {
                    Operation::Erode => all,
                    Operation::Dilate => any,
                };
                out[y as usize * width + x as usize] = on as u8;
            }
        }
        out
    }

    proptest::proptest! {
        #[test]
        fn matches_brute_force(
            width in 1usize..24,
            height in 1usize..24,
            radius in 0i32..4,
            cross in proptest::bool::ANY,
            erode in proptest::bool::ANY,
            seed in proptest::collection::vec(0u8..3, 24 * 24),
        ) {
            // Set pixels of different values (1 and 2): only non-zero counts.
            let data: Vec<u8> = seed[..width * height].to_vec();
            let element = if cross { Element::Cross } else { Element::Square };
            let operation = if erode { Operation::Erode } else { Operation::Dilate };
            let mut out = vec![0u8; data.len()];
            let (mut counts, mut row) = (vec![0u16; width], vec![0u8; width]);
            apply(
                &Image::new(&data[..], width as u32, height as u32).unwrap(),
                &mut Image::new(&mut out[..], width as u32, height as u32).unwrap(),
                element, radius as u32, operation, 1,
                MorphologyScratch { counts: &mut counts, row: &mut row },
            ).unwrap();
            proptest::prop_assert_eq!(out, reference(&data, width, height, element, radius, operation));
        }
    }
}
