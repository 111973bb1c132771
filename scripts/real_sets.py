#!/usr/bin/env python3
"""Builds training folders of real frames for `train/train.py --data`, with
their held-out halves, through `pitchvision dataset inputs` (the frames
letterboxed by the detector's own code):

    python3 scripts/real_sets.py data/real          # OUT/msl/train, OUT/msl/val[, OUT/hulks]

- `msl`: the 620 Middle Size League frames of ../shared/real/msl
  (Apache-2.0, Copyright 2019-2024 Andre Pool; the notice goes with every
  copy, written to OUT/msl/NOTICE). Classes: ball -> ball, obstacle ->
  robot (wheeled MSL robots, not humanoids), goal post -> goalpost; human
  and parking are ignored regions (`--ignore`: neither objects nor
  background). Split by recording (the date and robot of the name): a
  recording is held out for validation when the first byte of the md5 of
  its name is below 52 (about a fifth), fixed before any training, never
  tuned.
- `hulks` (with --hulks): the eight HULKs NAO frames of fixtures/real/hulks
  (CC BY 4.0) with their derived boxes; whole goals are ignored regions.
  They are the only real NAO frames the project holds, so by default they
  stay out of training, as the NAO evaluation set.

The frames have no pose, so each sidecar carries a nominal camera only (for
the size check); they train RGB models, or RGB-S models only where an S
plane is supplied (`--nominal-pose H,PITCH` writes one from that assumed
camera height in metres and pitch in degrees, with the nominal focal
length `--focal` for the MSL frames and the NAO head camera's for the HULKs
frames; an assumption, not a measurement).
"""
import argparse
import hashlib
import json
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
MSL = ROOT.parent / "shared" / "real" / "msl"
HULKS = ROOT / "fixtures" / "real" / "hulks"
# MSL class id -> the category written for `dataset inputs`.
MSL_CATEGORIES = ["ball", "robot", "human", "parking", "goalpost"]
MSL_IGNORED = ["human", "parking"]
VAL_MD5_BYTE_BELOW = 52
# The NAO V6 head camera's focal length at 640x480 (fixtures/cameras/nao_640x480.yaml):
# the HULKs frames come from that camera, so only its pose is assumed.
NAO_FOCAL_PX = 600.0


def recording(name):
    """`<date>_<robot>` of an MSL frame name."""
    return "_".join(name.split("_")[:2])


def held_out(record):
    return hashlib.md5(record.encode()).digest()[0] < VAL_MD5_BYTE_BELOW


def camera(width, height, focal):
    return {"image_width": width, "image_height": height, "camera_name": "nominal",
            "camera_matrix": {"rows": 3, "cols": 3,
                              "data": [focal, 0.0, (width - 1) / 2, 0.0, focal, (height - 1) / 2, 0.0, 0.0, 1.0]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.0] * 5}}


def sidecar(width, height, args, focal=None):
    side = {"camera": camera(width, height, focal or args.focal)}
    if args.nominal_pose:
        height_m, pitch = (float(v) for v in args.nominal_pose.split(","))
        side["pose"] = {"height_m": height_m, "pitch_deg": pitch, "roll_deg": 0.0, "yaw_deg": 0.0}
    return side


def image_size(path):
    from PIL import Image

    with Image.open(path) as image:
        return image.size


def inputs(binary, folder, coco, ignore, size):
    command = [str(binary), "dataset", "inputs", str(folder), "--size", size, "--coco", str(coco)]
    if ignore:
        command += ["--ignore", ",".join(ignore)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode:
        raise SystemExit(f"{' '.join(command)}:\n{result.stderr}")
    print(result.stdout.strip())


def msl(out, args):
    images = sorted((MSL / "images").glob("*.jpg"))
    if not images:
        raise SystemExit(f"{MSL}/images: no frames")
    splits = {"train": [], "val": []}
    for image in images:
        splits["val" if held_out(recording(image.stem)) else "train"].append(image)
    for split, frames in splits.items():
        folder = out / "msl" / split
        folder.mkdir(parents=True, exist_ok=True)
        coco = {"images": [], "annotations": [],
                "categories": [{"id": k, "name": n} for k, n in enumerate(MSL_CATEGORIES)]}
        for number, image in enumerate(frames):
            shutil.copyfile(image, folder / image.name)
            width, height = image_size(image)
            (folder / (image.stem + ".json")).write_text(json.dumps(sidecar(width, height, args)) + "\n")
            coco["images"].append({"id": number, "file_name": image.name, "width": width, "height": height})
            label = MSL / "labels" / (image.stem + ".txt")
            for line in label.read_text().splitlines() if label.exists() else []:
                if not line.strip():
                    continue
                c, cx, cy, w, h = line.split()
                w_px, h_px = float(w) * width, float(h) * height
                coco["annotations"].append({
                    "id": len(coco["annotations"]), "image_id": number, "category_id": int(c),
                    "bbox": [float(cx) * width - w_px / 2, float(cy) * height - h_px / 2, w_px, h_px]})
        (folder / "boxes.coco.json").write_text(json.dumps(coco) + "\n")
        inputs(args.binary, folder, folder / "boxes.coco.json", MSL_IGNORED, args.size)
        records = sorted({recording(i.stem) for i in frames})
        print(f"msl/{split}: {len(frames)} frames of {len(records)} recordings: {' '.join(records)}")
    shutil.copyfile(MSL / "README.md", out / "msl" / "NOTICE")


def hulks(out, args):
    folder = out / "hulks"
    folder.mkdir(parents=True, exist_ok=True)
    for image in sorted((HULKS / "images").glob("*.png")):
        shutil.copyfile(image, folder / image.name)
        width, height = image_size(image)
        side = sidecar(width, height, args, NAO_FOCAL_PX * width / 640)
        (folder / (image.stem + ".json")).write_text(json.dumps(side) + "\n")
    inputs(args.binary, folder, HULKS / "boxes.coco.json", ["goal"], args.size)
    shutil.copyfile(ROOT / "fixtures" / "real" / "README.md", folder / "NOTICE")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--binary", type=pathlib.Path, default=ROOT / "target" / "release" / "pitchvision")
    parser.add_argument("--size", default="416x320", help="network input, WxH")
    parser.add_argument("--hulks", action="store_true", help="also the HULKs frames (the NAO evaluation set)")
    parser.add_argument("--focal", type=float, default=300.0, help="nominal focal length, px")
    parser.add_argument("--nominal-pose", help="H,PITCH: an assumed camera height (m) and pitch (deg), for S")
    args = parser.parse_args()
    if not args.binary.exists():
        raise SystemExit(f"{args.binary}: build it first (cargo build --release)")
    msl(args.out, args)
    if args.hulks:
        hulks(args.out, args)


if __name__ == "__main__":
    sys.exit(main())
