#!/usr/bin/env python3
"""mAP of detectors under camera-pose errors.

    python3 train/studies/pose_error_study.py --dataset data/synth_nd --split test \
        --models "RGB=fixtures/models/study/seeds/synth_nd/rgb-seed?/model.onnx" \
                 "RGB-S=fixtures/models/study/seeds/synth_nd/rgbs-seed?/model.onnx" \
        --out fixtures/models/study/seeds/synth_nd/pose_error.md
    python3 train/studies/pose_error_study.py --grid shipped --dataset data/synth \
        --out fixtures/models/study/pose_error_test.md     # the shipped models' first table

Runs `pitchvision eval` on the split once per pose error and model; the
error is added to every frame's pose before S is built (`--pitch-error-deg`,
`--roll-error-deg`, `--height-scale`, seeded noise). A NAME=GLOB entry is
one variant: its mAP is the mean over the models the glob matches (one per
training seed). A model without S (RGB) reads the pose only to place its
boxes on the field, so its mAP cannot change: it is evaluated without error
and at the grid's largest error, the two must agree, and that value is its
line. Writes a markdown table (darknet mAP @0.5 and @0.7, mean over seeds),
a plot beside it (same name, .png) and the raw figures (.json, per model and
error: @0.5, @0.7, @0.9, written after each model); a model already in
that file for the same grid and dataset is not evaluated again.
"""
import argparse
import glob
import json
import subprocess
from pathlib import Path

import numpy as np

GRIDS = {
    # The grid of the seed study: fixed offsets in pitch, roll and height,
    # each with its axis on the plot (the error's kind and size).
    "offsets": [
        ("none", [], None),
        ("pitch −10°", ["--pitch-error-deg", "-10"], ("pitch error (°)", -10)),
        ("pitch −5°", ["--pitch-error-deg", "-5"], ("pitch error (°)", -5)),
        ("pitch −2°", ["--pitch-error-deg", "-2"], ("pitch error (°)", -2)),
        ("pitch +2°", ["--pitch-error-deg", "2"], ("pitch error (°)", 2)),
        ("pitch +5°", ["--pitch-error-deg", "5"], ("pitch error (°)", 5)),
        ("pitch +10°", ["--pitch-error-deg", "10"], ("pitch error (°)", 10)),
        ("roll −5°", ["--roll-error-deg", "-5"], ("roll error (°)", -5)),
        ("roll +5°", ["--roll-error-deg", "5"], ("roll error (°)", 5)),
        ("height −10 %", ["--height-scale", "0.9"], ("height error (%)", -10)),
        ("height +10 %", ["--height-scale", "1.1"], ("height error (%)", 10)),
    ],
    # The first study, on the shipped models (noise and offsets mixed: one
    # category axis).
    "shipped": [
        ("none", [], None),
        ("pitch +2°", ["--pitch-error-deg", "2"], None),
        ("pitch +5°", ["--pitch-error-deg", "5"], None),
        ("pitch −5°", ["--pitch-error-deg", "-5"], None),
        ("pitch +15°", ["--pitch-error-deg", "15"], None),
        ("pitch noise σ 2°", ["--pose-noise-seed", "1", "--pitch-sigma-deg", "2"], None),
        ("pitch noise σ 5°", ["--pose-noise-seed", "1", "--pitch-sigma-deg", "5"], None),
        ("height × 2", ["--height-scale", "2"], None),
    ],
}
SHIPPED = ["RGB=fixtures/models/yolov3_tiny_rgb.onnx", "RGB-S=fixtures/models/yolov3_tiny_rgbs.onnx"]
THRESHOLDS = (0.5, 0.7, 0.9)
# The error an RGB model is checked at: the largest pitch offset of the grid.
CHECK = {"offsets": "pitch +10°", "shipped": "pitch +15°"}


def has_s(model):
    import onnx

    meta = {p.key: p.value for p in onnx.load(model, load_external_data=False).metadata_props}
    return meta.get("pitchvision.s_channel", "none") != "none"


def evaluate(binary, model, dataset, split, flags):
    report = json.loads(subprocess.run(
        [binary, "eval", "--model", model, "--dataset", dataset, "--split", split, "--json", *flags],
        check=True, capture_output=True, text=True).stdout)
    maps = {round(d["iou"], 2): d["map"] for d in report["darknet"]}
    return [maps[t] for t in THRESHOLDS]


