#!/usr/bin/env python3
"""The full-width network from COCO, fine-tuned on renders and real frames,
against where it started and against the shipped quarter-width model.

    python3 scripts/real_sets.py data/real
    pitchvision synth --out data/spl_rand --count 1000 --seed 301 --split train --size 416x320 --randomise --league spl
    pitchvision synth --out data/spl_test --count 300 --seed 303 --split test --size 416x320 --league spl
    python3 train/train.py --data data/spl_rand data/real/msl/train --weights 1 1 --val data/real/msl/val \
        --variant rgb --init coco --width 1 --epochs 14 --batch 16 --lr 5e-4 --seed 0 --out RUN --export RUN/model.onnx
    python3 train/studies/coco_real_study.py RUN/model.onnx --real data/real --rendered data/spl_test \
        --out fixtures/models/study/coco_spl_rgb.md

Scored, for each model, with `pitchvision eval` at the defaults:
- the eight HULKs NAO frames (fixtures/real/hulks, boxes derived from the
  masks; never trained on: the stand-in for NAO frames the project has
  not seen);
- the held-out MSL recordings (data/real/msl/val: 149 frames of 15
  recordings no training frame comes from);
- a rendered test split of the league (plain look, the renderer's
  default distractor balls; `--rendered`);
- the Rome frame (../shared/real, read only), where it exists: what is
  detected at 0.25.
The models: the given one, COCO before fine-tuning (train/darknet.py's
start: ball and robot from sports ball and person, goal post fresh) and
the shipped quarter-width RGB model of the league (`--baseline`: the SPL
one by default; for KidSize, fixtures/models/yolov3_tiny_rgb.onnx with a
KidSize test split rendered with seed 313 and no --league).
"""
import argparse
import pathlib
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from common import HULKS_BOXES, ROOT, ap, describe, evaluate, rome_detections  # noqa: E402

BINARY = ROOT / "target" / "release" / "pitchvision"


def coco_start(path):
    """COCO's network before fine-tuning, exported as the detector's RGB model."""
    import torch

    import darknet
    import train

    torch.manual_seed(0)
    model, anchors = darknet.coco_start(3, train.CLASSES)
    train.export(model, "rgb", torch.from_numpy(anchors), 320, 416, path)


def figures(model, args):
    """Rows of the table for one model."""
    hulks = evaluate(BINARY, model, ["--dataset", str(ROOT / "fixtures" / "real" / "hulks"),
                                     "--coco", str(HULKS_BOXES)])
    msl = evaluate(BINARY, model, ["--dataset", str(args.real / "msl" / "val"),
                                   "--coco", str(args.real / "msl" / "val" / "boxes.coco.json")])
    rendered = evaluate(BINARY, model, ["--dataset", str(args.rendered), "--split", "test"])
    rome = rome_detections(BINARY, model)
    return hulks, msl, rendered, rome


def found(report, name):
    """'F of T' labelled boxes of class `name` found at `detect`'s default confidence."""
    entry = next(e for e in report["found"] if e["class"] == name)
    return f"{entry['found']} of {entry['truths']}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=pathlib.Path)
    parser.add_argument("--real", type=pathlib.Path, default=ROOT / "data" / "real")
    parser.add_argument("--rendered", type=pathlib.Path, default=ROOT / "data" / "spl_test")
    parser.add_argument("--baseline", type=pathlib.Path, default=ROOT / "fixtures" / "models" / "yolov3_tiny_rgb_spl.onnx",
                        help="the shipped quarter-width model to compare with (the KidSize one: yolov3_tiny_rgb.onnx)")
    parser.add_argument("--out", type=pathlib.Path, required=True)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        start = pathlib.Path(tmp) / "coco_start.onnx"
        coco_start(start)
        models = [("fine-tuned", args.model), ("COCO, before fine-tuning", start),
                  (f"shipped {args.baseline.stem}, quarter width", args.baseline)]
        rows = [(name, figures(path, args)) for name, path in models]
    lines = [f"# {args.model.name}: COCO start, fine-tuned on renders and real frames", "",
             "Written by `train/studies/coco_real_study.py` (its docstring gives the commands).", "",
             "| model | HULKs ball AP@0.5 | HULKs robot AP@0.5 | HULKs balls / robots found at 0.25 | "
             "HULKs detections a frame on nothing | MSL held-out AP@0.5 ball / robot / goal post | "
             "rendered test mAP@0.5 / @0.7 / @0.9 | Rome frame at 0.25 |",
             "|---|---|---|---|---|---|---|---|"]
    for name, (hulks, msl, rendered, rome) in rows:
        nothing = hulks["unmatched"]["per_frame"]
        lines.append(
            f"| {name} | {ap(hulks, 0.5, 'ball'):.3f} | {ap(hulks, 0.5, 'robot'):.3f} | "
            f"{found(hulks, 'ball')} / {found(hulks, 'robot')} | {nothing:.2f} | "
            f"{ap(msl, 0.5, 'ball'):.3f} / {ap(msl, 0.5, 'robot'):.3f} / {ap(msl, 0.5, 'goalpost'):.3f} | "
            f"{ap(rendered, 0.5, None):.3f} / {ap(rendered, 0.7, None):.3f} / {ap(rendered, 0.9, None):.3f} | "
            f"{describe(rome) if rome else 'no frame'} |")
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
