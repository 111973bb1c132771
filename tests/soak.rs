//! Soak: 10 000 frames through `pitchvision run`'s loop with flat memory.
//!
//! The source cycles the fixture frames (halved to the 320×240 camera) with
//! their sidecar poses, behind the same `FrameSource` trait as the cameras;
//! it reads the process's resident memory (`/proc/self/statm`) after frame
//! 1 000 and after the last frame, while the run is going on. Growth must stay
//! under 4 MiB (a per-frame leak of 400 bytes would show). It is a test
//! binary of its own, the only test in it, so no other test allocates in
//! the process it measures (cargo runs test binaries one after another).
//! The config is the tools' default, the field model.

use std::sync::atomic::AtomicBool;

use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_host::capture::{Frame, FrameSource, ReplaySource, SourceError};
use pitchvision_host::image_file::{rgb_image, RgbImage};
use pitchvision_host::run::{run, Emit, PoseSource, RunOptions};
use pitchvision_testkit::{camera, fixture};

const FRAMES: u64 = 10_000;

fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("Linux /proc");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

/// 2×2 box downscale.
fn halve(frame: &RgbImage) -> RgbImage {
    let (width, height) = (frame.width() / 2, frame.height() / 2);
    let pixels = frame.as_slice();
    let mut data = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height as usize {
        for x in 0..width as usize {
            for c in 0..3 {
                let at = |dx: usize, dy: usize| {
                    pixels[((2 * y + dy) * frame.width() as usize + 2 * x + dx) * 3 + c] as u32
                };
                data.push(((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8);
            }
        }
    }
    rgb_image(data, width, height).unwrap()
}

struct Cycle {
    frames: Vec<Frame>,
    next: u64,
    resident_at_1000: u64,
    resident_at_end: u64,
}

impl FrameSource for Cycle {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        match self.next {
            1_000 => self.resident_at_1000 = resident_bytes(),
            FRAMES => {
                self.resident_at_end = resident_bytes();
                return Ok(None);
            }
            _ => {}
        }
        let template = &self.frames[(self.next % self.frames.len() as u64) as usize];
        self.next += 1;
        Ok(Some(Frame {
            name: format!("soak-{}", self.next),
            timestamp_s: self.next as f64 / 30.0,
            rgb: template.rgb.clone(),
            pose: template.pose,
            camera: None,
            sidecar: None,
        }))
    }

    fn name(&self) -> String {
        "soak".into()
    }
}

#[test]
fn ten_thousand_frames_with_flat_memory() {
    let mut replay = ReplaySource::open(&fixture("frames")).unwrap();
    let mut frames = Vec::new();
    while let Some(frame) = replay.next_frame().unwrap() {
        if frame.rgb.width() == 640 {
            frames.push(Frame {
                rgb: halve(&frame.rgb),
                ..frame
            });
        }
    }
    assert!(frames.len() >= 10);
    let mut source = Cycle {
        frames,
        next: 0,
        resident_at_1000: 0,
        resident_at_end: 0,
    };
    let options = RunOptions {
        camera: Some(camera("wide_320x240.yaml")),
        poses: PoseSource::Sidecar,
        obstacles: ObstacleConfig::adaptive(),
        out: None,
        emit: Emit::Stdout,
        overlay_every: 0,
        max_frames: 0,
        threads: 1,
        view: None,
        publisher: None,
    };
    let summary = run(
        &options,
        &mut source,
        None,
        &AtomicBool::new(false),
        &mut std::io::sink(),
    )
    .unwrap();
    assert_eq!(summary.frames, FRAMES);
    assert_eq!(summary.processed, FRAMES);
    let growth = source.resident_at_end as i64 - source.resident_at_1000 as i64;
    eprintln!(
        "resident {} MiB after 1000 frames, {} MiB after {FRAMES}; p50 {:.2} ms",
        source.resident_at_1000 >> 20,
        source.resident_at_end >> 20,
        summary.latency_ms_p50
    );
    assert!(growth < 4 << 20, "resident memory grew by {growth} bytes");
}
