//! The green filter: RGB → HSV in integer arithmetic with OpenCV's 8-bit
//! convention (H 0..180, S and V 0..255, `cv::cvtColor(…, COLOR_RGB2HSV)`),
//! then inclusive thresholds as `cv::inRange`.
//!
//! The conversion is OpenCV's own fixed-point algorithm (12-bit reciprocal
//! tables), so it agrees with `cvtColor` exactly over the whole colour cube
//! (tested against values OpenCV wrote, `fixtures/reference/`). A
//! [`GreenLut`] answers the same question with one bit lookup per pixel,
//! and an [`HsTable`] with one lookup and three range tests for any
//! thresholds (`tables`).

mod tables;
#[cfg(test)]
mod tests;

pub use tables::{GreenLut, HsTable, HS_TABLE_ENTRIES, LUT_WORDS};

use tables::{value_of, RangeTest};

use crate::image::{ChannelOrder, Image};
use crate::obstacle::{Buffer, ObstacleError};

/// Fractional bits of OpenCV's HSV reciprocal tables.
const HSV_SHIFT: u32 = 12;

/// `round((255 << 12) / v)`, `[0] = 0`.
const SATURATION_DIVISORS: [i32; 256] = {
    let mut table = [0i32; 256];
    let mut i = 1;
    while i < 256 {
        // No ties: (255 << 13) / i never has a fractional part of exactly 1/2.
        table[i] = ((255 << HSV_SHIFT) * 2 + i as i32) / (2 * i as i32);
        i += 1;
    }
    table
};

/// `round((180 << 12) / (6 · diff))`, `[0] = 0`.
const HUE_DIVISORS: [i32; 256] = {
    let mut table = [0i32; 256];
    let mut i = 1;
    while i < 256 {
        table[i] = ((180 << HSV_SHIFT) * 2 + 6 * i as i32) / (12 * i as i32);
        i += 1;
    }
    table
};

/// An HSV colour in OpenCV's 8-bit convention.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hsv {
    /// Hue, 0..180 (degrees / 2).
    pub h: u8,
    /// Saturation, 0..255.
    pub s: u8,
    /// Value, 0..255.
    pub v: u8,
}

/// RGB → HSV exactly as OpenCV's 8-bit `cvtColor(COLOR_RGB2HSV)`.
///
/// ```
/// use pitchvision_core::obstacle::stages::colour::{rgb_to_hsv, Hsv};
/// assert_eq!(rgb_to_hsv(0, 255, 0), Hsv { h: 60, s: 255, v: 255 });
/// assert_eq!(rgb_to_hsv(10, 10, 10), Hsv { h: 0, s: 0, v: 10 });
/// ```
pub fn rgb_to_hsv(r: u8, g: u8, b: u8) -> Hsv {
    let (r, g, b) = (r as i32, g as i32, b as i32);
    let v = r.max(g).max(b);
    let min = r.min(g).min(b);
    let diff = v - min;
    let half = 1 << (HSV_SHIFT - 1);
    let s = (diff * SATURATION_DIVISORS[v as usize] + half) >> HSV_SHIFT;
    let numerator = if v == r {
        g - b
    } else if v == g {
        b - r + 2 * diff
    } else {
        r - g + 4 * diff
    };
    let mut h = (numerator * HUE_DIVISORS[diff as usize] + half) >> HSV_SHIFT;
    if h < 0 {
        h += 180;
    }
    // OpenCV stores h = 180 (a red a hair below 360°) as is; it fits in u8.
    Hsv {
        h: h as u8,
        s: s as u8,
        v: v as u8,
    }
}

/// Inclusive HSV bounds of "green", as `cv::inRange(hsv, low, high)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GreenThresholds {
    /// Lowest hue.
    pub h_min: u8,
    /// Highest hue.
    pub h_max: u8,
    /// Lowest saturation.
    pub s_min: u8,
    /// Highest saturation.
    pub s_max: u8,
    /// Lowest value.
    pub v_min: u8,
    /// Highest value.
    pub v_max: u8,
}

impl Default for GreenThresholds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl GreenThresholds {
    /// Field green under typical hall lighting: hue 35..85 (70°..170°),
    /// saturation at least 60, value 20..255 (dark enough for a badly lit
    /// hall; greys and black robots fail the saturation bound instead).
    pub const DEFAULT: Self = Self {
        h_min: 35,
        h_max: 85,
        s_min: 60,
        s_max: 255,
        v_min: 20,
        v_max: 255,
    };

