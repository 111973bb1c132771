#!/usr/bin/env python3
"""Upper bounds of field recall for a real frame with a pixel mask.

    python3 scripts/green_bound.py fixtures/real/hulks/images/00159.png fixtures/real/hulks/masks/00159.png

Prints, at obstacle rejection of at least 0.80 (the goal of
tests/it/real_frames.rs), the best field recall of
- any single OpenCV HSV box (hue 0..180 in steps of 5, saturation floor in
  steps of 8, value floor in steps of 16, no upper bounds), fitted to the
  frame's own mask, and
- any per-colour rule (RGB quantised to 5 bits a channel, colours taken in
  order of field to obstacle pixels), fitted to the frame's own mask.
Both are fitted to the answer, so they bound what a rule of that form can
reach on the frame; they are not classifiers. Mask colours as in
fixtures/real/README.md.
"""
import sys

import cv2
import numpy as np

FIELD = (245, 41, 5)
OBSTACLES = [(10, 193, 199), (199, 92, 10), (199, 10, 193)]
REJECTION = 0.80


def main(image_path, mask_path):
    image = cv2.imread(image_path)
    mask = cv2.imread(mask_path)[:, :, ::-1]
    field = np.all(mask == FIELD, axis=2)
    obstacle = np.zeros_like(field)
    for colour in OBSTACLES:
        obstacle |= np.all(mask == colour, axis=2)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)

    def histogram(selected):
        h = hsv[selected]
        counts = np.histogramdd(
            np.stack([h[:, 0], h[:, 1] >> 2, h[:, 2] >> 2], 1),
            bins=(181, 64, 64), range=((0, 181), (0, 64), (0, 64)))[0]
        return np.pad(counts, ((1, 0), (1, 0), (1, 0))).cumsum(0).cumsum(1).cumsum(2)

    cf, co = histogram(field), histogram(obstacle)
    total_f, total_o = cf[-1, -1, -1], co[-1, -1, -1]

    def box(c, h0, h1, s0, v0):
        s1 = v1 = 64
        return (c[h1 + 1, s1, v1] - c[h0, s1, v1] - c[h1 + 1, s0, v1] - c[h1 + 1, s1, v0]
                + c[h0, s0, v1] + c[h0, s1, v0] + c[h1 + 1, s0, v0] - c[h0, s0, v0])

    best = (0.0, None)
    for h0 in range(0, 181, 5):
        for h1 in range(h0, 181, 5):
            for s0 in range(0, 64, 2):
                for v0 in range(0, 64, 4):
                    rejection = 1 - box(co, h0, h1, s0, v0) / total_o
                    recall = box(cf, h0, h1, s0, v0) / total_f
                    if rejection >= REJECTION and recall > best[0]:
                        best = (recall, (h0, h1, 4 * s0, 4 * v0))
    print(f"best HSV box: recall {best[0]:.3f} (h {best[1][0]}..{best[1][1]}, "
          f"s >= {best[1][2]}, v >= {best[1][3]})")

    q = (image >> 3).astype(np.int64)
    key = (q[:, :, 0] << 10) | (q[:, :, 1] << 5) | q[:, :, 2]
    nf = np.bincount(key[field], minlength=1 << 15)
    no = np.bincount(key[obstacle], minlength=1 << 15)
    ratio = np.where(no > 0, nf / np.maximum(no, 1), np.inf)
    order = np.argsort(-ratio, kind="stable")
    recall = np.cumsum(nf[order]) / nf.sum()
    rejection = 1 - np.cumsum(no[order]) / no.sum()
    print(f"best per-colour rule: recall {recall[rejection >= REJECTION].max():.3f}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
