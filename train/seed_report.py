#!/usr/bin/env python3
"""The seed study's table: mean ± standard deviation over training seeds.

    python3 train/seed_report.py fixtures/models/study/seeds/synth_nd \
        [--out fixtures/models/study/seeds/synth_nd/table.md]

Reads every RUN/eval.json under the folder (`train/seed_run.sh` writes one
per run; RUN is VARIANT-seedN, with an optional tag after the seed) and
writes, per variant: darknet mAP at IoU 0.5 … 0.9 and COCO mAP@[.5:.95] as
mean ± sample standard deviation (n − 1) over its seeds; the same per class;
and every run's own figures. A variant with one seed shows its value alone.
"""
import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

THRESHOLDS = [0.5, 0.6, 0.7, 0.8, 0.9]
ORDER = ["rgb", "rgbs", "rbs", "late"]
NAMES = {"rgb": "RGB", "rgbs": "RGB-S", "rbs": "RBS", "late": "RGB-S, late fusion"}


def figures(report):
    """(mAP per threshold and COCO, {class: AP per threshold and COCO}) of one eval report."""
    darknet = {round(d["iou"], 2): d for d in report["darknet"]}
    row = [darknet[t]["map"] for t in THRESHOLDS] + [report["coco_map_50_95"]]
    classes = [name for name, _ in report["darknet"][0]["per_class"]]
    per_class = {}
    for name in classes:
        values = [dict(darknet[t]["per_class"])[name] for t in THRESHOLDS]
        values.append(float(np.mean([dict(c["per_class"])[name] for c in report["coco"]])))
        per_class[name] = values
    return row, per_class


def cell(values):
    values = np.asarray(values)
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{values.mean():.3f} ± {values.std(ddof=1):.3f}"


def runs(root):
    """{variant: [(run name, seed, report)]} of the runs under `root`."""
    found = defaultdict(list)
    for path in sorted(Path(root).glob("*/eval.json")):
        match = re.fullmatch(r"([a-z]+)-seed(\d+)(.*)", path.parent.name)
        if not match:
            continue
        variant, seed, tag = match.groups()
        found[variant + tag].append((path.parent.name, int(seed), json.loads(path.read_text())))
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root")
    parser.add_argument("--out")
    args = parser.parse_args()
    found = runs(args.root)
    if not found:
        raise SystemExit(f"no RUN/eval.json under {args.root}")
    def order(variant):
        base = re.match("[a-z]+", variant)[0]
        return (ORDER.index(base) if base in ORDER else len(ORDER), variant)

    variants = sorted(found, key=order)
    header = "| variant | seeds | " + " | ".join(f"@{t:.1f}" for t in THRESHOLDS) + " | COCO [.5:.95] |"
    rule = "|---|---|" + "---|" * (len(THRESHOLDS) + 1)
    lines = [f"Test split of `{args.root}` runs: darknet mAP per IoU threshold, mean ± sample standard "
             "deviation over training seeds (`train/seed_report.py`).", "", header, rule]
    per_class_lines = ["", "Per class (AP):", "", header.replace("| variant |", "| variant, class |"), rule]
    run_lines = ["", "Per run:", "", header.replace("| variant | seeds |", "| run | seed |"), rule]
    for variant in variants:
        rows, classes = [], defaultdict(list)
        for name, seed, report in sorted(found[variant], key=lambda r: r[1]):
            row, per_class = figures(report)
            rows.append(row)
            for c, values in per_class.items():
                classes[c].append(values)
            run_lines.append(f"| {name} | {seed} | " + " | ".join(f"{v:.3f}" for v in row) + " |")
        base = re.match("[a-z]+", variant)[0]
        label = NAMES.get(base, base) + variant[len(base):]
        seeds = ", ".join(str(seed) for _, seed, _ in sorted(found[variant], key=lambda r: r[1]))
        columns = np.asarray(rows).T
        lines.append(f"| {label} | {seeds} | " + " | ".join(cell(c) for c in columns) + " |")
        for c, values in classes.items():
            columns = np.asarray(values).T
            per_class_lines.append(f"| {label}, {c} | {seeds} | " + " | ".join(cell(v) for v in columns) + " |")
    text = "\n".join(lines + per_class_lines + run_lines) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
