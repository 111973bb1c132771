#!/usr/bin/env python3
"""The obstacle pipeline in OpenCV against `pitchvision bench`, on the same frame.

    pip install opencv-python-headless numpy
    python3 benches/opencv_obstacles.py [FRAME CAMERA POSE]

OpenCV runs single-threaded (cv2.setNumThreads(1)): cvtColor(RGB2HSV) +
inRange + erode + dilate (3x3) + distanceTransform(DIST_L2, 3) + compare with
the per-pixel threshold √2·L/2 + 1.5 px (L from `pitchvision scale-map`, outside the
timing) + findContours. The median over the iterations is compared with the
median total of `pitchvision bench` with the same chain (`[green] mode =
"fixed"`, the thresholds OpenCV's `inRange` gets) and the ratio printed.
"""
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
FRAME, CAMERA, POSE = (
    sys.argv[1:4]
    if len(sys.argv) >= 4
    else (
        "fixtures/frames/robots_near_1440x1088.png",
        "fixtures/frames/robots_near_1440x1088.json",
        "fixtures/frames/robots_near_1440x1088.json",
    )
)
ITERATIONS = 30
BINARY = ["cargo", "run", "--release", "-q", "--"]


def pitchvision(*args):
    return subprocess.run(BINARY + list(args), cwd=ROOT, check=True, capture_output=True, text=True).stdout


with tempfile.TemporaryDirectory() as tmp:
    pitchvision("scale-map", "--camera", CAMERA, "--pose", POSE, "--out", f"{tmp}/S.npy", "--line-width-out", f"{tmp}/L.npy")
    line_width = np.load(f"{tmp}/L.npy")
half_line = np.where(np.isnan(line_width), np.inf, line_width / 2 * np.sqrt(2) + 1.5).astype(np.float32)

cv2.setNumThreads(1)
rgb = cv2.cvtColor(cv2.imread(str(ROOT / FRAME)), cv2.COLOR_BGR2RGB)
kernel = np.ones((3, 3), np.uint8)
low, high = np.array([35, 60, 20]), np.array([85, 255, 255])
times = []
for _ in range(ITERATIONS):
    start = time.perf_counter()
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    green = cv2.inRange(hsv, low, high)
    opened = cv2.dilate(cv2.erode(green, kernel), kernel)
    distance = cv2.distanceTransform(cv2.bitwise_not(opened), cv2.DIST_L2, 3)
    survivors = cv2.compare(distance, half_line, cv2.CMP_GT)
    contours, _ = cv2.findContours(survivors, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    times.append(time.perf_counter() - start)
opencv_ms = 1e3 * float(np.median(times))

with tempfile.NamedTemporaryFile("w", suffix=".toml") as fixed:
    fixed.write('[green]\nmode = "fixed"\n')
    fixed.flush()
    ours = json.loads(pitchvision("bench", FRAME, "--camera", CAMERA, "--pose", POSE, "--config", fixed.name,
                                  "--iterations", str(ITERATIONS), "--json"))
print(f"frame {FRAME}: {rgb.shape[1]}x{rgb.shape[0]}, {len(contours)} OpenCV contours")
print(f"OpenCV {cv2.__version__} (1 thread): {opencv_ms:.3f} ms median")
print(f"pitchvision: {ours['total_ms']:.3f} ms median")
print(f"ratio OpenCV / pitchvision: {opencv_ms / ours['total_ms']:.2f}")
