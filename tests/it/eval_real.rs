//! `pitchvision eval` on real frames without poses: the HULKs NAO frames of
//! `fixtures/real/hulks/` with the boxes `scripts/hulks_boxes.py` derives from
//! their masks (4 balls, 12 robots, 3 whole goals). The RGB model evaluates
//! with a nominal camera (its boxes do not depend on the geometry); the
//! RGB-S model needs each frame's pose and says which frame lacks one.

use pitchvision_host::cli::run_with_args;
use pitchvision_testkit::fixture;

fn eval(model: &str) -> anyhow::Result<serde_json::Value> {
    let (dataset, coco) = (fixture("real/hulks"), fixture("real/hulks/boxes.coco.json"));
    let model = fixture(&format!("models/{model}"));
    let mut out = Vec::new();
    run_with_args(
        [
            "pitchvision",
            "eval",
            "--model",
            &model.display().to_string(),
            "--dataset",
            &dataset.display().to_string(),
            "--coco",
            &coco.display().to_string(),
            "--threads",
            "1",
            "--json",
        ],
        &mut out,
    )?;
    Ok(serde_json::from_slice(&out)?)
}

#[test]
fn the_rgb_model_is_scored_on_real_frames_without_poses() {
    let report = eval("yolov3_tiny_rgb.onnx").unwrap();
    assert_eq!(report["images"], 8);
    assert_eq!(report["truths"], 19);
    // AP for the model's classes that have boxes: ball and robot, not the
    // whole goals (no such class) nor goal posts (no such boxes).
    let classes: Vec<&str> = report["darknet"][0]["per_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|pair| pair[0].as_str().unwrap())
        .collect();
    assert_eq!(classes, ["ball", "robot"]);
    let unmatched = &report["unmatched"];
    assert_eq!(unmatched["confidence"], 0.25);
    assert!(unmatched["overlapping_nothing"].as_u64() <= unmatched["detections"].as_u64());
    // The labelled boxes found at the default confidence, per scored class.
    let found: Vec<(&str, u64, u64)> = report["found"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["class"].as_str().unwrap(),
                f["truths"].as_u64().unwrap(),
                f["found"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(found.len(), 2);
    assert_eq!((found[0].0, found[0].1), ("ball", 4));
    assert_eq!((found[1].0, found[1].1), ("robot", 12));
    assert!(found.iter().all(|f| f.2 <= f.1));
}

#[test]
fn the_rgbs_model_needs_the_frames_poses() {
    let error = format!("{:#}", eval("yolov3_tiny_rgbs.onnx").unwrap_err());
    assert!(
        error.contains("00096.png: an RGB-S model needs the frame's camera and pose"),
        "{error}"
    );
}
