//! Camera pixel formats to interleaved RGB8, the form every other stage reads.
//!
//! The capture backends hand over what the sensor or the USB camera sends:
//!
//! - `Rgb8`, `Bgr8`: copied (channels swapped for BGR);
//! - `Mono8`: the grey value in all three channels;
//! - `Yuyv` (YUV 4:2:2, `Y0 U Y1 V`): ITU-R BT.601 "video range" (Y 16–235),
//!   the convention of UVC webcams, in the 20-bit fixed point that OpenCV's
//!   `COLOR_YUV2RGB_YUYV` uses, so the output is bit-identical to it;
//! - `Bayer(pattern)` (GenICam `BayerRG8`, `BayerGR8`, `BayerGB8`, `BayerBG8`,
//!   the Blackfly's raw output): bilinear demosaicing on the 3×3
//!   neighbourhood with round-half-up averages; the outermost rows and
//!   columns copy their inner neighbours. This is OpenCV's bilinear
//!   `cvtColor` Bayer path, bit-identical to it. Note the names: GenICam names
//!   the first two pixels of the first row (`BayerRG8`: R at (0, 0)), OpenCV
//!   names the second row's (the same sensor is OpenCV's `COLOR_BayerBG2RGB`).
//!
//! The input is an [`Image`] view whose channel count is the format's bytes
//! per pixel (2 for YUYV, whose channel pairs are `Y U` and `Y V`), so rows may
//! carry padding. Nothing allocates; a size that does not fit is an error.

use crate::image::Image;

/// Where the red site sits in the sensor's 2×2 colour filter tile (GenICam
/// naming: the first row's first two sites, then the second row's).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BayerPattern {
    /// `R G / G B` (`BayerRG8`).
    Rggb,
    /// `G R / B G` (`BayerGR8`).
    Grbg,
    /// `G B / R G` (`BayerGB8`).
    Gbrg,
    /// `B G / G R` (`BayerBG8`).
    Bggr,
}

impl BayerPattern {
    /// Column and row parity of the red site.
    fn red_site(self) -> (usize, usize) {
        match self {
            Self::Rggb => (0, 0),
            Self::Grbg => (1, 0),
            Self::Gbrg => (0, 1),
            Self::Bggr => (1, 1),
        }
    }
}

/// A raw pixel format a camera delivers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawFormat {
    /// Interleaved `R G B`.
    Rgb8,
    /// Interleaved `B G R`.
    Bgr8,
    /// One grey byte per pixel.
    Mono8,
    /// YUV 4:2:2 as `Y0 U Y1 V` for each pixel pair (BT.601 video range).
    Yuyv,
    /// One byte per pixel behind a Bayer colour filter.
    Bayer(BayerPattern),
}

impl RawFormat {
    /// Bytes per pixel: the channel count of the input view.
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            Self::Rgb8 | Self::Bgr8 => 3,
            Self::Yuyv => 2,
            Self::Mono8 | Self::Bayer(_) => 1,
        }
    }
}

/// Why a raw frame could not be converted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum RawError {
    /// The input view's channel count is not the format's bytes per pixel.
    WrongChannels {
        /// What the format needs.
        expected: u32,
        /// What the view has.
        actual: u32,
    },
    /// The output is not an RGB8 image of the input's size.
    OutputMismatch {
        /// Width and height it must have (3 channels).
        width: u32,
        /// See `width`.
        height: u32,
    },
    /// YUYV needs an even width (pixels come in pairs).
    OddWidth {
        /// The width given.
        width: u32,
    },
    /// Demosaicing needs at least 3×3 pixels.
    TooSmall {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
    },
}

impl core::fmt::Display for RawError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::WrongChannels { expected, actual } => write!(
                f,
                "raw view has {actual} bytes per pixel, the format has {expected}"
            ),
            Self::OutputMismatch { width, height } => {
                write!(f, "output must be a {width}×{height} RGB8 image")
            }
            Self::OddWidth { width } => write!(f, "YUYV width {width} is odd"),
            Self::TooSmall { width, height } => {
                write!(
                    f,
                    "{width}×{height} is too small to demosaic (3×3 at least)"
                )
            }
        }
    }
}

impl core::error::Error for RawError {}

