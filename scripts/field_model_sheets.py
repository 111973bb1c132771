#!/usr/bin/env python3
"""Contact sheets of the green filter's two modes: the fixed thresholds
(`[green] mode = "fixed"`) against the field model (the default).

    python3 scripts/field_model_sheets.py fixtures   # docs/field_model_fixtures.jpg
    python3 scripts/field_model_sheets.py msl        # docs/field_model_msl.jpg
    python3 scripts/field_model_sheets.py real       # docs/real_fixed_vs_auto.jpg

`fixtures`: every rendered fixture frame through `pitchvision obstacles
--dump-stages`, each a row of [fixed overlay | field model overlay], and a
Markdown table of points, objects and admitted regions per frame.

`real`: HULKs 00136 (green cast), 00123 (dim hall) and 00159 (sunlight)
from fixtures/real/ (CC BY 4.0), fixed left and field model right, with
the camera and pitch of tests/it/real_frames.rs (0.5 m, f = 560 px).

`msl`: the 620 Middle Size League frames of ../shared/real/msl (no pose
recorded: a camera 0.8 m up, f = 300 px, pitched 30 deg, undistorted; the
pose decides only where sampling starts and the ground sizes of regions).
For each frame the share of the lower half the default mode calls green;
a sheet of the 6 lowest and 6 drawn at random (seed 7), green tinted, and
the count of frames below 0.5 printed, to look at by eye.
"""
import json
import pathlib
import random
import subprocess
import sys
import tempfile

import cv2
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
BINARY = ROOT / "target/release/pitchvision"


def obstacles(frame, camera, pose, stages, config=None):
    command = [str(BINARY), "obstacles", "--camera", str(camera), "--pose", str(pose), str(frame),
               "--json", "--dump-stages", str(stages)]
    if config:
        command += ["--config", str(config)]
    result = subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads(result.stdout)


