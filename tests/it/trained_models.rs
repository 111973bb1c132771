//! The trained detectors in `fixtures/models/` on fixture frames
//! they never saw, at camera sizes other than the training size (640×480 and
//! 1440×1088, letterboxed to 416×320 by the core): every labelled ball and
//! robot of at least 20×20 visible pixels is found by both the RGB and the
//! RGB-S model, a detection of its class with score ≥ 0.25 and IoU ≥ 0.5
//! with the renderer's box. A guard that the committed models load, honour
//! the contract and still work; the frames' boxes come from the renderer's
//! exact projection, not from the models.

use pitchvision_core::CameraGeometry;
use pitchvision_core::ChannelOrder;
use pitchvision_host::camera_info::load_camera;
use pitchvision_host::detector::decode::box_iou;
use pitchvision_host::detector::{Detector, DetectorConfig};
use pitchvision_host::image_file::load_rgb;
use pitchvision_host::pose_file::load_pose;
use pitchvision_testkit::fixture;

#[test]
fn both_models_find_the_balls_and_robots_of_the_fixture_frames() {
    for model in ["yolov3_tiny_rgb", "yolov3_tiny_rgbs"] {
        let config = DetectorConfig {
            confidence: 0.25,
            ..DetectorConfig::default()
        };
        let mut detector =
            Detector::load(&fixture(&format!("models/{model}.onnx")), config).unwrap();
        // Trained on frames with up to two unlabelled distractor balls.
        assert_eq!(detector.contract().distractors_max, Some(2));
        let mut found = 0;
        for frame_name in [
            "ball_near_640x480",
            "robots_near_640x480",
            "goal_posts_640x480",
            "ball_near_1440x1088",
            "robots_near_1440x1088",
        ] {
            let sidecar = fixture(&format!("frames/{frame_name}.json"));
            let geometry =
                CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
            let frame = load_rgb(&fixture(&format!("frames/{frame_name}.png"))).unwrap();
            let (detections, _) = detector
                .detect(&frame.view(), ChannelOrder::Rgb, &geometry)
                .unwrap();
            let json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&sidecar).unwrap()).unwrap();
            for object in json["objects"].as_array().unwrap() {
                let class = object["class"].as_str().unwrap_or("");
                let Some(b) = object["bbox"].as_array() else {
                    continue;
                };
                let b: Vec<f64> = b.iter().map(|v| v.as_f64().unwrap()).collect();
                if !matches!(class, "ball" | "robot") || b[2] < 20.0 || b[3] < 20.0 {
                    continue;
                }
                let truth = [b[0], b[1], b[0] + b[2], b[1] + b[3]];
                let best = detections
                    .iter()
                    .filter(|d| d.class == class)
                    .map(|d| box_iou(&truth, &d.bbox.map(f64::from)))
                    .fold(0.0, f64::max);
                assert!(
                    best >= 0.5,
                    "{model} on {frame_name}: the {class} at {truth:?} is found with IoU {best:.2} at best"
                );
                found += 1;
            }
        }
        assert!(found >= 7, "{model}: only {found} objects checked");
    }
}
