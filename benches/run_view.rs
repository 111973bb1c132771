//! What the live view costs `pitchvision run` with no page open: the same
//! run of 60 frames (robots_near_640x480, decoded once, handed out from
//! memory) without a view and with one that nobody watches, side by side
//! in one run. The view then records the counts of each frame and moves
//! the last frame aside; it copies nothing.

use std::sync::atomic::AtomicBool;

use criterion::{criterion_group, criterion_main, Criterion};
use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_host::capture::{Frame, FrameSource, SourceError};
use pitchvision_host::image_file::{load_rgb, RgbImage};
use pitchvision_host::run::{run, Emit, PoseSource, RunOptions};
use pitchvision_host::view::ViewServer;
use pitchvision_testkit::fixture;

const FRAMES: usize = 60;

/// One frame `left` more times.
struct Repeat {
    rgb: RgbImage,
    left: usize,
}

impl FrameSource for Repeat {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        Ok(Some(Frame {
            name: format!("frame{}", self.left),
            timestamp_s: self.left as f64 / 30.0,
            rgb: self.rgb.clone(),
            pose: None,
            camera: None,
            sidecar: None,
        }))
    }

    fn name(&self) -> String {
        "memory".into()
    }
}

fn run_view(c: &mut Criterion) {
    let sidecar = fixture("frames/robots_near_640x480.json");
    let rgb = load_rgb(&fixture("frames/robots_near_640x480.png")).unwrap();
    let camera = pitchvision_host::camera_info::load_camera(&sidecar).unwrap();
    let pose = pitchvision_host::pose_file::load_pose(&sidecar).unwrap();
    let config = ObstacleConfig::adaptive();
    let server = ViewServer::start("127.0.0.1:0", config).unwrap();
    let options = |view| RunOptions {
        camera: Some(camera),
        poses: PoseSource::Fixed(pose),
        obstacles: config,
        out: None,
        emit: Emit::Stdout,
        overlay_every: 0,
        max_frames: 0,
        threads: 1,
        view,
        publisher: None,
    };
    let (without, unwatched) = (options(None), options(Some(server.state())));
    let stop = AtomicBool::new(false);
    let mut group = c.benchmark_group("run_640x480_60_frames");
    group.sample_size(10);
    for (name, options) in [("without_view", &without), ("view_unwatched", &unwatched)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut source = Repeat {
                    rgb: rgb.clone(),
                    left: FRAMES,
                };
                let mut lines = std::io::sink();
                run(options, &mut source, None, &stop, &mut lines).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, run_view);
criterion_main!(benches);
