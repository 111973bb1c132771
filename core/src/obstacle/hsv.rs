//! The green filter: RGB → HSV in integer arithmetic with OpenCV's 8-bit
//! convention (H 0..180, S and V 0..255, `cv::cvtColor(…, COLOR_RGB2HSV)`),
//! then inclusive thresholds as `cv::inRange`.
//!
//! The conversion is OpenCV's own fixed-point algorithm (12-bit reciprocal
//! tables), so it agrees with `cvtColor` exactly over the whole colour cube
//! (tested against values OpenCV wrote, `fixtures/reference/`). A
//! [`GreenLut`] answers the same question with one bit lookup per pixel.

use crate::image::{ChannelOrder, Image};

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
/// use pitchvision_core::obstacle::hsv::{rgb_to_hsv, Hsv};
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

/// Words of a [`GreenLut`]: one bit per 24-bit colour, 2 MiB.
pub const LUT_WORDS: usize = (1 << 24) / 32;

/// A bit-packed lookup table over the whole RGB cube: bit `(b << 16) | (g << 8) | r`
/// is set when the colour is green (red in the low byte: the bytes of an RGB
/// pixel read little-endian, so the usual byte order needs no swap). 2 MiB ([`LUT_WORDS`] `u32`s) in a
/// container of the caller's (a `Vec` on the host, a `static` buffer on a
/// board), built once per threshold change; it equals the direct filter by
/// construction and remembers the thresholds it was built for.
pub struct GreenLut<C> {
    bits: C,
    thresholds: GreenThresholds,
}

impl<C: AsRef<[u32]> + AsMut<[u32]>> GreenLut<C> {
    /// Builds the table into `storage`, which must hold [`LUT_WORDS`] words.
    pub fn build(thresholds: &GreenThresholds, mut storage: C) -> Option<Self> {
        let words = storage.as_mut().get_mut(..LUT_WORDS)?;
        for (word_index, word) in words.iter_mut().enumerate() {
            let mut bits = 0u32;
            for bit in 0..32 {
                let colour = (word_index * 32 + bit) as u32;
                let (r, g, b) = (colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
                bits |= (thresholds.is_green(r, g, b) as u32) << bit;
            }
            *word = bits;
        }
        Some(Self {
            bits: storage,
            thresholds: *thresholds,
        })
    }
}

impl<C: AsRef<[u32]>> GreenLut<C> {
    /// The thresholds the table was built for.
    pub fn thresholds(&self) -> &GreenThresholds {
        &self.thresholds
    }

    /// A borrowed view of the table.
    pub fn view(&self) -> GreenLut<&[u32]> {
        GreenLut {
            bits: self.bits.as_ref(),
            thresholds: self.thresholds,
        }
    }

    /// Whether an RGB colour is green.
    #[inline(always)]
    pub fn is_green(&self, r: u8, g: u8, b: u8) -> bool {
        let colour = ((b as usize) << 16) | ((g as usize) << 8) | r as usize;
        self.bits
            .as_ref()
            .get(colour >> 5)
            .is_some_and(|word| word >> (colour & 31) & 1 == 1)
    }
}

/// Entries of an [`HsTable`]: one per 24-bit colour, 32 MiB of `u16`s.
pub const HS_TABLE_ENTRIES: usize = 1 << 24;

/// Every colour's OpenCV hue and saturation, precomputed: entry
/// `(b << 16) | (g << 8) | r` (the index of [`GreenLut`]) is `h << 8 | s`.
/// Unlike a [`GreenLut`] it does not depend on the thresholds, so frames
/// whose thresholds change (estimated field colour) are filtered with one
/// lookup and three range tests per pixel ([`green_mask_hs`]), and a
/// [`GreenLut`] for new thresholds is built from it without converting
/// colours ([`GreenLut::build_from`]). Value is `max(r, g, b)`, computed
/// per pixel. Host-sized: a board keeps the direct filter.
pub struct HsTable<C> {
    entries: C,
}

impl<C: AsRef<[u16]> + AsMut<[u16]>> HsTable<C> {
    /// Fills `storage`, which must hold [`HS_TABLE_ENTRIES`] entries.
    pub fn build(mut storage: C) -> Option<Self> {
        let entries = storage.as_mut().get_mut(..HS_TABLE_ENTRIES)?;
        for (colour, entry) in entries.iter_mut().enumerate() {
            let hsv = rgb_to_hsv(colour as u8, (colour >> 8) as u8, (colour >> 16) as u8);
            *entry = (hsv.h as u16) << 8 | hsv.s as u16;
        }
        Some(Self { entries: storage })
    }
}

impl<C: AsRef<[u16]>> HsTable<C> {
    /// A borrowed view of the table.
    pub fn view(&self) -> HsTable<&[u16]> {
        HsTable {
            entries: self.entries.as_ref(),
        }
    }

