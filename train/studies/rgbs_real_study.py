#!/usr/bin/env python3
"""The paper's claim at full width: RGB-S against RGB, both from COCO,
fine-tuned on the same renders and real frames, and what the nominal S of
the real frames costs.

    python3 scripts/real_sets.py data/real_s --hulks --nominal-pose 0.5,20
    pitchvision synth --out data/spl_rand_s --count 1000 --seed 301 --split train --size 416x320 \
        --randomise --league spl --s-channel
    pitchvision synth --out data/spl_test --count 300 --seed 303 --split test --size 416x320 --league spl
    pitchvision synth --out data/spl_test_plain --count 300 --seed 303 --split test --size 416x320 \
        --league spl --distractors 0
    python3 train/train.py --data data/spl_rand_s data/real_s/msl/train --weights 1 1 \
        --val data/real_s/msl/val --variant rgbs --init coco --width 1 --epochs 14 --batch 16 \
        --lr 5e-4 --seed 0 --out RUN --export RUN/model.onnx
    python3 train/studies/rgbs_real_study.py RUN/model.onnx --rgb fixtures/models/yolov3_tiny_full_rgb_spl_coco.onnx \
        --real data/real_s --rendered data/spl_test --plain data/spl_test_plain \
        --out fixtures/models/study/coco_spl_rgbs.md

KidSize likewise: the renders `--seed 311` and the test split `--seed 313`
without `--league spl`, `--epochs 12`, `--rgb
fixtures/models/yolov3_tiny_full_rgb_kidsize_coco.onnx --league KidSize`.

The RGB model is the shipped full-width one (`coco_real_study.py`'s
recipe: the same renders without S planes, the same real frames, seed,
epochs and settings). Scored with `pitchvision eval` at the defaults:
- the rendered test split of the league with the renderer's default
  distractor balls (`--rendered`) and the same scenes without them
  (`--plain`), S from each frame's true pose;
- the same split with every frame's pose replaced by the nominal one the
  real frames were trained with (0.5 m, 20° down, no roll or yaw): what a
  wrong S costs where the truth is known;
- the eight HULKs NAO frames (never trained on), RGB-S with the nominal S
  of `real_sets.py --nominal-pose` (the NAO head camera's focal length, an
  assumed pose);
- the held-out MSL recordings, with the nominal S likewise.
"""
import argparse
import json
import pathlib
import shutil
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from common import HULKS_BOXES, ROOT, ap, evaluate  # noqa: E402

BINARY = ROOT / "target" / "release" / "pitchvision"
NOMINAL_POSE = {"height_m": 0.5, "pitch_deg": 20.0, "roll_deg": 0.0, "yaw_deg": 0.0}


def with_nominal_pose(rendered, out):
    """A copy of a rendered split whose sidecars carry the nominal pose."""
    shutil.copytree(rendered, out, symlinks=True, ignore=shutil.ignore_patterns("*.labels.png"))
    for sidecar in (out / "meta").rglob("*.json"):
        meta = json.loads(sidecar.read_text())
        meta["pose"] = NOMINAL_POSE
        sidecar.write_text(json.dumps(meta))
    return out


def hulks_with_sidecars(real, out):
    """The HULKs frames laid out as their COCO file names say
    (`images/NAME.png`), each with real_sets.py's nominal sidecar where
    `eval` looks for it (`meta/NAME.json`)."""
    (out / "images").mkdir(parents=True)
    (out / "meta").mkdir()
    for sidecar in sorted((real / "hulks").glob("*.json")):
        frame = sidecar.with_suffix(".png")
        (out / "images" / frame.name).symlink_to(frame.resolve())
        shutil.copyfile(sidecar, out / "meta" / sidecar.name)
    return out


def maps(report):
    return " / ".join(f"{ap(report, t, None):.3f}" for t in (0.5, 0.7, 0.9))


def found(report, name):
    entry = next(e for e in report["found"] if e["class"] == name)
    return f"{entry['found']} of {entry['truths']}"


def row(name, model, args, nominal, hulks_dir):
    rendered = evaluate(BINARY, model, ["--dataset", str(args.rendered), "--split", "test"])
    plain = evaluate(BINARY, model, ["--dataset", str(args.plain), "--split", "test"])
    wrong = evaluate(BINARY, model, ["--dataset", str(nominal), "--split", "test"]) if nominal else None
    hulks = evaluate(BINARY, model, ["--dataset", str(hulks_dir), "--coco", str(HULKS_BOXES)])
    msl = evaluate(BINARY, model, ["--dataset", str(args.real / "msl" / "val"),
                                   "--coco", str(args.real / "msl" / "val" / "boxes.coco.json")])
    return (f"| {name} | {maps(rendered)} | {maps(plain)} | {maps(wrong) if wrong else '(no S)'} | "
            f"{ap(hulks, 0.5, 'ball'):.3f} / {ap(hulks, 0.5, 'robot'):.3f} | "
            f"{found(hulks, 'ball')} / {found(hulks, 'robot')} | {hulks['unmatched']['per_frame']:.2f} | "
            f"{ap(msl, 0.5, 'ball'):.3f} / {ap(msl, 0.5, 'robot'):.3f} / {ap(msl, 0.5, 'goalpost'):.3f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=pathlib.Path, help="the RGB-S model")
    parser.add_argument("--rgb", type=pathlib.Path,
                        default=ROOT / "fixtures" / "models" / "yolov3_tiny_full_rgb_spl_coco.onnx")
    parser.add_argument("--real", type=pathlib.Path, default=ROOT / "data" / "real_s",
                        help="real_sets.py's folder, built with --hulks --nominal-pose")
    parser.add_argument("--rendered", type=pathlib.Path, default=ROOT / "data" / "spl_test")
    parser.add_argument("--plain", type=pathlib.Path, default=ROOT / "data" / "spl_test_plain")
    parser.add_argument("--league", default="SPL", help="the rendered splits' league, for the table")
    parser.add_argument("--out", type=pathlib.Path, required=True)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        nominal = with_nominal_pose(args.rendered, pathlib.Path(tmp) / "nominal")
        hulks = hulks_with_sidecars(args.real, pathlib.Path(tmp) / "hulks")
        rows = [row("RGB-S", args.model, args, nominal, hulks),
                row("RGB", args.rgb, args, None, ROOT / "fixtures" / "real" / "hulks")]
    lines = [f"# {args.model.name} against {args.rgb.name}: RGB-S and RGB at full width, from COCO", "",
             "Written by `train/studies/rgbs_real_study.py` (its docstring gives the commands and the",
             "nominal pose). mAP columns are at IoU 0.5 / 0.7 / 0.9; real frames at IoU 0.5.", "",
             f"| model | rendered {args.league} test, 2 distractors | same scenes, no distractors | rendered, nominal pose for S | "
             "HULKs ball / robot AP | HULKs balls / robots found at 0.25 | HULKs detections a frame on nothing | "
             "MSL held-out ball / robot / goal post AP |",
             "|---|---|---|---|---|---|---|---|", *rows]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
