//! Image files: PNG or JPEG in, interleaved RGB8 out ([`RgbImage`]); PNG
//! writers for the debug stages.

use std::path::Path;

use anyhow::Context;
use pitchvision_core::Image;

/// An RGB8 image on the heap, rows packed (`stride = 3 · width`): the
/// core's image type on a `Vec`.
pub type RgbImage = Image<Vec<u8>, u8>;

/// `r, g, b` per pixel, row-major, as an [`RgbImage`]; an error if `data`
/// is not `3 · width · height` bytes.
pub fn rgb_image(data: Vec<u8>, width: u32, height: u32) -> anyhow::Result<RgbImage> {
    let expected = 3 * width as usize * height as usize;
    anyhow::ensure!(
        data.len() == expected,
        "an RGB image of {width}×{height} needs {expected} bytes, not {}",
        data.len()
    );
    Ok(Image::with_layout(
        data,
        width,
        height,
        3,
        width as usize * 3,
    )?)
}

/// Reads a PNG or JPEG file (grey, RGBA and 16-bit images are converted).
pub fn load_rgb(path: &Path) -> anyhow::Result<RgbImage> {
    let image = image::ImageReader::open(path)
        .with_context(|| format!("cannot open frame {}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read frame {}", path.display()))?
        .decode()
        .with_context(|| format!("cannot decode frame {}", path.display()))?
        .into_rgb8();
    let (width, height) = (image.width(), image.height());
    rgb_image(image.into_raw(), width, height).with_context(|| format!("frame {}", path.display()))
}

/// Writes a single-channel 8-bit PNG.
pub fn save_grey(path: &Path, width: u32, height: u32, data: Vec<u8>) -> anyhow::Result<()> {
    let image = image::GrayImage::from_raw(width, height, data).context("grey image size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes an [`RgbImage`] as a PNG.
pub fn save_rgb_image(path: &Path, image: &RgbImage) -> anyhow::Result<()> {
    save_rgb(
        path,
        image.width(),
        image.height(),
        image.as_slice().to_vec(),
    )
}

/// Writes an RGB8 PNG.
pub fn save_rgb(path: &Path, width: u32, height: u32, data: Vec<u8>) -> anyhow::Result<()> {
    let image = image::RgbImage::from_raw(width, height, data).context("RGB image size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}