    /// The full table, or `None` if the storage is short.
    fn entries(&self) -> Option<&[u16; HS_TABLE_ENTRIES]> {
        self.entries
            .as_ref()
            .get(..HS_TABLE_ENTRIES)
            .and_then(|entries| <&[u16; HS_TABLE_ENTRIES]>::try_from(entries).ok())
    }
}

impl<C: AsRef<[u32]> + AsMut<[u32]>> GreenLut<C> {
    /// [`Self::build`] from an [`HsTable`]: the same bits, without
    /// converting a colour. `None` if either storage is short.
    pub fn build_from<T: AsRef<[u16]>>(
        hs: &HsTable<T>,
        thresholds: &GreenThresholds,
        mut storage: C,
    ) -> Option<Self> {
        let entries = hs.entries()?;
        let words = storage.as_mut().get_mut(..LUT_WORDS)?;
        let test = RangeTest::new(thresholds);
        for (index, (word, colours)) in words.iter_mut().zip(entries.chunks_exact(32)).enumerate() {
            let base = index as u32 * 32;
            let mut bits = 0u32;
            for (bit, &entry) in colours.iter().enumerate() {
                bits |= (test.passes(entry, value_of(base + bit as u32)) as u32) << bit;
            }
            *word = bits;
        }
        Some(Self {
            bits: storage,
            thresholds: *thresholds,
        })
    }
}

/// `max(r, g, b)` of a colour index `(b << 16) | (g << 8) | r`.
#[inline(always)]
fn value_of(colour: u32) -> u8 {
    (colour as u8)
        .max((colour >> 8) as u8)
        .max((colour >> 16) as u8)
}

/// The thresholds as wrapping range tests: `x` is in `min..=max` exactly
/// when `x - min` (mod 256) is at most `max - min`; thresholds with a
/// bound pair out of order hold no colour, as in [`GreenThresholds::contains`].
#[derive(Clone, Copy)]
struct RangeTest {
    ordered: bool,
    h_min: u8,
    h_span: u8,
    s_min: u8,
    s_span: u8,
    v_min: u8,
    v_span: u8,
}

impl RangeTest {
    fn new(t: &GreenThresholds) -> Self {
        Self {
            ordered: t.h_min <= t.h_max && t.s_min <= t.s_max && t.v_min <= t.v_max,
            h_min: t.h_min,
            h_span: t.h_max.wrapping_sub(t.h_min),
            s_min: t.s_min,
            s_span: t.s_max.wrapping_sub(t.s_min),
            v_min: t.v_min,
            v_span: t.v_max.wrapping_sub(t.v_min),
        }
    }

    /// Whether a colour with table entry `h << 8 | s` and value `v` passes.
    #[inline(always)]
    fn passes(&self, entry: u16, v: u8) -> bool {
        self.passes_hue_saturation(entry) & self.passes_value(v)
    }

    /// Whether the hue and saturation of table entry `h << 8 | s` pass.
    #[inline(always)]
    fn passes_hue_saturation(&self, entry: u16) -> bool {
        let (h, s) = ((entry >> 8) as u8, entry as u8);
        (h.wrapping_sub(self.h_min) <= self.h_span) & (s.wrapping_sub(self.s_min) <= self.s_span)
    }

