//! `DETECTOR.toml`: the obstacle detector's settings. Every key is optional
//! and defaults to [`ObstacleConfig::adaptive`] (the field model decides
//! what is field, seeded by thresholds estimated per frame); unknown keys
//! are refused, so a typo cannot silently fall back to a default.
//!
//! ```toml
//! channel_order = "rgb"        # or "bgr"
//! opening_element = "square"   # or "cross"
//! opening_radius = 1
//! line_width_m = 0.05
//! line_margin_px = 1.5
//! junction_factor = 1.41421356 # √2: line crossings
//! max_range_m = 3.0
//! column_step = 1
//! [green]
//! mode = "auto"               # the field model; "fixed": these bounds on every frame
//!                              # (in "auto" they seed a frame that shows no field colour)
//! h_min = 35
//! h_max = 85
//! s_min = 60
//! s_max = 255
//! v_min = 20
//! v_max = 255
//! ```

use std::path::{Path, PathBuf};

use pitchvision_core::obstacle::stages::colour::GreenThresholds;
use pitchvision_core::obstacle::stages::opening::Element;
use pitchvision_core::obstacle::{GreenMode, ObstacleConfig};
use pitchvision_core::ChannelOrder;
use serde::Deserialize;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    channel_order: Option<String>,
    opening_element: Option<String>,
    opening_radius: Option<u32>,
    line_width_m: Option<f32>,
    line_margin_px: Option<f32>,
    junction_factor: Option<f32>,
    max_range_m: Option<f32>,
    column_step: Option<u32>,
    green: Option<Green>,
    /// The live camera's settings, read by [`crate::capture::CaptureSettings`].
    #[serde(rename = "capture")]
    _capture: Option<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Green {
    mode: Option<String>,
    h_min: Option<u8>,
    h_max: Option<u8>,
    s_min: Option<u8>,
    s_max: Option<u8>,
    v_min: Option<u8>,
    v_max: Option<u8>,
}

/// Why a `DETECTOR.toml` was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The file's contents were refused.
    #[error("detector config {}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: Box<ConfigError>,
    },
    /// Not TOML, an unknown key or a value of the wrong type: the parser's
    /// message, on one line, with where it is.
    #[error("TOML parse error at line {line}, column {column}: {message}")]
    Toml {
        /// The line, from 1.
        line: usize,
        /// The column, from 1 (characters).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A word setting that is none of its choices.
    #[error("{key} must be {allowed}, not {got:?}")]
    Choice {
        /// The key.
        key: &'static str,
        /// Its choices.
        allowed: &'static str,
        /// The value given.
        got: String,
    },
    /// Green thresholds out of order or beyond OpenCV's hue range.
    #[error("[green] thresholds must satisfy min ≤ max and h_max ≤ 180: {0:?}")]
    Thresholds(GreenThresholds),
    /// A number out of its range.
    #[error("{key} must be {range}")]
    Range {
        /// The key.
        key: &'static str,
        /// Its range, in words.
        range: &'static str,
    },
}

/// Parses TOML text into a checked configuration.
pub fn parse_detector_config(text: &str) -> Result<ObstacleConfig, ConfigError> {
    let file: File = toml::from_str(text).map_err(|error| {
        let at = error.span().map_or(0, |span| span.start.min(text.len()));
        let before = text.get(..at).unwrap_or_default();
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        ConfigError::Toml {
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
            message: error.message().trim().replace('\n', " "),
        }
    })?;
    let defaults = ObstacleConfig::adaptive();
    let channel_order = match file.channel_order.as_deref() {
        None | Some("rgb") => ChannelOrder::Rgb,
        Some("bgr") => ChannelOrder::Bgr,
        Some(other) => {
            return Err(ConfigError::Choice {
                key: "channel_order",
                allowed: "\"rgb\" or \"bgr\"",
                got: other.to_owned(),
            })
        }
    };
    let opening_element = match file.opening_element.as_deref() {
        None | Some("square") => Element::Square,
        Some("cross") => Element::Cross,
        Some(other) => {
            return Err(ConfigError::Choice {
                key: "opening_element",
                allowed: "\"square\" or \"cross\"",
                got: other.to_owned(),
            })
        }
    };
    let green_mode = match file.green.as_ref().and_then(|g| g.mode.as_deref()) {
        None | Some("auto") => GreenMode::Auto,
        Some("fixed") => GreenMode::Fixed,
        Some(other) => {
            return Err(ConfigError::Choice {
                key: "[green] mode",
                allowed: "\"auto\" or \"fixed\"",
                got: other.to_owned(),
            })
        }
    };
    let t = defaults.thresholds;
    let thresholds = match file.green {
        None => t,
        Some(g) => GreenThresholds {
            h_min: g.h_min.unwrap_or(t.h_min),
            h_max: g.h_max.unwrap_or(t.h_max),
            s_min: g.s_min.unwrap_or(t.s_min),
            s_max: g.s_max.unwrap_or(t.s_max),
            v_min: g.v_min.unwrap_or(t.v_min),
            v_max: g.v_max.unwrap_or(t.v_max),
        },
    };
    if !thresholds.is_valid() {
        return Err(ConfigError::Thresholds(thresholds));
    }
    let config = ObstacleConfig {
        thresholds,
        green_mode,
        channel_order,
        opening_element,
        opening_radius: file.opening_radius.unwrap_or(defaults.opening_radius),
        line_width_m: file.line_width_m.unwrap_or(defaults.line_width_m),
        line_margin_px: file.line_margin_px.unwrap_or(defaults.line_margin_px),
        junction_factor: file.junction_factor.unwrap_or(defaults.junction_factor),
        max_range_m: file.max_range_m.unwrap_or(defaults.max_range_m),
        column_step: file.column_step.unwrap_or(defaults.column_step),
    };
    let positive = |v: f32| v.is_finite() && v > 0.0;
    let checks = [
        (
            positive(config.line_width_m),
            "line_width_m",
            "a positive number of metres",
        ),
        (
            positive(config.max_range_m),
            "max_range_m",
            "a positive number of metres",
        ),
        (
            config.line_margin_px.is_finite() && (0.0..=512.0).contains(&config.line_margin_px),
            "line_margin_px",
            "between 0 and 512",
        ),
        (config.column_step >= 1, "column_step", "at least 1"),
        (
            config.junction_factor.is_finite() && (1.0..=4.0).contains(&config.junction_factor),
            "junction_factor",
            "between 1 and 4",
        ),
        (config.opening_radius <= 64, "opening_radius", "at most 64"),
    ];
    if let Some(&(_, key, range)) = checks.iter().find(|(ok, _, _)| !ok) {
        return Err(ConfigError::Range { key, range });
    }
    Ok(config)
}