    /// The bounds as `[h_min, h_max, s_min, s_max, v_min, v_max]`.
    pub const fn to_array(&self) -> [u8; 6] {
        [
            self.h_min, self.h_max, self.s_min, self.s_max, self.v_min, self.v_max,
        ]
    }

    /// Bounds from `[h_min, h_max, s_min, s_max, v_min, v_max]`.
    pub const fn from_array([h_min, h_max, s_min, s_max, v_min, v_max]: [u8; 6]) -> Self {
        Self {
            h_min,
            h_max,
            s_min,
            s_max,
            v_min,
            v_max,
        }
    }

    /// Whether the bounds are ordered (`min ≤ max`) and the hue within 0..=180.
    pub fn is_valid(&self) -> bool {
        self.h_min <= self.h_max
            && self.h_max <= 180
            && self.s_min <= self.s_max
            && self.v_min <= self.v_max
    }

    /// Whether an HSV colour is green.
    pub fn contains(&self, hsv: Hsv) -> bool {
        (self.h_min..=self.h_max).contains(&hsv.h)
            && (self.s_min..=self.s_max).contains(&hsv.s)
            && (self.v_min..=self.v_max).contains(&hsv.v)
    }

    /// Whether an RGB colour is green.
    pub fn is_green(&self, r: u8, g: u8, b: u8) -> bool {
        self.contains(rgb_to_hsv(r, g, b))
    }
}

