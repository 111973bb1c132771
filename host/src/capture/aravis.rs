//! GigE Vision and USB3 Vision cameras through Aravis (the Blackfly of the
//! paper's robot): `aravis:CAMERA_ID`, where the ID is what Aravis lists
//! (`Vendor-Model-Serial`, e.g. `Aravis-Fake-GV01`) or the camera's IP address.
//!
//! Opening applies the `[capture]` settings (region, pixel format, frame
//! rate, exposure, gain, GigE packet size), queues `buffers` stream buffers
//! and starts continuous acquisition. Pixel formats: BayerRG8/GR8/GB8/BG8
//! (demosaiced by the core), RGB8 and Mono8; without a configured format
//! the first of these the camera offers is taken, in that order.
//!
//! A buffer that arrives incomplete (missing packets, timeout) is a bad frame
//! and goes straight back to the stream. The camera is lost when the control
//! channel reports it (Aravis's heartbeat) or when no frame has arrived for
//! `lost_after_s`; [`crate::run::live::LiveSource`] then reopens it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use aravis::prelude::*;
use aravis::{AcquisitionMode, Buffer, BufferStatus, Camera, PixelFormat, Stream};
use gio::prelude::{InetAddressExt, InetSocketAddressExt};
use glib::prelude::Cast;
use pitchvision_core::pixel_format::{BayerPattern, RawFormat};

use super::source::{Frame, FrameSource, SourceError};
use super::{raw_to_rgb, CaptureSettings};

/// The pixel formats this backend converts, in order of preference.
const FORMATS: [(&str, PixelFormat, RawFormat); 6] = [
    (
        "BayerRG8",
        PixelFormat::BAYER_RG_8,
        RawFormat::Bayer(BayerPattern::Rggb),
    ),
    (
        "BayerGR8",
        PixelFormat::BAYER_GR_8,
        RawFormat::Bayer(BayerPattern::Grbg),
    ),
    (
        "BayerGB8",
        PixelFormat::BAYER_GB_8,
        RawFormat::Bayer(BayerPattern::Gbrg),
    ),
    (
        "BayerBG8",
        PixelFormat::BAYER_BG_8,
        RawFormat::Bayer(BayerPattern::Bggr),
    ),
    ("RGB8", PixelFormat::RGB_8_PACKED, RawFormat::Rgb8),
    ("Mono8", PixelFormat::MONO_8, RawFormat::Mono8),
];

/// An open Aravis camera, acquiring.
pub struct AravisSource {
    id: String,
    camera: Camera,
    stream: Stream,
    control_lost: Arc<AtomicBool>,
    last_frame: Instant,
    lost_after: Duration,
    frame_index: u64,
}

fn glib(error: glib::Error) -> anyhow::Error {
    anyhow::anyhow!("{error}")
}

impl AravisSource {
    /// Opens the camera `id` and starts acquisition with `settings`.
    pub fn open(id: &str, settings: &CaptureSettings) -> anyhow::Result<Self> {
        let camera = open_camera(id)?;
        configure(&camera, settings).with_context(|| format!("camera {id}"))?;
        let stream = camera
            .create_stream()
            .map_err(glib)
            .with_context(|| format!("camera {id}: cannot create the stream"))?;
        let payload = camera.payload().map_err(glib)? as usize;
        for _ in 0..settings.buffers {
            stream.push_buffer(Buffer::new_allocate(payload));
        }
        camera
            .set_acquisition_mode(AcquisitionMode::Continuous)
            .map_err(glib)?;
        camera
            .start_acquisition()
            .map_err(glib)
            .with_context(|| format!("camera {id}: cannot start acquisition"))?;
        let control_lost = Arc::new(AtomicBool::new(false));
        if let Some(device) = camera.device() {
            let flag = control_lost.clone();
            device.connect_control_lost(move |_| flag.store(true, Ordering::SeqCst));
        }
        let (x, y, width, height) = camera.region().map_err(glib)?;
        log::info!(
            "aravis:{id}: {width}×{height} at ({x}, {y}), {}, payload {payload} bytes",
            camera
                .pixel_format_as_string()
                .map(|s| s.to_string())
                .unwrap_or_default()
        );
        Ok(Self {
            id: id.to_owned(),
            camera,
            stream,
            control_lost,
            last_frame: Instant::now(),
            lost_after: Duration::from_secs_f64(settings.lost_after_s),
            frame_index: 0,
        })
    }

