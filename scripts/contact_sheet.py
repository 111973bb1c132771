#!/usr/bin/env python3
"""A contact sheet of 16 rendered training frames of a league, the look
randomised.

    python3 scripts/contact_sheet.py                 # docs/contact_sheet_randomised.jpg (KidSize)
    python3 scripts/contact_sheet.py --league spl    # docs/contact_sheet_spl.jpg

Renders 16 frames with `pitchvision synth --randomise --league L` at 320x240
(the default camera scaled) into a temporary folder and tiles them 4 x 4, in
name order.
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
                        "--split", "train", "--size", "320x240", "--randomise", "--threads", "2",
                        "--league", args.league],
                       check=True, capture_output=True)
        frames = sorted((pathlib.Path(tmp) / "images" / "train").glob("*.png"))
        tiles = [cv2.imread(str(f)) for f in frames]
    rows = [np.hstack(tiles[r * 4:(r + 1) * 4]) for r in range(4)]
    sheet = np.vstack(rows)
    cv2.imwrite(args.out, sheet, [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"{args.out}: {len(tiles)} frames, seed {args.seed}")


if __name__ == "__main__":
    main()
