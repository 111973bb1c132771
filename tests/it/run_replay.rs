//! `pitchvision run` on replayed frames: deterministic JSON lines, and every
//! frame that cannot be processed is skipped and counted.

use std::path::Path;

use pitchvision_host::cli::run_with_args;
use pitchvision_testkit::{fixture, fixture_frames};

fn run(args: &[&str]) -> anyhow::Result<serde_json::Value> {
    let mut out = Vec::new();
    let mut all = vec!["pitchvision", "run"];
    all.extend_from_slice(args);
    run_with_args(all, &mut out)?;
    Ok(serde_json::from_slice(&out).expect("summary JSON"))
}

/// The JSON lines without their timings.
fn lines_without_timings(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("frames.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("timings_ms");
            v
        })
        .collect()
}

#[test]
fn replay_is_deterministic() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let source = format!("dir:{}", fixture("frames").display());
    for out in [a.path(), b.path()] {
        let summary = run(&[
            "--source",
            &source,
            "--out",
            out.to_str().unwrap(),
            "--overlay-every",
            "0",
        ])
        .unwrap();
        assert_eq!(summary["processed"], summary["frames"]);
        assert_eq!(summary["skipped_no_pose"], 0);
    }
    let (la, lb) = (
        lines_without_timings(a.path()),
        lines_without_timings(b.path()),
    );
    assert!(la.len() >= 12);
    assert_eq!(la, lb);
    // Obstacles are in it.
    assert!(la
        .iter()
        .any(|l| !l["obstacles"]["points"].as_array().unwrap().is_empty()));
}

#[test]
fn frames_that_cannot_be_processed_are_counted() {
    let frames = tempfile::tempdir().unwrap();
    let copy = |name: &str, to: &str| {
        std::fs::copy(fixture(&format!("frames/{name}")), frames.path().join(to)).unwrap()
    };
    copy("robots_near_640x480.png", "a.png");
    copy("robots_near_640x480.json", "a.json");
    copy("ball_near_640x480.png", "b.png");
    copy("ball_near_640x480.json", "b.json");
    copy("lines_only_640x480.png", "c.png"); // no sidecar: no pose, no camera
    std::fs::write(frames.path().join("d.png"), b"not a png").unwrap();
    copy("robots_near_640x480.json", "d.json");
    copy("robots_near_1440x1088.png", "e.png"); // wrong size for the camera below
    let out = tempfile::tempdir().unwrap();
    let source = format!("dir:{}", frames.path().display());
    let camera = fixture("cameras/wide_640x480.yaml");
    let summary = run(&[
        "--source",
        &source,
        "--camera",
        camera.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ])
    .unwrap();
    assert_eq!(summary["frames"], 5, "{summary}");
    assert_eq!(summary["processed"], 2, "{summary}");
    assert_eq!(summary["skipped_no_pose"], 2, "{summary}"); // c and e have no sidecar
    assert_eq!(summary["skipped_bad_frame"], 1, "{summary}"); // d
    assert_eq!(lines_without_timings(out.path()).len(), 2);
    // A fixed pose processes the frames without sidecars; e still has the wrong size.
    let pose = fixture("poses/walking.json");
    let summary = run(&[
        "--source",
        &source,
        "--camera",
        camera.to_str().unwrap(),
        "--pose-source",
        pose.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
        "--max-frames",
        "4",
    ])
    .unwrap();
    assert_eq!(summary["frames"], 4, "{summary}");
    assert_eq!(summary["processed"], 3, "{summary}");
    assert_eq!(summary["skipped_bad_frame"], 1, "{summary}");
}

#[test]
fn unsupported_sources_and_bad_poses_are_clear_errors() {
    let message = |args: &[&str]| format!("{:#}", run(args).unwrap_err());
    // Without the v4l2 feature the message says how to build it; with it, the
    // device cannot be opened here (no V4L2 on these machines).
    assert!(message(&["--source", "v4l2:/dev/video0"]).contains("/dev/video0"));
    let source = format!("dir:{}", fixture("frames").display());
    assert!(message(&["--source", &source, "--pose-source", "nope.json"]).contains("nope.json"));
    assert!(message(&["--source", "dir:/nonexistent"]).contains("/nonexistent"));
    assert!(message(&["--source", &source, "--model", "missing.onnx"]).contains("missing.onnx"));
    let config = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(config.path(), "[capture]\nexposure_us = -5\n").unwrap();
    let config = config.path().to_str().unwrap();
    assert!(message(&["--source", &source, "--config", config]).contains("exposure_us"));
}

