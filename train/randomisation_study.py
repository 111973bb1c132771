#!/usr/bin/env python3
"""What the look randomisation is worth: two RGB models on the same scenes,
one rendered plain and one with `synth --randomise`, scored on the rendered
test split and on the real HULKs NAO frames.

    python3 train/randomisation_study.py --render --train --out fixtures/models/study/randomisation.md

--render draws the two training sets (2 000 frames, seed 101, and 300
validation frames, seed 202, at 416x320, no distractor balls: a real field
has one ball) into data/rand_study/{plain,randomised}; the scenes, poses and
labels of the two are identical (tests/synth.rs), only the look differs.
--train trains the quarter-width RGB model on each, side by side with one
thread each, same seed and schedule (--epochs), and exports
fixtures/models/study/yolov3_tiny_rgb_{plain,randomised}.onnx with their
logs. Then both are scored with `pitchvision eval` on the no-distractor test
split (data/synth_nd, seed 303, plain look) and on fixtures/real/hulks
(`--coco boxes.coco.json`, boxes derived from the masks), and the table goes
to --out.
"""
import argparse
import json
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "data/rand_study"
VARIANTS = ["plain", "randomised"]


def run(*args, **kwargs):
    return subprocess.run([str(a) for a in args], check=True, cwd=ROOT, **kwargs)


def render(binary):
    for variant in VARIANTS:
        flag = ["--randomise"] if variant == "randomised" else []
        for split, count, seed in (("train", 2000, 101), ("val", 300, 202)):
            run(binary, "synth", "--out", STUDY / variant, "--count", count, "--seed", seed, "--split", split,
                "--size", "416x320", "--distractors", "0", "--threads", "2", *flag)


def train(epochs):
    jobs = []
    for variant in VARIANTS:
        out = STUDY / f"run_{variant}"
        log = open(STUDY / f"train_{variant}.log", "w")
        jobs.append(subprocess.Popen(
            ["python3", "train/train.py", "--data", str(STUDY / variant), "--channels", "3", "--width", "0.25",
             "--epochs", str(epochs), "--seed", "0", "--threads", "1", "--out", str(out),
             "--export", str(ROOT / f"fixtures/models/study/yolov3_tiny_rgb_{variant}.onnx")],
            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT))
    for job in jobs:
        if job.wait() != 0:
            raise SystemExit("a training run failed: see data/rand_study/train_*.log")
    for variant in VARIANTS:
        keep = ROOT / f"fixtures/models/study/train_rgb_{variant}"
        keep.mkdir(parents=True, exist_ok=True)
        for name in ("log.csv", "summary.json", "anchors.json"):
            shutil.copy(STUDY / f"run_{variant}" / name, keep / name)


def evaluate(binary, model, extra):
    out = run(binary, "eval", "--model", model, "--json", "--threads", "2", *extra,
              capture_output=True, text=True).stdout
    return json.loads(out)


def ap(report, iou, name):
    at = next(a for a in report["darknet"] if abs(a["iou"] - iou) < 1e-9)
    if name is None:
        return at["map"]
    return dict(at["per_class"]).get(name, float("nan"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--render", action="store_true")
    parser.add_argument("--train", action="store_true")
    parser.add_argument("--epochs", type=int, default=8)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    if args.render:
        render(args.binary)
    if args.train:
        train(args.epochs)
    rows = []
    for variant in VARIANTS:
        model = f"fixtures/models/study/yolov3_tiny_rgb_{variant}.onnx"
        synthetic = evaluate(args.binary, model, ["--dataset", "data/synth_nd", "--split", "test"])
        real = evaluate(args.binary, model, ["--dataset", "fixtures/real/hulks",
                                             "--coco", "fixtures/real/hulks/boxes.coco.json"])
        summary = json.loads((ROOT / f"fixtures/models/study/train_rgb_{variant}/summary.json").read_text())
        rows.append((variant, synthetic, real, summary))
    lines = [
        "# Look randomisation: plain against randomised renders",
        "",
        "`python3 train/randomisation_study.py` (see its docstring). Two quarter-width RGB YOLOv3-tiny",
        f"models, {args.epochs} epochs on 2 000 frames (the same scenes, poses and labels; only the look",
        "differs), seed 0, one thread each. Synthetic: the no-distractor test split (1 000 frames, plain",
        "look). Real: the eight HULKs NAO frames, boxes derived from their masks (5 balls, 12 robots;",
        "the 3 whole goals are no class of the model), detections at 0.25 that overlap no labelled box.",
        "",
        "| training look | synthetic mAP@0.5 | synthetic ball AP@0.5 | real ball AP@0.5 | real robot AP@0.5 | real detections at 0.25 | on no labelled object | training time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for variant, synthetic, real, summary in rows:
        unmatched = real["unmatched"]
        lines.append(
            f"| {variant} | {ap(synthetic, 0.5, None):.3f} | {ap(synthetic, 0.5, 'ball'):.3f} "
            f"| {ap(real, 0.5, 'ball'):.3f} | {ap(real, 0.5, 'robot'):.3f} | {unmatched['detections']} "
            f"| {unmatched['overlapping_nothing']} ({unmatched['per_frame']:.2f} a frame) "
            f"| {summary['wall_s'] / 60:.0f} min |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
