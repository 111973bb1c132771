#!/usr/bin/env python3
"""Paired bootstrap of the mAP difference between two detectors.

    pitchvision eval --model A.onnx --dataset DIR --split test --predictions-out a.json
    pitchvision eval --model B.onnx --dataset DIR --split test --predictions-out b.json
    python3 train/paired_bootstrap.py --dataset DIR --split test --a a.json --b b.json \
        [--names RGB RGB-S] [--resamples 10000] [--seed 0] [--out result.md]
    python3 train/paired_bootstrap.py --dataset DIR --a rgb-seed?/predictions_test.json.gz \
        --b rgbs-seed?/predictions_test.json.gz --names RGB RGB-S

For each IoU threshold of the paper's table (0.5 to 0.9), darknet's mAP of
both detectors (all-point AP per class, the mean over classes with boxes;
the matching of `pitchvision eval`: each detection, in score order, takes
its image's box of its class with the highest IoU if that IoU reaches the
threshold and the box is free) and the difference B - A with a 95 % interval
from a paired bootstrap over test images: the images are resampled with
replacement, both mAPs recomputed on the same resample, 10 000 times from a
fixed seed. Whether a detection is a true positive depends only on its own
image, so a resample is a weighting of the images, and the AP of a weighted
set is computed exactly from the score-sorted detections.

With several files per side (one per training seed; .json or .json.gz), a
side's mAP is the mean over its files on each resample, so the interval is
that of the difference of the seed means over the test images drawn; the
spread over seeds themselves is `train/seed_report.py`'s.
"""
import argparse
import gzip
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from common import iou

THRESHOLDS = [0.5, 0.6, 0.7, 0.8, 0.9]


def hits(predictions, truths, threshold):
    """Per detection (in the given order), whether it is a true positive."""
    used = defaultdict(set)
    out = np.zeros(len(predictions), bool)
    for n, p in enumerate(predictions):
        boxes = truths.get((p["image_id"], p["category_id"]), [])
        best, best_iou = None, -1.0
        for k, box in enumerate(boxes):
            overlap = iou(p["bbox"], box)
            if overlap > best_iou:
                best, best_iou = k, overlap
        key = (p["image_id"], p["category_id"])
        if best is not None and best_iou >= threshold and best not in used[key]:
            used[key].add(best)
            out[n] = True
    return out


class Detector:
    """One detector's detections per class, score-sorted, with their images
    and hits at each threshold."""

    def __init__(self, results, truths, image_index, categories):
        self.per_class = {}
        for c in categories:
            preds = [p for p in results if p["category_id"] == c]
            scores = np.array([p["score"] for p in preds], float)
            order = np.argsort(-scores, kind="stable")
            preds = [preds[i] for i in order]
            images = np.array([image_index[p["image_id"]] for p in preds], int)
            self.per_class[c] = (images, {t: hits(preds, truths, t) for t in THRESHOLDS})

    def maps(self, weights, truth_counts, threshold):
        """mAP for each row of `weights` (resamples × images)."""
        aps = []
        for c, (images, by_threshold) in self.per_class.items():
            total = weights @ truth_counts[c]
            hit = by_threshold[threshold]
            if len(images) == 0:
                aps.append(np.zeros(len(weights)))
                continue
            w = weights[:, images]
            tp = np.cumsum(w * hit, axis=1)
            fp = np.cumsum(w * ~hit, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                precision = np.where(tp + fp > 0, tp / (tp + fp), 0.0)
                recall = np.where(total[:, None] > 0, tp / total[:, None], 0.0)
            envelope = np.maximum.accumulate(precision[:, ::-1], axis=1)[:, ::-1]
            steps = np.diff(np.concatenate([np.zeros((len(w), 1)), recall], axis=1), axis=1)
            aps.append((steps * envelope).sum(axis=1))
        return np.mean(aps, axis=0)


def read_results(path):
    """COCO results from a .json or .json.gz file."""
    path = Path(path)
    data = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
    return json.loads(data)


class Side:
    """One side of the comparison: the detectors of its seeds, scored as
    the mean of their mAPs."""

    def __init__(self, paths, truths, image_index, categories):
        self.detectors = [Detector(read_results(p), truths, image_index, categories) for p in paths]

    def maps(self, weights, truth_counts, threshold):
        return np.mean([d.maps(weights, truth_counts, threshold) for d in self.detectors], axis=0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--a", nargs="+", required=True, help="COCO results of the baseline (one file per seed)")
    parser.add_argument("--b", nargs="+", required=True, help="COCO results of the variant (one file per seed)")
    parser.add_argument("--names", nargs=2, default=["A", "B"])
    parser.add_argument("--resamples", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out")
    args = parser.parse_args()
    coco = json.loads((Path(args.dataset) / f"coco_{args.split}.json").read_text())
    image_ids = [i["id"] for i in coco["images"]]
    image_index = {i: n for n, i in enumerate(image_ids)}
    truths = defaultdict(list)
    for a in coco["annotations"]:
        truths[(a["image_id"], a["category_id"])].append(a["bbox"])
    categories = sorted({a["category_id"] for a in coco["annotations"]})
    truth_counts = {c: np.zeros(len(image_ids)) for c in categories}
    for a in coco["annotations"]:
        truth_counts[a["category_id"]][image_index[a["image_id"]]] += 1
    detectors = [Side(paths, truths, image_index, categories) for paths in (args.a, args.b)]
    rng = np.random.default_rng(args.seed)
    n = len(image_ids)
    full = np.ones((1, n))
    rows = []
    batch = 250
    draws = {t: [] for t in THRESHOLDS}
    for start in range(0, args.resamples, batch):
        count = min(batch, args.resamples - start)
        picks = rng.integers(0, n, size=(count, n))
        weights = np.zeros((count, n))
        np.add.at(weights, (np.repeat(np.arange(count), n), picks.ravel()), 1.0)
        for t in THRESHOLDS:
            a, b = (d.maps(weights, truth_counts, t) for d in detectors)
            draws[t].append(b - a)
    for t in THRESHOLDS:
        a, b = (d.maps(full, truth_counts, t)[0] for d in detectors)
        diffs = np.concatenate(draws[t])
        low, high = np.percentile(diffs, [2.5, 97.5])
        rows.append((t, a, b, b - a, low, high))
    name_a, name_b = args.names
    lines = [
        f"Paired bootstrap over the {n} images of `{args.dataset}` split `{args.split}`: "
        f"{args.resamples} resamples, seed {args.seed} (`train/paired_bootstrap.py`); darknet mAP"
        + (f", the mean of {len(args.a)} and {len(args.b)} training seeds." if max(len(args.a), len(args.b)) > 1 else "."),
        "",
        f"| IoU | {name_a} | {name_b} | {name_b} − {name_a} | 95 % interval | excludes 0 |",
        "|---|---|---|---|---|---|",
    ]
    for t, a, b, d, low, high in rows:
        excludes = "yes" if low > 0 or high < 0 else "no"
        lines.append(f"| {t:.1f} | {a:.4f} | {b:.4f} | {d:+.4f} | [{low:+.4f}, {high:+.4f}] | {excludes} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
