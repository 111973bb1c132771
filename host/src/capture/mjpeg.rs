//! MJPEG frames of USB cameras to RGB8.
//!
//! Many UVC cameras send "abbreviated" JPEG frames without Huffman tables
//! (no DHT segment), relying on the standard tables of the JPEG
//! specification (ITU T.81 annex K.3). A frame without a DHT before its scan
//! gets those tables inserted; then the `image` crate decodes it. A corrupt
//! or truncated frame is an error (a bad frame), never a panic.

use crate::image_file::{rgb_image, ImageFileError, RgbImage};

/// Why an MJPEG frame could not be decoded: a corrupt or truncated frame.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MjpegError {
    /// The frame does not start with a JPEG start-of-image marker.
    #[error("MJPEG frame has no SOI marker")]
    NoSoi,
    /// The frame ends before its first scan.
    #[error("MJPEG frame ends before its scan")]
    Truncated,
    /// A byte where a marker must be is not 0xFF.
    #[error("MJPEG frame: bad marker at byte {0}")]
    BadMarker(usize),
    /// A segment length below 2.
    #[error("MJPEG frame: bad segment length at byte {0}")]
    BadLength(usize),
    /// The JPEG decoder refused it (its message, said once).
    #[error("cannot decode MJPEG frame: {0}")]
    Decode(String),
    /// Decoded pixels that do not make the image's size.
    #[error(transparent)]
    Image(#[from] ImageFileError),
}

/// Decodes one MJPEG frame.
pub fn decode(frame: &[u8]) -> Result<RgbImage, MjpegError> {
    let completed;
    let bytes = match with_standard_tables(frame)? {
        Some(bytes) => {
            completed = bytes;
            &completed[..]
        }
        None => frame,
    };
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
        .map_err(|error| MjpegError::Decode(error.to_string()))?
        .into_rgb8();
    let (width, height) = (image.width(), image.height());
    Ok(rgb_image(image.into_raw(), width, height)?)
}

/// The frame with the standard Huffman tables inserted before its first
/// scan, or `None` when it has its own.
fn with_standard_tables(frame: &[u8]) -> Result<Option<Vec<u8>>, MjpegError> {
    if !frame.starts_with(&[0xFF, 0xD8]) {
        return Err(MjpegError::NoSoi);
    }
    let mut at = 2;
    loop {
        let marker = frame.get(at..at + 4).ok_or(MjpegError::Truncated)?;
        if marker[0] != 0xFF {
            return Err(MjpegError::BadMarker(at));
        }
        match marker[1] {
            0xC4 => return Ok(None),
            0xDA => {
                let mut out = Vec::with_capacity(frame.len() + STANDARD_DHT.len() + 4);
                out.extend_from_slice(&frame[..at]);
                out.extend_from_slice(&[0xFF, 0xC4]);
                out.extend_from_slice(&((STANDARD_DHT.len() + 2) as u16).to_be_bytes());
                out.extend_from_slice(&STANDARD_DHT);
                out.extend_from_slice(&frame[at..]);
                return Ok(Some(out));
            }
            // Fill bytes before a marker.
            0xFF => at += 1,
            _ => {
                let length = u16::from_be_bytes([marker[2], marker[3]]) as usize;
                if length < 2 {
                    return Err(MjpegError::BadLength(at));
                }
                at += 2 + length;
            }
        }
    }
}

/// The body of a DHT segment with the four tables of T.81 annex K.3
/// (luminance DC, chrominance DC, luminance AC, chrominance AC): each is
/// the class/id byte, 16 code-length counts, then the symbols.
const STANDARD_DHT: [u8; 416] = standard_dht();