/// [`green_mask`] through an [`HsTable`], for any thresholds ([`HsTest`]).
/// The same mask as the direct filter.
// Out of line: one call a frame, and a profile counts the stage by it
// (`benches/callgrind_obstacles.py`).
#[inline(never)]
pub fn green_mask_hs<CF, CM, CT>(
    frame: &Image<CF, u8>,
    table: &HsTable<CT>,
    thresholds: &GreenThresholds,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CT: AsRef<[u16]>,
{
    check_sizes(frame, mask)?;
    let test = HsTest::of(table, thresholds)?;
    colour_rows_in_order(frame, mask, order, &test);
    Ok(())
}

/// Mask value of a green pixel.
pub const GREEN: u8 = 255;
/// Mask value of a non-green pixel.
pub const NOT_GREEN: u8 = 0;

/// Writes the green mask ([`GREEN`] / [`NOT_GREEN`]) of an interleaved
/// 3-channel frame into `mask` (rows beyond either image are skipped).
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::stages::colour::{green_mask, GreenThresholds, GREEN, NOT_GREEN};
/// use pitchvision_core::ChannelOrder;
/// let frame = [40, 140, 50, 250, 250, 250u8]; // field green, line white
/// let mut mask = [0u8; 2];
/// green_mask(&Image::with_layout(&frame[..], 2, 1, 3, 6).unwrap(), &GreenThresholds::default(),
///            ChannelOrder::Rgb, &mut Image::new(&mut mask[..], 2, 1).unwrap()).unwrap();
/// assert_eq!(mask, [GREEN, NOT_GREEN]);
/// ```
// Out of line: one call a frame, and a profile counts the stage by it
// (`benches/callgrind_obstacles.py`).
#[inline(never)]
pub fn green_mask<CF, CM>(
    frame: &Image<CF, u8>,
    thresholds: &GreenThresholds,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
{
    check_sizes(frame, mask)?;
    colour_rows_in_order(frame, mask, order, thresholds);
    Ok(())
}

/// How many pixels of `frame`'s rows from `first_row` down `thresholds`
/// call green, and how many pixels those rows hold: `(green, pixels)`.
///
/// ```
/// use pitchvision_core::obstacle::stages::colour::{green_share, GreenThresholds};
/// use pitchvision_core::{ChannelOrder, Image};
/// let frame = [40, 140, 50, 250, 250, 250, 40, 140, 50, 40, 140, 50u8];
/// let image = Image::with_layout(&frame[..], 2, 2, 3, 6).unwrap();
/// assert_eq!(green_share(&image, &GreenThresholds::default(), ChannelOrder::Rgb, 0), (3, 4));
/// assert_eq!(green_share(&image, &GreenThresholds::default(), ChannelOrder::Rgb, 1), (2, 2));
/// ```
pub fn green_share<C: AsRef<[u8]>>(
    frame: &Image<C, u8>,
    thresholds: &GreenThresholds,
    order: ChannelOrder,
    first_row: u32,
) -> (u64, u64) {
    let (mut green, mut pixels) = (0u64, 0u64);
    if frame.channels() != 3 {
        return (0, 0);
    }
    for y in first_row..frame.height() {
        for pixel in frame.row(y).chunks_exact(3) {
            let (r, g, b) = order.split(pixel);
            green += thresholds.is_green(r, g, b) as u64;
            pixels += 1;
        }
    }
    (green, pixels)
}

/// [`green_mask`] through a lookup table: one bit per pixel, looked up in a
/// row loop with the table's size known, so no per-pixel bounds check or
/// call remains. The same mask as the direct filter for the table's
/// thresholds.
// Out of line: one call a frame, and a profile counts the stage by it
// (`benches/callgrind_obstacles.py`).
#[inline(never)]
pub fn green_mask_lut<CF, CM, CL>(
    frame: &Image<CF, u8>,
    lut: &GreenLut<CL>,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CL: AsRef<[u32]>,
{
    check_sizes(frame, mask)?;
    let test = LutTest::of(lut)?;
    colour_rows_in_order(frame, mask, order, &test);
    Ok(())
}

/// `SizeMismatch` unless `frame` has three channels and `mask` one, of the
/// same size.
pub(crate) fn check_sizes<CF, CM>(
    frame: &Image<CF, u8>,
    mask: &Image<CM, u8>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]>,
{
    let (width, height) = (frame.width(), frame.height());
    if frame.channels() != 3
        || mask.channels() != 1
        || mask.width() != width
        || mask.height() != height
    {
        return Err(ObstacleError::SizeMismatch { width, height });
    }
    Ok(())
}

/// A colour test of stage 1 on a pixel's 24-bit colour index `(b << 16) |
/// (g << 8) | r`: [`GREEN`] or [`NOT_GREEN`]. The three ways to filter
/// (a [`GreenLut`], an [`HsTable`], the direct conversion) are tests, so
/// that one row loop ([`colour_span`]) serves each, whole rows here and
/// squares of them in the field model.
pub trait ColourTest {
    /// The mask value of a colour index (bits above the 24 ignored).
    fn test(&self, colour: u32) -> u8;
}

/// The direct conversion: [`GreenThresholds::is_green`].
impl ColourTest for GreenThresholds {
    #[inline(always)]
    fn test(&self, colour: u32) -> u8 {
        let (r, g, b) = (colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
        0u8.wrapping_sub(self.is_green(r, g, b) as u8)
    }
}

/// A [`GreenLut`]'s bits, with the table's size known, so that no
/// per-pixel bounds check remains.
#[derive(Clone, Copy)]
pub struct LutTest<'a> {
    table: &'a [u32; LUT_WORDS],
}

impl<'a> LutTest<'a> {
    /// The test of a table; a table built some other way than
    /// [`GreenLut::build`] (which refuses short storage) is an error.
    pub fn of<C: AsRef<[u32]>>(lut: &'a GreenLut<C>) -> Result<Self, ObstacleError> {
        lut.words()
            .map(|table| Self { table })
            .ok_or(ObstacleError::BuffersTooSmall {
                buffer: Buffer::GreenLut,
                needed: LUT_WORDS,
            })
    }
}

impl<'a> LutTest<'a> {
    /// The test of a table's words (`None`: fewer than [`LUT_WORDS`]).
    pub(crate) fn of_words(words: &'a [u32]) -> Option<Self> {
        tables::lut_words(words).map(|table| Self { table })
    }
}

impl ColourTest for LutTest<'_> {
    #[inline(always)]
    fn test(&self, colour: u32) -> u8 {
        // Bits above the 24 of a colour are ignored, as by the other tests.
        let bit = self.table[((colour & 0x00ff_ffff) >> 5) as usize].wrapping_shr(colour) & 1;
        // 1 → 255 (GREEN), 0 → 0 (NOT_GREEN).
        0u8.wrapping_sub(bit as u8)
    }
}

/// An [`HsTable`] for one set of thresholds: per colour, its table entry
/// indexes a 64 KiB table of which hue–saturation pairs pass (built for the
/// thresholds, 65 536 tests), and its value a 256-byte one.
pub struct HsTest<'a> {
    entries: &'a [u16; HS_TABLE_ENTRIES],
    pairs: [u8; 1 << 16],
    values: [u8; 256],
}

impl<'a> HsTest<'a> {
    /// The test of `thresholds` through `table` (64 KiB on the stack); an
    /// error if the table's storage is short.
    pub fn of<C: AsRef<[u16]>>(
        table: &'a HsTable<C>,
        thresholds: &GreenThresholds,
    ) -> Result<Self, ObstacleError> {
        let entries = table.entries().ok_or_else(hs_table_too_small)?;
        let range = RangeTest::new(thresholds);
        // GREEN where the pair (or the value) passes, NOT_GREEN elsewhere;
        // the value table folds in whether the thresholds hold any colour.
        let mut pairs = [NOT_GREEN; 1 << 16];
        for (entry, pass) in pairs.iter_mut().enumerate() {
            *pass = 0u8.wrapping_sub(range.passes_hue_saturation(entry as u16) as u8);
        }
        let mut values = [NOT_GREEN; 256];
        for (v, pass) in values.iter_mut().enumerate() {
            *pass = 0u8.wrapping_sub(range.passes_value(v as u8) as u8);
        }
        Ok(Self {
            entries,
            pairs,
            values,
        })
    }
}

impl ColourTest for HsTest<'_> {
    #[inline(always)]
    fn test(&self, colour: u32) -> u8 {
        let entry = self.entries[(colour & 0x00ff_ffff) as usize];
        self.pairs[entry as usize] & self.values[value_of(colour) as usize]
    }
}