    /// Whether value `v` passes (and the thresholds hold any colour).
    #[inline(always)]
    fn passes_value(&self, v: u8) -> bool {
        self.ordered & (v.wrapping_sub(self.v_min) <= self.v_span)
    }
}

/// [`green_mask`] through an [`HsTable`], for any thresholds: per pixel, its
/// table entry indexes a 64 KiB table of which hue–saturation pairs pass
/// (built on the stack for `thresholds`, 65 536 tests), and its value a
/// 256-byte one. The same mask as the direct filter.
pub fn green_mask_hs<CF, CM, CT>(
    frame: &Image<CF, u8>,
    table: &HsTable<CT>,
    thresholds: &GreenThresholds,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), GreenMaskError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CT: AsRef<[u16]>,
{
    check_sizes(frame, mask)?;
    let Some(entries) = table.entries() else {
        return Err(GreenMaskError::TableTooShort);
    };
    let test = RangeTest::new(thresholds);
    // GREEN where the pair (or the value) passes, NOT_GREEN elsewhere; the
    // value table folds in whether the thresholds hold any colour.
    let mut pairs = [NOT_GREEN; 1 << 16];
    for (entry, pass) in pairs.iter_mut().enumerate() {
        *pass = 0u8.wrapping_sub(test.passes_hue_saturation(entry as u16) as u8);
    }
    let mut values = [NOT_GREEN; 256];
    for (v, pass) in values.iter_mut().enumerate() {
        *pass = 0u8.wrapping_sub(test.passes_value(v as u8) as u8);
    }
    let looked_up = |colour: u32| -> u8 {
        let entry = entries[(colour & 0x00ff_ffff) as usize];
        pairs[entry as usize] & values[value_of(colour) as usize]
    };
    match order {
        ChannelOrder::Rgb => colour_rows::<false, _, _>(frame, mask, looked_up),
        ChannelOrder::Bgr => colour_rows::<true, _, _>(frame, mask, looked_up),
    }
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
/// use pitchvision_core::obstacle::hsv::{green_mask, GreenThresholds, GREEN, NOT_GREEN};
/// use pitchvision_core::ChannelOrder;
/// let frame = [40, 140, 50, 250, 250, 250u8]; // field green, line white
/// let mut mask = [0u8; 2];
/// green_mask(&Image::with_layout(&frame[..], 2, 1, 3, 6).unwrap(), &GreenThresholds::default(),
///            ChannelOrder::Rgb, &mut Image::new(&mut mask[..], 2, 1).unwrap()).unwrap();
/// assert_eq!(mask, [GREEN, NOT_GREEN]);
/// ```
pub fn green_mask<CF, CM>(
    frame: &Image<CF, u8>,
    thresholds: &GreenThresholds,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), GreenMaskError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
{
    check_sizes(frame, mask)?;
    for y in 0..frame.height() {
        let source = frame.row(y);
        for (pixel, out) in source.chunks_exact(3).zip(mask.row_mut(y).iter_mut()) {
            let (r, g, b) = order.split(pixel);
            *out = if thresholds.is_green(r, g, b) {
                GREEN
            } else {
                NOT_GREEN
            };
        }
    }
    Ok(())
}

/// How many pixels of `frame`'s rows from `first_row` down `thresholds`
/// call green, and how many pixels those rows hold: `(green, pixels)`.
///
/// ```
/// use pitchvision_core::obstacle::hsv::{green_share, GreenThresholds};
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
pub fn green_mask_lut<CF, CM, CL>(
    frame: &Image<CF, u8>,
    lut: &GreenLut<CL>,
    order: ChannelOrder,
    mask: &mut Image<CM, u8>,
) -> Result<(), GreenMaskError>
where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
    CL: AsRef<[u32]>,
{
    check_sizes(frame, mask)?;
    let Some(table) = lut
        .bits
        .as_ref()
        .get(..LUT_WORDS)
        .and_then(|words| <&[u32; LUT_WORDS]>::try_from(words).ok())
    else {
        // [`GreenLut::build`] refuses short storage, so this is a table
        // built some other way.
        return Err(GreenMaskError::TableTooShort);
    };
    match order {
        ChannelOrder::Rgb => lut_rows::<false, _, _>(frame, table, mask),
        ChannelOrder::Bgr => lut_rows::<true, _, _>(frame, table, mask),
    }
    Ok(())
}

/// Why a green mask was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum GreenMaskError {
    /// The frame is not a 3-channel image, or the mask not a single-channel
    /// image of the frame's size.
    SizeMismatch {
        /// The frame's width.
        width: u32,
        /// The frame's height.
        height: u32,
    },
    /// The lookup table holds fewer than [`LUT_WORDS`] words.
    TableTooShort,
}

impl core::fmt::Display for GreenMaskError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::SizeMismatch { width, height } => write!(
                f,
                "the frame must be RGB and the mask a single-channel {width}×{height} image"
            ),
            Self::TableTooShort => write!(
                f,
                "the green lookup table holds fewer than {LUT_WORDS} words"
            ),
        }
    }
}

impl core::error::Error for GreenMaskError {}

fn check_sizes<CF, CM>(frame: &Image<CF, u8>, mask: &Image<CM, u8>) -> Result<(), GreenMaskError>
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
        return Err(GreenMaskError::SizeMismatch { width, height });
    }
    Ok(())
}