    fn convert(&self, buffer: &Buffer) -> Result<Frame, SourceError> {
        let status = buffer.status();
        if status != BufferStatus::Success {
            return Err(SourceError::BadFrame(anyhow::anyhow!(
                "aravis:{}: incomplete buffer ({status:?})",
                self.id
            )));
        }
        let pixel_format = buffer.image_pixel_format();
        let Some(&(_, _, format)) = FORMATS.iter().find(|(_, f, _)| *f == pixel_format) else {
            return Err(SourceError::BadFrame(anyhow::anyhow!(
                "aravis:{}: pixel format 0x{:08x} is not converted",
                self.id,
                pixel_format.raw()
            )));
        };
        let (width, height) = (buffer.image_width(), buffer.image_height());
        let (Ok(width), Ok(height)) = (u32::try_from(width), u32::try_from(height)) else {
            return Err(SourceError::BadFrame(anyhow::anyhow!(
                "aravis:{}: buffer size {width}×{height}",
                self.id
            )));
        };
        let data = buffer.image_data();
        let stride = width as usize * format.bytes_per_pixel() as usize;
        let rgb = raw_to_rgb(format, &data, width, height, stride)?;
        let timestamp_ns = buffer.system_timestamp();
        Ok(Frame {
            name: format!("{}-{:06}", self.id, self.frame_index),
            timestamp_s: if timestamp_ns > 0 {
                timestamp_ns as f64 * 1e-9
            } else {
                super::wall_clock_s()
            },
            rgb,
            pose: None,
            camera: None,
            sidecar: None,
        })
    }
}

/// Opens the camera `id`. A GigE camera found by its ID is opened through
/// the host interface its discovery answer came in on. Aravis broadcasts
/// discovery on every interface, and a camera on the loopback address (a
/// simulated one: `arv-fake-gv-camera-0.8`) answers the broadcast of the
/// network interface too; opened through that interface, the camera would
/// stream to the network address, where no packet from loopback arrives.
/// Such a camera is reopened by its address, which binds the stream to
/// loopback.
fn open_camera(id: &str) -> anyhow::Result<Camera> {
    let open = |id: &str| {
        Camera::new(Some(id))
            .map_err(glib)
            .with_context(|| format!("no Aravis camera {id:?}"))
    };
    let camera = open(id)?;
    let Some((device, interface)) = gv_addresses(&camera) else {
        return Ok(camera);
    };
    if device.is_loopback() && !interface.is_loopback() {
        let address = device.to_str().to_string();
        log::info!(
            "aravis:{id} is at {address} but was reached through {}; opened by its address",
            interface.to_str()
        );
        drop(camera);
        return open(&address);
    }
    Ok(camera)
}

/// The IP addresses of a GigE camera and of the host interface Aravis
/// talks to it through; `None` for other cameras.
fn gv_addresses(camera: &Camera) -> Option<(gio::InetAddress, gio::InetAddress)> {
    let device = camera.device()?.downcast::<aravis::GvDevice>().ok()?;
    let ip = |address: gio::SocketAddress| {
        address
            .downcast::<gio::InetSocketAddress>()
            .ok()
            .map(|a| a.address())
    };
    Some((
        ip(device.device_address()?)?,
        ip(device.interface_address()?)?,
    ))
}