fn hs_table_too_small() -> ObstacleError {
    ObstacleError::BuffersTooSmall {
        buffer: Buffer::HsTable,
        needed: HS_TABLE_ENTRIES,
    }
}

/// Writes `test` of every pixel of every row, in the frame's byte order.
fn colour_rows_in_order<CF, CM, T>(
    frame: &Image<CF, u8>,
    mask: &mut Image<CM, u8>,
    order: ChannelOrder,
    test: &T,
) where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
    T: ColourTest,
{
    for y in 0..frame.height().min(mask.height()) {
        let (pixels, out) = (frame.row(y), mask.row_mut(y));
        match order {
            ChannelOrder::Rgb => colour_span::<false, T>(pixels, out, test),
            ChannelOrder::Bgr => colour_span::<true, T>(pixels, out, test),
        };
    }
}

/// Writes `test(colour)` for each pixel of `pixels` (interleaved, three
/// bytes; `BGR`: blue first) into `out`, where `colour` is the pixel's
/// 24-bit index `(b << 16) | (g << 8) | r`.
///
/// Colour indices come from 4-byte loads: four pixels are twelve bytes, and
/// each pixel's three bytes lie in a 4-byte window of them (the first three
/// pixels at their window's start, the last at its end), read little-endian
/// (RGB) or big-endian (BGR) so that red lands in bits 0..8.
#[inline(always)]
pub(crate) fn colour_span<const BGR: bool, T: ColourTest>(pixels: &[u8], out: &mut [u8], test: &T) {
    let at_start = |bytes: [u8; 4]| {
        if BGR {
            u32::from_be_bytes(bytes) >> 8
        } else {
            u32::from_le_bytes(bytes) & 0x00ff_ffff
        }
    };
    let at_end = |bytes: [u8; 4]| {
        if BGR {
            u32::from_be_bytes(bytes) & 0x00ff_ffff
        } else {
            u32::from_le_bytes(bytes) >> 8
        }
    };
    for (chunk, out) in pixels.chunks_exact(12).zip(out.chunks_exact_mut(4)) {
        // `chunks_exact` gives these lengths; the arrays let the windows
        // below go unchecked.
        let (Ok(chunk), Ok(out)) = (<&[u8; 12]>::try_from(chunk), <&mut [u8; 4]>::try_from(out))
        else {
            continue;
        };
        let window = |at: usize| -> [u8; 4] {
            let mut bytes = [0; 4];
            bytes.copy_from_slice(&chunk[at..at + 4]);
            bytes
        };
        *out = [
            test.test(at_start(window(0))),
            test.test(at_start(window(3))),
            test.test(at_start(window(6))),
            test.test(at_end(window(8))),
        ];
    }
    let done = (pixels.len() / 12 * 4).min(out.len());
    let rest = pixels.get(done * 3..).unwrap_or_default();
    for (pixel, out) in rest.chunks_exact(3).zip(out.iter_mut().skip(done)) {
        *out = test.test(at_end([0, pixel[0], pixel[1], pixel[2]]));
    }
}
