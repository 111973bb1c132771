"""The training sets: a rendered one and a team's own frames.

A rendered set (`pitchvision synth --size 416x320 --s-channel`) is drawn at
the network's input size (416x320), so the detector's letterbox is the
identity and training sees exactly what inference sees. Per frame:
images/SPLIT/NAME.png (RGB), images/SPLIT/NAME.s.npy (the S channel as the
Rust detector computes it, S/512, 0 above the horizon; written by the core,
never recomputed here) and labels/SPLIT/NAME.txt (YOLO: class cx cy w h,
normalised).

A team's folder, after `pitchvision dataset inputs DIR`, has beside each
frame NAME.net.png (the frame letterboxed as the detector feeds it),
NAME.net.txt (its labels moved with it) and, for a frame with a pose,
NAME.s.npy; every frame of it trains (it has no splits). A frame without an
S plane trains RGB models only: for RGB-S it is an error naming it.

Everything is loaded into memory once (about 0.7 MB a frame), except the
pose-error copies of S (`pitchvision dataset s-planes --pose-copies K`:
NAME.s.pose0.npy …), which are read per sample: with `s_pose_copies`, each
training sample takes one copy, drawn from a generator of its own so that
the data order and the augmentation stay those of the same seed without it.
"""
import pathlib

import cv2
import numpy as np
import torch

from augment import augment


def is_rendered(root):
    """Whether `root` is a rendered set (synth layout) rather than a team's folder."""
    return (pathlib.Path(root) / "images").is_dir()


def has_split(root, split):
    root = pathlib.Path(root)
    return (root / "images" / split).is_dir() if is_rendered(root) else False


def team_frames(root):
    """(image, labels, S plane) of every frame of a team's folder with inputs."""
    nets = sorted(pathlib.Path(root).rglob("*.net.png"))
    if not nets:
        raise SystemExit(f"no NAME.net.png in {root}: run `pitchvision dataset inputs {root}` first")
    stem = lambda p: p.name[: -len(".net.png")]
    return [(p, p.with_name(stem(p) + ".net.txt"), p.with_name(stem(p) + ".s.npy")) for p in nets]


class Frames:
    def __init__(self, root, split, channels, limit=None, s_pose_copies=0, seed=0):
        self.channels = channels
        self.s_pose_copies = s_pose_copies
        self.pose_rng = np.random.default_rng([seed, 0x5E])
        root = pathlib.Path(root)
        if is_rendered(root):
            images = sorted(p for p in (root / "images" / split).glob("*.png") if not p.name.endswith(".net.png"))
            files = [(p, root / "labels" / split / (p.stem + ".txt"), p.with_suffix(".s.npy")) for p in images]
        else:
            files = team_frames(root)
        if limit:
            files = files[:limit]
        if not files:
            raise SystemExit(f"no frames in {root}/images/{split}: run `make dataset` first")
        self.rgb, self.s, self.boxes, self.names, self.s_copies = [], [], [], [], []
        for path, label, s_path in files:
            rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            height, width = rgb.shape[:2]
            self.rgb.append(rgb)
            if channels == 4:
                if not s_path.exists():
                    raise SystemExit(f"{path}: no S plane {s_path.name} (its sidecar has no pose): "
                                     "train RGB only (--variant rgb) or leave the frame out")
                s = np.load(s_path).astype(np.float32)
                if s.shape != (height, width):
                    raise SystemExit(f"{path}: S is {s.shape}, the frame {height}x{width}")
                self.s.append(s)
                if s_pose_copies:
                    copies = [s_path.with_name(s_path.name[: -len(".s.npy")] + f".s.pose{k}.npy")
                              for k in range(s_pose_copies)]
                    missing = [c.name for c in copies if not c.exists()]
                    if missing:
                        raise SystemExit(f"{path}: no pose-error S planes {', '.join(missing)}: run "
                                         f"`pitchvision dataset s-planes --pose-copies {s_pose_copies} …` first")
                    self.s_copies.append(copies)
            if not label.exists():
                raise SystemExit(f"{path}: no labels {label}")
            rows = np.loadtxt(label, ndmin=2) if label.stat().st_size else np.zeros((0, 5))
            # Ignored regions (`pitchvision dataset inputs --ignore`), class -1.
            regions = label.with_name(label.name[: -len(".txt")] + ".ignore.txt")
            if regions.exists() and regions.stat().st_size:
                more = np.loadtxt(regions, ndmin=2)
                more[:, 0] = -1
                rows = np.concatenate([rows.reshape(-1, 5), more])
            boxes = np.zeros((len(rows), 5))
            if len(rows):
                boxes[:, 0] = rows[:, 0]
                boxes[:, 1] = (rows[:, 1] - rows[:, 3] / 2) * width
                boxes[:, 2] = (rows[:, 2] - rows[:, 4] / 2) * height
                boxes[:, 3] = (rows[:, 1] + rows[:, 3] / 2) * width
                boxes[:, 4] = (rows[:, 2] + rows[:, 4] / 2) * height
            self.boxes.append(boxes)
            self.names.append(path.stem)
        # The dataset each frame came from (see `concat`).
        self.sources = [0] * len(self.rgb)

    @classmethod
    def concat(cls, parts):
        """One set of the frames of `parts` (all of one size and channel count)."""
        sizes = {p.rgb[0].shape for p in parts}
        if len(sizes) != 1:
            raise SystemExit(f"the datasets have frames of different sizes {sorted(sizes)}: "
                             "write every set's inputs at the network size")
        joined = cls.__new__(cls)
        joined.channels = parts[0].channels
        joined.s_pose_copies = parts[0].s_pose_copies
        joined.pose_rng = parts[0].pose_rng
        joined.rgb, joined.s, joined.boxes, joined.names, joined.sources = [], [], [], [], []
        joined.s_copies = []
        for k, part in enumerate(parts):
            joined.rgb += part.rgb
            joined.s += part.s
            joined.s_copies += part.s_copies
            joined.boxes += part.boxes
            joined.names += part.names
            joined.sources += [k] * len(part.rgb)
        return joined

    def epoch_order(self, rng, weights=None):
        """The frames of one epoch: a permutation, or with `weights` (one per
        source dataset) as many frames drawn with replacement, each dataset
        taking its weight's share."""
        if weights is None:
            return rng.permutation(len(self))
        sources = np.asarray(self.sources)
        counts = np.bincount(sources, minlength=len(weights))
        share = np.asarray(weights, float) / np.sum(weights)
        p = share[sources] / counts[sources]
        return rng.choice(len(self), size=len(self), replace=True, p=p / p.sum())

    def __len__(self):
        return len(self.rgb)

    def sample(self, index, rng=None):
        """(tensor C x H x W in [0, 1] plus S, boxes N x [class, x0, y0, x1, y1] px)."""
        rgb, boxes = self.rgb[index], self.boxes[index]
        s = self.s[index] if self.channels == 4 else None
        if s is not None and rng is not None and self.s_pose_copies:
            copy = self.s_copies[index][self.pose_rng.integers(self.s_pose_copies)]
            s = np.load(copy).astype(np.float32)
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
