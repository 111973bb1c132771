//! The `[capture]` table of the `--config` file: what a live camera is set
//! to when it is opened (and reopened). Every key is optional: an absent key
//! leaves the camera's own setting. Unknown keys and nonsense values are
//! refused at start-up. `pitchvision run` with a camera file fills in
//! `width` and `height` from it, and refuses a `[capture]` size that differs.
//!
//! ```toml
//! [capture]
//! width = 1440              # pixels; V4L2: the capture size, Aravis: the region
//! height = 1088
//! pixel_format = "BayerRG8" # Aravis: BayerRG8/GR8/GB8/BG8, RGB8, Mono8;
//!                           # V4L2: YUYV, MJPG, RGB3
//! frame_rate_hz = 30.0
//! exposure_us = 8000.0      # V4L2: manual exposure, in the driver's 100 µs units
//! gain_db = 6.0             # Aravis only
//! packet_size = 8000        # GigE packet size, bytes (default: negotiated)
//! buffers = 4               # driver/stream buffers
//! lost_after_s = 2.0        # no frame for this long: the camera is lost
//! reconnect_max_s = 5.0     # longest wait between reopening attempts
//! ```

use pitchvision_core::CameraModel;
use serde::Deserialize;

/// Capture settings.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaptureSettings {
    /// Frame width, pixels.
    pub width: Option<u32>,
    /// Frame height, pixels.
    pub height: Option<u32>,
    /// Pixel format name (GenICam for Aravis, the FourCC for V4L2).
    pub pixel_format: Option<String>,
    /// Frames per second.
    pub frame_rate_hz: Option<f64>,
    /// Exposure time, µs.
    pub exposure_us: Option<f64>,
    /// Analogue gain, dB.
    pub gain_db: Option<f64>,
    /// GigE Vision packet size, bytes.
    pub packet_size: Option<u32>,
    /// Buffers queued in the driver or stream.
    pub buffers: u32,
    /// Seconds without a frame after which the camera counts as lost.
    pub lost_after_s: f64,
    /// Longest wait between reopening attempts, seconds.
    pub reconnect_max_s: f64,
}

impl Default for CaptureSettings {
    fn default() -> Self {
        Self {
            width: None,
            height: None,
            pixel_format: None,
            frame_rate_hz: None,
            exposure_us: None,
            gain_db: None,
            packet_size: None,
            buffers: 4,
            lost_after_s: 2.0,
            reconnect_max_s: 5.0,
        }
    }
}

#[derive(Deserialize)]
struct File {
    capture: Option<toml::Value>,
}

/// Why a `[capture]` table was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// The file is not TOML (the parser's message, with the line).
    #[error(transparent)]
    Toml(#[from] toml::de::Error),
    /// The table has an unknown key or a value of the wrong type.
    #[error("[capture]: {0}")]
    Table(toml::de::Error),
    /// A value out of its range.
    #[error("[capture] {key} must be {rule}")]
    Value {
        /// The key.
        key: &'static str,
        /// What it must be, and what it was.
        rule: String,
    },
    /// A frame size that disagrees with the camera file.
    #[error("[capture] {key} {value} differs from the camera file's {width}×{height}")]
    SizeDiffers {
        /// `width` or `height`.
        key: &'static str,
        /// The configured value.
        value: u32,
        /// The camera file's width.
        width: u32,
        /// The camera file's height.
        height: u32,
    },
}

fn refuse(key: &'static str, rule: String) -> Result<(), SettingsError> {
    Err(SettingsError::Value { key, rule })
}

impl CaptureSettings {
    /// The `[capture]` table of a config file's text (defaults without one).
    pub fn from_config_text(text: &str) -> Result<Self, SettingsError> {
        let file: File = toml::from_str(text)?;
        let settings: Self = match file.capture {
            Some(table) => table.try_into().map_err(SettingsError::Table)?,
            None => Self::default(),
        };
        settings.check()?;
        Ok(settings)
    }

