#!/usr/bin/env python3
"""Exports the weights of a checkpoint (a stopped run's last.pt) as an ONNX
model with the pitchvision metadata, to score a run between parts.

    python3 train/export_checkpoint.py fixtures/models/study/spl/rgb-seed0/last.pt \
        /tmp/spl_partial.onnx

The variant, width, anchors and data (for the ball radius and the
distractor count in the metadata) come from the checkpoint; the run itself
is untouched and resumes as before. The input size is the rendered sets'
416x320.
"""
import argparse
import sys

import train


def export_checkpoint(path, out):
    """Writes the checkpoint at `path` to `out`; returns (epoch, epochs) of its run."""
    checkpoint = train.read_checkpoint(path, "checkpoint")
    if "args" not in checkpoint:
        raise SystemExit(f"{path}: no run options in it (written before --resume existed)")
    run = checkpoint["args"]
    model = train.build_model(run["variant"], run["width"], darknet=run.get("init") == "coco")
    model.load_state_dict(checkpoint["model"])
    train.export(model, run["variant"], checkpoint["anchors"], 320, 416, out, data=run["data"])
    return checkpoint.get("epoch"), run["epochs"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("out")
    args = parser.parse_args()
    epoch, epochs = export_checkpoint(args.checkpoint, args.out)
    print(f"{args.out}: weights after epoch {epoch} of {epochs}", file=sys.stderr)


if __name__ == "__main__":
    main()
