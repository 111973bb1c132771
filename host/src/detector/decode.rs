//! Decoding of the YOLOv3 heads and per-class non-maximum suppression, in
//! network-input pixels (edge coordinates: the input spans `0..W`).
//!
//! Head layout `[anchor][5 + classes][grid y][grid x]`: `x = (σ(tx) + gx)·stride`,
//! `y = (σ(ty) + gy)·stride`, `w = anchor_w·exp(tw)`, `h = anchor_h·exp(th)`,
//! objectness `σ(to)`, class probabilities `σ(tc)` (YOLOv3's independent
//! logistic classifiers). A box's score is objectness × its best class.

use super::contract::{Head, OutputLayout};

/// A detection before or after NMS, network pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Class id.
    pub class: usize,
    /// Objectness × class probability.
    pub score: f32,
    /// Left edge.
    pub x0: f32,
    /// Top edge.
    pub y0: f32,
    /// Right edge.
    pub x1: f32,
    /// Bottom edge.
    pub y1: f32,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The boxes of a model's outputs (in the layout's order) whose score
/// reaches `threshold`, before NMS, in place of `out`'s: every head
/// decoded, or the rows of the decoded tensor. Returns how many cells or
/// rows reached the threshold with a box that is not one (a NaN or an
/// infinity, a negative size): left out, and counted so that the caller can
/// say so.
pub fn decode_outputs(
    layout: &OutputLayout,
    outputs: &[Vec<f32>],
    classes: usize,
    threshold: f32,
    out: &mut Vec<Candidate>,
) -> usize {
    out.clear();
    match layout {
        OutputLayout::Heads(heads) => heads
            .iter()
            .zip(outputs)
            .map(|(head, data)| decode_head(data, head, classes, threshold, out))
            .sum(),
        OutputLayout::Decoded(_) => outputs
            .first()
            .map_or(0, |data| decode_rows(data, classes, threshold, out)),
    }
}

/// Appends the box of centre `(cx, cy)` and size `(w, h)` if it is one:
/// finite, with edges in order; whether it was.
fn push_box(out: &mut Vec<Candidate>, class: usize, score: f32, [cx, cy, w, h]: [f32; 4]) -> bool {
    let c = Candidate {
        class,
        score,
        x0: cx - w / 2.0,
        y0: cy - h / 2.0,
        x1: cx + w / 2.0,
        y1: cy + h / 2.0,
    };
    let is_box = [c.score, c.x0, c.y0, c.x1, c.y1]
        .iter()
        .all(|v| v.is_finite())
        && c.x0 <= c.x1
        && c.y0 <= c.y1;
    if is_box {
        out.push(c);
    }
    is_box
}

/// Appends the boxes of one head whose score reaches `threshold`; returns
/// the cells left out for a box that is not one (see [`decode_outputs`]).
pub fn decode_head(
    data: &[f32],
    head: &Head,
    classes: usize,
    threshold: f32,
    out: &mut Vec<Candidate>,
) -> usize {
    let (gw, gh) = (head.grid_width, head.grid_height);
    let cells = gw * gh;
    let per_anchor = 5 + classes;
    if data.len() < 3 * per_anchor * cells {
        return 0;
    }
    let mut broken = 0;
    let at = |anchor: usize, k: usize, cell: usize| data[(anchor * per_anchor + k) * cells + cell];
    for (anchor, &(anchor_w, anchor_h)) in head.anchors.iter().enumerate() {
        for cell in 0..cells {
            let objectness = sigmoid(at(anchor, 4, cell));
            // NaN never reaches a threshold (a cell of NaN is no detection).
            if objectness.is_nan() || objectness < threshold {
                continue;
            }
            let (class, probability) = (0..classes)
                .map(|c| (c, sigmoid(at(anchor, 5 + c, cell))))
                .fold(
                    (0, f32::NEG_INFINITY),
                    |best, x| if x.1 > best.1 { x } else { best },
                );
            let score = objectness * probability;
            if score.is_nan() || score < threshold {
                continue;
            }
            let (gx, gy) = ((cell % gw) as f32, (cell / gw) as f32);
            let stride = head.stride as f32;
            let cx = (sigmoid(at(anchor, 0, cell)) + gx) * stride;
            let cy = (sigmoid(at(anchor, 1, cell)) + gy) * stride;
            let w = anchor_w * at(anchor, 2, cell).clamp(-20.0, 10.0).exp();
            let h = anchor_h * at(anchor, 3, cell).clamp(-20.0, 10.0).exp();
            broken += usize::from(!push_box(out, class, score, [cx, cy, w, h]));
        }
    }
    broken
}