/// Converts a raw frame to RGB8.
///
/// ```
/// use pitchvision_core::pixel_format::{to_rgb, RawFormat};
/// use pitchvision_core::Image;
/// // Two pixels of YUYV: black (Y 16) and white (Y 235), no colour.
/// let yuyv = [16u8, 128, 235, 128];
/// let raw = Image::with_layout(&yuyv[..], 2, 1, 2, 4).unwrap();
/// let mut rgb = Image::with_layout([0u8; 6], 2, 1, 3, 6).unwrap();
/// to_rgb(RawFormat::Yuyv, &raw, &mut rgb).unwrap();
/// assert_eq!(rgb.as_slice(), &[0, 0, 0, 255, 255, 255]);
/// ```
pub fn to_rgb<I, O>(
    format: RawFormat,
    raw: &Image<I, u8>,
    rgb: &mut Image<O, u8>,
) -> Result<(), RawError>
where
    I: AsRef<[u8]>,
    O: AsRef<[u8]> + AsMut<[u8]>,
{
    let (width, height) = (raw.width(), raw.height());
    if raw.channels() != format.bytes_per_pixel() {
        return Err(RawError::WrongChannels {
            expected: format.bytes_per_pixel(),
            actual: raw.channels(),
        });
    }
    if (rgb.width(), rgb.height(), rgb.channels()) != (width, height, 3) {
        return Err(RawError::OutputMismatch { width, height });
    }
    match format {
        RawFormat::Rgb8 => {
            for y in 0..height {
                rgb.row_mut(y).copy_from_slice(raw.row(y));
            }
        }
        RawFormat::Bgr8 => {
            for y in 0..height {
                for (out, bgr) in rgb
                    .row_mut(y)
                    .chunks_exact_mut(3)
                    .zip(raw.row(y).chunks_exact(3))
                {
                    out.copy_from_slice(&[bgr[2], bgr[1], bgr[0]]);
                }
            }
        }
        RawFormat::Mono8 => {
            for y in 0..height {
                for (out, &grey) in rgb.row_mut(y).chunks_exact_mut(3).zip(raw.row(y)) {
                    out.copy_from_slice(&[grey; 3]);
                }
            }
        }
        RawFormat::Yuyv => {
            if width % 2 != 0 {
                return Err(RawError::OddWidth { width });
            }
            for y in 0..height {
                for (out, yuyv) in rgb
                    .row_mut(y)
                    .chunks_exact_mut(6)
                    .zip(raw.row(y).chunks_exact(4))
                {
                    let (u, v) = (yuyv[1], yuyv[3]);
                    out[..3].copy_from_slice(&bt601_video_to_rgb(yuyv[0], u, v));
                    out[3..].copy_from_slice(&bt601_video_to_rgb(yuyv[2], u, v));
                }
            }
        }
        RawFormat::Bayer(pattern) => demosaic_bilinear(pattern, raw, rgb)?,
    }
    Ok(())
}

/// OpenCV's fixed point for BT.601 video range (20 fractional bits):
/// 1.164, 2.018, −0.391, −0.813, 1.596.
const YUV_SHIFT: u32 = 20;
const YUV_CY: i32 = 1_220_542;
const YUV_CUB: i32 = 2_116_026;
const YUV_CUG: i32 = -409_993;
const YUV_CVG: i32 = -852_492;
const YUV_CVR: i32 = 1_673_527;

fn bt601_video_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let luma = (i32::from(y) - 16).max(0) * YUV_CY + (1 << (YUV_SHIFT - 1));
    let (u, v) = (i32::from(u) - 128, i32::from(v) - 128);
    let channel = |value: i32| (value >> YUV_SHIFT).clamp(0, 255) as u8;
    [
        channel(luma + YUV_CVR * v),
        channel(luma + YUV_CVG * v + YUV_CUG * u),
        channel(luma + YUV_CUB * u),
    ]
}

fn demosaic_bilinear<I, O>(
    pattern: BayerPattern,
    raw: &Image<I, u8>,
    rgb: &mut Image<O, u8>,
) -> Result<(), RawError>
where
    I: AsRef<[u8]>,
    O: AsRef<[u8]> + AsMut<[u8]>,
{
    let (width, height) = (raw.width(), raw.height());
    if width < 3 || height < 3 {
        return Err(RawError::TooSmall { width, height });
    }
    let (red_x, red_y) = pattern.red_site();
    let w = width as usize;
    for y in 1..height - 1 {
        let (above, here, below) = (raw.row(y - 1), raw.row(y), raw.row(y + 1));
        // Channel index (0 red, 2 blue) of this row's non-green sites.
        let row_colour = if y as usize % 2 == red_y { 0 } else { 2 };
        let out = rgb.row_mut(y);
        for x in 1..w - 1 {
            let at = |row: &[u8], dx: usize| u16::from(row[x + dx - 1]);
            let mut pixel = [0u8; 3];
            if (x % 2 == red_x) == (row_colour == 0) {
                // A red or blue site: green from the cross, the other from the corners.
                let cross = at(above, 1) + at(below, 1) + at(here, 0) + at(here, 2);
                let corners = at(above, 0) + at(above, 2) + at(below, 0) + at(below, 2);
                pixel[row_colour] = here[x];
                pixel[1] = ((cross + 2) >> 2) as u8;
                pixel[2 - row_colour] = ((corners + 2) >> 2) as u8;
            } else {
                // A green site: the row's colour left and right, the other above and below.
                pixel[1] = here[x];
                pixel[row_colour] = ((at(here, 0) + at(here, 2) + 1) >> 1) as u8;
                pixel[2 - row_colour] = ((at(above, 1) + at(below, 1) + 1) >> 1) as u8;
            }
            out[3 * x..3 * x + 3].copy_from_slice(&pixel);
        }
        out.copy_within(3..6, 0);
        out.copy_within(3 * (w - 2)..3 * (w - 1), 3 * (w - 1));
    }
    copy_row(rgb, 1, 0);
    copy_row(rgb, height - 2, height - 1);
    Ok(())
}

