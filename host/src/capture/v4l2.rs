//! USB (UVC) and other V4L2 cameras through the `v4l` crate:
//! `v4l2:/dev/videoN`, mmap streaming.
//!
//! Opening sets the `[capture]` format (size and FourCC: `YUYV`, `MJPG` or
//! `RGB3`; without one, the first of these the device offers, in that
//! order), the frame rate, and a manual exposure when one is configured,
//! then queues `buffers` mmap buffers. What the driver settles on is checked
//! against what was asked, so a camera that silently picks another size is
//! an error at start-up, not frames that disagree with the camera file.
//!
//! A buffer the driver flags as erroneous, or shorter than its format
//! needs, is a bad frame. A device that stops delivering for `lost_after_s`
//! or whose file goes away (unplugged: `ENODEV`) is lost, and the live
//! source reopens it. Driver timestamps (CLOCK_MONOTONIC) are moved onto the
//! wall clock the pose stream uses.

use std::io::ErrorKind;
use std::time::{Duration, Instant};

use anyhow::Context;
use pitchvision_core::pixel_format::RawFormat;
use v4l::buffer::{Flags, Type};
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

use super::source::{Frame, FrameSource, SourceError};
use super::{mjpeg, raw_to_rgb, wall_clock_s, CaptureSettings};

/// The FourCCs this backend converts, in order of preference.
const FOURCCS: [&[u8; 4]; 3] = [b"YUYV", b"MJPG", b"RGB3"];

/// `V4L2_CID_EXPOSURE_AUTO` and `V4L2_CID_EXPOSURE_ABSOLUTE` (the camera
/// class base `0x009a0900` plus 1 and 2, linux/v4l2-controls.h), and the
/// `V4L2_EXPOSURE_MANUAL` menu entry.
const EXPOSURE_AUTO: u32 = 0x009a_0901;
const EXPOSURE_ABSOLUTE: u32 = 0x009a_0902;
const EXPOSURE_MANUAL: i64 = 1;

/// How a frame's bytes become RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Decoding {
    Raw(RawFormat),
    Mjpeg,
}

fn decoding(fourcc: FourCC) -> Option<Decoding> {
    match &fourcc.repr {
        b"YUYV" => Some(Decoding::Raw(RawFormat::Yuyv)),
        b"RGB3" => Some(Decoding::Raw(RawFormat::Rgb8)),
        b"MJPG" => Some(Decoding::Mjpeg),
        _ => None,
    }
}

/// An open V4L2 device, streaming.
pub struct V4l2Source {
    path: String,
    stream: Stream<'static>,
    // Kept open for the stream's lifetime.
    _device: Device,
    decoding: Decoding,
    width: u32,
    height: u32,
    stride: usize,
    last_frame: Instant,
    lost_after: Duration,
}

impl V4l2Source {
    /// Opens `path` and starts streaming with `settings`.
    pub fn open(path: &str, settings: &CaptureSettings) -> anyhow::Result<Self> {
        let device = Device::with_path(path).with_context(|| format!("cannot open {path}"))?;
        let current = device
            .format()
            .with_context(|| format!("{path}: not a capture device"))?;
        let offered: Vec<FourCC> = device
            .enum_formats()
            .with_context(|| format!("{path}: cannot list formats"))?
            .iter()
            .map(|f| f.fourcc)
            .collect();
        let fourcc = match &settings.pixel_format {
            Some(name) => {
                let bytes: [u8; 4] = name.as_bytes().try_into().map_err(|_| {
                    anyhow::anyhow!("pixel_format {name:?} is not a FourCC (YUYV, MJPG, RGB3)")
                })?;
                let fourcc = FourCC::new(&bytes);
                anyhow::ensure!(
                    decoding(fourcc).is_some(),
                    "pixel_format {name:?} is not converted (YUYV, MJPG, RGB3)"
                );
                anyhow::ensure!(
                    offered.contains(&fourcc),
                    "{path} does not offer {name} (it offers {offered:?})"
                );
                fourcc
            }
            None => FOURCCS
                .iter()
                .map(|b| FourCC::new(b))
                .find(|f| offered.contains(f))
                .with_context(|| format!("{path} offers no usable format ({offered:?})"))?,
        };
        let wanted = v4l::Format::new(
            settings.width.unwrap_or(current.width),
            settings.height.unwrap_or(current.height),
            fourcc,
        );
        let format = device
            .set_format(&wanted)
            .with_context(|| format!("{path}: cannot set format"))?;
        anyhow::ensure!(
            (format.width, format.height, format.fourcc)
                == (wanted.width, wanted.height, wanted.fourcc),
            "{path}: asked for {}×{} {}, the driver set {}×{} {}",
            wanted.width,
            wanted.height,
            wanted.fourcc,
            format.width,
            format.height,
            format.fourcc
        );
        if let Some(rate) = settings.frame_rate_hz {
            let params = device
                .set_params(&v4l::video::capture::Parameters::new(v4l::Fraction::new(
                    1000,
                    (rate * 1000.0).round() as u32,
                )))
                .with_context(|| format!("{path}: cannot set {rate} frames/s"))?;
            log::info!("{path}: frame interval {}", params.interval);
        }
        if let Some(exposure_us) = settings.exposure_us {
            // V4L2's absolute exposure is in units of 100 µs.
            let units = (exposure_us / 100.0).round().max(1.0) as i64;
            for (id, value) in [(EXPOSURE_AUTO, EXPOSURE_MANUAL), (EXPOSURE_ABSOLUTE, units)] {
                device
                    .set_control(v4l::Control {
                        id,
                        value: v4l::control::Value::Integer(value),
                    })
                    .with_context(|| format!("{path}: cannot set exposure {exposure_us} µs"))?;
            }
        }
        if settings.gain_db.is_some() || settings.packet_size.is_some() {
            log::warn!("{path}: gain_db and packet_size apply to Aravis cameras only");
        }
        let decoding = decoding(format.fourcc).context("format")?;
        let mut stream = Stream::with_buffers(&device, Type::VideoCapture, settings.buffers)
            .with_context(|| format!("{path}: cannot map buffers"))?;
        stream.set_timeout(Duration::from_millis(200));
        log::info!(
            "{path}: {}×{} {}, stride {}",
            format.width,
            format.height,
            format.fourcc,
            format.stride
        );
        Ok(Self {
            path: path.to_owned(),
            stream,
            _device: device,
            decoding,
            width: format.width,
            height: format.height,
            stride: format.stride as usize,
            last_frame: Instant::now(),
            lost_after: Duration::from_secs_f64(settings.lost_after_s),
        })
    }
}

