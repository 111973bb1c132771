//! `pitchvision eval`: a detector on a labelled dataset, scored the way the
//! paper's table (darknet's `detector map`) and COCO score it ([`metrics`]).
//!
//! The dataset is what `pitchvision synth` writes: `coco_SPLIT.json` (ground
//! truth), the frames it names, and each frame's sidecar
//! `meta/SPLIT/NAME.json` (camera and pose, which the RGB-S detector needs
//! for its S channel; the core computes it, as on the robot). Each frame goes
//! through [`crate::detector::Detector`] exactly as in `pitchvision detect`,
//! with a low score threshold (0.005, darknet's `map` default) so the whole
//! precision–recall curve is seen.
//!
//! A team's or a real dataset scores the same way with `--coco FILE` (its
//! ground truth, `file_name` relative to the dataset folder, sidecars beside
//! the frames). Frames without a sidecar or a pose evaluate RGB models (the
//! geometry only places detections on the field, which eval does not score:
//! a nominal camera stands in); for an RGB-S model they are an error naming
//! the frame. The report also counts, at `detect`'s default confidence, the
//! detections that overlap no labelled object and, per class, the labelled
//! boxes found at IoU ≥ 0.5.

pub mod metrics;
pub mod plot;

use std::path::PathBuf;

use anyhow::Context;
use pitchvision_core::CameraGeometry;
use pitchvision_core::ChannelOrder;
use serde::Serialize;

pub use crate::coco::{
    load_ground_truth, CocoAnnotation, CocoCategory, CocoDataset, CocoImage, CocoResult,
};

use crate::camera_info::load_camera;
use crate::detector::{Detector, DetectorConfig};
use crate::image_file::load_rgb;
use crate::pose_file::load_pose;
use metrics::{
    all_point_ap, coco_ap, coco_curve, coco_thresholds, darknet_curve, darknet_hits, Prediction,
    Truth,
};

/// IoU thresholds of the paper's table.
pub const PAPER_THRESHOLDS: [f64; 5] = [0.5, 0.6, 0.7, 0.8, 0.9];

/// Per-class and mean AP at one IoU threshold.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ApAt {
    /// IoU threshold.
    pub iou: f64,
    /// AP per class name (classes without ground truth are left out).
    pub per_class: Vec<(String, f64)>,
    /// Mean over those classes.
    pub map: f64,
}

/// What `pitchvision eval` reports.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EvalReport {
    /// Frames evaluated.
    pub images: usize,
    /// Ground-truth boxes.
    pub truths: usize,
    /// Detections at or above the score threshold.
    pub detections: usize,
    /// darknet all-point AP at IoU 0.5 … 0.9.
    pub darknet: Vec<ApAt>,
    /// COCO 101-point AP at IoU 0.50 … 0.95.
    pub coco: Vec<ApAt>,
    /// COCO mAP@[.5:.95].
    pub coco_map_50_95: f64,
    /// Detections at `detect`'s default confidence that overlap no
    /// labelled box of any class.
    pub unmatched: Unmatched,
    /// Per scored class, the labelled boxes that detections at `detect`'s
    /// default confidence find at IoU ≥ 0.5.
    pub found: Vec<Found>,
}

/// A class's labelled boxes found by the detections at a confidence.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Found {
    /// The class.
    pub class: String,
    /// Its labelled boxes.
    pub truths: usize,
    /// Of those, the ones a detection of the class at or above the
    /// confidence matches at IoU ≥ 0.5 (darknet's matching, as the AP).
    pub found: usize,
}

/// The boxes of class `class` that the predictions at or above
/// `confidence` find at IoU ≥ `threshold`: the true positives of darknet's
/// matching among those predictions.
pub fn found(
    truths: &[Truth],
    predictions: &[Prediction],
    class: usize,
    threshold: f64,
    confidence: f64,
) -> usize {
    let kept: Vec<Prediction> = predictions
        .iter()
        .filter(|p| p.score >= confidence)
        .copied()
        .collect();
    darknet_hits(truths, &kept, class, threshold)
        .into_iter()
        .filter(|&hit| hit)
        .count()
}

