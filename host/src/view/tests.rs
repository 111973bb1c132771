//! Every endpoint of the view against a frame of the fixtures, over real
//! sockets.

use std::io::{Read, Write};
use std::net::TcpStream;

use pitchvision_core::obstacle::{GreenMode, ObstacleConfig};
use pitchvision_core::CameraGeometry;

use super::*;
use crate::camera_info::load_camera;
use crate::image_file::load_rgb;
use crate::pose_file::load_pose;

/// One request; the status, the content type and the body.
fn request(address: SocketAddr, method: &str, path: &str, body: &[u8]) -> (u16, String, Vec<u8>) {
    http::request(address, method, path, body).unwrap()
}

fn snapshot(config: &ObstacleConfig) -> Snapshot {
    let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/frames");
    let sidecar = fixtures.join("robots_near_320x240.json");
    let geometry =
        CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
    let frame = load_rgb(&fixtures.join("robots_near_320x240.png")).unwrap();
    let mut runner = ObstacleRunner::new(frame.width(), frame.height());
    let found = runner.detect(&frame.view(), &geometry, config).unwrap();
    Snapshot::capture(
        "robots_near_320x240",
        &frame,
        &geometry,
        &found,
        None,
        config,
        &runner,
    )
}

fn server() -> ViewServer {
    let server = ViewServer::start("127.0.0.1:0", ObstacleConfig::adaptive()).unwrap();
    assert!(server.address().ip().is_loopback());
    server
}

#[test]
fn before_a_frame_the_page_and_the_api_answer_and_the_images_say_why_not() {
    let server = server();
    let address = server.address();
    let (status, kind, page) = request(address, "GET", "/", b"");
    assert_eq!((status, kind.as_str()), (200, "text/html; charset=utf-8"));
    assert!(String::from_utf8(page)
        .unwrap()
        .contains("EventSource(\"/events\")"));
    let (status, _, body) = request(address, "GET", "/frame.jpg", b"");
    assert_eq!((status, body.as_slice()), (404, &b"no frame yet\n"[..]));
    let (status, _, stats) = request(address, "GET", "/api/stats", b"");
    assert_eq!(status, 200);
    let stats: serde_json::Value = serde_json::from_slice(&stats).unwrap();
    assert_eq!(stats["frame_seq"], 0);
    assert_eq!(stats["green_mode"], "auto");
}

#[test]
fn the_latest_frame_and_every_stage_are_images_of_its_size() {
    let server = server();
    let address = server.address();
    server
        .state()
        .publish(snapshot(&ObstacleConfig::adaptive()));
    let (status, kind, jpeg) = request(address, "GET", "/frame.jpg?frame=1", b"");
    assert_eq!((status, kind.as_str()), (200, "image/jpeg"));
    let image = image::load_from_memory(&jpeg).unwrap();
    assert_eq!((image.width(), image.height()), (320, 240));
    for stage in stage_images::STAGES.iter().chain(&["frame"]) {
        let (status, kind, png) = request(address, "GET", &format!("/stage/{stage}.png"), b"");
        assert_eq!((status, kind.as_str()), (200, "image/png"), "{stage}");
        let image = image::load_from_memory(&png).unwrap();
        assert_eq!((image.width(), image.height()), (320, 240), "{stage}");
    }
    // The green stage is the mask the frame's filter made: most of the
    // ground below the horizon is field.
    let (_, _, png) = request(address, "GET", "/stage/green.png", b"");
    let green = image::load_from_memory(&png).unwrap().to_luma8();
    let share = green.pixels().filter(|p| p.0[0] == 255).count() as f64 / (320.0 * 240.0);
    assert!(share > 0.4, "green share {share}");
    for path in [
        "/stage/nothing.png",
        "/stage/../Cargo.toml",
        "/../Cargo.toml",
        "/etc/passwd",
    ] {
        assert_eq!(request(address, "GET", path, b"").0, 404, "{path}");
    }
    assert_eq!(request(address, "DELETE", "/api/config", b"").0, 405);
}

#[test]
fn a_config_is_checked_then_taken_once_and_a_bad_one_changes_nothing() {
    let server = server();
    let (address, state) = (server.address(), server.state());
    let (status, _, text) = request(address, "GET", "/api/config", b"");
    assert_eq!(status, 200);
    let running = String::from_utf8(text).unwrap();
    assert_eq!(
        parse_detector_config(&running).unwrap(),
        ObstacleConfig::adaptive()
    );
    // A bad value: 400 with the CLI's one-line message; nothing changes.
    let (status, _, text) = request(address, "PUT", "/api/config", b"[green]\nh_min = 300\n");
    assert_eq!(status, 400);
    assert_eq!(
        String::from_utf8(text).unwrap(),
        "TOML parse error at line 2, column 9: invalid value: integer `300`, expected u8\n"
    );
    let (status, _, text) = request(address, "PUT", "/api/config", b"[green]\nh_min = 90\n");
    assert_eq!(status, 400);
    assert!(String::from_utf8(text)
        .unwrap()
        .starts_with("[green] thresholds must satisfy"));
    assert_eq!(
        request(address, "GET", "/api/config", b"").2,
        running.as_bytes()
    );
    assert_eq!(state.take_config(), None);
    // Over the body limit: 413, unread.
    let huge = vec![b'#'; http::MAX_BODY + 1];
    assert_eq!(request(address, "PUT", "/api/config", &huge).0, 413);
    // A good one: taken by the next frame, once.
    let (status, _, _) = request(
        address,
        "PUT",
        "/api/config",
        b"[green]\nmode = \"fixed\"\nh_min = 40\n",
    );
    assert_eq!(status, 200);
    let taken = state.take_config().unwrap();
    assert_eq!(
        (taken.green_mode, taken.thresholds.h_min),
        (GreenMode::Fixed, 40)
    );
    assert_eq!(state.take_config(), None);
    let (_, _, text) = request(address, "GET", "/api/config", b"");
    assert_eq!(
        parse_detector_config(std::str::from_utf8(&text).unwrap()).unwrap(),
        taken
    );
}

#[test]
fn an_event_stream_says_each_new_frame_and_makes_snapshots_wanted() {
    let server = server();
    let (address, state) = (server.address(), server.state());
    let mut stream = TcpStream::connect(address).unwrap();
    stream.write_all(b"GET /events HTTP/1.1\r\n\r\n").unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut read_until = |needle: &str| {
        let mut seen = Vec::new();
        let mut byte = [0u8];
        while !String::from_utf8_lossy(&seen).contains(needle) {
            stream.read_exact(&mut byte).unwrap();
            seen.push(byte[0]);
        }
    };
    read_until("text/event-stream");
    // The stream is open: the pipeline is asked for snapshots.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !state.wants_snapshot() {
        assert!(
            Instant::now() < deadline,
            "an open stream wants no snapshot"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    state.publish(snapshot(&ObstacleConfig::adaptive()));
    read_until("data: 1\n\n");
    // Right after one, the next is not due yet.
    assert!(!state.wants_snapshot());
}

#[test]
fn with_no_page_open_no_snapshot_is_wanted() {
    let server = server();
    assert!(!server.state().wants_snapshot());
}
