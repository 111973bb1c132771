//! The pixel-format decoders (RGB, BGR, mono, YUYV, the four Bayer
//! patterns) on arbitrary raw frames, row strides and output views.
//!
//! Input: a format byte, width and height bytes (0 to 63 × 0 to 47), a
//! stride padding byte (bytes after each row), a flags byte (an output of
//! the wrong size or channel count), then the raw bytes (repeated to fill
//! the frame).
//!
//! Oracles:
//! - no allocation;
//! - a raw view or an output view that does not fit is refused, never read
//!   or written out of bounds, and so is a Bayer mosaic smaller than 3×3
//!   or YUYV of an odd width; anything else is decoded;
//! - RGB is copied, BGR has its channels swapped, mono gives three equal
//!   channels, each pixel against its one-line definition.

use pitchvision_core::pixel_format::{to_rgb, BayerPattern, RawFormat};
use pitchvision_core::Image;

use crate::alloc_count::allocations_in;
use crate::bytes::Bytes;
use crate::{check, Violation};

const FORMATS: [RawFormat; 8] = [
    RawFormat::Rgb8,
    RawFormat::Bgr8,
    RawFormat::Mono8,
    RawFormat::Yuyv,
    RawFormat::Bayer(BayerPattern::Rggb),
    RawFormat::Bayer(BayerPattern::Grbg),
    RawFormat::Bayer(BayerPattern::Gbrg),
    RawFormat::Bayer(BayerPattern::Bggr),
];

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let mut bytes = Bytes::new(data);
    let format = FORMATS[usize::from(bytes.byte()) % FORMATS.len()];
    let width = u32::from(bytes.byte() % 64);
    let height = u32::from(bytes.byte() % 48);
    let padding = usize::from(bytes.byte() % 8);
    let flags = bytes.byte();
    let channels = format.bytes_per_pixel();
    let stride = (width * channels) as usize + padding;
    let len = stride * height as usize;
    let rest = bytes.rest();
    let raw_bytes: Vec<u8> = if rest.is_empty() {
        vec![0; len]
    } else {
        rest.iter().copied().cycle().take(len).collect()
    };
    let Ok(raw) = Image::with_layout(&raw_bytes[..], width, height, channels, stride) else {
        return Ok(());
    };
    let (out_width, out_channels) = match flags % 4 {
        1 => (width + 1, 3),
        2 => (width, 4),
        _ => (width, 3),
    };
    let mut rgb_bytes = vec![0u8; (out_width * out_channels * height) as usize];
    let Ok(mut rgb) = Image::with_layout(
        &mut rgb_bytes[..],
        out_width,
        height,
        out_channels,
        (out_width * out_channels) as usize,
    ) else {
        return Ok(());
    };
    let (result, allocated) = allocations_in(|| to_rgb(format, &raw, &mut rgb))?;
    check(allocated == 0, || {
        format!("{format:?}: allocated {allocated} times")
    })?;
    let fits = out_width == width && out_channels == 3;
    // What each format needs besides a fitting output: a Bayer mosaic at
    // least 3×3 pixels (the demosaicing window), YUYV whole pixel pairs.
    let decodable = match format {
        RawFormat::Bayer(_) => width >= 3 && height >= 3,
        RawFormat::Yuyv => width % 2 == 0,
        _ => true,
    };
    check(result.is_ok() == (fits && decodable), || {
        format!("{format:?}: {width}×{height} into {out_width}×{height}×{out_channels}: {result:?}")
    })?;
    if result.is_err() {
        return Ok(());
    }
    for y in 0..height {
        let (input, output) = (raw.row(y), rgb.row(y));
        for x in 0..width as usize {
            let out = &output[3 * x..3 * x + 3];
            let expected = match format {
                RawFormat::Rgb8 => [input[3 * x], input[3 * x + 1], input[3 * x + 2]],
                RawFormat::Bgr8 => [input[3 * x + 2], input[3 * x + 1], input[3 * x]],
                RawFormat::Mono8 => [input[x]; 3],
                _ => continue,
            };
            check(out == expected, || {
                format!("{format:?} pixel ({x}, {y}): {out:?}, expected {expected:?}")
            })?;
        }
    }
    Ok(())
}
