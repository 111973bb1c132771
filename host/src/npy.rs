//! NumPy `.npy` files of `float32` maps (height × width, C order), written
//! by `ndarray-npy` (format version 1.0, little-endian `<f4`), the format
//! `numpy.load` and the training code read.

use std::path::{Path, PathBuf};

use ndarray::ArrayView2;

/// Why a `.npy` file could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NpyError {
    /// The values do not fill the array's shape.
    #[error("npy: {values} values for a {width}×{height} array")]
    Shape {
        /// Values given.
        values: usize,
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The file could not be written. The writer's message is kept as
    /// text: it already holds its cause, so the chain says it once.
    #[error("cannot write {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's message.
        message: String,
    },
}

/// Writes a `height × width` float32 array to `path`.
pub fn write_f32(path: &Path, width: usize, height: usize, values: &[f32]) -> Result<(), NpyError> {
    let array = ArrayView2::from_shape((height, width), values).map_err(|_| NpyError::Shape {
        values: values.len(),
        width,
        height,
    })?;
    ndarray_npy::write_npy(path, &array).map_err(|error| NpyError::Write {
        path: path.to_owned(),
        message: error.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_follows_the_npy_spec() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npy");
        write_f32(&path, 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, f32::NAN]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        // The format's own layout: magic, version 1.0, a header padded so
        // the data starts on a multiple of 64 bytes, then the values.
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        for part in [
            "'descr': '<f4'",
            "'fortran_order': False",
            "'shape': (2, 3)",
        ] {
            assert!(header.contains(part), "{header}");
        }
        assert!(header.ends_with('\n'));
        let data = &bytes[10 + header_len..];
        assert_eq!(data.len(), 24);
        assert_eq!(f32::from_le_bytes(data[4..8].try_into().unwrap()), 2.0);
        assert!(f32::from_le_bytes(data[20..24].try_into().unwrap()).is_nan());
        let error = write_f32(&path, 2, 2, &[0.0]).unwrap_err();
        assert!(
            format!("{error:#}").contains("1 values for a 2×2"),
            "{error:#}"
        );
    }
}
