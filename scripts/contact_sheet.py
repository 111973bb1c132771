#!/usr/bin/env python3
"""A contact sheet of 16 rendered training frames of a league, the look
randomised.

    python3 scripts/contact_sheet.py                 # docs/contact_sheet_randomised.jpg (KidSize)
    python3 scripts/contact_sheet.py --league spl    # docs/contact_sheet_spl.jpg

Renders 16 frames with `pitchvision synth --randomise --league L` at the
training size, 416x320, through the league's default camera (SPL: without
distractor balls, as its models train) into a temporary folder, shrinks
each to 320x246 and tiles them 4 x 4, in name order.
"""
import argparse
import pathlib
import subprocess
import tempfile

import cv2
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=404)
    parser.add_argument("--league", default="kidsize", choices=("kidsize", "spl"))
    parser.add_argument("--out")
    args = parser.parse_args()
    name = "contact_sheet_randomised.jpg" if args.league == "kidsize" else f"contact_sheet_{args.league}.jpg"
    args.out = args.out or str(ROOT / "docs" / name)
    subprocess.run(["cargo", "build", "--release", "-q"], cwd=ROOT, check=True)
    binary = ROOT / "target/release/pitchvision"
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([str(binary), "synth", "--out", tmp, "--count", "16", "--seed", str(args.seed),
                        "--split", "train", "--size", "416x320", "--randomise", "--threads", "2",
                        "--league", args.league] + (["--distractors", "0"] if args.league == "spl" else []),
                       check=True, capture_output=True)
        frames = sorted((pathlib.Path(tmp) / "images" / "train").glob("*.png"))
        tiles = [cv2.resize(cv2.imread(str(f)), (320, 246), interpolation=cv2.INTER_AREA) for f in frames]
    rows = [np.hstack(tiles[r * 4:(r + 1) * 4]) for r in range(4)]
    sheet = np.vstack(rows)
    cv2.imwrite(args.out, sheet, [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"{args.out}: {len(tiles)} frames, seed {args.seed}")


if __name__ == "__main__":
    main()