/// The rows of [`green_mask_lut`] for one byte order (`BGR`: blue first).
///
/// Colour indices come from 4-byte loads: four pixels are twelve bytes, and
/// each pixel's three bytes lie in a 4-byte window of them (the first three
/// pixels at their window's start, the last at its end), read little-endian
/// (RGB) or big-endian (BGR) so that red lands in bits 0..8.
fn lut_rows<const BGR: bool, CF, CM>(
    frame: &Image<CF, u8>,
    table: &[u32; LUT_WORDS],
    mask: &mut Image<CM, u8>,
) where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
{
    colour_rows::<BGR, _, _>(frame, mask, |colour: u32| -> u8 {
        let bit = table[(colour >> 5) as usize].wrapping_shr(colour) & 1;
        // 1 → 255 (GREEN), 0 → 0 (NOT_GREEN).
        0u8.wrapping_sub(bit as u8)
    });
}

/// Writes `looked_up(colour)` for every pixel, where `colour` is the
/// pixel's 24-bit index `(b << 16) | (g << 8) | r`; the loads of
/// [`lut_rows`].
#[inline(always)]
fn colour_rows<const BGR: bool, CF, CM>(
    frame: &Image<CF, u8>,
    mask: &mut Image<CM, u8>,
    looked_up: impl Fn(u32) -> u8,
) where
    CF: AsRef<[u8]>,
    CM: AsRef<[u8]> + AsMut<[u8]>,
{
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
    for y in 0..frame.height().min(mask.height()) {
        let (pixels, out) = (frame.row(y), mask.row_mut(y));
        for (chunk, out) in pixels.chunks_exact(12).zip(out.chunks_exact_mut(4)) {
            // `chunks_exact` gives these lengths; the arrays let the
            // windows below go unchecked.
            let (Ok(chunk), Ok(out)) =
                (<&[u8; 12]>::try_from(chunk), <&mut [u8; 4]>::try_from(out))
            else {
                continue;
            };
            let window = |at: usize| -> [u8; 4] {
                let mut bytes = [0; 4];
                bytes.copy_from_slice(&chunk[at..at + 4]);
                bytes
            };
            out[0] = looked_up(at_start(window(0)));
            out[1] = looked_up(at_start(window(3)));
            out[2] = looked_up(at_start(window(6)));
            out[3] = looked_up(at_end(window(8)));
        }
        let done = pixels.len() / 12 * 4;
        let rest = pixels.get(done * 3..).unwrap_or_default();
        for (pixel, out) in rest.chunks_exact(3).zip(out.iter_mut().skip(done)) {
            *out = looked_up(at_end([0, pixel[0], pixel[1], pixel[2]]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_match_opencv_definitions() {
        // cvRound((255 << 12) / i) and cvRound((180 << 12) / (6 i)), in f64.
        for i in 1..256 {
            let s = ((255u32 << 12) as f64 / i as f64).round() as i32;
            let h = ((180u32 << 12) as f64 / (6.0 * i as f64)).round() as i32;
            assert_eq!(SATURATION_DIVISORS[i], s, "{i}");
            assert_eq!(HUE_DIVISORS[i], h, "{i}");
        }
    }

    #[test]
    fn primaries_and_greys() {
        assert_eq!(
            rgb_to_hsv(255, 0, 0),
            Hsv {
                h: 0,
                s: 255,
                v: 255
            }
        );
        assert_eq!(
            rgb_to_hsv(0, 0, 255),
            Hsv {
                h: 120,
                s: 255,
                v: 255
            }
        );
        assert_eq!(
            rgb_to_hsv(255, 255, 0),
            Hsv {
                h: 30,
                s: 255,
                v: 255
            }
        );
        assert_eq!(rgb_to_hsv(0, 0, 0), Hsv { h: 0, s: 0, v: 0 });
        assert_eq!(rgb_to_hsv(200, 200, 200).s, 0);
    }

    #[test]
    fn bgr_order_swaps_red_and_blue() {
        assert_eq!(ChannelOrder::Bgr.split(&[1, 2, 3]), (3, 2, 1));
        assert_eq!(ChannelOrder::Rgb.split(&[1, 2, 3]), (1, 2, 3));
    }

    #[test]
    fn lookup_table_equals_the_direct_filter_over_the_whole_cube() {
        let thresholds = GreenThresholds::default();
        let lut = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
        for colour in 0u32..1 << 24 {
            let (r, g, b) = ((colour >> 16) as u8, (colour >> 8) as u8, colour as u8);
            assert_eq!(
                lut.is_green(r, g, b),
                thresholds.is_green(r, g, b),
                "{r} {g} {b}"
            );
        }
        assert!(GreenLut::build(&thresholds, [0u32; 16]).is_none());
    }

    #[test]
    fn mask_through_the_table_equals_the_direct_mask() {
        // Every colour of the cube, one red value per 256×256 frame (x = blue,
        // y = green), in both byte orders, with a row stride wider than the
        // row.
        let thresholds = GreenThresholds::default();
        let lut = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
        let stride = 256 * 3 + 5;
        let mut frame = std::vec![0u8; stride * 256];
        let (mut direct, mut looked_up) = (std::vec![0u8; 256 * 256], std::vec![0u8; 256 * 256]);
        for r in 0..=255u8 {
            for g in 0..256 {
                for b in 0..256 {
                    frame[g * stride + b * 3..][..3].copy_from_slice(&[r, g as u8, b as u8]);
                }
            }
            // The full width (whole groups of four pixels) and one pixel
            // less (a group's tail of three).
            for width in [256, 255] {
                let image = Image::with_layout(&frame[..], width, 256, 3, stride).unwrap();
                let pixels = width as usize * 256;
                for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                    green_mask(
                        &image,
                        &thresholds,
                        order,
                        &mut Image::new(&mut direct[..pixels], width, 256).unwrap(),
                    )
                    .unwrap();
                    green_mask_lut(
                        &image,
                        &lut,
                        order,
                        &mut Image::new(&mut looked_up[..pixels], width, 256).unwrap(),
                    )
                    .unwrap();
                    assert!(direct == looked_up, "red {r}, width {width}, {order:?}");
                }
            }
        }
    }

    /// Thresholds the field-colour estimate can produce, one with a bound
    /// pair out of order, and the extremes.
    fn varied_thresholds() -> [GreenThresholds; 5] {
        let t = GreenThresholds::from_array;
        [
            GreenThresholds::DEFAULT,
            t([52, 73, 47, 255, 31, 228]),
            t([0, 180, 0, 255, 0, 255]),
            t([60, 60, 200, 200, 255, 255]),
            t([40, 80, 100, 60, 20, 255]),
        ]
    }

    #[test]
    fn hs_table_filter_and_its_lookup_tables_equal_the_direct_filter() {
        let hs = HsTable::build(std::vec![0u16; HS_TABLE_ENTRIES]).unwrap();
        assert!(HsTable::build([0u16; 16]).is_none());
        for thresholds in varied_thresholds() {
            let direct = GreenLut::build(&thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
            let from_hs =
                GreenLut::build_from(&hs, &thresholds, std::vec![0u32; LUT_WORDS]).unwrap();
            assert!(direct.bits == from_hs.bits, "{thresholds:?}");
        }
        // The mask, every colour of the cube as in the test above, both
        // byte orders, a tail of three pixels.
        let stride = 256 * 3 + 5;
        let mut frame = std::vec![0u8; stride * 256];
        let (mut direct, mut looked_up) = (std::vec![0u8; 256 * 256], std::vec![0u8; 256 * 256]);
        for r in (0..=255u8).step_by(3) {
            for g in 0..256 {
                for b in 0..256 {
                    frame[g * stride + b * 3..][..3].copy_from_slice(&[r, g as u8, b as u8]);
                }
            }
            for (k, thresholds) in varied_thresholds().iter().enumerate() {
                let width = if k % 2 == 0 { 256 } else { 255 };
                let image = Image::with_layout(&frame[..], width, 256, 3, stride).unwrap();
                let pixels = width as usize * 256;
                for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
                    let mut mask = Image::new(&mut direct[..pixels], width, 256).unwrap();
                    green_mask(&image, thresholds, order, &mut mask).unwrap();
                    let mut mask = Image::new(&mut looked_up[..pixels], width, 256).unwrap();
                    green_mask_hs(&image, &hs.view(), thresholds, order, &mut mask).unwrap();
                    assert!(direct == looked_up, "red {r}, {thresholds:?}, {order:?}");
                }
            }
        }
    }

    #[test]
    fn thresholds_validate() {
        assert!(GreenThresholds::default().is_valid());
        let inverted = GreenThresholds {
            h_min: 90,
            h_max: 30,
            ..GreenThresholds::default()
        };
        assert!(!inverted.is_valid());
    }
}
