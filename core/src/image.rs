//! The one image view type, generic over its container.
//!
//! `Image<&[u8]>` on the robot, `Image<Vec<u8>>` or `Image<&mut [u32]>` on a
//! laptop: the same code runs on all of them. The layout (width, height,
//! channels, row stride in elements) is validated once in the constructor, so
//! the accessors never panic.

use core::marker::PhantomData;

/// Byte order of the frame's pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ChannelOrder {
    /// Red, green, blue.
    #[default]
    Rgb,
    /// Blue, green, red (OpenCV's default).
    Bgr,
}

impl ChannelOrder {
    /// `(r, g, b)` of a 3-byte pixel.
    #[inline(always)]
    pub(crate) fn split(self, pixel: &[u8]) -> (u8, u8, u8) {
        match (self, pixel) {
            (Self::Rgb, [r, g, b, ..]) => (*r, *g, *b),
            (Self::Bgr, [b, g, r, ..]) => (*r, *g, *b),
            _ => (0, 0, 0),
        }
    }
}

/// Why an image buffer was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ImageError {
    /// Width, height or channel count is zero.
    ZeroSize,
    /// The row stride is shorter than one row (`width · channels` elements).
    StrideTooSmall {
        /// The smallest stride that fits a row, in elements.
        min_stride: usize,
    },
    /// The buffer holds fewer elements than the layout needs.
    BufferTooSmall {
        /// Elements the layout needs.
        needed: usize,
        /// Elements the buffer has.
        actual: usize,
    },
    /// The layout's size does not fit in `usize`.
    SizeOverflow,
}

impl core::fmt::Display for ImageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ZeroSize => write!(f, "image width, height and channels must be non-zero"),
            Self::StrideTooSmall { min_stride } => {
                write!(
                    f,
                    "row stride is shorter than one row ({min_stride} elements)"
                )
            }
            Self::BufferTooSmall { needed, actual } => {
                write!(
                    f,
                    "image buffer holds {actual} elements, layout needs {needed}"
                )
            }
            Self::SizeOverflow => write!(f, "image layout size overflows"),
        }
    }
}

impl core::error::Error for ImageError {}

/// An image view: a container of elements `T` with a validated layout.
///
/// Element `(x, y, c)` lives at index `y · stride + x · channels + c`.
///
/// ```
/// use pitchvision_core::Image;
/// let pixels = [0u8; 4 * 3];
/// let image = Image::new(&pixels[..], 4, 3).unwrap();
/// assert_eq!(image.row(2).len(), 4);
/// assert!(Image::new(&pixels[..], 5, 3).is_err());
/// ```
#[derive(Clone, Debug)]
pub struct Image<C, T = u8> {
    data: C,
    width: u32,
    height: u32,
    channels: u32,
    stride: usize,
    element: PhantomData<T>,
}

impl<C: AsRef<[T]>, T> Image<C, T> {
    /// A tightly packed single-channel image.
    pub fn new(data: C, width: u32, height: u32) -> Result<Self, ImageError> {
        Self::with_layout(data, width, height, 1, width as usize)
    }

