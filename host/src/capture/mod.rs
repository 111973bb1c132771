//! Where frames come from: the [`FrameSource`] trait ([`source`]), its
//! backends, the live wrapper ([`live`]) and the `--source` string that
//! picks one.
//!
//! | `--source`            | backend                         | cargo feature |
//! |-----------------------|---------------------------------|---------------|
//! | `dir:PATH` or a path  | replay ([`ReplaySource`])        | always        |
//! | `v4l2:/dev/videoN`    | USB/V4L2, mmap streaming         | `v4l2`        |
//! | `aravis:CAMERA_ID`    | GigE Vision / USB3 Vision        | `aravis`      |
//!
//! Live backends convert what the camera sends with the core's
//! [`pitchvision_core::pixel_format`] conversions (MJPEG is decoded here, in
//! [`mjpeg`]) and run behind [`LiveSource`] (latest-frame policy,
//! reconnection). Their settings come from the `[capture]` table of the
//! `--config` file ([`CaptureSettings`]).
//!
//! Frame timestamps are host wall-clock seconds since the UNIX epoch, the
//! clock the UDP pose stream must use as well.

#[cfg(feature = "aravis")]
pub mod aravis;
pub mod live;
pub mod mjpeg;
pub mod settings;
pub mod source;
#[cfg(feature = "v4l2")]
pub mod v4l2;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use pitchvision_core::pixel_format::{to_rgb, RawFormat};
use pitchvision_core::Image;
pub use settings::{CaptureSettings, SettingsError};

use crate::image_file::{rgb_image, RgbImage};
pub use live::{LiveSource, Opener};
pub use source::{Frame, FrameSource, ReplaySource, SourceError, SourceStats};

/// Opens the frame source a `--source` string names.
pub fn open_source(
    spec: &str,
    settings: &CaptureSettings,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<Box<dyn FrameSource>> {
    let opener = match spec.split_once(':') {
        Some(("dir", path)) => return Ok(Box::new(ReplaySource::open(&PathBuf::from(path))?)),
        Some(("v4l2", device)) => v4l2_opener(device, settings),
        Some(("aravis", id)) => aravis_opener(id, settings),
        Some((kind, _)) if !kind.contains('/') && !kind.contains('.') && kind.len() > 1 => {
            anyhow::bail!("--source {spec}: unknown source kind {kind:?} (dir:, v4l2:, aravis:)")
        }
        _ => return Ok(Box::new(ReplaySource::open(&PathBuf::from(spec))?)),
    }
    .with_context(|| format!("--source {spec}"))?;
    let max_retry = Duration::from_secs_f64(settings.reconnect_max_s);
    Ok(Box::new(LiveSource::start(spec, opener, max_retry, stop)?))
}

/// The error for a backend this build left out.
#[cfg(not(all(feature = "v4l2", feature = "aravis")))]
fn unbuilt(backend: &str, feature: &str, packages: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "this build has no {backend} backend; build with `--features {feature}` \
         (scripts/setup --live installs {packages} for it)"
    )
}

#[cfg(feature = "v4l2")]
fn v4l2_opener(device: &str, settings: &CaptureSettings) -> anyhow::Result<Opener> {
    let (device, settings) = (device.to_owned(), settings.clone());
    Ok(Box::new(move || {
        Ok(Box::new(v4l2::V4l2Source::open(&device, &settings)?) as Box<dyn FrameSource>)
    }))
}

#[cfg(not(feature = "v4l2"))]
fn v4l2_opener(_: &str, _: &CaptureSettings) -> anyhow::Result<Opener> {
    Err(unbuilt("V4L2", "v4l2", "libclang-dev"))
}

#[cfg(feature = "aravis")]
fn aravis_opener(id: &str, settings: &CaptureSettings) -> anyhow::Result<Opener> {
    let (id, settings) = (id.to_owned(), settings.clone());
    Ok(Box::new(move || {
        Ok(Box::new(aravis::AravisSource::open(&id, &settings)?) as Box<dyn FrameSource>)
    }))
}

#[cfg(not(feature = "aravis"))]
fn aravis_opener(_: &str, _: &CaptureSettings) -> anyhow::Result<Opener> {
    Err(unbuilt(
        "Aravis",
        "aravis",
        "libaravis-dev and libusb-1.0-0-dev",
    ))
}

/// Converts one raw camera buffer to RGB8. A buffer shorter than its
/// layout (a truncated transfer) or of a size the format cannot have is a
/// bad frame, never a panic.
pub fn raw_to_rgb(
    format: RawFormat,
    data: &[u8],
    width: u32,
    height: u32,
    stride: usize,
) -> Result<RgbImage, SourceError> {
    let convert = || -> anyhow::Result<RgbImage> {
        let raw = Image::with_layout(data, width, height, format.bytes_per_pixel(), stride)
            .with_context(|| format!("{width}×{height} {format:?} buffer"))?;
        let mut rgb = rgb_image(vec![0; 3 * width as usize * height as usize], width, height)?;
        to_rgb(format, &raw, &mut rgb)?;
        Ok(rgb)
    };
    convert().map_err(SourceError::BadFrame)
}

/// Now, as seconds since the UNIX epoch.
pub fn wall_clock_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_and_impossible_buffers_are_bad_frames() {
        let short = vec![0u8; 99];
        for (format, width) in [
            (RawFormat::Yuyv, 10),
            (
                RawFormat::Bayer(pitchvision_core::pixel_format::BayerPattern::Rggb),
                10,
            ),
            (RawFormat::Rgb8, 10),
        ] {
            let stride = width as usize * format.bytes_per_pixel() as usize;
            assert!(matches!(
                raw_to_rgb(format, &short, width, 10, stride),
                Err(SourceError::BadFrame(_))
            ));
        }
        let odd = vec![0u8; 2 * 9 * 2];
        assert!(matches!(
            raw_to_rgb(RawFormat::Yuyv, &odd, 9, 2, 18),
            Err(SourceError::BadFrame(_))
        ));
        let ok = raw_to_rgb(RawFormat::Mono8, &[5; 12], 4, 3, 4).unwrap();
        assert_eq!((ok.width(), ok.height(), ok.as_slice().len()), (4, 3, 36));
    }

    #[test]
    fn unknown_or_unbuilt_sources_say_what_to_do() {
        let stop = Arc::new(AtomicBool::new(false));
        let settings = CaptureSettings::default();
        let message = |spec: &str| {
            format!(
                "{:#}",
                open_source(spec, &settings, stop.clone()).err().unwrap()
            )
        };
        assert!(message("rtsp:cam").contains("unknown source kind"));
        #[cfg(not(feature = "v4l2"))]
        assert!(message("v4l2:/dev/video0").contains("--features v4l2"));
        #[cfg(not(feature = "aravis"))]
        assert!(message("aravis:cam").contains("--features aravis"));
        assert!(message("dir:/nonexistent").contains("/nonexistent"));
    }
}