#[test]
fn json_lines_go_out_as_udp_datagrams() {
    let receiver = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    receiver
        .set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .unwrap();
    let emit = format!("udp:{}", receiver.local_addr().unwrap());
    let out = tempfile::tempdir().unwrap();
    let source = format!("dir:{}", fixture("frames").display());
    let summary = run(&[
        "--source",
        &source,
        "--emit",
        &emit,
        "--out",
        out.path().to_str().unwrap(),
        "--overlay-every",
        "0",
        "--max-frames",
        "3",
    ])
    .unwrap();
    assert_eq!(
        (
            summary["processed"].as_u64(),
            summary["emit_errors"].as_u64()
        ),
        (Some(3), Some(0))
    );
    let mut buffer = vec![0u8; 65_536];
    let mut frames = Vec::new();
    for _ in 0..3 {
        let length = receiver.recv(&mut buffer).unwrap();
        let line: serde_json::Value = serde_json::from_slice(&buffer[..length]).unwrap();
        frames.push(line["frame"].as_str().unwrap().to_owned());
        assert!(line["obstacles"]["points"].is_array(), "{line}");
    }
    let names: Vec<String> = fixture_frames()
        .iter()
        .map(|path| path.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(frames, names[..3]);
    // No frames.jsonl when the lines go elsewhere.
    assert!(!out.path().join("frames.jsonl").exists());
}

#[test]
fn udp_poses_are_matched_by_time_and_missing_ones_counted() {
    use std::sync::atomic::AtomicBool;

    use pitchvision_core::obstacle::ObstacleConfig;
    use pitchvision_host::capture::ReplaySource;
    use pitchvision_host::run::pose_stream::PoseStream;
    use pitchvision_host::run::{run as run_frames, Emit, PoseSource, RunOptions};

    // Three frames without sidecars: replay times 0, 1/30 and 2/30 s.
    let frames = tempfile::tempdir().unwrap();
    for (k, name) in [
        "robots_near_640x480",
        "ball_near_640x480",
        "lines_only_640x480",
    ]
    .iter()
    .enumerate()
    {
        std::fs::copy(
            fixture(&format!("frames/{name}.png")),
            frames.path().join(format!("{k}.png")),
        )
        .unwrap();
    }
    let stream = PoseStream::bind("127.0.0.1:0").unwrap();
    let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    // Poses for the first two frames only (the second 5 ms late), and one malformed datagram.
    for packet in [
        r#"{"timestamp_s": 0.0, "height_m": 0.55, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}"#,
        r#"{"timestamp_s": 0.0383, "height_m": 0.55, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}"#,
        r#"{"timestamp_s": "soon"}"#,
    ] {
        sender
            .send_to(packet.as_bytes(), stream.address().unwrap())
            .unwrap();
    }
    assert!(stream.wait_for(3, std::time::Duration::from_secs(1)));
    let options = RunOptions {
        camera: Some(
            pitchvision_host::camera_info::load_camera(&fixture("cameras/wide_640x480.yaml"))
                .unwrap(),
        ),
        poses: PoseSource::Stream {
            stream,
            max_skew_s: 0.02,
            wait: std::time::Duration::ZERO,
        },
        obstacles: ObstacleConfig::default(),
        out: None,
        emit: Emit::Default,
        overlay_every: 0,
        max_frames: 0,
        threads: 1,
        view: None,
        publisher: None,
    };
    let mut source = ReplaySource::open(frames.path()).unwrap();
    let mut lines = Vec::new();
    let summary = run_frames(
        &options,
        &mut source,
        None,
        &AtomicBool::new(false),
        &mut lines,
    )
    .unwrap();
    assert_eq!(
        (summary.frames, summary.processed, summary.skipped_no_pose),
        (3, 2, 1),
        "{summary:?}"
    );
    assert_eq!(summary.refused_poses, 1);
    assert_eq!(String::from_utf8(lines).unwrap().lines().count(), 2);
}