/// Detections at a confidence that overlap no labelled object.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Unmatched {
    /// The score threshold (`detect`'s default).
    pub confidence: f64,
    /// Detections at or above it.
    pub detections: usize,
    /// Of those, the ones whose box meets no ground-truth box.
    pub overlapping_nothing: usize,
    /// That per frame.
    pub per_frame: f64,
}

/// Counts the predictions at or above `confidence` whose box intersects no
/// ground-truth box of its image (of any class).
pub fn unmatched(
    truths: &[Truth],
    predictions: &[Prediction],
    images: usize,
    confidence: f64,
) -> Unmatched {
    let meets =
        |a: &[f64; 4], b: &[f64; 4]| a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
    let kept: Vec<&Prediction> = predictions
        .iter()
        .filter(|p| p.score >= confidence)
        .collect();
    let overlapping_nothing = kept
        .iter()
        .filter(|p| {
            !truths
                .iter()
                .any(|t| t.image == p.image && meets(&t.bbox, &p.bbox))
        })
        .count();
    Unmatched {
        confidence,
        detections: kept.len(),
        overlapping_nothing,
        per_frame: overlapping_nothing as f64 / images.max(1) as f64,
    }
}

/// The ground truth and the results as metric boxes (indices into the
/// dataset's images and categories).
pub fn to_boxes(
    dataset: &CocoDataset,
    results: &[CocoResult],
) -> anyhow::Result<(Vec<Truth>, Vec<Prediction>)> {
    let image_index = |id: u64| dataset.images.iter().position(|i| i.id == id);
    let class_index = |id: u64| dataset.categories.iter().position(|c| c.id == id);
    let to_corners = |b: [f64; 4]| [b[0], b[1], b[0] + b[2], b[1] + b[3]];
    let mut truths = Vec::new();
    for a in &dataset.annotations {
        truths.push(Truth {
            image: image_index(a.image_id)
                .with_context(|| format!("annotation of unknown image {}", a.image_id))?,
            class: class_index(a.category_id)
                .with_context(|| format!("annotation of unknown category {}", a.category_id))?,
            bbox: to_corners(a.bbox),
        });
    }
    let mut predictions = Vec::new();
    for r in results {
        anyhow::ensure!(
            r.score.is_finite() && r.bbox.iter().all(|v| v.is_finite()),
            "a prediction for image {} is not finite",
            r.image_id
        );
        predictions.push(Prediction {
            image: image_index(r.image_id)
                .with_context(|| format!("prediction for unknown image {}", r.image_id))?,
            class: class_index(r.category_id)
                .with_context(|| format!("prediction of unknown category {}", r.category_id))?,
            score: r.score,
            bbox: to_corners(r.bbox),
        });
    }
    Ok((truths, predictions))
}

/// Scores `results` against `dataset` with both conventions.
pub fn score(dataset: &CocoDataset, results: &[CocoResult]) -> anyhow::Result<EvalReport> {
    score_classes(dataset, results, None)
}

