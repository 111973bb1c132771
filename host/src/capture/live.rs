//! Live capture around any [`FrameSource`]: a capture thread with a
//! latest-frame policy, and reopening of a lost camera with backoff.
//!
//! The capture thread grabs frames as fast as the camera delivers them and
//! keeps only the newest in a one-frame mailbox: when processing is slower
//! than the camera, the stale frame is replaced (and counted in
//! [`SourceStats::dropped_stale`]) instead of queueing up latency. Bad frames
//! are passed on one by one so the run counts each of them.
//!
//! When the backend reports [`SourceError::Lost`] (or the camera cannot be
//! opened again), the thread drops it and calls the opener again after
//! 100 ms, doubling up to the configured maximum, until it succeeds or the run
//! stops. The first open happens before [`LiveSource::start`] returns, so a
//! wrong camera name or setting is a clean error at start-up.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::time::Duration;

use super::source::{Frame, FrameSource, SourceError, SourceStats};

/// Opens (or reopens) the camera; runs on the capture thread.
pub type Opener = Box<dyn FnMut() -> anyhow::Result<Box<dyn FrameSource>> + Send>;

/// First wait before reopening a lost camera; it doubles up to the maximum.
pub const FIRST_RETRY: Duration = Duration::from_millis(100);

#[derive(Default)]
struct Mailbox {
    latest: Option<Frame>,
    bad_frames: u64,
    last_bad: Option<String>,
    ended: bool,
    stats: SourceStats,
}

struct Shared {
    mailbox: Mutex<Mailbox>,
    ready: Condvar,
    stop: AtomicBool,
}

