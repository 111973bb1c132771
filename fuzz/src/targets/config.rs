//! The detector config reader (`DETECTOR.toml`, as `--config` and the live
//! view's PUT take it) on arbitrary text.
//!
//! Oracles:
//! - an error says each cause once;
//! - a config it accepts, written back by `config_text` (the live view's
//!   "Save") and read again, is the same config.

use pitchvision_host::obstacle_config::{config_text, parse_detector_config};

use crate::clauses::said_once;
use crate::{check, Violation};

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let text = String::from_utf8_lossy(data);
    let config = match parse_detector_config(&text) {
        Ok(config) => config,
        Err(error) => return said_once(&error.into()),
    };
    let written = config_text(&config);
    let again = parse_detector_config(&written);
    check(again.as_ref().ok() == Some(&config), || {
        format!("{config:?} written as\n{written}\nreads back as {again:?}")
    })
}
