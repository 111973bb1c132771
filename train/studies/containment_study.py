#!/usr/bin/env python3
"""NMS containment threshold against mAP and the operating point.

For each model and each `--containment` value, runs `pitchvision eval` on a
split (mAP at the evaluation's low confidence, so recall lost to the rule
shows) and, on the same predictions cut at the detector's default confidence
0.25, counts detections, true positives at IoU 0.5 (greedy by score, one
truth per detection, per image and class) and nested duplicates (a detection
more than 80 % inside a stronger one of its class).

    python3 train/studies/containment_study.py --dataset data/synth --split val \
        --out fixtures/models/containment_val.md
"""

import argparse
import json
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import iou  # noqa: E402

MODELS = {
    "RGB": "fixtures/models/yolov3_tiny_rgb.onnx",
    "RGB-S": "fixtures/models/yolov3_tiny_rgbs.onnx",
}
OPERATING_CONFIDENCE = 0.25


def area(b):
    return max(0.0, b[2]) * max(0.0, b[3])


def intersection(a, b):
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)


def operating_point(predictions, truth):
    """Detections, true positives at IoU 0.5 and nested duplicates at 0.25."""
    truths = defaultdict(list)
    for a in truth["annotations"]:
        truths[(a["image_id"], a["category_id"])].append(a["bbox"])
    kept = defaultdict(list)
    for p in predictions:
        if p["score"] >= OPERATING_CONFIDENCE:
            kept[(p["image_id"], p["category_id"])].append(p)
    detections = tp = nested = 0
    for key, group in kept.items():
        group.sort(key=lambda p: -p["score"])
        used = set()
        for n, p in enumerate(group):
            detections += 1
            for q in group[:n]:
                smaller = min(area(p["bbox"]), area(q["bbox"]))
                if smaller > 0 and intersection(p["bbox"], q["bbox"]) / smaller > 0.8:
                    nested += 1
                    break
            best, best_iou = None, 0.5
            for t, box in enumerate(truths.get(key, [])):
                overlap = iou(p["bbox"], box)
                if t not in used and overlap >= best_iou:
                    best, best_iou = t, overlap
            if best is not None:
                used.add(best)
                tp += 1
    return detections, tp, nested


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/synth")
    parser.add_argument("--split", default="val")
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--thresholds", default="1.0,0.95,0.9,0.8,0.7,0.6")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    truth = json.loads((Path(args.dataset) / f"coco_{args.split}.json").read_text())
    n_truths = len(truth["annotations"])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, model in MODELS.items():
            for threshold in args.thresholds.split(","):
                preds = Path(tmp) / f"{name}_{threshold}.json"
                report = json.loads(
                    subprocess.run(
                        [args.binary, "eval", "--model", model, "--dataset", args.dataset,
                         "--split", args.split, "--containment", threshold, "--json",
                         "--predictions-out", str(preds)],
                        check=True, capture_output=True, text=True,
                    ).stdout
                )
                maps = {round(d["iou"], 2): d["map"] for d in report["darknet"]}
                detections, tp, nested = operating_point(json.loads(preds.read_text()), truth)
                rows.append((name, threshold, maps[0.5], maps[0.7], maps[0.9],
                             report["coco_map_50_95"], detections, tp, nested))
                print(rows[-1], flush=True)
    lines = [
        f"NMS containment on `{args.dataset}` split `{args.split}` ({len(truth['images'])} images, "
        f"{n_truths} boxes); mAP from `pitchvision eval` (confidence 0.005), the rest at "
        f"confidence {OPERATING_CONFIDENCE}: TP at IoU 0.5, nested = more than 80 % inside a "
        "stronger box of its class. `train/studies/containment_study.py`.",
        "",
        "| model | containment | mAP@0.5 | mAP@0.7 | mAP@0.9 | COCO | detections | TP@0.5 | recall | precision | nested |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, threshold, m50, m70, m90, coco, detections, tp, nested in rows:
        precision = tp / detections if detections else 0.0
        lines.append(
            f"| {name} | {threshold} | {m50:.4f} | {m70:.4f} | {m90:.4f} | {coco:.4f} | "
            f"{detections} | {tp} | {tp / n_truths:.4f} | {precision:.4f} | {nested} |"
        )
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
