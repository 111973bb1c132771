//! NumPy `.npy` files (format version 1.0): little-endian `float32`, C order.
//! The header is `{'descr': '<f4', 'fortran_order': False, 'shape': (h, w), }`,
//! padded with spaces to a multiple of 64 bytes and ended by a newline.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

/// Encodes a `height × width` float32 array.
pub fn encode_f32(width: usize, height: usize, values: &[f32]) -> anyhow::Result<Vec<u8>> {
    anyhow::ensure!(
        values.len() == width * height,
        "npy: {} values for a {width}×{height} array",
        values.len()
    );
    let mut header =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    // magic (6) + version (2) + header length (2) + header + '\n' ≡ 0 mod 64
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + values.len() * 4);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for value in values {
        bytes.extend_from_slice(&value.to_le_bytes());
    }
    Ok(bytes)
}

/// Writes a `height × width` float32 array to `path`.
pub fn write_f32(path: &Path, width: usize, height: usize, values: &[f32]) -> anyhow::Result<()> {
    let bytes = encode_f32(width, height, values)?;
    let mut file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(&bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_follows_the_npy_spec() {
        let bytes = encode_f32(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, f32::NAN]).unwrap();
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"));
        assert!(header.ends_with('\n'));
        let data = &bytes[10 + header_len..];
        assert_eq!(data.len(), 24);
        assert_eq!(f32::from_le_bytes(data[4..8].try_into().unwrap()), 2.0);
        assert!(f32::from_le_bytes(data[20..24].try_into().unwrap()).is_nan());
        assert!(encode_f32(2, 2, &[0.0]).is_err());
    }
}
