//! `pitchvision eval`'s metrics against pycocotools' COCOeval and an
//! independent numpy implementation of darknet's all-point AP, on the same
//! ground truth and predictions (`fixtures/reference/make_eval_reference.py`
//! wrote all three files once).

use pitchvision_host::cli::run_with_args;
use pitchvision_host::eval::{score, CocoDataset, CocoResult};
use pitchvision_testkit::fixture;

fn expected() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture("reference/eval_expected.json")).unwrap())
        .unwrap()
}

fn report() -> pitchvision_host::eval::EvalReport {
    let dataset: CocoDataset =
        serde_json::from_str(&std::fs::read_to_string(fixture("reference/eval_gt.json")).unwrap())
            .unwrap();
    let results: Vec<CocoResult> = serde_json::from_str(
        &std::fs::read_to_string(fixture("reference/eval_results.json")).unwrap(),
    )
    .unwrap();
    score(&dataset, &results).unwrap()
}

fn assert_same(ours: &[pitchvision_host::eval::ApAt], theirs: &serde_json::Value, what: &str) {
    let theirs = theirs.as_array().unwrap();
    assert_eq!(ours.len(), theirs.len());
    for (at, reference) in ours.iter().zip(theirs) {
        assert!((at.iou - reference["iou"].as_f64().unwrap()).abs() < 1e-12);
        for (name, ap) in &at.per_class {
            let want = reference["per_class"][name].as_f64().unwrap();
            assert!(
                (ap - want).abs() < 1e-9,
                "{what} IoU {}: {name} {ap} vs {want}",
                at.iou
            );
        }
    }
}

#[test]
fn coco_ap_equals_pycocotools() {
    let (ours, expected) = (report(), expected());
    assert_same(&ours.coco, &expected["coco"], "COCO");
    let want = expected["coco_map_50_95"].as_f64().unwrap();
    assert!(
        (ours.coco_map_50_95 - want).abs() < 1e-9,
        "{} vs {want}",
        ours.coco_map_50_95
    );
}

#[test]
fn darknet_ap_equals_the_reference_implementation() {
    assert_same(&report().darknet, &expected()["darknet"], "darknet");
}

#[test]
fn the_cli_scores_a_results_file_and_plots_curves() {
    // The CLI reads coco_test.json from the dataset directory.
    let dataset = tempfile::tempdir().unwrap();
    std::fs::copy(
        fixture("reference/eval_gt.json"),
        dataset.path().join("coco_test.json"),
    )
    .unwrap();
    let plots = dataset.path().join("plots");
    let mut out = Vec::new();
    run_with_args(
        [
            "pitchvision",
            "eval",
            "--dataset",
            dataset.path().to_str().unwrap(),
            "--predictions",
            fixture("reference/eval_results.json").to_str().unwrap(),
            "--plots",
            plots.to_str().unwrap(),
            "--json",
        ],
        &mut out,
    )
    .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let want = expected()["coco_map_50_95"].as_f64().unwrap();
    assert!((json["coco_map_50_95"].as_f64().unwrap() - want).abs() < 1e-9);
    for t in [50, 60, 70, 80, 90] {
        assert!(plots.join(format!("pr_iou{t}.png")).is_file());
    }
}