    /// An image with `channels` interleaved elements per pixel and rows
    /// `stride` elements apart.
    pub fn with_layout(
        data: C,
        width: u32,
        height: u32,
        channels: u32,
        stride: usize,
    ) -> Result<Self, ImageError> {
        if width == 0 || height == 0 || channels == 0 {
            return Err(ImageError::ZeroSize);
        }
        let row_len = (width as usize)
            .checked_mul(channels as usize)
            .ok_or(ImageError::SizeOverflow)?;
        if stride < row_len {
            return Err(ImageError::StrideTooSmall {
                min_stride: row_len,
            });
        }
        let needed = stride
            .checked_mul(height as usize - 1)
            .and_then(|n| n.checked_add(row_len))
            .ok_or(ImageError::SizeOverflow)?;
        let actual = data.as_ref().len();
        if actual < needed {
            return Err(ImageError::BufferTooSmall { needed, actual });
        }
        Ok(Self {
            data,
            width,
            height,
            channels,
            stride,
            element: PhantomData,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Elements per pixel.
    pub fn channels(&self) -> u32 {
        self.channels
    }

    /// Distance between rows, in elements.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Row `y` (`width · channels` elements); `y` is clamped to the last row.
    pub fn row(&self, y: u32) -> &[T] {
        let start = self.stride * y.min(self.height - 1) as usize;
        let len = self.width as usize * self.channels as usize;
        &self.data.as_ref()[start..start + len]
    }

    /// The element at `(x, y)` of channel 0, or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<&T> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.data
            .as_ref()
            .get(y as usize * self.stride + x as usize * self.channels as usize)
    }

    /// The container back.
    pub fn into_inner(self) -> C {
        self.data
    }

    /// The whole backing slice.
    pub fn as_slice(&self) -> &[T] {
        self.data.as_ref()
    }

    /// A borrowed view with the same layout (an `Image<Vec<u8>>` as the
    /// `Image<&[u8]>` the core's functions take).
    pub fn view(&self) -> Image<&[T], T> {
        Image {
            data: self.data.as_ref(),
            width: self.width,
            height: self.height,
            channels: self.channels,
            stride: self.stride,
            element: PhantomData,
        }
    }

    /// The rows from `y` down, as a view of the same layout; `None` when `y`
    /// is past the last row.
    ///
    /// ```
    /// use pitchvision_core::Image;
    /// let pixels = [0, 1, 2, 3, 4, 5u8];
    /// let image = Image::new(&pixels[..], 2, 3).unwrap();
    /// assert_eq!(image.rows_from(1).unwrap().row(0), &[2, 3]);
    /// assert!(image.rows_from(3).is_none());
    /// ```
    pub fn rows_from(&self, y: u32) -> Option<Image<&[T], T>> {
        self.row_range(y..self.height)
    }

    /// Rows `rows.start..rows.end` as a view of the same layout; `None` when
    /// the range is empty or ends past the last row.
    ///
    /// ```
    /// use pitchvision_core::Image;
    /// let pixels = [0, 1, 2, 3, 4, 5u8];
    /// let image = Image::new(&pixels[..], 2, 3).unwrap();
    /// let middle = image.row_range(1..2).unwrap();
    /// assert_eq!((middle.height(), middle.row(0)), (1, &[2, 3][..]));
    /// assert!(image.row_range(2..4).is_none());
    /// ```
    pub fn row_range(&self, rows: core::ops::Range<u32>) -> Option<Image<&[T], T>> {
        if rows.start >= rows.end || rows.end > self.height {
            return None;
        }
        let y = rows.start;
        if y >= self.height {
            return None;
        }
        let data = self.data.as_ref().get(y as usize * self.stride..)?;
        Image::with_layout(data, self.width, rows.end - y, self.channels, self.stride).ok()
    }
}

impl<C: AsRef<[T]> + AsMut<[T]>, T> Image<C, T> {
    /// The whole backing slice, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        self.data.as_mut()
    }

    /// Row `y`, mutable; `y` is clamped to the last row.
    pub fn row_mut(&mut self, y: u32) -> &mut [T] {
        let start = self.stride * y.min(self.height - 1) as usize;
        let len = self.width as usize * self.channels as usize;
        &mut self.data.as_mut()[start..start + len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_validated_once() {
        let buffer = [0u16; 10];
        assert_eq!(
            Image::new(&buffer[..], 0, 1).unwrap_err(),
            ImageError::ZeroSize
        );
        assert_eq!(
            Image::with_layout(&buffer[..], 4, 2, 1, 3).unwrap_err(),
            ImageError::StrideTooSmall { min_stride: 4 }
        );
        assert_eq!(
            Image::with_layout(&buffer[..], 4, 2, 1, 7).unwrap_err(),
            ImageError::BufferTooSmall {
                needed: 11,
                actual: 10
            }
        );
        let image = Image::with_layout(&buffer[..], 4, 2, 1, 6).unwrap();
        assert_eq!(image.row(1).len(), 4);
        assert_eq!(image.get(4, 0), None);
        assert_eq!(
            Image::with_layout(&buffer[..], 1, 3, 1, usize::MAX).unwrap_err(),
            ImageError::SizeOverflow
        );
    }

    #[test]
    fn rows_respect_stride_and_channels() {
        let mut buffer = [0u8; 2 * 8];
        let mut image = Image::with_layout(&mut buffer[..], 2, 2, 3, 8).unwrap();
        image.row_mut(1).copy_from_slice(&[1, 2, 3, 4, 5, 6]);
        assert_eq!(image.row(1), &[1, 2, 3, 4, 5, 6]);
        assert_eq!(image.get(1, 1), Some(&4));
        assert_eq!(image.row(0), &[0; 6]);
    }
}