/// A live camera behind the latest-frame policy and reconnection.
pub struct LiveSource {
    name: String,
    shared: Arc<Shared>,
    run_stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl LiveSource {
    /// Starts the capture thread. `stop` (the run's SIGINT/SIGTERM flag) ends
    /// it as well; `max_retry` bounds the reconnection backoff.
    pub fn start(
        name: &str,
        mut opener: Opener,
        max_retry: Duration,
        stop: Arc<AtomicBool>,
    ) -> anyhow::Result<Self> {
        let shared = Arc::new(Shared {
            mailbox: Mutex::new(Mailbox::default()),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let (opened_tx, opened_rx) = mpsc::channel::<anyhow::Result<()>>();
        let thread = {
            let (shared, run_stop, name) = (shared.clone(), stop.clone(), name.to_owned());
            std::thread::Builder::new()
                .name(format!("capture {name}"))
                .spawn(move || {
                    let source = match opener() {
                        Ok(source) => {
                            let _ = opened_tx.send(Ok(()));
                            source
                        }
                        Err(error) => {
                            let _ = opened_tx.send(Err(error));
                            return;
                        }
                    };
                    capture_loop(&name, source, opener, max_retry, &shared, &run_stop);
                    if let Ok(mut mailbox) = shared.mailbox.lock() {
                        mailbox.ended = true;
                    }
                    shared.ready.notify_all();
                })?
        };
        match opened_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(error)) => {
                let _ = thread.join();
                return Err(error.context(format!("cannot open {name}")));
            }
            Err(_) => anyhow::bail!("the capture thread of {name} ended at start-up"),
        }
        log::info!("{name}: capturing");
        Ok(Self {
            name: name.to_owned(),
            shared,
            run_stop: stop,
            thread: Some(thread),
        })
    }
}

fn capture_loop(
    name: &str,
    first: Box<dyn FrameSource>,
    mut opener: Opener,
    max_retry: Duration,
    shared: &Shared,
    run_stop: &AtomicBool,
) {
    let stopped = || shared.stop.load(Ordering::SeqCst) || run_stop.load(Ordering::SeqCst);
    let mut source = Some(first);
    loop {
        if stopped() {
            return;
        }
        let Some(current) = source.as_mut() else {
            // The lost camera is closed before it is reopened, so its
            // connection (a GigE camera's control channel) is released.
            let mut wait = FIRST_RETRY;
            source = loop {
                // Sleep in small steps so a stop request is seen quickly.
                let mut slept = Duration::ZERO;
                while slept < wait {
                    if stopped() {
                        return;
                    }
                    let step = Duration::from_millis(20).min(wait - slept);
                    std::thread::sleep(step);
                    slept += step;
                }
                match opener() {
                    Ok(source) => break Some(source),
                    Err(error) => {
                        wait = (wait * 2).min(max_retry.max(FIRST_RETRY));
                        log::warn!("{name}: {error:#}; next try in {wait:?}");
                    }
                }
            };
            if let Ok(mut mailbox) = shared.mailbox.lock() {
                mailbox.stats.reconnects += 1;
            }
            log::info!("{name}: reopened");
            continue;
        };
        match current.next_frame() {
            Ok(Some(frame)) => {
                if let Ok(mut mailbox) = shared.mailbox.lock() {
                    if mailbox.latest.replace(frame).is_some() {
                        mailbox.stats.dropped_stale += 1;
                    }
                }
                shared.ready.notify_all();
            }
            Ok(None) => return,
            Err(SourceError::BadFrame(error)) => {
                if let Ok(mut mailbox) = shared.mailbox.lock() {
                    mailbox.bad_frames += 1;
                    mailbox.last_bad = Some(format!("{error:#}"));
                }
                shared.ready.notify_all();
            }
            Err(SourceError::Lost(error)) => {
                log::error!("{name}: {error:#}; reopening");
                source = None;
            }
        }
    }
}

impl FrameSource for LiveSource {
    /// Waits for the newest frame; `Ok(None)` once the thread has ended (the
    /// run was stopped or the camera's stream ended).
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        let Ok(mut mailbox) = self.shared.mailbox.lock() else {
            return Ok(None);
        };
        loop {
            if mailbox.bad_frames > 0 {
                mailbox.bad_frames -= 1;
                let message = mailbox.last_bad.clone().unwrap_or_default();
                return Err(SourceError::BadFrame(anyhow::anyhow!(message)));
            }
            if let Some(frame) = mailbox.latest.take() {
                return Ok(Some(frame));
            }
            if mailbox.ended || self.run_stop.load(Ordering::SeqCst) {
                return Ok(None);
            }
            // A timed wait, so a stop request ends the wait too.
            mailbox = match self
                .shared
                .ready
                .wait_timeout(mailbox, Duration::from_millis(50))
            {
                Ok((guard, _)) => guard,
                Err(_) => return Ok(None),
            };
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn stats(&self) -> SourceStats {
        self.shared
            .mailbox
            .lock()
            .map(|m| m.stats)
            .unwrap_or_default()
    }
}

impl Drop for LiveSource {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicU64;
    use std::time::Instant;

    use super::*;
    use crate::image_file::rgb_image;

    /// A camera that delivers `frames` frames every `period`, reports a bad
    /// frame at each index in `bad`, and is lost after `lose_after` frames.
    struct MockCamera {
        next: u64,
        period: Duration,
        bad: Vec<u64>,
        lose_after: Option<u64>,
        frames: u64,
    }

    impl FrameSource for MockCamera {
        fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
            if self.next == self.frames {
                return Ok(None);
            }
            if Some(self.next) == self.lose_after {
                self.lose_after = None;
                return Err(SourceError::Lost(anyhow::anyhow!("unplugged")));
            }
            std::thread::sleep(self.period);
            let index = self.next;
            self.next += 1;
            if self.bad.contains(&index) {
                return Err(SourceError::BadFrame(anyhow::anyhow!("truncated {index}")));
            }
            Ok(Some(Frame {
                name: index.to_string(),
                timestamp_s: index as f64,
                rgb: rgb_image(vec![0; 3], 1, 1).expect("a 1×1 image"),
                pose: None,
                camera: None,
                sidecar: None,
            }))
        }

        fn name(&self) -> String {
            "mock".into()
        }
    }

