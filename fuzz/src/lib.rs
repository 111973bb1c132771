//! # pitchvision-fuzz
//!
//! Fuzz targets for every entry point that takes outside input, each with
//! oracles stronger than "it does not panic". A target takes arbitrary
//! bytes, reads what it needs from them with [`Bytes`], runs the code under
//! test and returns a [`Violation`] where an oracle fails:
//!
//! | target | code under test | oracles besides no panic |
//! |---|---|---|
//! | `obstacles` | the core obstacle pipeline: frame, strips and rows drivers | no allocation in core; the three drivers agree; points inside the frame; no NaN |
//! | `scale_map` | the scale-map builder and its fills | no allocation; the same result twice; a fill only after a compute |
//! | `pixels` | the pixel-format decoders (Bayer, YUYV, mono, RGB, BGR) | no allocation; RGB, BGR and mono against their one-line definitions |
//! | `camera_info` | the ROS `camera_info` YAML reader | a camera read back from its own YAML is the same camera; errors say each cause once |
//! | `config` | the detector config TOML reader | a config read back from its own text is the same config; errors say each cause once |
//! | `replay` | the replay frame reader (PNG or JPEG bytes and sidecar JSON) | the frame has the size its pixels have; errors say each cause once |
//! | `pose_packet` | the UDP pose packet parser | a pose is finite and rigid, its time finite; errors say each cause once |
//! | `detections` | the detector's output decoder and NMS (arbitrary tensors) | every box finite and ordered, its score within [threshold, 1]; no two kept boxes of a class overlap beyond the NMS threshold |
//!
//! The fuzzing binary (`src/bin/pitchvision-fuzz.rs`, built by `cargo afl`)
//! runs one target on AFL's inputs and aborts on a violation; the
//! regression tests run every target on the seed corpora and on every
//! input that once failed (`fuzz/regressions/`). The seeds come from
//! `fixtures/` ([`seeds`]). How to run it: `docs/reliability.md`.

pub mod alloc_count;
pub mod bytes;
pub mod clauses;
pub mod seeds;
pub mod targets;

pub use alloc_count::CountingAllocator;
pub use bytes::Bytes;

/// An oracle that failed: which, and what it saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation(pub String);

impl core::fmt::Display for Violation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Violation {}

/// Fails with `what` unless `ok`.
pub fn check(ok: bool, what: impl FnOnce() -> String) -> Result<(), Violation> {
    if ok {
        Ok(())
    } else {
        Err(Violation(what()))
    }
}

/// One fuzz target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The core obstacle pipeline, three drivers.
    Obstacles,
    /// The scale-map builder.
    ScaleMap,
    /// The pixel-format decoders.
    Pixels,
    /// The `camera_info` YAML reader.
    CameraInfo,
    /// The detector config TOML reader.
    Config,
    /// The replay frame reader.
    Replay,
    /// The UDP pose packet parser.
    PosePacket,
    /// The detector's output decoder.
    Detections,
}

impl Target {
    /// Every target, in the order `make fuzz` runs them.
    pub const ALL: [Target; 8] = [
        Target::Obstacles,
        Target::ScaleMap,
        Target::Pixels,
        Target::CameraInfo,
        Target::Config,
        Target::Replay,
        Target::PosePacket,
        Target::Detections,
    ];

    /// The target's name (its corpus folder, the binary's argument).
    pub fn name(self) -> &'static str {
        match self {
            Target::Obstacles => "obstacles",
            Target::ScaleMap => "scale_map",
            Target::Pixels => "pixels",
            Target::CameraInfo => "camera_info",
            Target::Config => "config",
            Target::Replay => "replay",
            Target::PosePacket => "pose_packet",
            Target::Detections => "detections",
        }
    }

    /// The target called `name`.
    pub fn from_name(name: &str) -> Option<Target> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Runs the target on one input.
    pub fn run(self, data: &[u8]) -> Result<(), Violation> {
        match self {
            Target::Obstacles => targets::obstacles::run(data),
            Target::ScaleMap => targets::scale_map::run(data),
            Target::Pixels => targets::pixels::run(data),
            Target::CameraInfo => targets::camera_info::run(data),
            Target::Config => targets::config::run(data),
            Target::Replay => targets::replay::run(data),
            Target::PosePacket => targets::pose_packet::run(data),
            Target::Detections => targets::detections::run(data),
        }
    }
}