const DC_LUMINANCE_BITS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];
const DC_CHROMINANCE_BITS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];
const DC_SYMBOLS: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
const AC_LUMINANCE_BITS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7d];
const AC_CHROMINANCE_BITS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];
/// The irregular start of the luminance AC symbols; the rest are the runs
/// `0xN3..=0xNA` (N = 4..8), `0xN2..=0xNA` (N = 9..D), `0xN1..=0xNA` (N = E, F).
const AC_LUMINANCE_HEAD: [u8; 57] = [
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xa1, 0x08, 0x23, 0x42, 0xb1, 0xc1, 0x15, 0x52, 0xd1, 0xf0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0a, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2a, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a,
];
/// The same for chrominance; the runs are `0xN3..=0xNA` (N = 4..7) and
/// `0xN2..=0xNA` (N = 8..F).
const AC_CHROMINANCE_HEAD: [u8; 58] = [
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xa1, 0xb1, 0xc1, 0x09, 0x23, 0x33, 0x52, 0xf0,
    0x15, 0x62, 0x72, 0xd1, 0x0a, 0x16, 0x24, 0x34, 0xe1, 0x25, 0xf1, 0x17, 0x18, 0x19, 0x1a, 0x26,
    0x27, 0x28, 0x29, 0x2a, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a,
];

const fn standard_dht() -> [u8; 416] {
    let mut out = [0u8; 416];
    let mut at = 0;
    // (class/id, bits, head, first low nibble per high nibble 4..=F)
    let tables: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMINANCE_BITS, &DC_SYMBOLS),
        (0x01, &DC_CHROMINANCE_BITS, &DC_SYMBOLS),
        (0x10, &AC_LUMINANCE_BITS, &AC_LUMINANCE_HEAD),
        (0x11, &AC_CHROMINANCE_BITS, &AC_CHROMINANCE_HEAD),
    ];
    let mut t = 0;
    while t < 4 {
        let (class_id, bits, head) = tables[t];
        out[at] = class_id;
        at += 1;
        let mut i = 0;
        while i < 16 {
            out[at] = bits[i];
            at += 1;
            i += 1;
        }
        i = 0;
        while i < head.len() {
            out[at] = head[i];
            at += 1;
            i += 1;
        }
        if class_id >= 0x10 {
            let mut high = 4;
            while high <= 0xF {
                let low_start = match (class_id, high) {
                    (0x10, 4..=8) | (0x11, 4..=7) => 3,
                    (0x10, 0xE..=0xF) => 1,
                    _ => 2,
                };
                let mut low = low_start;
                while low <= 0xA {
                    out[at] = (high << 4 | low) as u8;
                    at += 1;
                    low += 1;
                }
                high += 1;
            }
        }
        t += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A JPEG of a smooth colour pattern, encoded by the `image` crate
    /// (which writes the standard tables).
    fn encoded() -> (Vec<u8>, RgbImage) {
        let (width, height) = (64u32, 48u32);
        let data: Vec<u8> = (0..width * height)
            .flat_map(|i| {
                let (x, y) = (i % width, i / width);
                [(x * 4) as u8, (y * 5) as u8, ((x + y) * 2) as u8]
            })
            .collect();
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
            .encode(&data, width, height, image::ExtendedColorType::Rgb8)
            .unwrap();
        let reference = decode(&jpeg).unwrap();
        (jpeg, reference)
    }

    /// The frame without its DHT segments.
    fn strip_tables(jpeg: &[u8]) -> Vec<u8> {
        let (mut out, mut at) = (jpeg[..2].to_vec(), 2);
        while jpeg[at + 1] != 0xDA {
            let length = u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]) as usize;
            if jpeg[at + 1] != 0xC4 {
                out.extend_from_slice(&jpeg[at..at + 2 + length]);
            }
            at += 2 + length;
        }
        out.extend_from_slice(&jpeg[at..]);
        out
    }

    #[test]
    fn frames_without_huffman_tables_decode_like_complete_ones() {
        let (jpeg, reference) = encoded();
        let abbreviated = strip_tables(&jpeg);
        assert!(abbreviated.len() < jpeg.len());
        let decoded = decode(&abbreviated).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (64, 48));
        assert_eq!(decoded.as_slice(), reference.as_slice());
        // The pattern survives compression.
        let error = decoded.as_slice()[3 * (20 * 64 + 30)] as i32 - 120;
        assert!(error.abs() <= 8, "{error}");
    }

    #[test]
    fn corrupt_frames_are_errors() {
        let (jpeg, _) = encoded();
        for bad in [
            &b""[..],
            b"\xFF\xD8",
            b"not a jpeg",
            &jpeg[..jpeg.len() / 3],
        ] {
            assert!(decode(bad).is_err());
        }
    }
}
