#!/usr/bin/env python3
"""After `make train`: scores both models on the test split with
`pitchvision eval` (Rust), times them with `pitchvision bench` (the same
frame, alternating, in one run), picks test frames where S helped and where it
hurt, and writes fixtures/models/results.json, the README table
(fixtures/models/results.md) and overlays in fixtures/models/examples/.

    python3 train/report.py [--data data/synth] [--seed-label seed0]

"S helped" on a frame: RGB-S finds more of its ground-truth boxes than RGB
does, counting a box as found when a detection of its class with score
>= 0.3 overlaps it with IoU >= 0.7; "hurt" the other way round.
"""
import argparse
import json
import statistics
import subprocess

from common import BINARY, MODELS, ROOT, iou


def run(*args):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True).stdout


def found_per_image(gt, predictions, min_score=0.3, min_iou=0.7):
    by_image = {}
    for p in predictions:
        if p["score"] >= min_score:
            by_image.setdefault(p["image_id"], []).append(p)
    found = {}
    for a in gt["annotations"]:
        hit = any(p["category_id"] == a["category_id"] and iou(p["bbox"], a["bbox"]) >= min_iou
                  for p in by_image.get(a["image_id"], []))
        found[a["image_id"]] = found.get(a["image_id"], 0) + hit
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="data/synth")
    parser.add_argument("--seed-label", default="seed0")
    args = parser.parse_args()
    data = ROOT / args.data
    results, predictions = {}, {}
    for name in ("rgb", "rgbs"):
        model = MODELS / f"yolov3_tiny_{name}.onnx"
        preds = MODELS / f"predictions_{name}_test.json"
        plots = MODELS / f"pr_{name}"
        results[name] = json.loads(run(BINARY, "eval", "--model", model, "--dataset", data, "--split", "test",
                                       "--predictions-out", preds, "--plots", plots, "--json"))
        predictions[name] = json.loads(preds.read_text())
        preds.unlink()  # large; the scores above are what is kept

    # Inference time: the same test frame, alternating models, 5 rounds of 30.
    frame = sorted((data / "images" / "test").glob("*.png"))[0]
    sidecar = data / "meta" / "test" / (frame.stem + ".json")
    times = {"rgb": [], "rgbs": []}
    for _ in range(5):
        for name in ("rgb", "rgbs"):
            out = json.loads(run(BINARY, "bench", frame, "--camera", sidecar, "--pose", sidecar, "--model",
                                 MODELS / f"yolov3_tiny_{name}.onnx", "--iterations", "30", "--json"))
            times[name].append(out)
    timing = {name: {k: statistics.median(t[k] for t in runs) for k in runs[0]} for name, runs in times.items()}
    ratio = timing["rgbs"]["total_ms"] / timing["rgb"]["total_ms"]
    inference_ratio = timing["rgbs"]["inference_ms"] / timing["rgb"]["inference_ms"]

    gt = json.loads((data / "coco_test.json").read_text())
    found = {name: found_per_image(gt, predictions[name]) for name in predictions}
    files = {i["id"]: i["file_name"] for i in gt["images"]}
    diffs = sorted(((found["rgbs"].get(i, 0) - found["rgb"].get(i, 0), i) for i in files), key=lambda d: d[0])
    examples = MODELS / "examples"
    examples.mkdir(exist_ok=True)
    for old in examples.glob("*.png"):
        old.unlink()
    picked = {"helped": [i for d, i in reversed(diffs) if d > 0][:2], "hurt": [i for d, i in diffs if d < 0][:2]}
    for kind, ids in picked.items():
        for k, image_id in enumerate(ids):
            path = data / files[image_id]
            side = data / "meta" / "test" / (path.stem + ".json")
            for name in ("rgb", "rgbs"):
                run(BINARY, "detect", path, "--model", MODELS / f"yolov3_tiny_{name}.onnx", "--camera", side,
                    "--pose", side, "--confidence", "0.3", "--overlay", examples / f"{kind}_{k + 1}_{name}.png")
    summary = {
        "seed": args.seed_label,
        "eval": results,
        "timing_ms": timing,
        "total_ratio_rgbs_over_rgb": ratio,
        "inference_ratio_rgbs_over_rgb": inference_ratio,
        "examples": {kind: [files[i] for i in ids] for kind, ids in picked.items()},
        "frames_helped": sum(d > 0 for d, _ in diffs),
        "frames_hurt": sum(d < 0 for d, _ in diffs),
    }
    (MODELS / "results.json").write_text(json.dumps(summary, indent=1) + "\n")
    rows = ["| model | mAP@0.5 | mAP@0.6 | mAP@0.7 | mAP@0.8 | mAP@0.9 | COCO mAP@[.5:.95] |", "|---|---|---|---|---|---|---|"]
    for name, label in (("rgb", "RGB"), ("rgbs", "RGB-S")):
        r = results[name]
        rows.append(f"| {label} | " + " | ".join(f"{a['map']:.3f}" for a in r["darknet"]) + f" | {r['coco_map_50_95']:.3f} |")
    (MODELS / "results.md").write_text("\n".join(rows) + "\n")
    print("\n".join(rows))
    print(f"RGB-S / RGB time: total {ratio:.3f}, inference {inference_ratio:.3f}")


if __name__ == "__main__":
    main()
