#!/usr/bin/env python3
"""mAP of the shipped RGB and RGB-S models under camera-pose errors.

    python3 train/pose_error_study.py --dataset data/synth --split test \
        --out fixtures/models/study/pose_error_test.md

Runs `pitchvision eval` on the split once per pose error (fixed pitch
offsets, a doubled height, per-frame Gaussian pitch noise from a fixed
seed) for both models; the error is added to every frame's pose before S is
built. RGB reads the pose only to place its detections on the field, so its
mAP is the reference S must beat.
"""
import argparse
import json
import subprocess
from pathlib import Path

MODELS = {
    "RGB": "fixtures/models/yolov3_tiny_rgb.onnx",
    "RGB-S": "fixtures/models/yolov3_tiny_rgbs.onnx",
}
ERRORS = [
    ("none", []),
    ("pitch +2°", ["--pitch-error-deg", "2"]),
    ("pitch +5°", ["--pitch-error-deg", "5"]),
    ("pitch −5°", ["--pitch-error-deg", "-5"]),
    ("pitch +15°", ["--pitch-error-deg", "15"]),
    ("pitch noise σ 2°", ["--pose-noise-seed", "1", "--pitch-sigma-deg", "2"]),
    ("pitch noise σ 5°", ["--pose-noise-seed", "1", "--pitch-sigma-deg", "5"]),
    ("height × 2", ["--height-scale", "2"]),
]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/synth")
    parser.add_argument("--split", default="test")
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    rows = []
    for label, flags in ERRORS:
        row = [label]
        for model in MODELS.values():
            report = json.loads(subprocess.run(
                [args.binary, "eval", "--model", model, "--dataset", args.dataset,
                 "--split", args.split, "--json", *flags],
                check=True, capture_output=True, text=True).stdout)
            maps = {round(d["iou"], 2): d["map"] for d in report["darknet"]}
            row += [maps[0.5], maps[0.9]]
        rows.append(row)
        print(row, flush=True)
    lines = [
        f"Pose errors on `{args.dataset}` split `{args.split}`, shipped models, darknet mAP "
        "(`train/pose_error_study.py`).",
        "",
        "| pose error | RGB @0.5 | RGB @0.9 | RGB-S @0.5 | RGB-S @0.9 |",
        "|---|---|---|---|---|",
    ]
    for label, a50, a90, b50, b90 in rows:
        lines.append(f"| {label} | {a50:.4f} | {a90:.4f} | {b50:.4f} | {b90:.4f} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
