//! The UDP pose packet parser (`run --pose-udp`) on arbitrary datagrams.
//!
//! Oracles:
//! - an error says each cause once;
//! - an accepted packet has a finite time and a pose whose rotation is
//!   rigid (orthonormal, right-handed) and whose translation is finite.

use pitchvision_host::run::udp_pose::parse_packet;

use crate::clauses::said_once;
use crate::{check, Violation};

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let (time, pose) = match parse_packet(data) {
        Ok(parsed) => parsed,
        Err(error) => return said_once(&error.into()),
    };
    check(time.is_finite(), || format!("time {time}"))?;
    let transform = pose.camera_to_ground();
    let (rotation, translation) = (transform.rotation(), transform.translation());
    check(translation.is_finite(), || {
        format!("translation {translation}")
    })?;
    let gram = rotation.transpose() * rotation;
    let rigid = (gram - glam::Mat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|v| v.abs() < 1e-3)
        && (rotation.determinant() - 1.0).abs() < 1e-3;
    check(rigid, || format!("rotation {rotation} is not rigid"))
}