def label(image, text):
    cv2.putText(image, text, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return image


def fixtures(tmp):
    fixed = tmp / "fixed.toml"
    fixed.write_text('[green]\nmode = "fixed"\n')
    frames = sorted(p for p in (ROOT / "fixtures/frames").glob("*.png") if not p.name.endswith(".labels.png"))
    rows = []
    print("| frame | fixed points | fixed objects | model points | model objects | admitted regions |")
    print("|---|---|---|---|---|---|")
    for frame in frames:
        sidecar = frame.with_suffix(".json")
        tiles = []
        counts = []
        for mode, config in (("fixed", fixed), ("model", None)):
            stages = tmp / f"{frame.stem}_{mode}"
            found = obstacles(frame, sidecar, sidecar, stages, config)
            points = len(found["obstacles"]["points"])
            objects = len(found["obstacles"]["objects"])
            model = found["green"].get("field_model") or {}
            counts.append((points, objects, model.get("admitted_regions", "")))
            overlay = cv2.resize(cv2.imread(str(stages / "overlay.png")), (320, 240), interpolation=cv2.INTER_AREA)
            tiles.append(label(overlay, f"{frame.stem} {mode}: {points} pts"))
        rows.append(np.hstack(tiles))
        (fp, fo, _), (mp, mo, admitted) = counts
        print(f"| {frame.stem} | {fp} | {fo} | {mp} | {mo} | {admitted} |")
    sheet = np.vstack([np.hstack(rows[i:i + 2]) if i + 1 < len(rows) else
                       np.hstack([rows[i], np.zeros_like(rows[i])]) for i in range(0, len(rows), 2)])
    out = ROOT / "docs/field_model_fixtures.jpg"
    cv2.imwrite(str(out), sheet, [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"wrote {out}")


MSL_CAMERA = """image_width: {w}
image_height: {h}
camera_name: msl_guess
camera_matrix:
  rows: 3
  cols: 3
  data: [300, 0, {cx}, 0, 300, {cy}, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
"""


def msl(tmp):
    folder = ROOT.parent / "shared/real/msl/images"
    frames = sorted(folder.glob("*.jpg"))
    first = cv2.imread(str(frames[0]))
    h, w = first.shape[:2]
    camera = tmp / "camera.yaml"
    camera.write_text(MSL_CAMERA.format(w=w, h=h, cx=(w - 1) / 2, cy=(h - 1) / 2))
    pose = tmp / "pose.json"
    pose.write_text(json.dumps({"height_m": 0.8, "yaw_deg": 0.0, "pitch_deg": 30.0, "roll_deg": 0.0}))
    shares = []
    for frame in frames:
        png = tmp / "frame.png"
        cv2.imwrite(str(png), cv2.imread(str(frame)))
        stages = tmp / "stages"
        obstacles(png, camera, pose, stages)
        green = cv2.imread(str(stages / "green.png"), cv2.IMREAD_GRAYSCALE)
        shares.append((float((green[h // 2:] > 0).mean()), frame))
    shares.sort()
    lost = sum(share < 0.5 for share, _ in shares)
    print(f"{len(shares)} frames; {lost} with less than half of the lower half green")
    random.seed(7)
    picked = shares[:6] + random.sample(shares[6:], 6)
    tiles = []
    for share, frame in picked:
        png = tmp / "frame.png"
        cv2.imwrite(str(png), cv2.imread(str(frame)))
        stages = tmp / "stages"
        obstacles(png, camera, pose, stages)
        image = cv2.imread(str(frame))
        green = cv2.imread(str(stages / "green.png"), cv2.IMREAD_GRAYSCALE) > 0
        tinted = image.copy()
        tinted[green] = (0.5 * tinted[green] + 0.5 * np.array([0, 255, 0])).astype(np.uint8)
        tiles.append(label(cv2.resize(tinted, (228, 300), interpolation=cv2.INTER_AREA),
                           f"{frame.stem[-12:]} {share:.2f}"))
    sheet = np.vstack([np.hstack(tiles[i:i + 6]) for i in (0, 6)])
    out = ROOT / "docs/field_model_msl.jpg"
    cv2.imwrite(str(out), sheet, [cv2.IMWRITE_JPEG_QUALITY, 80])
    for share, frame in shares[:24]:
        print(f"  {share:.3f} {frame.name}")
    print(f"wrote {out}")


NAO_CAMERA = MSL_CAMERA.replace("[300, 0, {cx}, 0, 300, {cy}, 0, 0, 1]", "[560, 0, {cx}, 0, 560, {cy}, 0, 0, 1]")


def real(tmp):
    fixed = tmp / "fixed.toml"
    fixed.write_text('[green]\nmode = "fixed"\n')
    camera = tmp / "camera.yaml"
    camera.write_text(NAO_CAMERA.format(w=640, h=480, cx=319.5, cy=239.5))
    rows = []
    for name, pitch in (("00136", 21.0), ("00123", 24.0), ("00159", 1.0)):
        pose = tmp / f"{name}.json"
        pose.write_text(json.dumps({"height_m": 0.5, "yaw_deg": 0.0, "pitch_deg": pitch, "roll_deg": 0.0}))
        frame = ROOT / f"fixtures/real/hulks/images/{name}.png"
        tiles = []
        for mode, config in (("fixed", fixed), ("field model", None)):
            stages = tmp / f"{name}_{mode.replace(' ', '_')}"
            obstacles(frame, camera, pose, stages, config)
            tiles.append(label(cv2.resize(cv2.imread(str(stages / "overlay.png")), (400, 300),
                                          interpolation=cv2.INTER_AREA), f"HULKs {name}: {mode}"))
        rows.append(np.hstack(tiles))
    out = ROOT / "docs/real_fixed_vs_auto.jpg"
    cv2.imwrite(str(out), np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"wrote {out}")


def main():
    which = sys.argv[1] if len(sys.argv) > 1 else "fixtures"
    subprocess.run(["cargo", "build", "--release", "-q"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        {"fixtures": fixtures, "msl": msl, "real": real}[which](pathlib.Path(tmp))


if __name__ == "__main__":
    main()
