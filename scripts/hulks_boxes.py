#!/usr/bin/env python3
"""Boxes of the HULKs frames in fixtures/real/hulks/, derived from their
pixel masks, as COCO ground truth for `pitchvision eval --coco`.

    python3 scripts/hulks_boxes.py  # writes fixtures/real/hulks/boxes.coco.json

Boxes are the connected components (8-connectivity, OpenCV) of the ball,
robot and goal colours of each mask, pixel-edge coordinates; components
below 20 (ball) or 150 (robot, goal) pixels are dropped, and ball boxes of
one frame less than 8 px apart merge into one (a ball the mask splits with
line or uncertain pixels: 00136's ball is labelled ball on its left part
and line on its right, with a 6 x 6 px ball island beyond). They are derived,
not upstream annotations: touching robots merge into one box, a robot split
by uncertain (black) pixels may give several, and a goal is the whole goal
(posts, crossbar and what is seen through it), so it is the category `goal`,
which the detectors do not have (they find `goalpost`s); `goalpost` is listed
with no boxes so that the models' classes are all categories.
"""
import json
import pathlib

import cv2
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
HULKS = ROOT / "fixtures/real/hulks"
COLOURS = {"ball": (199, 92, 10), "robot": (10, 193, 199), "goal": (199, 10, 193)}
MIN_PIXELS = {"ball": 20, "robot": 150, "goal": 150}
BALL_MERGE_GAP = 8
CATEGORIES = ["ball", "goalpost", "robot", "goal"]


def merge_close(boxes, gap):
    """`boxes` (x0, y0, x1, y1) with every pair less than `gap` px apart on
    both axes replaced by their union, until no such pair is left."""
    def close(a, b):
        return max(a[0], b[0]) - min(a[2], b[2]) < gap and max(a[1], b[1]) - min(a[3], b[3]) < gap

    boxes = list(boxes)
    while pair := next(((i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
                        if close(boxes[i], boxes[j])), None):
        i, j = pair
        a, b = boxes[i], boxes.pop(j)
        boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
    return boxes


def main():
    images, annotations = [], []
    for k, mask_path in enumerate(sorted((HULKS / "masks").glob("*.png"))):
        mask = cv2.imread(str(mask_path))[:, :, ::-1]
        height, width = mask.shape[:2]
        images.append({"id": k + 1, "file_name": f"images/{mask_path.name}", "width": width, "height": height})
        for name, colour in COLOURS.items():
            pixels = np.all(mask == colour, axis=2).astype(np.uint8)
            count, _, stats, _ = cv2.connectedComponentsWithStats(pixels, connectivity=8)
            boxes = [[int(x), int(y), int(x + w), int(y + h)]
                     for x, y, w, h, area in stats[1:count] if area >= MIN_PIXELS[name]]
            if name == "ball":
                boxes = merge_close(boxes, BALL_MERGE_GAP)
            for x0, y0, x1, y1 in boxes:
                annotations.append({"id": len(annotations) + 1, "image_id": k + 1,
                                    "category_id": CATEGORIES.index(name) + 1,
                                    "bbox": [x0, y0, x1 - x0, y1 - y0], "area": (x1 - x0) * (y1 - y0),
                                    "iscrowd": 0})
    coco = {"info": {"description": __doc__.strip().splitlines()[0],
                     "licence": "CC BY 4.0, Göttsch & Schmidt, Nao Robot Soccer Image Segmentation Dataset"},
            "images": images, "annotations": annotations,
            "categories": [{"id": i + 1, "name": n} for i, n in enumerate(CATEGORIES)]}
    out = HULKS / "boxes.coco.json"
    out.write_text(json.dumps(coco, indent=1) + "\n")
    by_class = {n: sum(a["category_id"] == i + 1 for a in annotations) for i, n in enumerate(CATEGORIES)}
    print(f"{out.relative_to(ROOT)}: {len(images)} frames, {by_class}")


if __name__ == "__main__":
    main()