fn configure(camera: &Camera, settings: &CaptureSettings) -> anyhow::Result<()> {
    if settings.width.is_some() || settings.height.is_some() {
        let (x, y, width, height) = camera.region().map_err(glib)?;
        let width = settings.width.map_or(width, |w| w as i32);
        let height = settings.height.map_or(height, |h| h as i32);
        let (width_bounds, height_bounds) = (
            camera.width_bounds().map_err(glib)?,
            camera.height_bounds().map_err(glib)?,
        );
        for (name, value, (low, high)) in [
            ("width", width, width_bounds),
            ("height", height, height_bounds),
        ] {
            anyhow::ensure!(
                (low..=high).contains(&value),
                "{name} {value} is outside the camera's {low}..={high}"
            );
        }
        camera
            .set_region(x, y, width, height)
            .map_err(glib)
            .with_context(|| format!("region {width}×{height}"))?;
        // Aravis clamps to the sensor's bounds; a different size is an error
        // here rather than frames that do not match the camera file.
        let (_, _, got_width, got_height) = camera.region().map_err(glib)?;
        anyhow::ensure!(
            (got_width, got_height) == (width, height),
            "region {width}×{height} refused: the camera set {got_width}×{got_height}"
        );
    }
    let offered: Vec<String> = camera
        .dup_available_pixel_formats_as_strings()
        .map_err(glib)?
        .iter()
        .map(|s| s.to_string())
        .collect();
    let format = match &settings.pixel_format {
        Some(name) => {
            anyhow::ensure!(
                FORMATS.iter().any(|(n, _, _)| n == name),
                "pixel_format {name:?} is not converted (BayerRG8, BayerGR8, BayerGB8, BayerBG8, RGB8, Mono8)"
            );
            anyhow::ensure!(
                offered.contains(name),
                "the camera does not offer pixel_format {name:?} (it offers {offered:?})"
            );
            name.clone()
        }
        None => FORMATS
            .iter()
            .map(|(n, _, _)| n.to_string())
            .find(|n| offered.contains(n))
            .with_context(|| format!("the camera offers no usable pixel format ({offered:?})"))?,
    };
    camera
        .set_pixel_format_from_string(&format)
        .map_err(glib)
        .with_context(|| format!("pixel_format {format}"))?;
    if let Some(rate) = settings.frame_rate_hz {
        camera
            .set_frame_rate(rate)
            .map_err(glib)
            .with_context(|| format!("frame_rate_hz {rate}"))?;
    }
    if let Some(exposure) = settings.exposure_us {
        camera
            .set_exposure_time(exposure)
            .map_err(glib)
            .with_context(|| format!("exposure_us {exposure}"))?;
    }
    if let Some(gain) = settings.gain_db {
        camera
            .set_gain(gain)
            .map_err(glib)
            .with_context(|| format!("gain_db {gain}"))?;
    }
    // Cameras round these to their own steps; the log says what was applied.
    log::info!(
        "frame rate {:?} Hz, exposure {:?} µs, gain {:?} dB",
        camera.frame_rate().ok(),
        camera.exposure_time().ok(),
        camera.gain().ok()
    );
    if camera.is_gv_device() {
        match settings.packet_size {
            Some(size) => camera
                .gv_set_packet_size(size as i32)
                .map_err(glib)
                .with_context(|| format!("packet_size {size}"))?,
            None => {
                if let Err(error) = camera.gv_auto_packet_size() {
                    log::debug!("no packet size negotiation: {error}");
                }
            }
        }
    }
    Ok(())
}

impl FrameSource for AravisSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        loop {
            if self.control_lost.load(Ordering::SeqCst) {
                return Err(SourceError::Lost(anyhow::anyhow!(
                    "aravis:{}: control channel lost",
                    self.id
                )));
            }
            // Short waits, so a lost control channel is seen promptly.
            match self.stream.timeout_pop_buffer(200_000) {
                Some(buffer) => {
                    self.last_frame = Instant::now();
                    let frame = self.convert(&buffer);
                    self.stream.push_buffer(buffer);
                    self.frame_index += 1;
                    return frame.map(Some);
                }
                None if self.last_frame.elapsed() > self.lost_after => {
                    return Err(SourceError::Lost(anyhow::anyhow!(
                        "aravis:{}: no frame for {:.1} s",
                        self.id,
                        self.lost_after.as_secs_f64()
                    )));
                }
                None => {}
            }
        }
    }

    fn name(&self) -> String {
        format!("aravis:{}", self.id)
    }
}

impl Drop for AravisSource {
    fn drop(&mut self) {
        if let Err(error) = self.camera.stop_acquisition() {
            log::debug!("aravis:{}: stop acquisition: {error}", self.id);
        }
    }
}
