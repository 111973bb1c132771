#!/usr/bin/env python3
"""How a run's figures on real frames move from epoch to epoch: each
checkpoint (a run's last.pt, copied after each epoch) exported and scored
on the rendered test split, the eight HULKs NAO frames and the Rome frame.

    python3 train/studies/real_by_epoch.py --test data/spl_nao \
        --out fixtures/models/study/spl/real_by_epoch data/spl_epochs/ep*.pt

For each checkpoint: exported (`train/export_checkpoint.py`) into a temporary model,
`pitchvision eval` on the test split of --test (when given) and on
fixtures/real/hulks (the detections go to OUT/hulks_epN.json, COCO results,
so the real figures can be scored again with `eval --predictions`), and
`pitchvision detect` on ../shared/real/spl_rome_bottom_ball.png where it
exists (OUT/rome_epN.json). The table goes to OUT/README.md. The
checkpoints themselves (6.6 MB each) are not kept.
"""
import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import HULKS_BOXES, ap, describe, evaluate, real_truths, rome_detections  # noqa: E402
from export_checkpoint import export_checkpoint  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--binary", default="target/release/pitchvision")
    parser.add_argument("--test", help="a rendered set whose test split is scored too")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for checkpoint in args.checkpoints:
        with tempfile.TemporaryDirectory() as tmp:
            model = Path(tmp) / "model.onnx"
            epoch, epochs = export_checkpoint(checkpoint, model)
            synthetic = (evaluate(args.binary, model, ["--dataset", args.test, "--split", "test"])
                         if args.test else None)
            real = evaluate(args.binary, model, ["--dataset", "fixtures/real/hulks", "--coco", HULKS_BOXES,
                                                 "--predictions-out", out / f"hulks_ep{epoch}.json"])
            text = rome_detections(args.binary, model)
            if text is not None:
                (out / f"rome_ep{epoch}.json").write_text(text)
            rome = None if text is None else describe(text)
        rows.append((epoch, synthetic, real, rome))
        print(f"epoch {epoch}: done", file=sys.stderr)
    rows.sort(key=lambda row: row[0])
    with_test, with_rome = args.test is not None, any(row[3] is not None for row in rows)
    lines = [
        "# Real-frame figures by epoch",
        "",
        "`python3 train/studies/real_by_epoch.py` (see its docstring): the run's weights after each epoch, "
        f"of {epochs}. HULKs: the eight NAO frames, boxes derived from their masks ({real_truths()} "
        "are no class of the model); balls found and detections on no labelled object at 0.25."
        + (f" Rendered: the test split of `{args.test}`." if with_test else "")
        + (" Rome: the detections at 0.25 on `spl_rome_bottom_ball.png` (one ball)." if with_rome else ""),
        "",
        "| epoch |" + (" rendered mAP@0.5 | rendered mAP@0.7 |" if with_test else "")
        + " HULKs ball AP@0.5 | HULKs robot AP@0.5 | balls found at 0.25 | detections at 0.25 | on no labelled object |"
        + (" Rome |" if with_rome else ""),
        "|---|" + ("---|---|" if with_test else "") + "---|---|---|---|---|" + ("---|" if with_rome else ""),
    ]
    for epoch, synthetic, real, rome in rows:
        balls = next(f for f in real["found"] if f["class"] == "ball")
        unmatched = real["unmatched"]
        lines.append(
            f"| {epoch} |" + (f" {ap(synthetic, 0.5, None):.3f} | {ap(synthetic, 0.7, None):.3f} |" if with_test else "")
            + f" {ap(real, 0.5, 'ball'):.3f} | {ap(real, 0.5, 'robot'):.3f} | {balls['found']} of {balls['truths']} "
            f"| {unmatched['detections']} | {unmatched['overlapping_nothing']} ({unmatched['per_frame']:.2f} a frame) |"
            + (f" {rome} |" if with_rome else ""))
    (out / "README.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
