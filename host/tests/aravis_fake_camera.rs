//! The Aravis backend against Aravis's own simulated GigE Vision camera
//! (`ArvGvFakeCamera`, a real GVCP/GVSP peer on 127.0.0.1), through the same
//! `--source aravis:…` path the robot uses: 1440×1088 BayerRG8 frames,
//! demosaiced, then the camera disappears and comes back, and the live
//! source reopens it; then the same camera by its Aravis ID, at a camera
//! file's size.
//!
//! One test function on purpose: fake GigE cameras on one port must not run
//! side by side.
#![cfg(feature = "aravis")]

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use pitchvision_host::capture::{open_source, CaptureSettings};
use pitchvision_host::capture::{FrameSource, SourceError};

fn fake_camera() -> aravis::GvFakeCamera {
    let camera = aravis::GvFakeCamera::new(Some("127.0.0.1"), Some("PV01"));
    let started = Instant::now();
    while !camera.is_running() {
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "the fake camera did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    camera
}

/// The next frame within `timeout`, counting bad frames on the way.
fn next_frame(
    source: &mut dyn FrameSource,
    timeout: Duration,
    bad: &mut u32,
) -> pitchvision_host::capture::Frame {
    let started = Instant::now();
    loop {
        assert!(started.elapsed() < timeout, "no frame within {timeout:?}");
        match source.next_frame() {
            Ok(Some(frame)) => return frame,
            Ok(None) => panic!("the live source ended"),
            Err(SourceError::BadFrame(error)) => {
                eprintln!("bad frame: {error:#}");
                *bad += 1;
            }
            Err(SourceError::Lost(error)) => panic!("not reopened: {error:#}"),
        }
    }
}

#[test]
fn bayer_frames_from_the_fake_gige_camera_survive_a_disconnect() {
    let _ = env_logger::builder().is_test(true).try_init();
    let camera = fake_camera();
    let settings = CaptureSettings::from_config_text(
        "[capture]\nwidth = 1440\nheight = 1088\npixel_format = \"BayerRG8\"\n\
         frame_rate_hz = 20.0\npacket_size = 8000\nlost_after_s = 1.0\nreconnect_max_s = 0.5\n",
    )
    .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let mut source = open_source("aravis:127.0.0.1", &settings, stop.clone()).unwrap();
    let mut bad = 0;

    let mut last_time = f64::NEG_INFINITY;
    for _ in 0..5 {
        let frame = next_frame(source.as_mut(), Duration::from_secs(10), &mut bad);
        assert_eq!((frame.rgb.width(), frame.rgb.height()), (1440, 1088));
        assert_eq!(frame.rgb.as_slice().len(), 1440 * 1088 * 3);
        assert!(frame.timestamp_s > last_time);
        last_time = frame.timestamp_s;
        // The fake camera draws a pattern, not a flat field.
        let (min, max) = frame
            .rgb
            .as_slice()
            .iter()
            .fold((255u8, 0u8), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        assert!(max > min + 50, "flat frame {min}..{max}");
    }

    // Unplug: the fake camera goes away; the source notices and keeps trying.
    drop(camera);
    std::thread::sleep(Duration::from_millis(2500));
    let camera = fake_camera();
    let replugged_at = pitchvision_host::capture::wall_clock_s();
    // Frames captured before the unplug may still be on their way; the test
    // waits for one captured after the new camera came up.
    let started = Instant::now();
    let frame = loop {
        let frame = next_frame(source.as_mut(), Duration::from_secs(30), &mut bad);
        if frame.timestamp_s > replugged_at {
            break frame;
        }
        assert!(started.elapsed() < Duration::from_secs(30));
    };
    assert_eq!((frame.rgb.width(), frame.rgb.height()), (1440, 1088));
    let stats = source.stats();
    assert_eq!(stats.reconnects, 1, "{stats:?}");
    eprintln!("bad frames: {bad}, stats: {stats:?}");
    drop(source);

    // By its Aravis ID, at the size of a camera file: the camera answers
    // discovery on the network interface too, and is reopened by its
    // address so that its stream reaches loopback.
    let camera_file = pitchvision_core::CameraModel::new(
        pitchvision_core::Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
        },
        pitchvision_core::Distortion::None,
    )
    .unwrap();
    let sized = CaptureSettings::from_config_text("[capture]\nframe_rate_hz = 20.0\n")
        .unwrap()
        .with_frame_size_of(&camera_file)
        .unwrap();
    let mut source = open_source("aravis:Aravis-Fake-PV01", &sized, stop.clone()).unwrap();
    for _ in 0..3 {
        let frame = next_frame(source.as_mut(), Duration::from_secs(10), &mut bad);
        assert_eq!((frame.rgb.width(), frame.rgb.height()), (640, 480));
    }
    drop(source);

    // Wrong settings and unknown cameras are clean errors at start-up.
    let message = |spec: &str, config: &str| {
        let settings = CaptureSettings::from_config_text(config).unwrap();
        format!(
            "{:#}",
            open_source(spec, &settings, stop.clone())
                .err()
                .unwrap_or_else(|| panic!("{spec} with {config:?} opened"))
        )
    };
    let text = message("aravis:127.0.0.1", "[capture]\npixel_format = \"Mono16\"");
    assert!(text.contains("not converted"), "{text}");
    let text = message("aravis:127.0.0.1", "[capture]\nwidth = 100000");
    assert!(text.contains("outside the camera"), "{text}");
    let text = message("aravis:No-Such-Camera", "");
    assert!(text.contains("No-Such-Camera"), "{text}");
    drop(camera);
}
