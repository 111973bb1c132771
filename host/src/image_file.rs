//! Frame files: PNG or JPEG in, interleaved RGB8 out; PNG writers for the
//! debug stages.

use std::path::Path;

use anyhow::Context;

/// An RGB8 frame, rows packed (`stride = 3 · width`).
pub struct RgbFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `r, g, b` per pixel, row-major.
    pub data: Vec<u8>,
}

impl RgbFrame {
    /// Reads a PNG or JPEG file (grey, RGBA and 16-bit images are converted).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let image = image::ImageReader::open(path)
            .with_context(|| format!("cannot open frame {}", path.display()))?
            .with_guessed_format()
            .with_context(|| format!("cannot read frame {}", path.display()))?
            .decode()
            .with_context(|| format!("cannot decode frame {}", path.display()))?
            .into_rgb8();
        Ok(Self {
            width: image.width(),
            height: image.height(),
            data: image.into_raw(),
        })
    }

    /// The frame as a core image view.
    pub fn view(&self) -> anyhow::Result<pitchvision_core::Image<&[u8], u8>> {
        Ok(pitchvision_core::Image::with_layout(
            &self.data[..],
            self.width,
            self.height,
            3,
            self.width as usize * 3,
        )?)
    }
}

/// Writes a single-channel 8-bit PNG.
pub fn save_grey(path: &Path, width: u32, height: u32, data: Vec<u8>) -> anyhow::Result<()> {
    let image = image::GrayImage::from_raw(width, height, data).context("grey image size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes an RGB8 PNG.
pub fn save_rgb(path: &Path, width: u32, height: u32, data: Vec<u8>) -> anyhow::Result<()> {
    let image = image::RgbImage::from_raw(width, height, data).context("RGB image size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}