    fn drain(source: &mut LiveSource, per_frame: Duration) -> (Vec<u64>, u64) {
        let (mut seen, mut bad) = (Vec::new(), 0);
        loop {
            match source.next_frame() {
                Ok(Some(frame)) => {
                    seen.push(frame.name.parse().unwrap());
                    std::thread::sleep(per_frame);
                }
                Ok(None) => return (seen, bad),
                Err(SourceError::BadFrame(_)) => bad += 1,
                Err(SourceError::Lost(_)) => panic!("a live source reopens instead"),
            }
        }
    }

    #[test]
    fn slow_processing_drops_stale_frames_and_counts_them() {
        let opener: Opener = Box::new(|| {
            Ok(Box::new(MockCamera {
                next: 0,
                period: Duration::from_millis(2),
                bad: vec![5],
                lose_after: None,
                frames: 60,
            }))
        });
        let stop = Arc::new(AtomicBool::new(false));
        let mut source = LiveSource::start("mock", opener, Duration::from_secs(1), stop).unwrap();
        let (seen, bad) = drain(&mut source, Duration::from_millis(10));
        let stats = source.stats();
        assert_eq!(bad, 1);
        // Every captured frame is either processed or counted as dropped.
        assert_eq!(
            seen.len() as u64 + stats.dropped_stale + bad,
            60,
            "{stats:?}"
        );
        assert!(stats.dropped_stale > 20, "{stats:?}");
        // Newest first: what is processed only moves forward.
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "{seen:?}");
        assert_eq!(*seen.last().unwrap(), 59);
    }

    #[test]
    fn a_lost_camera_is_reopened_with_backoff() {
        let opens = Arc::new(AtomicU64::new(0));
        let opener: Opener = {
            let opens = opens.clone();
            Box::new(move || {
                let n = opens.fetch_add(1, Ordering::SeqCst);
                // Open 0 works and is lost after 3 frames; opens 1 and 2 fail
                // (still unplugged); open 3 works to the end.
                match n {
                    1 | 2 => anyhow::bail!("no such camera"),
                    _ => Ok(Box::new(MockCamera {
                        next: 0,
                        period: Duration::from_millis(1),
                        bad: vec![],
                        lose_after: (n == 0).then_some(3),
                        frames: if n == 0 { 100 } else { 5 },
                    })),
                }
            })
        };
        let stop = Arc::new(AtomicBool::new(false));
        let started = Instant::now();
        let mut source = LiveSource::start("mock", opener, Duration::from_secs(1), stop).unwrap();
        let (seen, _) = drain(&mut source, Duration::from_millis(20));
        assert_eq!(opens.load(Ordering::SeqCst), 4);
        assert_eq!(source.stats().reconnects, 1);
        // Backoff 100 + 200 + 400 ms before the fourth open.
        assert!(started.elapsed() >= Duration::from_millis(700));
        assert_eq!(*seen.last().unwrap(), 4, "{seen:?}");
    }

    #[test]
    fn a_camera_that_cannot_open_is_an_error_at_start_up() {
        let opener: Opener = Box::new(|| anyhow::bail!("no camera named X"));
        let stop = Arc::new(AtomicBool::new(false));
        let error = LiveSource::start("aravis:X", opener, Duration::from_secs(1), stop)
            .err()
            .unwrap();
        assert!(format!("{error:#}").contains("no camera named X"));
    }

    #[test]
    fn stop_ends_a_source_that_waits_for_a_camera() {
        let opener: Opener = Box::new(|| {
            Ok(Box::new(MockCamera {
                next: 0,
                period: Duration::from_millis(1),
                bad: vec![],
                lose_after: Some(0),
                frames: 10,
            }))
        });
        let stop = Arc::new(AtomicBool::new(false));
        let mut source =
            LiveSource::start("mock", opener, Duration::from_secs(5), stop.clone()).unwrap();
        stop.store(true, Ordering::SeqCst);
        let started = Instant::now();
        assert!(matches!(source.next_frame(), Ok(None) | Ok(Some(_))));
        drop(source);
        assert!(started.elapsed() < Duration::from_secs(1));
    }
}