/// Converts one dequeued buffer (`bytes`, the driver's used length).
fn convert_buffer(
    decoding: Decoding,
    bytes: &[u8],
    width: u32,
    height: u32,
    stride: usize,
) -> Result<crate::image_file::RgbImage, SourceError> {
    match decoding {
        Decoding::Raw(format) => {
            let stride = if stride == 0 {
                width as usize * format.bytes_per_pixel() as usize
            } else {
                stride
            };
            raw_to_rgb(format, bytes, width, height, stride)
        }
        Decoding::Mjpeg => {
            let rgb = mjpeg::decode(bytes).map_err(|e| SourceError::BadFrame(e.into()))?;
            if (rgb.width(), rgb.height()) != (width, height) {
                return Err(SourceError::BadFrame(anyhow::anyhow!(
                    "MJPEG frame is {}×{}, the stream {width}×{height}",
                    rgb.width(),
                    rgb.height()
                )));
            }
            Ok(rgb)
        }
    }
}

/// Seconds on CLOCK_MONOTONIC, the clock of V4L2 buffer timestamps.
fn monotonic_s() -> f64 {
    let now = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    now.tv_sec as f64 + now.tv_nsec as f64 * 1e-9
}

impl FrameSource for V4l2Source {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        loop {
            match self.stream.next() {
                Ok((data, meta)) => {
                    self.last_frame = Instant::now();
                    let name = format!(
                        "{}-{:06}",
                        self.path.trim_start_matches("/dev/"),
                        meta.sequence
                    );
                    if meta.flags.contains(Flags::ERROR) {
                        return Err(SourceError::BadFrame(anyhow::anyhow!(
                            "{name}: the driver flagged the buffer as corrupt"
                        )));
                    }
                    let used = (meta.bytesused as usize).min(data.len());
                    let rgb = convert_buffer(
                        self.decoding,
                        &data[..used],
                        self.width,
                        self.height,
                        self.stride,
                    )
                    .map_err(|e| match e {
                        SourceError::BadFrame(e) => SourceError::BadFrame(e.context(name.clone())),
                        lost => lost,
                    })?;
                    let driver_s = meta.timestamp.sec as f64 + meta.timestamp.usec as f64 * 1e-6;
                    let timestamp_s = if driver_s > 0.0 {
                        driver_s + (wall_clock_s() - monotonic_s())
                    } else {
                        wall_clock_s()
                    };
                    return Ok(Some(Frame {
                        name,
                        timestamp_s,
                        rgb,
                        pose: None,
                        camera: None,
                        sidecar: None,
                    }));
                }
                Err(error) if error.kind() == ErrorKind::TimedOut => {
                    if self.last_frame.elapsed() > self.lost_after {
                        return Err(SourceError::Lost(anyhow::anyhow!(
                            "{}: no frame for {:.1} s",
                            self.path,
                            self.lost_after.as_secs_f64()
                        )));
                    }
                }
                Err(error) if error.kind() == ErrorKind::Interrupted => {}
                Err(error) => {
                    return Err(SourceError::Lost(
                        anyhow::Error::new(error).context(self.path.clone()),
                    ))
                }
            }
        }
    }

    fn name(&self) -> String {
        format!("v4l2:{}", self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourccs_map_to_decoders() {
        assert_eq!(
            decoding(FourCC::new(b"YUYV")),
            Some(Decoding::Raw(RawFormat::Yuyv))
        );
        assert_eq!(decoding(FourCC::new(b"MJPG")), Some(Decoding::Mjpeg));
        assert_eq!(decoding(FourCC::new(b"NV12")), None);
    }

    #[test]
    fn padded_and_truncated_buffers() {
        // 4×2 YUYV with 4 bytes of row padding (stride 12): padding is skipped.
        let mut padded = Vec::new();
        for _ in 0..2 {
            padded.extend_from_slice(&[235, 128, 16, 128, 235, 128, 16, 128]);
            padded.extend_from_slice(&[0xAA; 4]);
        }
        let rgb = convert_buffer(Decoding::Raw(RawFormat::Yuyv), &padded, 4, 2, 12).unwrap();
        assert_eq!(&rgb.as_slice()[..6], &[255, 255, 255, 0, 0, 0]);
        assert!(matches!(
            convert_buffer(Decoding::Raw(RawFormat::Yuyv), &padded[..15], 4, 2, 12),
            Err(SourceError::BadFrame(_))
        ));
        assert!(matches!(
            convert_buffer(Decoding::Mjpeg, b"\xFF\xD8\xFF", 4, 2, 0),
            Err(SourceError::BadFrame(_))
        ));
    }

    #[test]
    fn a_missing_device_is_a_clear_error() {
        let error = V4l2Source::open("/dev/video-none", &CaptureSettings::default())
            .err()
            .unwrap();
        assert!(format!("{error:#}").contains("/dev/video-none"));
    }
}
