//! Detection metrics, the two conventions the paper's table and COCO use.
//!
//! **darknet** (`detector map -iou_thresh T`): per class, all detections of
//! that class over the whole set sorted by score (descending; ties keep
//! image order); each is a true positive when its best-IoU ground truth of
//! the class in the same image has IoU ≥ T and is not yet matched, else a
//! false positive. AP is the area under the precision envelope at every
//! recall step ("all-point" interpolation, VOC 2010+), mAP the mean over
//! classes with ground truth.
//!
//! **COCO** (pycocotools' `COCOeval`, bbox, area "all", 100 detections per
//! image): per image and class the top-100 detections by score are matched
//! greedily to the unmatched ground truth of highest IoU ≥ t; per class the
//! precision envelope is sampled at the 101 recall points 0, 0.01, …, 1; AP
//! is their mean, mAP@[.5:.95] the mean over classes with ground truth and
//! the ten thresholds 0.50, 0.55, …, 0.95.
//!
//! Boxes are `[x0, y0, x1, y1]` in pixels, IoU without the "+1" of old VOC
//! code (as pycocotools computes it), by the detector's
//! [`box_iou`].

use crate::detector::decode::box_iou;

/// A ground-truth box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Image index.
    pub image: usize,
    /// Class index.
    pub class: usize,
    /// `[x0, y0, x1, y1]`, pixels.
    pub bbox: [f64; 4],
}

/// A detection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Image index.
    pub image: usize,
    /// Class index.
    pub class: usize,
    /// Score.
    pub score: f64,
    /// `[x0, y0, x1, y1]`, pixels.
    pub bbox: [f64; 4],
}

/// One class's precision–recall curve (in score order) and its number of
/// ground-truth boxes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// Recall after each detection.
    pub recall: Vec<f64>,
    /// Precision after each detection.
    pub precision: Vec<f64>,
    /// Ground-truth boxes of the class.
    pub truths: usize,
}

/// Indices of `predictions` sorted by score, descending, stable.
fn by_score(predictions: &[&Prediction]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..predictions.len()).collect();
    order.sort_by(|&a, &b| predictions[b].score.total_cmp(&predictions[a].score));
    order
}

fn curve_from_hits(hits: &[bool], truths: usize) -> Curve {
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve = Curve {
        truths,
        ..Curve::default()
    };
    for &hit in hits {
        if hit {
            tp += 1;
        } else {
            fp += 1;
        }
        curve.recall.push(if truths > 0 {
            tp as f64 / truths as f64
        } else {
            0.0
        });
        curve.precision.push(tp as f64 / (tp + fp) as f64);
    }
    curve
}

/// darknet's per-class curve at IoU `threshold`.
pub fn darknet_curve(
    truths: &[Truth],
    predictions: &[Prediction],
    class: usize,
    threshold: f64,
) -> Curve {
    let count = truths.iter().filter(|t| t.class == class).count();
    curve_from_hits(&darknet_hits(truths, predictions, class, threshold), count)
}

/// darknet's matching of one class at IoU `threshold`: for each prediction
/// of the class, in score order, whether it is a true positive (its
/// best-overlapping box of the image reaches the threshold and was not
/// matched before).
pub fn darknet_hits(
    truths: &[Truth],
    predictions: &[Prediction],
    class: usize,
    threshold: f64,
) -> Vec<bool> {
    let truths: Vec<&Truth> = truths.iter().filter(|t| t.class == class).collect();
    let predictions: Vec<&Prediction> = predictions.iter().filter(|p| p.class == class).collect();
    let mut matched = vec![false; truths.len()];
    by_score(&predictions)
        .into_iter()
        .map(|index| {
            let p = predictions[index];
            let best = truths
                .iter()
                .enumerate()
                .filter(|(_, t)| t.image == p.image)
                .map(|(k, t)| (k, box_iou(&p.bbox, &t.bbox)))
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match best {
                Some((k, overlap)) if overlap >= threshold && !matched[k] => {
                    matched[k] = true;
                    true
                }
                _ => false,
            }
        })
        .collect()
}

/// All-point interpolated AP of a curve (the area under its precision envelope).
pub fn all_point_ap(curve: &Curve) -> f64 {
    if curve.truths == 0 {
        return 0.0;
    }
    let mut envelope = curve.precision.clone();
    for i in (1..envelope.len()).rev() {
        envelope[i - 1] = envelope[i - 1].max(envelope[i]);
    }
    let mut previous_recall = 0.0;
    let mut area = 0.0;
    for (recall, precision) in curve.recall.iter().zip(&envelope) {
        area += (recall - previous_recall) * precision;
        previous_recall = *recall;
    }
    area
}