/// Appends the rows of a decoded `[N, 5 + classes]` tensor whose score
/// reaches `threshold` (centre, size, objectness, class scores; activated);
/// returns the rows left out for a box that is not one (see
/// [`decode_outputs`]).
pub fn decode_rows(
    data: &[f32],
    classes: usize,
    threshold: f32,
    out: &mut Vec<Candidate>,
) -> usize {
    let mut broken = 0;
    for row in data.chunks_exact(5 + classes) {
        let (class, probability) =
            row[5..]
                .iter()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |best, (c, p)| {
                    if *p > best.1 {
                        (c, *p)
                    } else {
                        best
                    }
                });
        let score = row[4] * probability;
        if score.is_nan() || score < threshold {
            continue;
        }
        broken += usize::from(!push_box(
            out,
            class,
            score,
            [row[0], row[1], row[2], row[3]],
        ));
    }
    broken
}

/// Intersection over union of two candidates.
pub fn iou(a: &Candidate, b: &Candidate) -> f32 {
    let corners = |c: &Candidate| [c.x0, c.y0, c.x1, c.y1].map(f64::from);
    box_iou(&corners(a), &corners(b)) as f32
}

/// Intersection over union of two `[x0, y0, x1, y1]` boxes, in f64 (the
/// evaluation matches pycocotools with it); an inverted box has no area, and
/// two boxes without area have IoU 0.
pub fn box_iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let intersection = w * h;
    let area = |c: &[f64; 4]| (c[2] - c[0]).max(0.0) * (c[3] - c[1]).max(0.0);
    let union = area(a) + area(b) - intersection;
    if union <= 0.0 {
        0.0
    } else {
        intersection / union
    }
}

/// Intersection over the smaller box's area ("intersection over smaller",
/// the `IOS` match metric of SAHI, Akyon et al. 2022): 1 when one box lies
/// wholly inside the other, whatever their sizes; 0 when either has no area.
pub fn intersection_over_smaller(a: &Candidate, b: &Candidate) -> f32 {
    let w = (a.x1.min(b.x1) - a.x0.max(b.x0)).max(0.0);
    let h = (a.y1.min(b.y1) - a.y0.max(b.y0)).max(0.0);
    let area = |c: &Candidate| (c.x1 - c.x0).max(0.0) * (c.y1 - c.y0).max(0.0);
    let smaller = area(a).min(area(b));
    if smaller <= 0.0 {
        0.0
    } else {
        w * h / smaller
    }
}