/// The `DETECTOR.toml` text of `config`, every key written:
/// [`parse_detector_config`] reads it back to `config`.
pub fn config_text(config: &ObstacleConfig) -> String {
    let channel_order = match config.channel_order {
        ChannelOrder::Rgb => "rgb",
        ChannelOrder::Bgr => "bgr",
    };
    let opening_element = match config.opening_element {
        Element::Square => "square",
        Element::Cross => "cross",
    };
    let mode = match config.green_mode {
        GreenMode::Auto => "auto",
        GreenMode::Fixed => "fixed",
    };
    // `{:?}` writes an f32 so that it reads back to the same value.
    let mut text = format!(
        "channel_order = \"{channel_order}\"\n\
         opening_element = \"{opening_element}\"\n\
         opening_radius = {}\n\
         line_width_m = {:?}\n\
         line_margin_px = {:?}\n\
         junction_factor = {:?}\n\
         max_range_m = {:?}\n\
         column_step = {}\n\
         [green]\n\
         mode = \"{mode}\"\n",
        config.opening_radius,
        config.line_width_m,
        config.line_margin_px,
        config.junction_factor,
        config.max_range_m,
        config.column_step,
    );
    let keys = ["h_min", "h_max", "s_min", "s_max", "v_min", "v_max"];
    for (key, value) in keys.iter().zip(config.thresholds.to_array()) {
        text.push_str(&format!("{key} = {value}\n"));
    }
    text
}

/// Reads a `DETECTOR.toml`, or the defaults when `path` is `None`.
pub fn load_detector_config(path: Option<&Path>) -> Result<ObstacleConfig, ConfigError> {
    let Some(path) = path else {
        return Ok(ObstacleConfig::adaptive());
    };
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_detector_config(&text).map_err(|source| ConfigError::File {
        path: path.to_owned(),
        source: Box::new(source),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_text_reads_back_to_the_same_config() {
        let mut config = ObstacleConfig::adaptive();
        assert_eq!(
            parse_detector_config(&config_text(&config)).unwrap(),
            config
        );
        config.green_mode = GreenMode::Fixed;
        config.channel_order = ChannelOrder::Bgr;
        config.opening_element = Element::Cross;
        config.thresholds.h_min = 41;
        config.line_margin_px = 0.1;
        config.junction_factor = core::f32::consts::SQRT_2;
        assert_eq!(
            parse_detector_config(&config_text(&config)).unwrap(),
            config
        );
    }

    #[test]
    fn a_toml_error_is_one_line_with_its_place() {
        let error = parse_detector_config("max_range_m = 3.0\n[green]\nh_min = 300\n").unwrap_err();
        assert_eq!(
            error.to_string(),
            "TOML parse error at line 3, column 9: invalid value: integer `300`, expected u8"
        );
    }

    #[test]
    fn defaults_and_overrides() {
        assert_eq!(
            parse_detector_config("").unwrap(),
            ObstacleConfig::adaptive()
        );
        assert_eq!(
            parse_detector_config("[green]\nmode = \"fixed\"\n").unwrap(),
            ObstacleConfig::default()
        );
        let config = parse_detector_config("max_range_m = 2.0\n[green]\nh_min = 30\n").unwrap();
        assert_eq!(config.max_range_m, 2.0);
        assert_eq!(config.thresholds.h_min, 30);
        assert_eq!(config.thresholds.h_max, 85);
    }

    #[test]
    fn nonsense_is_refused() {
        for text in [
            "max_range = 2.0",
            "max_range_m = -1.0",
            "[green]\nh_min = 90\nh_max = 10",
            "[green]\nh_max = 200",
            "channel_order = \"grb\"",
            "column_step = 0",
            "line_margin_px = nan",
            "[green]\nh_min = 300",
        ] {
            assert!(parse_detector_config(text).is_err(), "{text}");
        }
    }
}