/// [`score`], AP only for the categories named in `classes` (a model's;
/// `None`: every category with boxes). Boxes of the other categories (a real
/// set's whole goals, which the detectors do not find) still count as
/// labelled objects for [`EvalReport::unmatched`].
pub fn score_classes(
    dataset: &CocoDataset,
    results: &[CocoResult],
    classes: Option<&[String]>,
) -> anyhow::Result<EvalReport> {
    let (truths, predictions) = to_boxes(dataset, results)?;
    let scored = |c: usize| classes.is_none_or(|names| names.contains(&dataset.categories[c].name));
    let with_truth: Vec<usize> = (0..dataset.categories.len())
        .filter(|&c| scored(c) && truths.iter().any(|t| t.class == c))
        .collect();
    let at = |threshold: f64, ap: &dyn Fn(usize) -> f64| {
        let per_class: Vec<(String, f64)> = with_truth
            .iter()
            .map(|&c| (dataset.categories[c].name.clone(), ap(c)))
            .collect();
        let map = per_class.iter().map(|(_, v)| v).sum::<f64>() / per_class.len().max(1) as f64;
        ApAt {
            iou: threshold,
            per_class,
            map,
        }
    };
    let darknet = PAPER_THRESHOLDS
        .iter()
        .map(|&t| {
            at(t, &|c| {
                all_point_ap(&darknet_curve(&truths, &predictions, c, t))
            })
        })
        .collect();
    let coco: Vec<ApAt> = coco_thresholds()
        .iter()
        .map(|&t| {
            at(t, &|c| {
                coco_ap(&coco_curve(&truths, &predictions, c, t, 100)).unwrap_or(0.0)
            })
        })
        .collect();
    let coco_map_50_95 = coco.iter().map(|a| a.map).sum::<f64>() / coco.len() as f64;
    let confidence = DetectorConfig::default().confidence as f64;
    let found = with_truth
        .iter()
        .map(|&c| Found {
            class: dataset.categories[c].name.clone(),
            truths: truths.iter().filter(|t| t.class == c).count(),
            found: found(&truths, &predictions, c, 0.5, confidence),
        })
        .collect();
    Ok(EvalReport {
        images: dataset.images.len(),
        truths: truths.len(),
        detections: predictions.len(),
        darknet,
        coco,
        coco_map_50_95,
        unmatched: unmatched(&truths, &predictions, dataset.images.len(), confidence),
        found,
    })
}

/// Options of `pitchvision eval`.
pub struct EvalOptions {
    /// The model.
    pub model: PathBuf,
    /// The dataset directory.
    pub dataset: PathBuf,
    /// Its ground truth, when not `DIR/coco_SPLIT.json`.
    pub ground_truth: Option<PathBuf>,
    /// `train`, `val` or `test`.
    pub split: String,
    /// Lowest score kept.
    pub confidence: f32,
    /// NMS containment threshold ([`DetectorConfig::containment`]).
    pub containment: f32,
    /// ONNX Runtime threads.
    pub threads: Option<usize>,
    /// Show a progress bar.
    pub progress: bool,
    /// Errors added to every frame's pose before S is built.
    pub pose_error: crate::pose_error::PoseError,
}

