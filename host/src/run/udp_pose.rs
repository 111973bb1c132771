//! The live pose stream: the robot's motion process sends one JSON datagram
//! per pose, `{"timestamp_s": 12.345, "height_m": …, "pitch_deg": …,
//! "roll_deg": …, "yaw_deg": …}` or with `"camera_to_ground"` instead of the
//! angles (the `POSE.json` forms plus a timestamp on the frames' clock). A
//! receiver thread keeps the recent history; each frame takes the pose
//! nearest its capture time if it is within the allowed skew, and none
//! otherwise (the frame is then skipped and counted, never processed with a
//! wrong pose). Malformed datagrams are logged and counted.

use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context;
use pitchvision_core::CameraPose;

use crate::pose_file::PoseSpec;

/// Poses kept, newest last.
const HISTORY: usize = 512;

/// A bounded, time-ordered pose history.
#[derive(Debug, Default)]
pub struct PoseHistory {
    entries: VecDeque<(f64, CameraPose)>,
}

impl PoseHistory {
    /// Adds a pose; out-of-order poses are inserted in place; the oldest fall
    /// off beyond the capacity.
    pub fn insert(&mut self, timestamp_s: f64, pose: CameraPose) {
        let at = self.entries.partition_point(|(t, _)| *t <= timestamp_s);
        self.entries.insert(at, (timestamp_s, pose));
        while self.entries.len() > HISTORY {
            self.entries.pop_front();
        }
    }

    /// The pose nearest `timestamp_s`, if within `max_skew_s`.
    pub fn nearest(&self, timestamp_s: f64, max_skew_s: f64) -> Option<CameraPose> {
        let at = self.entries.partition_point(|(t, _)| *t < timestamp_s);
        [at.checked_sub(1), Some(at)]
            .into_iter()
            .flatten()
            .filter_map(|i| self.entries.get(i))
            .map(|(t, pose)| ((t - timestamp_s).abs(), pose))
            .filter(|(skew, _)| *skew <= max_skew_s)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, pose)| *pose)
    }
}

/// Why a pose datagram was refused (it is counted as malformed and logged).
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

/// A UDP pose receiver on its own thread.
pub struct PoseStream {
    history: Arc<Mutex<PoseHistory>>,
    malformed: Arc<AtomicU64>,
    received: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    address: SocketAddr,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl PoseStream {
    /// Listens on `address` (`127.0.0.1:0` picks a free port).
    pub fn bind(address: &str) -> anyhow::Result<Self> {
        let socket = UdpSocket::bind(address)
            .with_context(|| format!("cannot listen for poses on {address}"))?;
        socket.set_read_timeout(Some(Duration::from_millis(50)))?;
        let local = socket.local_addr()?;
        let history = Arc::new(Mutex::new(PoseHistory::default()));
        let malformed = Arc::new(AtomicU64::new(0));
        let received = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (history, malformed, received, stop) = (
                history.clone(),
                malformed.clone(),
                received.clone(),
                stop.clone(),
            );
            std::thread::spawn(move || {
                let mut buffer = [0u8; 2048];
                while !stop.load(Ordering::SeqCst) {
                    let Ok((length, from)) = socket.recv_from(&mut buffer) else {
                        continue;
                    };
                    match parse_packet(&buffer[..length]) {
                        Ok((timestamp, pose)) => {
                            received.fetch_add(1, Ordering::SeqCst);
                            if let Ok(mut history) = history.lock() {
                                history.insert(timestamp, pose);
                            }
                        }
                        Err(error) => {
                            malformed.fetch_add(1, Ordering::SeqCst);
                            log::warn!("malformed pose datagram from {from}: {error:#}");
                        }
                    }
                }
            })
        };
        Ok(Self {
            history,
            malformed,
            received,
            stop,
            address: local,
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// The pose nearest `timestamp_s` within `max_skew_s`.
    pub fn pose_at(&self, timestamp_s: f64, max_skew_s: f64) -> Option<CameraPose> {
        self.history.lock().ok()?.nearest(timestamp_s, max_skew_s)
    }

    /// Valid poses received so far.
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::SeqCst)
    }

    /// Malformed datagrams so far.
    pub fn malformed(&self) -> u64 {
        self.malformed.load(Ordering::SeqCst)
    }
}

impl Drop for PoseStream {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(pitch_deg: f32) -> CameraPose {
        CameraPose::from_height_and_angles(0.5, 0.0, pitch_deg.to_radians(), 0.0).unwrap()
    }

    #[test]
    fn nearest_within_skew() {
        let mut history = PoseHistory::default();
        history.insert(1.0, pose(10.0));
        history.insert(1.1, pose(20.0));
        history.insert(1.05, pose(15.0));
        assert_eq!(history.nearest(1.06, 0.02), Some(pose(15.0)));
        assert_eq!(history.nearest(1.09, 0.02), Some(pose(20.0)));
        assert_eq!(history.nearest(1.3, 0.02), None);
        assert_eq!(history.nearest(0.5, 0.1), None);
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
            sender.send_to(packet, stream.address()).unwrap();
        }
        // Bounded wait for the receiver thread.
        for _ in 0..100 {
            if stream.received() + stream.malformed() == 3 {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!((stream.received(), stream.malformed()), (2, 1));
        assert_eq!(stream.pose_at(0.09, 0.02), Some(pose(20.0)));
        assert_eq!(stream.pose_at(0.05, 0.02), None);
    }
}