fn copy_row<O: AsRef<[u8]> + AsMut<[u8]>>(image: &mut Image<O, u8>, from: u32, to: u32) {
    let (start, length, stride) = (
        from as usize * image.stride(),
        image.width() as usize * 3,
        image.stride(),
    );
    let target = to as usize * stride;
    image
        .as_mut_slice()
        .copy_within(start..start + length, target);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn convert(format: RawFormat, raw: &[u8], width: u32, height: u32) -> [u8; 3 * 16] {
        let view = Image::with_layout(
            raw,
            width,
            height,
            format.bytes_per_pixel(),
            (width * format.bytes_per_pixel()) as usize,
        )
        .unwrap();
        let mut out = [0u8; 3 * 16];
        let mut rgb = Image::with_layout(
            &mut out[..3 * (width * height) as usize],
            width,
            height,
            3,
            3 * width as usize,
        )
        .unwrap();
        to_rgb(format, &view, &mut rgb).unwrap();
        out
    }

    #[test]
    fn flat_colour_survives_every_pattern() {
        // A uniform scene (R 200, G 100, B 50) behind each filter layout
        // demosaics to itself everywhere, borders included.
        for pattern in [
            BayerPattern::Rggb,
            BayerPattern::Grbg,
            BayerPattern::Gbrg,
            BayerPattern::Bggr,
        ] {
            let (red_x, red_y) = pattern.red_site();
            let mut raw = [0u8; 16];
            for (i, value) in raw.iter_mut().enumerate() {
                let (x, y) = (i % 4, i / 4);
                *value = match (x % 2 == red_x, y % 2 == red_y) {
                    (true, true) => 200,
                    (false, false) => 50,
                    _ => 100,
                };
            }
            let out = convert(RawFormat::Bayer(pattern), &raw, 4, 4);
            for pixel in out.chunks_exact(3) {
                assert_eq!(pixel, [200, 100, 50], "{pattern:?}");
            }
        }
    }

    #[test]
    fn copies_swaps_and_greys() {
        let rgb = [1, 2, 3, 4, 5, 6];
        assert_eq!(convert(RawFormat::Rgb8, &rgb, 2, 1)[..6], rgb);
        assert_eq!(
            convert(RawFormat::Bgr8, &rgb, 2, 1)[..6],
            [3, 2, 1, 6, 5, 4]
        );
        assert_eq!(
            convert(RawFormat::Mono8, &[7, 9], 2, 1)[..6],
            [7, 7, 7, 9, 9, 9]
        );
    }

    #[test]
    fn yuyv_primaries() {
        // BT.601 video range: Y 81, U 90, V 240 is red (255, 0, 0) within rounding.
        let out = convert(RawFormat::Yuyv, &[81, 90, 81, 240], 2, 1);
        assert!(
            out[0] >= 254 && out[1] <= 1 && out[2] <= 1,
            "{:?}",
            &out[..3]
        );
    }

    #[test]
    fn sizes_that_do_not_fit_are_errors() {
        let raw = [0u8; 16];
        let mut out = [0u8; 48];
        let view = Image::with_layout(&raw[..], 3, 2, 2, 6).unwrap();
        let mut rgb = Image::with_layout(&mut out[..18], 3, 2, 3, 9).unwrap();
        assert_eq!(
            to_rgb(RawFormat::Yuyv, &view, &mut rgb),
            Err(RawError::OddWidth { width: 3 })
        );
        assert_eq!(
            to_rgb(RawFormat::Mono8, &view, &mut rgb),
            Err(RawError::WrongChannels {
                expected: 1,
                actual: 2
            })
        );
        let mono = Image::with_layout(&raw[..], 2, 2, 1, 2).unwrap();
        let mut small = Image::with_layout(&mut out[..12], 2, 2, 3, 6).unwrap();
        assert_eq!(
            to_rgb(RawFormat::Bayer(BayerPattern::Rggb), &mono, &mut small),
            Err(RawError::TooSmall {
                width: 2,
                height: 2
            })
        );
        let mut wrong = Image::with_layout(&mut out[..], 4, 4, 3, 12).unwrap();
        assert_eq!(
            to_rgb(RawFormat::Mono8, &mono, &mut wrong),
            Err(RawError::OutputMismatch {
                width: 2,
                height: 2
            })
        );
    }
}
