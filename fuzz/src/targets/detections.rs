//! The detector's output decoder and NMS on arbitrary tensors: raw YOLO
//! heads or a decoded `[N, 5 + classes]` tensor, any values (NaN and ±∞
//! included), any grid and anchors.
//!
//! Input: a flags byte (bit 0 the decoded layout, bit 1 a second head),
//! the class count byte (1 to 4), per head the grid width and height
//! bytes (1 to 8), the stride byte and six anchor values; the confidence,
//! IoU and containment thresholds; then the tensors' values, four bytes
//! each (an `f32`'s bits; zero past the end).
//!
//! Oracles, for what the model contract admits (anchors finite and
//! positive, strides of a pixel or more) and a confidence in [0, 1] (the
//! CLI refuses others):
//! - every box is finite, with its left edge at most its right and its top
//!   at most its bottom, and a finite score at least the confidence (at
//!   most 1 from raw heads, whose scores are products of sigmoids);
//! - after NMS, no two kept boxes of a class overlap beyond the IoU
//!   threshold or the containment threshold.

use pitchvision_host::detector::contract::{Head, OutputLayout};
use pitchvision_host::detector::decode::{
    decode_outputs, intersection_over_smaller, iou, non_maximum_suppression, Candidate,
};

use crate::bytes::Bytes;
use crate::{check, Violation};

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let mut bytes = Bytes::new(data);
    let flags = bytes.byte();
    let classes = 1 + usize::from(bytes.byte() % 4);
    let per_anchor = 5 + classes;
    let heads: Vec<Head> = (0..1 + usize::from(flags & 2 != 0))
        .map(|k| Head {
            output: format!("head{k}"),
            grid_width: 1 + usize::from(bytes.byte() % 8),
            grid_height: 1 + usize::from(bytes.byte() % 8),
            stride: usize::from(bytes.byte()),
            anchors: core::array::from_fn(|_| (bytes.value(0.0, 400.0), bytes.value(0.0, 400.0))),
        })
        .collect();
    let confidence = bytes.value(0.0, 1.0);
    let iou_threshold = bytes.value(0.0, 1.0);
    let containment = bytes.value(0.0, 1.5);
    let decoded = flags & 1 != 0;
    let lengths: Vec<usize> = if decoded {
        vec![per_anchor * usize::from(bytes.byte() % 64)]
    } else {
        heads
            .iter()
            .map(|h| 3 * per_anchor * h.grid_width * h.grid_height)
            .collect()
    };
    let outputs: Vec<Vec<f32>> = lengths
        .iter()
        .map(|&n| (0..n).map(|_| bytes.raw_f32()).collect())
        .collect();
    // What the model contract admits: anchors finite and positive, a
    // stride of at least one pixel; the CLI's confidence.
    let admitted = heads.iter().all(|h| {
        h.stride > 0
            && h.anchors
                .iter()
                .all(|&(w, h)| w.is_finite() && w > 0.0 && h.is_finite() && h > 0.0)
    });
    if !admitted || !(0.0..=1.0).contains(&confidence) {
        return Ok(());
    }
    let layout = if decoded {
        OutputLayout::Decoded("output".into())
    } else {
        OutputLayout::Heads(heads)
    };
    let mut candidates = Vec::new();
    let broken = decode_outputs(&layout, &outputs, classes, confidence, &mut candidates);
    check(broken <= lengths.iter().sum::<usize>(), || {
        format!("{broken} boxes left out")
    })?;
    for c in &candidates {
        let Candidate {
            class,
            score,
            x0,
            y0,
            x1,
            y1,
        } = *c;
        check(
            [score, x0, y0, x1, y1].iter().all(|v| v.is_finite()),
            || format!("a box with a non-finite value: {c:?}"),
        )?;
        check(x0 <= x1 && y0 <= y1, || {
            format!("edges out of order: {c:?}")
        })?;
        check(score >= confidence && (decoded || score <= 1.0), || {
            format!("score {score} for confidence {confidence}: {c:?}")
        })?;
        check(class < classes, || format!("class {class} of {classes}"))?;
    }
    non_maximum_suppression(&mut candidates, iou_threshold, containment);
    for (i, a) in candidates.iter().enumerate() {
        for b in &candidates[i + 1..] {
            check(
                a.class != b.class
                    || !(iou(a, b) > iou_threshold
                        || intersection_over_smaller(a, b) > containment),
                || format!("NMS kept two overlapping boxes: {a:?} and {b:?}"),
            )?;
        }
    }
    Ok(())
}