/// COCO's per-class curve at IoU `threshold` (top `max_per_image` per image).
pub fn coco_curve(
    truths: &[Truth],
    predictions: &[Prediction],
    class: usize,
    threshold: f64,
    max_per_image: usize,
) -> Curve {
    let images = truths
        .iter()
        .map(|t| t.image)
        .chain(predictions.iter().map(|p| p.image))
        .max()
        .map_or(0, |m| m + 1);
    let mut scored = Vec::new();
    for image in 0..images {
        let gts: Vec<&Truth> = truths
            .iter()
            .filter(|t| t.class == class && t.image == image)
            .collect();
        let dts: Vec<&Prediction> = predictions
            .iter()
            .filter(|p| p.class == class && p.image == image)
            .collect();
        let mut matched = vec![false; gts.len()];
        for index in by_score(&dts).into_iter().take(max_per_image) {
            let p = dts[index];
            let mut best: Option<usize> = None;
            let mut best_iou = threshold.min(1.0 - 1e-10);
            for (k, t) in gts.iter().enumerate() {
                if matched[k] {
                    continue;
                }
                let overlap = box_iou(&p.bbox, &t.bbox);
                if overlap < best_iou {
                    continue;
                }
                best_iou = overlap;
                best = Some(k);
            }
            if let Some(k) = best {
                matched[k] = true;
            }
            scored.push((p.score, best.is_some()));
        }
    }
    // Across images: a stable sort by score, descending (pycocotools' mergesort).
    let mut order: Vec<usize> = (0..scored.len()).collect();
    order.sort_by(|&a, &b| scored[b].0.total_cmp(&scored[a].0));
    let hits: Vec<bool> = order.into_iter().map(|i| scored[i].1).collect();
    let truths = truths.iter().filter(|t| t.class == class).count();
    curve_from_hits(&hits, truths)
}

/// COCO's 101-point AP of a curve; `None` for a class without ground truth.
pub fn coco_ap(curve: &Curve) -> Option<f64> {
    if curve.truths == 0 {
        return None;
    }
    let mut envelope = curve.precision.clone();
    for i in (1..envelope.len()).rev() {
        envelope[i - 1] = envelope[i - 1].max(envelope[i]);
    }
    let mut sum = 0.0;
    for step in 0..=100 {
        // numpy's linspace(0, 1, 101): i · 0.01, bit for bit.
        let recall = step as f64 * 0.01;
        let at = curve.recall.partition_point(|&r| r < recall);
        if let Some(precision) = envelope.get(at) {
            sum += precision;
        }
    }
    Some(sum / 101.0)
}

/// The ten COCO IoU thresholds, as pycocotools' `linspace(.5, .95, 10)`.
pub fn coco_thresholds() -> [f64; 10] {
    let step = (0.95 - 0.5) / 9.0;
    core::array::from_fn(|k| k as f64 * step + 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(image: usize, x: f64) -> Truth {
        Truth {
            image,
            class: 0,
            bbox: [x, 0.0, x + 10.0, 10.0],
        }
    }

    fn prediction(image: usize, x: f64, score: f64) -> Prediction {
        Prediction {
            image,
            class: 0,
            score,
            bbox: [x, 0.0, x + 10.0, 10.0],
        }
    }

    #[test]
    fn hand_computed_average_precision() {
        // Two truths; detections in score order: hit, miss, duplicate of the
        // first (a false positive), hit. Precision 1, 1/2, 1/3, 1/2 at recall
        // 1/2, 1/2, 1/2, 1: the envelope gives 1·½ + ½·½ = 0.75.
        let truths = [truth(0, 0.0), truth(1, 0.0)];
        let predictions = [
            prediction(0, 0.0, 0.9),
            prediction(0, 50.0, 0.8),
            prediction(0, 1.0, 0.7),
            prediction(1, 1.0, 0.6),
        ];
        let curve = darknet_curve(&truths, &predictions, 0, 0.5);
        assert_eq!(curve.recall, [0.5, 0.5, 0.5, 1.0]);
        assert!((all_point_ap(&curve) - 0.75).abs() < 1e-12);
        // COCO: 51 recall points at precision 1 (0 … 0.5), 50 at 1/2.
        let coco = coco_curve(&truths, &predictions, 0, 0.5, 100);
        assert!((coco_ap(&coco).unwrap() - (51.0 + 25.0) / 101.0).abs() < 1e-12);
        // A shift of 1 px on a 10 px box is IoU 9/11 ≈ 0.82: a miss at 0.85.
        let strict = darknet_curve(&truths, &predictions, 0, 0.85);
        assert!((all_point_ap(&strict) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn no_truths_no_ap() {
        let curve = darknet_curve(&[], &[prediction(0, 0.0, 0.5)], 0, 0.5);
        assert_eq!(all_point_ap(&curve), 0.0);
        assert_eq!(coco_ap(&coco_curve(&[], &[], 0, 0.5, 100)), None);
    }
}
