"""The synthetic dataset of `pitchvision synth --size 416x320 --s-channel`.

Frames are rendered at the network's input size (416x320), so the detector's
letterbox is the identity and training sees exactly what inference sees. Per
frame: images/SPLIT/NAME.png (RGB), images/SPLIT/NAME.s.npy (the S channel as
the Rust detector computes it, S/512, 0 above the horizon; written by the
core, never recomputed here) and labels/SPLIT/NAME.txt (YOLO: class cx cy w h,
normalised). Everything is loaded into memory once (about 0.7 MB a frame).
"""
import pathlib

import cv2
import numpy as np
import torch

from augment import augment


class Frames:
    def __init__(self, root, split, channels, limit=None):
        self.channels = channels
        images = sorted(p for p in (pathlib.Path(root) / "images" / split).glob("*.png"))
        if limit:
            images = images[:limit]
        if not images:
            raise SystemExit(f"no frames in {root}/images/{split}: run `make dataset` first")
        self.rgb, self.s, self.boxes, self.names = [], [], [], []
        for path in images:
            rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            height, width = rgb.shape[:2]
            self.rgb.append(rgb)
            if channels == 4:
                s = np.load(path.with_suffix(".s.npy")).astype(np.float32)
                if s.shape != (height, width):
                    raise SystemExit(f"{path}: S is {s.shape}, the frame {height}x{width}")
                self.s.append(s)
            label = pathlib.Path(root) / "labels" / split / (path.stem + ".txt")
            rows = np.loadtxt(label, ndmin=2) if label.stat().st_size else np.zeros((0, 5))
            boxes = np.zeros((len(rows), 5))
            if len(rows):
                boxes[:, 0] = rows[:, 0]
                boxes[:, 1] = (rows[:, 1] - rows[:, 3] / 2) * width
                boxes[:, 2] = (rows[:, 2] - rows[:, 4] / 2) * height
                boxes[:, 3] = (rows[:, 1] + rows[:, 3] / 2) * width
                boxes[:, 4] = (rows[:, 2] + rows[:, 4] / 2) * height
            self.boxes.append(boxes)
            self.names.append(path.stem)

    def __len__(self):
        return len(self.rgb)

    def sample(self, index, rng=None):
        """(tensor C x H x W in [0, 1] plus S, boxes N x [class, x0, y0, x1, y1] px)."""
        rgb, boxes = self.rgb[index], self.boxes[index]
        s = self.s[index] if self.channels == 4 else None
        if rng is not None:
            rgb, s, boxes = augment(rng, rgb, s, boxes)
        planes = rgb.astype(np.float32).transpose(2, 0, 1) / 255.0
        if s is not None:
            planes = np.concatenate([planes, s[None]], axis=0)
        return torch.from_numpy(np.ascontiguousarray(planes)), torch.from_numpy(boxes).float()

    def batch(self, indices, rng=None):
        images, targets = [], []
        for k, index in enumerate(indices):
            image, boxes = self.sample(index, rng)
            images.append(image)
            targets.append(torch.cat([torch.full((len(boxes), 1), float(k)), boxes], 1))
        return torch.stack(images), torch.cat(targets)