/// Per-class greedy NMS: highest score first, dropping a box of the same
/// class as a kept one when their IoU exceeds `iou_threshold`, or when their
/// intersection covers more than `containment` of the smaller box (a part
/// box nested in a whole one, which IoU alone keeps). `containment` of 1 or
/// more turns the second rule off. Ties keep input order.
pub fn non_maximum_suppression(
    candidates: &mut Vec<Candidate>,
    iou_threshold: f32,
    containment: f32,
) {
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept: Vec<Candidate> = Vec::with_capacity(candidates.len());
    for candidate in candidates.drain(..) {
        let suppressed = kept.iter().any(|k| {
            k.class == candidate.class
                && (iou(k, &candidate) > iou_threshold
                    || intersection_over_smaller(k, &candidate) > containment)
        });
        if !suppressed {
            kept.push(candidate);
        }
    }
    *candidates = kept;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head() -> Head {
        Head {
            output: "h".into(),
            stride: 32,
            anchors: [(10.0, 20.0), (40.0, 40.0), (100.0, 50.0)],
            grid_width: 4,
            grid_height: 3,
        }
    }

    #[test]
    fn one_confident_cell_decodes_to_its_box() {
        let (classes, cells) = (3, 12);
        let per_anchor = 5 + classes;
        let mut data = vec![-10.0f32; 3 * per_anchor * cells];
        // Anchor 1, cell (gx 2, gy 1): tx = ty = 0 (σ = 0.5), tw = ln 2, th = 0,
        // objectness logit 4, class 2 logit 3.
        let cell = 4 + 2;
        let set = |data: &mut Vec<f32>, k: usize, v: f32| data[(per_anchor + k) * cells + cell] = v;
        for (k, v) in [
            (0, 0.0),
            (1, 0.0),
            (2, 2f32.ln()),
            (3, 0.0),
            (4, 4.0),
            (7, 3.0),
        ] {
            set(&mut data, k, v);
        }
        let mut out = Vec::new();
        assert_eq!(decode_head(&data, &head(), classes, 0.25, &mut out), 0);
        assert_eq!(out.len(), 1);
        // A NaN objectness is no detection; a confident cell whose box is
        // NaN, or infinite, is left out and counted.
        let at = |anchor: usize, k: usize, cell: usize| (anchor * per_anchor + k) * cells + cell;
        let mut broken = data.clone();
        broken[at(0, 4, 3)] = f32::NAN;
        // Anchor 2, cell 1: confident, with x NaN.
        broken[at(2, 4, 1)] = 5.0;
        broken[at(2, 5, 1)] = 5.0;
        broken[at(2, 0, 1)] = f32::NAN;
        // Anchor 0, cell 2: confident, with an anchor too wide for f32.
        let mut huge = head();
        huge.anchors[0] = (f32::MAX, 20.0);
        broken[at(0, 4, 2)] = 5.0;
        broken[at(0, 5, 2)] = 5.0;
        broken[at(0, 2, 2)] = 5.0;
        let mut kept = Vec::new();
        assert_eq!(decode_head(&broken, &huge, classes, 0.25, &mut kept), 2);
        assert_eq!(kept, out);
        let c = out[0];
        assert_eq!(c.class, 2);
        let expected_score = (1.0 / (1.0 + (-4f32).exp())) * (1.0 / (1.0 + (-3f32).exp()));
        assert!((c.score - expected_score).abs() < 1e-6);
        // Centre (2.5·32, 1.5·32) = (80, 48), size 80 × 40.
        assert!((c.x0 - 40.0).abs() < 1e-4 && (c.x1 - 120.0).abs() < 1e-4);
        assert!((c.y0 - 28.0).abs() < 1e-4 && (c.y1 - 68.0).abs() < 1e-4);
    }

    #[test]
    fn nms_is_per_class() {
        let b = |class, score, x0: f32| Candidate {
            class,
            score,
            x0,
            y0: 0.0,
            x1: x0 + 10.0,
            y1: 10.0,
        };
        let mut boxes = vec![
            b(0, 0.6, 1.0),
            b(0, 0.9, 0.0),
            b(1, 0.8, 0.0),
            b(0, 0.5, 50.0),
        ];
        non_maximum_suppression(&mut boxes, 0.45, 1.0);
        assert_eq!(boxes, vec![b(0, 0.9, 0.0), b(1, 0.8, 0.0), b(0, 0.5, 50.0)]);
        assert!((iou(&b(0, 1.0, 0.0), &b(0, 1.0, 5.0)) - 50.0 / 150.0).abs() < 1e-6);
    }

    #[test]
    fn nested_boxes_are_suppressed_by_containment() {
        let b = |class, score, x0: f32, y0: f32, side: f32| Candidate {
            class,
            score,
            x0,
            y0,
            x1: x0 + side,
            y1: y0 + side,
        };
        let whole = b(0, 0.9, 0.0, 0.0, 40.0);
        // Inside the whole box: IoU 100 / 1600, intersection over smaller 1.
        let part = b(0, 0.3, 10.0, 10.0, 10.0);
        assert!((iou(&whole, &part) - 0.0625).abs() < 1e-6);
        assert_eq!(intersection_over_smaller(&whole, &part), 1.0);
        // Half of it inside: intersection over smaller 0.5.
        let straddling = b(0, 0.3, 35.0, 10.0, 10.0);
        assert!((intersection_over_smaller(&whole, &straddling) - 0.5).abs() < 1e-6);
        let other_class = b(1, 0.3, 10.0, 10.0, 10.0);

        let mut boxes = vec![part, whole, straddling, other_class];
        non_maximum_suppression(&mut boxes, 0.45, 1.0);
        assert_eq!(boxes.len(), 4, "containment 1 keeps nested boxes");
        let mut boxes = vec![part, whole, straddling, other_class];
        non_maximum_suppression(&mut boxes, 0.45, 0.8);
        assert_eq!(boxes, vec![whole, straddling, other_class]);
        // A weaker whole box around a stronger part goes too.
        let mut boxes = vec![b(0, 0.2, 0.0, 0.0, 40.0), b(0, 0.7, 10.0, 10.0, 10.0)];
        non_maximum_suppression(&mut boxes, 0.45, 0.8);
        assert_eq!(boxes, vec![b(0, 0.7, 10.0, 10.0, 10.0)]);
        // Boxes without area are never contained.
        let empty = b(0, 0.1, 5.0, 5.0, 0.0);
        assert_eq!(intersection_over_smaller(&whole, &empty), 0.0);
    }

    #[test]
    fn decoded_rows() {
        let mut out = Vec::new();
        decode_rows(
            &[
                50.0, 60.0, 20.0, 10.0, 0.9, 0.1, 0.8, 0.2, 1.0, 1.0, 1.0, 1.0, 0.1, 0.9, 0.9, 0.9,
            ],
            3,
            0.25,
            &mut out,
        );
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].class, 1);
        assert!((out[0].x0 - 40.0).abs() < 1e-6 && (out[0].y1 - 65.0).abs() < 1e-6);
    }
}
