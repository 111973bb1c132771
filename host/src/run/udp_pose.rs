//! The UDP pose stream: the robot's motion process sends one JSON datagram
//! per pose, `{"timestamp_s": 12.345, "height_m": …, "pitch_deg": …,
//! "roll_deg": …, "yaw_deg": …}` or with `"camera_to_ground"` instead of the
//! angles (the `POSE.json` forms plus a timestamp on the frames' clock).
//! Frames take poses from it through a [`PoseStream`] (time matching, skew
//! guard); malformed datagrams are logged and counted as refused.

use std::net::UdpSocket;
use std::time::Duration;

use anyhow::Context;
use pitchvision_core::CameraPose;

use super::pose_stream::{PoseReceiver, PoseStream, Received};
use crate::pose_file::PoseSpec;

/// Why a pose datagram was refused (it is counted as refused and logged).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PacketError {
    /// The bytes are not JSON.
    #[error("not JSON")]
    NotJson(#[source] serde_json::Error),
    /// JSON, but not an object.
    #[error("not a JSON object")]
    NotObject,
    /// No `timestamp_s`, or one that is not a finite number.
    #[error("no finite timestamp_s")]
    NoTimestamp,
    /// The pose's fields are missing or of the wrong type.
    #[error("pose")]
    Fields(#[source] serde_json::Error),
    /// The pose itself is refused (a camera below the field, a matrix that
    /// is not rigid…).
    #[error(transparent)]
    Pose(#[from] pitchvision_core::PoseError),
}

/// Parses one datagram into its timestamp and pose.
pub fn parse_packet(bytes: &[u8]) -> Result<(f64, CameraPose), PacketError> {
    let mut value: serde_json::Value =
        serde_json::from_slice(bytes).map_err(PacketError::NotJson)?;
    let object = value.as_object_mut().ok_or(PacketError::NotObject)?;
    let timestamp = object
        .remove("timestamp_s")
        .and_then(|t| t.as_f64())
        .filter(|t| t.is_finite())
        .ok_or(PacketError::NoTimestamp)?;
    let pose = PoseSpec::from_value(value)
        .map_err(PacketError::Fields)?
        .to_pose()?;
    Ok((timestamp, pose))
}

/// The UDP transport of a [`PoseStream`].
struct UdpReceiver {
    socket: UdpSocket,
    buffer: [u8; 2048],
}

impl PoseReceiver for UdpReceiver {
    fn receive(&mut self) -> Received {
        let Ok((length, from)) = self.socket.recv_from(&mut self.buffer) else {
            return Received::Nothing;
        };
        match parse_packet(&self.buffer[..length]) {
            Ok((timestamp, pose)) => Received::Pose(timestamp, pose),
            Err(error) => Received::Refused(format!(
                "malformed pose datagram from {from}: {:#}",
                anyhow::Error::from(error)
            )),
        }
    }
}

impl PoseStream {
    /// Listens for pose datagrams on `address` (`127.0.0.1:0` picks a free
    /// port; [`PoseStream::address`] says which).
    pub fn bind(address: &str) -> anyhow::Result<Self> {
        let socket = UdpSocket::bind(address)
            .with_context(|| format!("cannot listen for poses on {address}"))?;
        socket.set_read_timeout(Some(Duration::from_millis(50)))?;
        let local = socket.local_addr()?;
        let receiver = UdpReceiver {
            socket,
            buffer: [0; 2048],
        };
        Ok(Self::spawn(receiver, Some(local)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(pitch_deg: f32) -> CameraPose {
        CameraPose::from_height_and_angles(0.5, 0.0, pitch_deg.to_radians(), 0.0).unwrap()
    }

    #[test]
    fn packets_parse_or_say_why_not() {
        let (t, p) = parse_packet(br#"{"timestamp_s": 2.5, "height_m": 0.5, "pitch_deg": 10, "roll_deg": 0, "yaw_deg": 0}"#).unwrap();
        assert_eq!((t, p), (2.5, pose(10.0)));
        let why = |bytes: &[u8]| parse_packet(bytes).unwrap_err();
        assert!(matches!(why(b"garbage"), PacketError::NotJson(_)));
        assert!(matches!(why(br#"[1, 2]"#), PacketError::NotObject));
        assert!(matches!(
            why(br#"{"height_m": 0.5}"#),
            PacketError::NoTimestamp
        ));
        assert!(matches!(
            why(br#"{"timestamp_s": 1, "height_m": 0.5}"#),
            PacketError::Fields(_)
        ));
        assert!(matches!(
            why(br#"{"timestamp_s": 1, "height_m": -1, "pitch_deg": 0, "roll_deg": 0, "yaw_deg": 0}"#),
            PacketError::Pose(_)
        ));
    }

    #[test]
    fn datagrams_on_loopback() {
        let stream = PoseStream::bind("127.0.0.1:0").unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        for packet in [
            &br#"{"timestamp_s": 0.0, "height_m": 0.5, "pitch_deg": 10, "roll_deg": 0, "yaw_deg": 0}"#[..],
            b"not json",
            br#"{"timestamp_s": 0.1, "height_m": 0.5, "pitch_deg": 20, "roll_deg": 0, "yaw_deg": 0}"#,
        ] {
            sender.send_to(packet, stream.address().unwrap()).unwrap();
        }
        assert!(stream.wait_for(3, Duration::from_secs(1)));
        assert_eq!((stream.received(), stream.refused()), (2, 1));
        assert_eq!(stream.pose_at(0.09, 0.02), Some(pose(20.0)));
        assert_eq!(stream.pose_at(0.05, 0.02), None);
    }
}
