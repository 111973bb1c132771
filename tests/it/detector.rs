//! The ONNX detector against ONNX Runtime's Python API (same models, same
//! input; reference outputs written by `fixtures/models/make_test_models.py`),
//! the model contract on bad models, and a whole frame end to end.

use pitchvision_core::ChannelOrder;
use pitchvision_core::{CameraGeometry, Ground, Point3};
use pitchvision_host::camera_info::load_camera;
use pitchvision_host::detector::{Detector, DetectorConfig};
use pitchvision_host::image_file::load_rgb;
use pitchvision_host::pose_file::load_pose;
use pitchvision_testkit::{fixture, read_npy_f32};

/// The reference input of the script: ((7c + 13y + 3x) mod 256) / 255.
fn reference_input(channels: usize) -> Vec<f32> {
    let (h, w) = (320, 416);
    let mut input = Vec::with_capacity(channels * h * w);
    for c in 0..channels {
        for y in 0..h {
            for x in 0..w {
                input.push(((7 * c + 13 * y + 3 * x) % 256) as f32 / 255.0);
            }
        }
    }
    input
}

#[test]
fn raw_outputs_equal_onnx_runtime_python() {
    for (name, channels) in [("test_rgb", 3), ("test_rgbs", 4), ("test_rbs", 3)] {
        let mut detector = Detector::load(
            &fixture(&format!("models/{name}.onnx")),
            DetectorConfig::default(),
        )
        .unwrap();
        assert_eq!(detector.contract().channels, channels);
        let outputs = detector.infer(&reference_input(channels)).unwrap();
        for (output, stride) in outputs.iter().zip([32, 16]) {
            let (rows, columns, expected) =
                read_npy_f32(&fixture(&format!("reference/ort_{name}_head_{stride}.npy")));
            assert_eq!(output.len(), rows * columns);
            for (got, want) in output.iter().zip(&expected) {
                assert!(
                    (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                    "{name} head {stride}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn models_that_break_the_contract_are_refused() {
    let message = |name: &str| {
        let error = Detector::load(
            &fixture(&format!("models/{name}.onnx")),
            DetectorConfig::default(),
        )
        .err()
        .unwrap();
        // The chain, as the command line prints it.
        format!("{:#}", anyhow::Error::from(error))
    };
    let text = message("bad_channels");
    assert!(
        text.contains("bad_channels.onnx") && text.contains("3 or 4"),
        "{text}"
    );
    let text = message("bad_metadata");
    assert!(text.contains("pitchvision.version"), "{text}");
    let text = message("bad_output");
    assert!(
        text.contains("head_32") && text.contains("[1, 24, 10, 13]"),
        "{text}"
    );
    let text = message("does_not_exist");
    assert!(
        text.contains("does_not_exist.onnx") && text.contains("does not exist"),
        "{text}"
    );
}

#[test]
fn a_frame_end_to_end() {
    let sidecar = fixture("frames/robots_near_640x480.json");
    let geometry =
        CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
    let frame = load_rgb(&fixture("frames/robots_near_640x480.png")).unwrap();
    for name in ["test_rgb", "test_rgbs"] {
        let config = DetectorConfig {
            confidence: 0.05,
            ..DetectorConfig::default()
        };
        let mut detector =
            Detector::load(&fixture(&format!("models/{name}.onnx")), config).unwrap();
        // The test models do not say how their data was rendered.
        assert_eq!(detector.contract().distractors_max, None);
        let (detections, times) = detector
            .detect(&frame.view(), ChannelOrder::Rgb, &geometry)
            .unwrap();
        assert!(times.inference_ms > 0.0);
        assert!(
            !detections.is_empty(),
            "{name}: the untrained test model finds nothing at 0.05"
        );
        for d in &detections {
            assert!(d.score >= 0.05 && d.bbox[0] < d.bbox[2] && d.bbox[1] < d.bbox[3]);
            // Non-ball detections stand where their box's bottom-centre meets the ground.
            if let (Some([x, y]), false) = (d.ground_m, d.class == "ball") {
                let point: Point3<Ground> = Point3::new(x, y, 0.0);
                let pixel = geometry.ground_to_pixel(point).unwrap();
                let bottom_centre = ((d.bbox[0] + d.bbox[2]) / 2.0 - 0.5, d.bbox[3] - 0.5);
                assert!(
                    (pixel.x() - bottom_centre.0).abs() < 0.05
                        && (pixel.y() - bottom_centre.1).abs() < 0.05
                );
            }
        }
    }
}

#[test]
fn rbs_models_see_s_in_place_of_green() {
    // test_rbs (R, S, B) and its twin (R, G, B, S with a zero weight on G and
    // test_rbs's weights on R, B, S) give the same heads exactly when the
    // detector writes S over the green plane and leaves R and B as they are.
    let sidecar = fixture("frames/robots_near_640x480.json");
    let geometry =
        CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
    let frame = load_rgb(&fixture("frames/robots_near_640x480.png")).unwrap();
    let detect = |name: &str| {
        let config = DetectorConfig {
            confidence: 0.05,
            ..DetectorConfig::default()
        };
        let mut detector =
            Detector::load(&fixture(&format!("models/{name}.onnx")), config).unwrap();
        let s_plane = detector.contract().s_plane;
        let (detections, _) = detector
            .detect(&frame.view(), ChannelOrder::Rgb, &geometry)
            .unwrap();
        (s_plane, detections)
    };
    let (rbs_plane, rbs) = detect("test_rbs");
    let (twin_plane, twin) = detect("test_rbs_twin");
    assert_eq!((rbs_plane, twin_plane), (Some(1), Some(3)));
    assert!(!rbs.is_empty());
    assert_eq!(rbs.len(), twin.len());
    for (a, b) in rbs.iter().zip(&twin) {
        assert_eq!(a.class, b.class);
        assert!((a.score - b.score).abs() < 1e-5, "{a:?} vs {b:?}");
        for (p, q) in a.bbox.iter().zip(&b.bbox) {
            assert!((p - q).abs() < 1e-3, "{a:?} vs {b:?}");
        }
    }
}