/// Runs the detector over the split; returns the ground truth, the
/// detections in COCO results format and the model's classes.
pub fn predict(
    options: &EvalOptions,
) -> anyhow::Result<(CocoDataset, Vec<CocoResult>, Vec<String>)> {
    let dataset = load_ground_truth(
        &options.dataset,
        &options.split,
        options.ground_truth.as_deref(),
    )?;
    let mut config = DetectorConfig {
        confidence: options.confidence,
        containment: options.containment,
        ..DetectorConfig::default()
    };
    if let Some(threads) = options.threads {
        config.threads = threads;
    }
    let mut detector = Detector::load(&options.model, config)?;
    let names: Vec<&str> = detector
        .contract()
        .classes
        .iter()
        .map(String::as_str)
        .collect();
    let category_of: Vec<u64> = names
        .iter()
        .map(|name| {
            dataset
                .categories
                .iter()
                .find(|c| c.name == *name)
                .map(|c| c.id)
                .with_context(|| format!("model class {name:?} is not a dataset category"))
        })
        .collect::<anyhow::Result<_>>()?;
    let progress = if options.progress {
        indicatif::ProgressBar::new(dataset.images.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut results = Vec::new();
    options.pose_error.check()?;
    let rgb_only = detector.contract().s_plane.is_none();
    for (index, image) in dataset.images.iter().enumerate() {
        let path = options.dataset.join(&image.file_name);
        let frame = load_rgb(&path)?;
        let (_, sidecar) = crate::dataset::companions(&options.dataset, &path);
        let geometry = match (load_camera(&sidecar), load_pose(&sidecar)) {
            (Ok(camera), Ok(pose)) => {
                let pose = options.pose_error.apply(&pose, index).with_context(|| {
                    format!("{}: the pose with the given error", sidecar.display())
                })?;
                CameraGeometry::new(camera, pose)
            }
            // The boxes of an RGB model do not depend on the geometry.
            _ if rgb_only => nominal_geometry(frame.width(), frame.height())?,
            (camera, pose) => {
                let error = camera
                    .err()
                    .map(anyhow::Error::from)
                    .or_else(|| pose.err().map(anyhow::Error::from));
                let error = error.unwrap_or_else(|| anyhow::anyhow!("no camera or pose"));
                return Err(error.context(format!(
                    "{}: an RGB-S model needs the frame's camera and pose ({})",
                    path.display(),
                    sidecar.display()
                )));
            }
        };
        let (detections, _) = detector
            .detect(&frame.view(), ChannelOrder::Rgb, &geometry)
            .with_context(|| format!("{}", path.display()))?;
        for d in detections {
            results.push(CocoResult {
                image_id: image.id,
                category_id: category_of[d.class_id],
                bbox: [
                    d.bbox[0] as f64,
                    d.bbox[1] as f64,
                    (d.bbox[2] - d.bbox[0]) as f64,
                    (d.bbox[3] - d.bbox[1]) as f64,
                ],
                score: d.score as f64,
            });
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    let classes = detector.contract().classes.clone();
    Ok((dataset, results, classes))
}

/// A camera and pose for a frame without a sidecar: an RGB model's boxes
/// do not depend on them (they only place detections on the field).
fn nominal_geometry(width: u32, height: u32) -> anyhow::Result<CameraGeometry> {
    let intrinsics = pitchvision_core::Intrinsics {
        fx: width as f32,
        fy: width as f32,
        cx: (width as f32 - 1.0) / 2.0,
        cy: (height as f32 - 1.0) / 2.0,
        width,
        height,
    };
    let camera =
        pitchvision_core::CameraModel::new(intrinsics, pitchvision_core::Distortion::None)?;
    let pose = pitchvision_core::CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.0)?;
    Ok(CameraGeometry::new(camera, pose))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn truth(image: usize, class: usize, bbox: [f64; 4]) -> Truth {
        Truth { image, class, bbox }
    }

    fn prediction(image: usize, class: usize, score: f64, bbox: [f64; 4]) -> Prediction {
        Prediction {
            image,
            class,
            score,
            bbox,
        }
    }

    #[test]
    fn sidecars_sit_under_meta() {
        assert_eq!(
            crate::dataset::companions(
                Path::new("/d"),
                Path::new("/d/images/test/00000001_000002.png")
            )
            .1,
            PathBuf::from("/d/meta/test/00000001_000002.json")
        );
    }

    #[test]
    fn detections_meeting_no_box_are_counted_at_the_confidence() {
        let truths = [truth(0, 0, [10.0, 10.0, 20.0, 20.0])];
        let predictions = [
            // Overlaps the box (another class still counts as labelled).
            prediction(0, 1, 0.9, [15.0, 15.0, 30.0, 30.0]),
            // Touches its edge only: no overlap.
            prediction(0, 1, 0.8, [20.0, 10.0, 30.0, 20.0]),
            // Same place, another image.
            prediction(1, 1, 0.7, [10.0, 10.0, 20.0, 20.0]),
            // Below the confidence.
            prediction(0, 1, 0.1, [50.0, 50.0, 60.0, 60.0]),
        ];
        let found = unmatched(&truths, &predictions, 2, 0.25);
        assert_eq!(
            found,
            Unmatched {
                confidence: 0.25,
                detections: 3,
                overlapping_nothing: 2,
                per_frame: 1.0
            }
        );
    }

    #[test]
    fn boxes_found_count_matches_at_the_confidence_and_iou() {
        let truths = [
            truth(0, 0, [0.0, 0.0, 10.0, 10.0]),
            truth(0, 0, [100.0, 100.0, 110.0, 110.0]),
            truth(0, 0, [200.0, 200.0, 210.0, 210.0]),
            // Of class 1, beside the third; in another image, the first.
            truth(0, 1, [300.0, 300.0, 310.0, 310.0]),
            truth(1, 0, [0.0, 0.0, 10.0, 10.0]),
        ];
        let predictions = [
            // Found: IoU 1.
            prediction(0, 0, 0.9, [0.0, 0.0, 10.0, 10.0]),
            // A second box on the same truth finds nothing more.
            prediction(0, 0, 0.8, [0.0, 0.0, 10.0, 9.0]),
            // IoU 50/100 = 0.5 exactly: found.
            prediction(0, 0, 0.5, [100.0, 100.0, 105.0, 110.0]),
            // IoU 40/100 < 0.5: not found.
            prediction(0, 0, 0.5, [200.0, 200.0, 204.0, 210.0]),
            // Below the confidence.
            prediction(0, 0, 0.2, [200.0, 200.0, 210.0, 210.0]),
            // Class 1 on class 0's box finds neither class's box.
            prediction(0, 1, 0.9, [200.0, 200.0, 210.0, 210.0]),
        ];
        assert_eq!(found(&truths, &predictions, 0, 0.5, 0.25), 2);
        assert_eq!(found(&truths, &predictions, 0, 0.5, 0.1), 3);
        assert_eq!(found(&truths, &predictions, 1, 0.5, 0.25), 0);
        assert_eq!(found(&truths, &[], 0, 0.5, 0.25), 0);
        // Class 1's box, found.
        let on_class_1 = [prediction(0, 1, 0.9, [300.0, 300.0, 310.0, 310.0])];
        assert_eq!(found(&truths, &on_class_1, 1, 0.5, 0.25), 1);
    }

    #[test]
    fn categories_outside_the_models_classes_are_not_scored() {
        let dataset: CocoDataset = serde_json::from_str(
            r#"{"images": [{"id": 1, "file_name": "a.png"}], "annotations": [{"image_id": 1, "category_id": 1, "bbox": [0, 0, 10, 10]}, {"image_id": 1, "category_id": 2, "bbox": [50, 50, 10, 10]}], "categories": [{"id": 1, "name": "ball"}, {"id": 2, "name": "goal"}]}"#,
        )
        .unwrap();
        let results = [CocoResult {
            image_id: 1,
            category_id: 1,
            bbox: [0.0, 0.0, 10.0, 10.0],
            score: 0.9,
        }];
        let all = score(&dataset, &results).unwrap();
        assert_eq!(all.darknet[0].per_class.len(), 2);
        assert_eq!(all.darknet[0].map, 0.5);
        let model = ["ball".to_owned(), "robot".to_owned()];
        let scored = score_classes(&dataset, &results, Some(&model)).unwrap();
        assert_eq!(scored.darknet[0].per_class, vec![("ball".to_owned(), 1.0)]);
        assert_eq!(scored.darknet[0].map, 1.0);
    }

    #[test]
    fn unknown_ids_and_nan_are_errors() {
        let dataset: CocoDataset = serde_json::from_str(
            r#"{"images": [{"id": 1, "file_name": "a.png"}], "annotations": [{"image_id": 1, "category_id": 1, "bbox": [0, 0, 10, 10]}], "categories": [{"id": 1, "name": "ball"}]}"#,
        )
        .unwrap();
        let result = |image_id, category_id, score| CocoResult {
            image_id,
            category_id,
            bbox: [0.0, 0.0, 10.0, 10.0],
            score,
        };
        let perfect = score(&dataset, &[result(1, 1, 0.9)]).unwrap();
        assert_eq!(perfect.darknet[4].map, 1.0);
        assert_eq!(perfect.coco_map_50_95, 1.0);
        assert!(score(&dataset, &[result(2, 1, 0.9)]).is_err());
        assert!(score(&dataset, &[result(1, 7, 0.9)]).is_err());
        assert!(score(&dataset, &[result(1, 1, f64::NAN)]).is_err());
    }
}