    /// These settings with the frame size of `camera` (the camera file the
    /// frames are processed with), so that a live camera delivers frames of
    /// that size or fails at start-up: an unset `width` or `height` is taken
    /// from the camera; a set one must agree with it.
    pub fn with_frame_size_of(mut self, camera: &CameraModel) -> Result<Self, SettingsError> {
        let intrinsics = camera.intrinsics();
        for (name, setting, size) in [
            ("width", &mut self.width, intrinsics.width),
            ("height", &mut self.height, intrinsics.height),
        ] {
            match *setting {
                Some(value) if value != size => {
                    return Err(SettingsError::SizeDiffers {
                        key: name,
                        value,
                        width: intrinsics.width,
                        height: intrinsics.height,
                    })
                }
                _ => *setting = Some(size),
            }
        }
        Ok(self)
    }

    fn check(&self) -> Result<(), SettingsError> {
        let positive = |key: &'static str, value: Option<f64>| match value {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                refuse(key, format!("a positive number, not {v}"))
            }
            _ => Ok(()),
        };
        positive("frame_rate_hz", self.frame_rate_hz)?;
        positive("exposure_us", self.exposure_us)?;
        positive("lost_after_s", Some(self.lost_after_s))?;
        positive("reconnect_max_s", Some(self.reconnect_max_s))?;
        if self.gain_db.is_some_and(|gain| !gain.is_finite()) {
            refuse("gain_db", "finite".into())?;
        }
        for (key, value) in [("width", self.width), ("height", self.height)] {
            if value == Some(0) {
                refuse(key, "positive".into())?;
            }
        }
        if !(1..=64).contains(&self.buffers) {
            refuse("buffers", format!("1 to 64, not {}", self.buffers))?;
        }
        if let Some(size) = self
            .packet_size
            .filter(|size| !(576..=16_384).contains(size))
        {
            refuse("packet_size", format!("576 to 16384 bytes, not {size}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_checks_and_ignores_the_detector_keys() {
        let settings = CaptureSettings::from_config_text(
            "max_range_m = 3.0\n[capture]\nwidth = 1440\nheight = 1088\npixel_format = \"BayerRG8\"\nexposure_us = 8000\n",
        )
        .unwrap();
        assert_eq!(settings.width, Some(1440));
        assert_eq!(settings.exposure_us, Some(8000.0));
        assert_eq!(settings.buffers, 4);
        assert_eq!(
            CaptureSettings::from_config_text("max_range_m = 3.0").unwrap(),
            CaptureSettings::default()
        );
        for bad in [
            "[capture]\nexposure_us = -1",
            "[capture]\nframe_rate_hz = nan",
            "[capture]\nwidth = 0",
            "[capture]\nbuffers = 0",
            "[capture]\npacket_size = 100",
            "[capture]\nexposure = 5",
        ] {
            assert!(CaptureSettings::from_config_text(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_camera_file_sets_the_frame_size_or_disagrees() {
        let camera = CameraModel::new(
            pitchvision_core::Intrinsics {
                fx: 500.0,
                fy: 500.0,
                cx: 319.5,
                cy: 239.5,
                width: 640,
                height: 480,
            },
            pitchvision_core::Distortion::None,
        )
        .unwrap();
        let filled = CaptureSettings::default()
            .with_frame_size_of(&camera)
            .unwrap();
        assert_eq!((filled.width, filled.height), (Some(640), Some(480)));
        let same = CaptureSettings::from_config_text("[capture]\nwidth = 640\n").unwrap();
        assert_eq!(same.with_frame_size_of(&camera).unwrap().height, Some(480));
        let other = CaptureSettings::from_config_text("[capture]\nheight = 512\n").unwrap();
        let message = other.with_frame_size_of(&camera).unwrap_err().to_string();
        assert!(
            message.contains("height 512") && message.contains("640×480"),
            "{message}"
        );
    }
}
