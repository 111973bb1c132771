#!/usr/bin/env python3
"""What the look randomisation is worth: two RGB models on the same scenes,
one rendered plain and one with `synth --randomise`, scored on the rendered
test split and on the real HULKs NAO frames.

    python3 train/studies/randomisation_study.py --render --train --out fixtures/models/study/randomisation.md
    python3 train/studies/randomisation_study.py --league spl --render --train --jobs 1 \
        --out fixtures/models/study/randomisation_spl.md

--render draws the two training sets (2 000 frames, seed 101, and 300
validation frames, seed 202, at 416x320, no distractor balls: a real field
has one ball) into data/rand_study/{plain,randomised}; the scenes, poses and
labels of the two are identical (tests/it/synth.rs), only the look differs.
--train trains the quarter-width RGB model on each, side by side with one
thread each, same seed and schedule (--epochs), and exports
fixtures/models/study/yolov3_tiny_rgb_{plain,randomised}.onnx with their
logs. Then both are scored with `pitchvision eval` on the no-distractor test
split (data/synth_nd, seed 303, plain look) and on fixtures/real/hulks
(`--coco boxes.coco.json`, boxes derived from the masks), and the table goes
to --out.

--league spl does the same with SPL scenes through the preset's NAO camera
(data/rand_study_spl, models yolov3_tiny_rgb_spl_{plain,randomised}.onnx),
scores them on an SPL test split of its own (300 frames, seed 313, plain
look) and adds, where ../shared/real/spl_rome_bottom_ball.png exists (a real
SPL frame that may not be copied here), what each model detects on it.
--jobs 1 trains the two one after the other.
"""
import argparse
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import HULKS_BOXES, ROOT, ROME, ap, describe, evaluate, real_truths, rome_detections, run  # noqa: E402

VARIANTS = ["plain", "randomised"]


class Study:
    """Where a league's study keeps its data and models."""

    def __init__(self, league):
        self.league = league
        self.data = ROOT / ("data/rand_study" if league == "kidsize" else f"data/rand_study_{league}")
        self.tag = "" if league == "kidsize" else f"_{league}"

    def model(self, variant):
        return ROOT / f"fixtures/models/study/yolov3_tiny_rgb{self.tag}_{variant}.onnx"

    def kept(self, variant):
        return ROOT / f"fixtures/models/study/train_rgb{self.tag}_{variant}"

    def test_split(self):
        """The synthetic test set: (dataset, split)."""
        if self.league == "kidsize":
            return "data/synth_nd", "test"
        return str(self.data / "plain"), "test"


def render(binary, study, threads):
    for variant in VARIANTS:
        flag = ["--randomise"] if variant == "randomised" else []
        splits = [("train", 2000, 101), ("val", 300, 202)]
        if study.league != "kidsize" and variant == "plain":
            splits.append(("test", 300, 313))
        for split, count, seed in splits:
            run(binary, "synth", "--out", study.data / variant, "--count", count, "--seed", seed, "--split", split,
                "--size", "416x320", "--distractors", "0", "--threads", threads, "--league", study.league, *flag)


def train(study, epochs, jobs):
    running = []
    for variant in VARIANTS:
        out = study.data / f"run_{variant}"
        log = open(study.data / f"train_{variant}.log", "w")
        running.append(subprocess.Popen(
            ["python3", "train/train.py", "--data", str(study.data / variant), "--channels", "3", "--width", "0.25",
             "--epochs", str(epochs), "--seed", "0", "--threads", "1", "--out", str(out),
             "--export", str(study.model(variant))],
            cwd=ROOT, stdout=log, stderr=subprocess.STDOUT))
        if jobs == 1 and running[-1].wait() != 0:
            raise SystemExit(f"a training run failed: see {study.data}/train_{variant}.log")
    for job in running:
        if job.wait() != 0:
            raise SystemExit(f"a training run failed: see {study.data}/train_*.log")
    for variant in VARIANTS:
        keep = study.kept(variant)
        keep.mkdir(parents=True, exist_ok=True)
        for name in ("log.csv", "summary.json", "anchors.json"):
            shutil.copy(study.data / f"run_{variant}" / name, keep / name)


def rome(binary, model):
    """What a model detects at 0.25 on the Rome frame, described, or None
    without the frame."""
    text = rome_detections(binary, model)
    return None if text is None else describe(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--render", action="store_true")
    parser.add_argument("--train", action="store_true")
    parser.add_argument("--epochs", type=int, default=8)
    parser.add_argument("--league", default="kidsize", choices=("kidsize", "spl"))
    parser.add_argument("--jobs", type=int, default=2, choices=(1, 2),
                        help="training runs at a time (one thread each)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    study = Study(args.league)
    if args.render:
        render(args.binary, study, args.jobs)
    if args.train:
        train(study, args.epochs, args.jobs)
    rows = []
    dataset, split = study.test_split()
    for variant in VARIANTS:
        model = study.model(variant)
        synthetic = evaluate(args.binary, model, ["--dataset", dataset, "--split", split])
        real = evaluate(args.binary, model, ["--dataset", "fixtures/real/hulks",
                                             "--coco", HULKS_BOXES])
        summary = json.loads((study.kept(variant) / "summary.json").read_text())
        rows.append((variant, synthetic, real, summary, rome(args.binary, model)))
    with_rome = any(row[4] is not None for row in rows)
    scenes = "KidSize scenes" if args.league == "kidsize" else "SPL scenes through the NAO camera"
    test = ("the no-distractor test split (1 000 frames, plain look)" if args.league == "kidsize"
            else "an SPL test split (300 frames, seed 313, plain look)")
    lines = [
        "# Look randomisation: plain against randomised renders" + ("" if args.league == "kidsize" else " (SPL)"),
        "",
        f"`python3 train/studies/randomisation_study.py{'' if args.league == 'kidsize' else ' --league ' + args.league}` "
        "(see its docstring). Two quarter-width RGB YOLOv3-tiny",
        f"models, {args.epochs} epochs on 2 000 frames of {scenes} (the same scenes, poses and labels; only the look",
        f"differs), seed 0, one thread each. Synthetic: {test}. Real: the eight HULKs NAO frames, boxes",
        f"derived from their masks ({real_truths()} are no class of the model),",
        "balls found at 0.25 (IoU ≥ 0.5), detections at 0.25 that overlap no labelled box."
        + (" Rome: what the model detects at 0.25 on the real SPL frame `spl_rome_bottom_ball.png`"
           " (one ball, about 80 px wide)." if with_rome else ""),
        "",
        "| training look | synthetic mAP@0.5 | synthetic ball AP@0.5 | real ball AP@0.5 | real robot AP@0.5 "
        "| real balls found at 0.25 | real detections at 0.25 | on no labelled object | training time |" + (" Rome |" if with_rome else ""),
        "|---|---|---|---|---|---|---|---|---|" + ("---|" if with_rome else ""),
    ]
    for variant, synthetic, real, summary, on_rome in rows:
        unmatched = real["unmatched"]
        balls = next(f for f in real["found"] if f["class"] == "ball")
        lines.append(
            f"| {variant} | {ap(synthetic, 0.5, None):.3f} | {ap(synthetic, 0.5, 'ball'):.3f} "
            f"| {ap(real, 0.5, 'ball'):.3f} | {ap(real, 0.5, 'robot'):.3f} | {balls['found']} of {balls['truths']} "
            f"| {unmatched['detections']} "
            f"| {unmatched['overlapping_nothing']} ({unmatched['per_frame']:.2f} a frame) "
            f"| {summary['wall_s'] / 60:.0f} min |" + (f" {on_rome} |" if with_rome else ""))
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