def plot(path, grid, results, dataset):
    """mAP@0.5 and @0.7 against the error: one panel per kind of error (the
    error-free figure at 0 on each) where the grid gives axes, else one
    category axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def mean(name, label, k):
        return np.mean([run[label][k] for run in results[name]])

    kinds = list(dict.fromkeys(axis[0] for _, _, axis in grid if axis))
    if not kinds:
        labels = [label for label, _, _ in grid]
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharex=True)
        for axis, k in zip(axes, (0, 1)):
            for name in results:
                axis.plot(range(len(labels)), [mean(name, label, k) for label in labels], marker="o", label=name)
            axis.set_title(f"mAP@{THRESHOLDS[k]} under pose errors ({dataset})")
            axis.set_xticks(range(len(labels)))
            axis.set_xticklabels(labels, rotation=45, ha="right")
            axis.grid(alpha=0.3)
        axes[0].legend()
    else:
        fig, axes = plt.subplots(2, len(kinds), figsize=(4.2 * len(kinds), 7), sharey="row", squeeze=False)
        for row, k in enumerate((0, 1)):
            for column, kind in enumerate(kinds):
                axis = axes[row][column]
                points = sorted([(0, "none")] + [(a[1], label) for label, _, a in grid if a and a[0] == kind])
                for name in results:
                    axis.plot([x for x, _ in points], [mean(name, label, k) for _, label in points],
                              marker="o", label=name)
                axis.set_xticks([x for x, _ in points])
                axis.set_xlabel(kind)
                axis.grid(alpha=0.3)
            axes[row][0].set_ylabel(f"mAP@{THRESHOLDS[k]}")
        axes[0][0].legend()
        fig.suptitle(f"Detection under camera-pose errors ({dataset}; the mean over each variant's seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/synth")
    parser.add_argument("--split", default="test")
    parser.add_argument("--models", nargs="+", help="NAME=GLOB, one per variant (default: the shipped models)")
    parser.add_argument("--grid", choices=sorted(GRIDS), default="offsets")
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    grid = GRIDS[args.grid]
    variants = {}
    for entry in args.models or SHIPPED:
        name, _, pattern = entry.partition("=")
        paths = sorted(glob.glob(pattern))
        if not name or not paths:
            raise SystemExit(f"{entry!r}: give NAME=GLOB matching at least one model")
        variants[name] = paths
    out = Path(args.out)
    # Figures of an earlier run of the same grid are kept (per model and error).
    earlier = {}
    if out.with_suffix(".json").exists():
        previous = json.loads(out.with_suffix(".json").read_text())
        if previous.get("grid") == args.grid and previous.get("dataset") == args.dataset:
            earlier = previous.get("per_model", {})
    results, per_model = {}, {}

    def save(figures):
        out.with_suffix(".json").write_text(json.dumps(
            {"dataset": args.dataset, "split": args.split, "grid": args.grid, "thresholds": THRESHOLDS,
             "models": variants, "per_model": figures}, indent=1) + "\n")

    for name, paths in variants.items():
        rows = []
        for model in paths:
            if model in earlier and set(earlier[model]) == {label for label, _, _ in grid}:
                run = earlier[model]
            elif has_s(model):
                run = {label: evaluate(args.binary, model, args.dataset, args.split, flags) for label, flags, _ in grid}
            else:
                base = evaluate(args.binary, model, args.dataset, args.split, [])
                check_flags = next(f for label, f, _ in grid if label == CHECK[args.grid])
                if evaluate(args.binary, model, args.dataset, args.split, check_flags) != base:
                    raise SystemExit(f"{model}: no S, yet its mAP changed with the pose")
                run = {label: base for label, _, _ in grid}
            rows.append(run)
            per_model[model] = run
            print(name, model, json.dumps(run), flush=True)
            # Each model's figures are kept as they come, so a cut-off run
            # loses at most the model it was on.
            save({**earlier, **per_model})
        results[name] = rows
    seeds = ", ".join(f"{name} {len(paths)}" for name, paths in variants.items())
    lines = [
        f"Pose errors on `{args.dataset}` split `{args.split}`: darknet mAP, the mean over each variant's "
        f"models (seeds: {seeds}; `train/studies/pose_error_study.py --grid {args.grid}`). Models without S do not "
        "depend on the pose (checked at the largest pitch error).",
        "",
        "| pose error | " + " | ".join(f"{n} @{t}" for n in variants for t in THRESHOLDS[:2]) + " |",
        "|---|" + "---|" * (2 * len(variants)),
    ]
    for label, _, _ in grid:
        cells = [f"{np.mean([run[label][k] for run in results[n]]):.3f}" for n in variants for k in (0, 1)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    save(per_model)
    plot(out.with_suffix(".png"), grid, results, args.dataset)
    print(text)


if __name__ == "__main__":
    main()
