//! Image files: PNG or JPEG in, interleaved RGB8 out ([`RgbImage`]); PNG
//! writers for the debug stages.

use std::path::{Path, PathBuf};

use pitchvision_core::{Image, ImageError};

/// An RGB8 image on the heap, rows packed (`stride = 3 · width`): the
/// core's image type on a `Vec`.
pub type RgbImage = Image<Vec<u8>, u8>;

/// Why an image could not be read, made or written. A decoder's or
/// encoder's own message is kept as text: it already names its cause, so
/// the chain says it once.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageFileError {
    /// The file could not be opened or read.
    #[error("cannot read frame {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are no PNG or JPEG the decoder reads.
    #[error("cannot decode frame {}: {message}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// Pixel bytes that do not make an image of the size.
    #[error("{kind} image of {width}×{height} needs {expected} bytes, not {got}")]
    Size {
        /// `an RGB` or `a grey`.
        kind: &'static str,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Bytes the size needs.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// A size the core's image type cannot hold.
    #[error("image layout: {0}")]
    Layout(#[from] ImageError),
    /// The file could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The encoder's or the system's message.
        message: String,
    },
}

fn size_error(
    kind: &'static str,
    width: u32,
    height: u32,
    per_pixel: usize,
    got: usize,
) -> ImageFileError {
    ImageFileError::Size {
        kind,
        width,
        height,
        expected: per_pixel * width as usize * height as usize,
        got,
    }
}

/// `r, g, b` per pixel, row-major, as an [`RgbImage`]; an error if `data`
/// is not `3 · width · height` bytes.
pub fn rgb_image(data: Vec<u8>, width: u32, height: u32) -> Result<RgbImage, ImageFileError> {
    if data.len() != 3 * width as usize * height as usize {
        return Err(size_error("an RGB", width, height, 3, data.len()));
    }
    Ok(Image::with_layout(
        data,
        width,
        height,
        3,
        width as usize * 3,
    )?)
}

/// Reads a PNG or JPEG file (grey, RGBA and 16-bit images are converted).
pub fn load_rgb(path: &Path) -> Result<RgbImage, ImageFileError> {
    let bytes = std::fs::read(path).map_err(|source| ImageFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    decode_rgb(path, &bytes)
}

/// Decodes the bytes of a PNG or JPEG file read from `path` (the name in
/// errors; the format is the bytes' or else the name's), as [`load_rgb`]
/// does.
pub fn decode_rgb(path: &Path, bytes: &[u8]) -> Result<RgbImage, ImageFileError> {
    let decode = |message: String| ImageFileError::Decode {
        path: path.to_owned(),
        message,
    };
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes));
    // The name's format where the bytes say none (a PNG whose signature is
    // broken is decoded as a PNG, and its decoder says what is wrong).
    if let Ok(format) = image::ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let image = reader
        .with_guessed_format()
        .map_err(|error| decode(error.to_string()))?
        .decode()
        .map_err(|error| decode(error.to_string()))?
        .into_rgb8();
    let (width, height) = (image.width(), image.height());
    rgb_image(image.into_raw(), width, height)
}

fn write_error(path: &Path, error: image::ImageError) -> ImageFileError {
    ImageFileError::Write {
        path: path.to_owned(),
        message: error.to_string(),
    }
}

/// Writes a single-channel 8-bit PNG.
pub fn save_grey(
    path: &Path,
    width: u32,
    height: u32,
    data: Vec<u8>,
) -> Result<(), ImageFileError> {
    let got = data.len();
    let image = image::GrayImage::from_raw(width, height, data)
        .ok_or_else(|| size_error("a grey", width, height, 1, got))?;
    image.save(path).map_err(|e| write_error(path, e))
}

/// Writes an [`RgbImage`] as a PNG.
pub fn save_rgb_image(path: &Path, image: &RgbImage) -> Result<(), ImageFileError> {
    save_rgb(
        path,
        image.width(),
        image.height(),
        image.as_slice().to_vec(),
    )
}

/// Writes an RGB8 PNG.
pub fn save_rgb(path: &Path, width: u32, height: u32, data: Vec<u8>) -> Result<(), ImageFileError> {
    let got = data.len();
    let image = image::RgbImage::from_raw(width, height, data)
        .ok_or_else(|| size_error("an RGB", width, height, 3, got))?;
    image.save(path).map_err(|e| write_error(path, e))
}
