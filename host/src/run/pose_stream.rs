//! A live pose stream: a receiver thread keeps the recent history of
//! timestamped camera poses, and each frame takes the pose nearest its
//! capture time if it lies within the allowed skew, and none otherwise (the
//! frame is then skipped and counted, never processed with a wrong pose).
//!
//! The transport is a [`PoseReceiver`]: UDP datagrams ([`super::udp_pose`])
//! or a ROS 2 topic (`crate::ros2::pose`, feature `ros2`). Whatever the
//! transport, a message it refuses (malformed, not finite, not rigid, of the
//! wrong frames) and a pose stamped more than [`STALE_S`] before the newest
//! one received are counted as refused and logged, never used.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use pitchvision_core::CameraPose;

/// Poses kept, newest last.
const HISTORY: usize = 512;

/// A pose stamped this many seconds before the newest one received is
/// stale: a straggler or a publisher on another clock. It is refused.
pub const STALE_S: f64 = 1.0;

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

    /// The newest timestamp held.
    pub fn newest(&self) -> Option<f64> {
        self.entries.back().map(|(t, _)| *t)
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

/// One step of a transport.
pub enum Received {
    /// A pose and its time on the frames' clock, seconds.
    Pose(f64, CameraPose),
    /// A message that was refused, with the whole log line's text (what it
    /// was, where from, and why).
    Refused(String),
    /// Nothing arrived within the receiver's wait.
    Nothing,
}

/// A pose transport, run on the stream's thread.
pub trait PoseReceiver: Send + 'static {
    /// Waits a short while (about 50 ms at most, so that the stream can
    /// stop) for the next message.
    fn receive(&mut self) -> Received;
}

/// A pose receiver on its own thread, with its history and counts.
pub struct PoseStream {
    history: Arc<(Mutex<PoseHistory>, Condvar)>,
    refused: Arc<AtomicU64>,
    received: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    address: Option<SocketAddr>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl PoseStream {
    /// Starts the thread; `address` is the local socket of a UDP stream.
    pub fn spawn(mut receiver: impl PoseReceiver, address: Option<SocketAddr>) -> Self {
        let history = Arc::new((Mutex::new(PoseHistory::default()), Condvar::new()));
        let refused = Arc::new(AtomicU64::new(0));
        let received = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (history, refused, received, stop) = (
                history.clone(),
                refused.clone(),
                received.clone(),
                stop.clone(),
            );
            std::thread::spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    let why = match receiver.receive() {
                        Received::Nothing => continue,
                        Received::Refused(why) => why,
                        Received::Pose(timestamp, pose) => {
                            let (lock, inserted) = &*history;
                            let Ok(mut history) = lock.lock() else {
                                return;
                            };
                            match history.newest() {
                                Some(newest) if timestamp < newest - STALE_S => format!(
                                    "stale pose refused: stamped {timestamp:.3} s, \
                                     {:.3} s before the newest received ({newest:.3} s)",
                                    newest - timestamp
                                ),
                                _ => {
                                    history.insert(timestamp, pose);
                                    received.fetch_add(1, Ordering::SeqCst);
                                    inserted.notify_all();
                                    continue;
                                }
                            }
                        }
                    };
                    refused.fetch_add(1, Ordering::SeqCst);
                    log::warn!("{why}");
                }
            })
        };
        Self {
            history,
            refused,
            received,
            stop,
            address,
            thread: Some(thread),
        }
    }

    /// The local address of a UDP stream.
    pub fn address(&self) -> Option<SocketAddr> {
        self.address
    }

    /// The pose nearest `timestamp_s` within `max_skew_s`.
    pub fn pose_at(&self, timestamp_s: f64, max_skew_s: f64) -> Option<CameraPose> {
        self.history.0.lock().ok()?.nearest(timestamp_s, max_skew_s)
    }

    /// The pose nearest `timestamp_s` within `max_skew_s`, after waiting up
    /// to `wait` for a pose stamped at or after `timestamp_s` (poses that
    /// lag the frames, as a kinematics process's may). A zero wait is
    /// [`PoseStream::pose_at`].
    pub fn pose_at_waiting(
        &self,
        timestamp_s: f64,
        max_skew_s: f64,
        wait: Duration,
    ) -> Option<CameraPose> {
        let (lock, inserted) = &*self.history;
        let mut history = lock.lock().ok()?;
        let deadline = Instant::now() + wait;
        while history.newest().is_none_or(|newest| newest < timestamp_s) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            history = inserted.wait_timeout(history, left).ok()?.0;
        }
        history.nearest(timestamp_s, max_skew_s)
    }

    /// Poses received and kept so far.
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::SeqCst)
    }

    /// Messages refused so far (each also logged).
    pub fn refused(&self) -> u64 {
        self.refused.load(Ordering::SeqCst)
    }

    /// Waits up to `timeout` until `received() + refused()` reaches `count`;
    /// whether it did.
    pub fn wait_for(&self, count: u64, timeout: Duration) -> bool {
        let start = Instant::now();
        while self.received() + self.refused() < count {
            if start.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        true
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
        assert_eq!(history.newest(), Some(1.1));
    }

    /// Hands out a fixed list of steps, then nothing.
    struct Script(std::vec::IntoIter<Received>);

    impl PoseReceiver for Script {
        fn receive(&mut self) -> Received {
            self.0.next().unwrap_or_else(|| {
                std::thread::sleep(Duration::from_millis(1));
                Received::Nothing
            })
        }
    }

    #[test]
    fn stale_and_refused_messages_are_counted_not_kept() {
        let steps = vec![
            Received::Pose(10.0, pose(10.0)),
            Received::Refused("bad".into()),
            // Within STALE_S of the newest: kept, in order.
            Received::Pose(9.5, pose(5.0)),
            Received::Pose(8.9, pose(20.0)),
            Received::Pose(12.0, pose(30.0)),
        ];
        let stream = PoseStream::spawn(Script(steps.into_iter()), None);
        // Waits for the pose at 12.0, the last one sent.
        assert_eq!(
            stream.pose_at_waiting(11.9, 0.5, Duration::from_secs(5)),
            Some(pose(30.0))
        );
        assert!(stream.wait_for(5, Duration::from_secs(5)));
        assert_eq!((stream.received(), stream.refused()), (3, 2));
        assert_eq!(stream.pose_at(9.5, 0.01), Some(pose(5.0)));
        assert_eq!(stream.pose_at(8.9, 0.01), None);
        assert_eq!(stream.pose_at(12.0, 0.0), Some(pose(30.0)));
    }
}
