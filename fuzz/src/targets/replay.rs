//! The replay frame reader (`run --source dir:…`): an image file's bytes
//! (PNG or JPEG, any content) and its sidecar JSON (any text, or none).
//!
//! Input: the sidecar's length (two bytes, little-endian; `0xFFFF`: no
//! sidecar), the sidecar's bytes, then the image file's bytes.
//!
//! Oracles:
//! - an error says each cause once;
//! - a frame it delivers has the size the image's header gives, three
//!   bytes a pixel, and a finite time.

use std::io::Cursor;
use std::path::Path;

use pitchvision_host::capture::source::replay_frame;

use crate::bytes::Bytes;
use crate::clauses::said_once;
use crate::{check, Violation};

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let mut bytes = Bytes::new(data);
    let len = usize::from(bytes.u16());
    let rest = bytes.rest();
    let (sidecar, image) = if len == usize::from(u16::MAX) {
        (None, rest)
    } else {
        let (text, image) = rest.split_at(len.min(rest.len()));
        (Some(String::from_utf8_lossy(text).into_owned()), image)
    };
    let frame = match replay_frame(Path::new("fuzz.png"), 7, image, sidecar.as_deref()) {
        Ok(frame) => frame,
        Err(error) => return said_once(&error),
    };
    let header = image::ImageReader::new(Cursor::new(image))
        .with_guessed_format()
        .ok()
        .and_then(|reader| reader.into_dimensions().ok());
    let size = (frame.rgb.width(), frame.rgb.height());
    check(header == Some(size), || {
        format!("frame of {size:?}, the image's header says {header:?}")
    })?;
    let pixels = frame.rgb.as_slice().len();
    check(pixels == 3 * size.0 as usize * size.1 as usize, || {
        format!("{pixels} bytes for {size:?}")
    })?;
    check(frame.timestamp_s.is_finite(), || {
        format!("time {}", frame.timestamp_s)
    })
}
