#!/usr/bin/env python3
"""Trains YOLOv3-tiny (RGB, RGB-S, RBS or RGB-S with late fusion) on the
synthetic dataset and exports it to ONNX with the detector's metadata
contract (host/src/detector/contract.rs).

    python3 train/train.py --variant rgbs --out train/runs/rgbs --export fixtures/models/yolov3_tiny_rgbs.onnx
    python3 train/train.py --variant rgb --data data/synth team/ --weights 1 3 --out train/runs/team

With several --data sets (a rendered set and a team's folder after
`pitchvision dataset inputs`), each epoch draws as many frames as they hold
together, with replacement, each set taking its --weights share (default: in
proportion to its frames, a plain permutation as with one set); validation
is the val split of the first rendered set (or --val). --init starts from an
earlier run's checkpoint (weights and anchors): pretrain on renders, then
fine-tune on a team's frames.

A run too long for one go runs in parts: --max-minutes M (or
--stop-after-epoch K) ends it after an epoch, leaving OUT/last.pt with the
weights, the optimiser, the schedule position, the log and the random
generators' state; the same command with --resume OUT/last.pt goes on from
there, and gives the weights an uninterrupted run would (test_smoke.py).

--init coco starts the full-width network from darknet's COCO weights
(darknet.py). Under torchrun (`torchrun --nproc_per_node N train/train.py
...`) N processes train with DistributedDataParallel, --batch the global
batch (Processes); one process with --shards N computes what they do.

Both variants use identical data, schedule, anchors and seeds: the sample
order and every augmentation parameter come from one numpy generator seeded
with --seed, which the S channel does not consume. AdamW (lr 1e-3, weight
decay 5e-4 on conv weights), linear warm-up over 200 iterations, then cosine
decay to 5 % of the peak. Writes OUT/log.csv (per epoch: train and val loss
terms, images/s), OUT/curves.png, OUT/anchors.json and the ONNX model.
"""
import argparse
import csv
import json
import math
import os
import pathlib
import sys
import time

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from anchors import kmeans_anchors  # noqa: E402
from data import Frames, has_split  # noqa: E402
from loss import BOX, CLASS, combine, loss_terms, yolo_loss  # noqa: E402
from model import YoloV3Tiny  # noqa: E402

CLASSES = ["ball", "goalpost", "robot"]
S_CHANNEL_VERSION = "s-linear-512-v1"
# Per variant: the planes loaded per frame (RGB, or RGB and S), the network
# input's channels, where S enters, and the ONNX input contract
# (host/src/detector/contract.rs).
VARIANTS = {
    "rgb": {"planes": 3, "inputs": 3, "fusion": "none", "input": "rgb01-letterbox"},
    "rgbs": {"planes": 4, "inputs": 4, "fusion": "input", "input": "rgb01-letterbox"},
    "rbs": {"planes": 4, "inputs": 3, "fusion": "input", "input": "rsb01-letterbox"},
    "late": {"planes": 4, "inputs": 4, "fusion": "stride8", "input": "rgb01-letterbox"},
}


def network_input(images, variant):
    """The network's input from a batch of RGB (and S) planes: for RBS, the
    green plane replaced by S (R, S, B)."""
    return images[:, [0, 3, 2]] if variant == "rbs" else images


def build_model(variant, width, darknet=False):
    spec = VARIANTS[variant]
    return YoloV3Tiny(spec["inputs"], len(CLASSES), width, late_s=spec["fusion"] == "stride8", darknet=darknet)


def coco_init(args):
    """The model and anchors of `--init coco`: COCO's YOLOv3-tiny at full
    width (train/darknet.py), S's kernels zero, ball and robot rows from
    sports ball and person, COCO's anchors."""
    from darknet import coco_start

    if args.width != 1.0:
        raise SystemExit(f"--init coco is the full-width network: --width 1, not {args.width:g}")
    if args.variant == "rbs":
        raise SystemExit("--init coco: rbs replaces the green plane COCO's kernels read; use rgb, rgbs or late")
    spec = VARIANTS[args.variant]
    model, anchors = coco_start(spec["inputs"], CLASSES, late_s=spec["fusion"] == "stride8")
    return model, torch.from_numpy(anchors)


def parse():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", default=["data/synth"],
                   help="training sets: rendered (synth layout, its train split) or a team's folder with inputs")
    p.add_argument("--weights", nargs="+", type=float,
                   help="share of each epoch per --data set (default: in proportion to their frames)")
    p.add_argument("--val", help="validation set (default: the first --data with a val split)")
    p.add_argument("--variant", choices=sorted(VARIANTS),
                   help="rgb; rgbs (S as a 4th input channel, the paper's); rbs (green replaced by S); "
                   "late (S joins after the stride-8 block)")
    p.add_argument("--channels", type=int, choices=(3, 4), help="3 for --variant rgb, 4 for rgbs")
    p.add_argument("--width", type=float, default=0.5, help="channel width multiplier")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=0, help="initialisation, data order and augmentation")
    p.add_argument("--anchor-seed", type=int, help="seed of the anchors' k-means (default: --seed)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    p.add_argument("--limit", type=int, default=0, help="use only the first N frames of each split (smoke runs)")
    p.add_argument("--iterations", type=int, default=0, help="stop after N iterations (smoke runs)")
    p.add_argument("--s-pose-copies", type=int, default=0,
                   help="train on S planes from perturbed poses: each sample one of K copies "
                   "(NAME.s.pose0.npy …, from `pitchvision dataset s-planes --pose-copies K`)")
    p.add_argument("--init", help="start from this checkpoint (OUT/last.pt of an earlier run: its weights and "
                   "anchors), to fine-tune a model pretrained on renders on a team's frames; or 'coco': "
                   "from COCO's YOLOv3-tiny (train/darknet.py; --width 1)")
    p.add_argument("--resume", help="continue a stopped run from its OUT/last.pt: weights, optimiser, "
                   "schedule position, log and random state; the run's options must be given again unchanged")
    p.add_argument("--stop-after-epoch", type=int, default=0,
                   help="stop after this epoch, leaving OUT/last.pt for --resume (0: train to the end)")
    p.add_argument("--max-minutes", type=float, default=0,
                   help="stop after the last epoch expected to end within this many minutes of this "
                   "invocation (data loading included), leaving OUT/last.pt for --resume (0: no limit)")
    p.add_argument("--shards", type=int, default=1,
                   help="split each batch into this many interleaved shards, each through the network on its "
                   "own (batch-norm statistics per shard), as that many data-parallel processes do; under "
                   "torchrun the processes are the shards (default 1: the batch whole)")
    p.add_argument("--out", required=True)
    p.add_argument("--export", help="ONNX file to write")
    args = p.parse_args()
    if args.resume and args.init:
        p.error("--resume continues a run and --init starts one: give one of them")
    if args.variant is None and args.channels is None:
        p.error("give --variant (or --channels)")
    if args.variant is None:
        args.variant = "rgb" if args.channels == 3 else "rgbs"
    elif args.channels is not None and args.channels != VARIANTS[args.variant]["planes"]:
        p.error(f"--channels {args.channels} contradicts --variant {args.variant}")
    args.channels = VARIANTS[args.variant]["planes"]
    return args


# The options that define a run's result: a resumed run must repeat them.
# --threads, --out, --export and the stopping options may change.
RUN_OPTIONS = ("data", "weights", "val", "variant", "channels", "width", "epochs", "batch", "lr", "seed",
               "anchor_seed", "limit", "iterations", "s_pose_copies", "init", "shards")
# What a checkpoint written before an option existed ran with.
OPTION_DEFAULTS = {"shards": 1}


class Processes:
    """The data-parallel processes of a run: torchrun's environment (RANK,
    WORLD_SIZE, LOCAL_RANK), NCCL on GPUs and gloo on CPUs; a plain run is
    process 0 of 1. Every process draws the same epoch order and the same
    augmentations from the shared seed and takes its interleaved share of
    each batch (`rank::world`, as DistributedSampler splits); gradients are
    averaged by DistributedDataParallel; process 0 alone logs, checkpoints
    and exports."""

    def __init__(self):
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        local = int(os.environ.get("LOCAL_RANK", "0"))
        cuda = torch.cuda.is_available()
        self.device = torch.device(f"cuda:{local}" if cuda else "cpu")
        if self.world > 1:
            import torch.distributed as dist

            if cuda:
                torch.cuda.set_device(self.device)
            dist.init_process_group("nccl" if cuda else "gloo")
            self.dist = dist

    @property
    def lead(self):
        return self.rank == 0

    def wrap(self, model):
        """The model on this process's device, under DDP when there are several."""
        model = model.to(self.device)
        if self.world == 1:
            return model
        from torch.nn.parallel import DistributedDataParallel

        ids = [self.device.index] if self.device.type == "cuda" else None
        return DistributedDataParallel(model, device_ids=ids)

    def sum(self, values):
        """`values` (floats) summed over the processes."""
        tensor = torch.tensor(values, dtype=torch.float64, device=self.device)
        if self.world > 1:
            self.dist.all_reduce(tensor)
        return tensor.tolist()

    def decide(self, flag):
        """Process 0's `flag`, on every process."""
        if self.world == 1:
            return flag
        tensor = torch.tensor([int(flag)], device=self.device)
        self.dist.broadcast(tensor, 0)
        return bool(tensor.item())

    def close(self):
        if self.world > 1:
            self.dist.destroy_process_group()


def sharded_step(model, images, targets, anchors, variant, shards, processes):
    """The loss of one batch to differentiate, and the whole batch's loss
    and terms for the log. The batch is cut into `shards` interleaved
    shards (`processes.world` of them under torchrun, one a process); each
    goes through the network alone, and the loss's normalisation (the
    positives of the whole batch) is shared, so that the mean of the
    shards' losses is the batch's loss (loss.combine)."""
    batch = len(images)
    if processes.world > 1:
        mine = [processes.rank]
        shards = processes.world
    else:
        mine = range(shards)
    pieces = []
    for shard in mine:
        keep = targets[:, 0].long() % shards == shard
        shard_targets = targets[keep].clone()
        shard_targets[:, 0] = torch.div(shard_targets[:, 0], shards, rounding_mode="floor")
        outputs = model(network_input(images[shard::shards], variant))
        pieces.append(loss_terms(outputs, shard_targets, anchors))
    if shards == 1:
        loss, parts = combine(pieces[0], batch, pieces[0][3], 1)
        return loss, float(loss.detach()), parts
    box, obj, cls, positives = processes.sum([
        sum(float(p[0].detach()) for p in pieces), sum(float(p[1].detach()) for p in pieces),
        sum(float(p[2].detach()) for p in pieces), sum(p[3] for p in pieces)])
    losses = [combine(p, batch, positives, shards)[0] for p in pieces]
    loss = sum(losses) / len(losses)
    p = max(positives, 1)
    parts = {"box": box / p, "obj": obj / shards, "cls": cls / p}
    total = batch * (BOX * parts["box"] + parts["obj"] + CLASS * parts["cls"])
    return loss, total, parts


def read_checkpoint(path, option):
    """A checkpoint file, or an error naming `option` and the file."""
    try:
        return torch.load(path, weights_only=False, map_location="cpu")
    except (OSError, RuntimeError, EOFError) as error:
        raise SystemExit(f"{option} {path}: cannot read the checkpoint: {error}")


def resumed_state(path, args):
    """The checkpoint of a stopped run, after checking that `args` repeat the
    options it was started with."""
    checkpoint = read_checkpoint(path, "--resume")
    if "optimiser" not in checkpoint:
        raise SystemExit(f"--resume {path}: the checkpoint has no training state (written before --resume "
                         "existed); start it with --init instead")
    started = checkpoint["args"]
    changed = [f"--{k.replace('_', '-')} {started.get(k)!r} -> {getattr(args, k)!r}"
               for k in RUN_OPTIONS if k != "init" and started.get(k, OPTION_DEFAULTS.get(k)) != getattr(args, k)]
    if changed:
        raise SystemExit(f"--resume {path}: options differ from the run's: " + ", ".join(changed))
    # Where the run started is the checkpoint's to say.
    args.init = started.get("init")
    return checkpoint


def anchors_for(frames, out, seed):
    # Ignored regions (class -1) are not objects to fit.
    wh = np.concatenate([b[b[:, 0] >= 0, 3:5] - b[b[:, 0] >= 0, 1:3] for b in frames.boxes if len(b)])
    anchors, mean_iou = kmeans_anchors(wh, seed=seed)
    (out / "anchors.json").write_text(json.dumps({"anchors": anchors.round(2).tolist(), "mean_iou": mean_iou}) + "\n")
    return torch.tensor(anchors.round(2), dtype=torch.float32)


def evaluate_loss(model, frames, anchors, batch, variant, device="cpu"):
    model.eval()
    totals, count = {"box": 0.0, "obj": 0.0, "cls": 0.0, "total": 0.0}, 0
    with torch.no_grad():
        for start in range(0, len(frames), batch):
            images, targets = frames.batch(range(start, min(start + batch, len(frames))))
            images, targets = images.to(device), targets.to(device)
            loss, parts = yolo_loss(model(network_input(images, variant)), targets, anchors)
            n = len(images)
            totals["total"] += float(loss) / n * n
            for k, v in parts.items():
                totals[k] += v * n
            count += n
    model.train()
    return {k: v / max(count, 1) for k, v in totals.items()}


def roots(data):
    """The --data sets as paths (one path, a list, or None)."""
    if data is None:
        return []
    return [pathlib.Path(data)] if isinstance(data, (str, pathlib.Path)) else [pathlib.Path(d) for d in data]


def dataset_yaml_value(root, key):
    """The value of `key:` in `root/dataset.yaml` (`pitchvision synth` writes
    its settings there), or None when the file or the key is missing."""
    path = root / "dataset.yaml"
    if not path.exists():
        return None
    value = None
    for line in path.read_text().splitlines():
        if line.strip().startswith(f"{key}:"):
            value = line.split(":", 1)[1].strip()
    return value


def distractors_max(data):
    """The most unlabelled distractor balls a training frame held: the largest
    `distractors_max` of the rendered sets' dataset.yaml, "0" for team folders
    alone (real frames have one ball), "unknown" where a rendered set does not
    say (rendered before the renderer recorded it, or not by it)."""
    if data is None:
        return "unknown"
    values = []
    for root in roots(data):
        if not (root / "dataset.yaml").exists() and not (root / "images").is_dir():
            continue  # a team folder
        value = dataset_yaml_value(root, "distractors_max")
        if value is None or not value.isdigit():
            return "unknown"
        values.append(int(value))
    return str(max(values)) if values else "0"


def ball_radius_m(data):
    """`pitchvision: ball_radius_m` of the rendered sets' dataset.yaml when
    they agree (team folders say nothing), else None."""
    values = {dataset_yaml_value(root, "ball_radius_m") for root in roots(data)} - {None}
    return values.pop() if len(values) == 1 else None


def provenance(args):
    """The metadata saying how a model was trained: where it started, the
    data mix, the epochs and the commit of train/ (with `+changes` when
    train/ differs from it)."""
    import subprocess

    here = pathlib.Path(__file__).resolve().parent
    git = lambda *a: subprocess.run(["git", "-C", str(here), *a], capture_output=True, text=True)
    commit = git("rev-parse", "HEAD").stdout.strip() or "unknown"
    if git("status", "--porcelain", "--", str(here)).stdout.strip():
        commit += "+changes"
    weights = args.weights or ["frames"] * len(args.data)
    return {
        "pitchvision.init": args.init or "random",
        "pitchvision.data_mix": ";".join(f"{d}={w}" for d, w in zip(args.data, weights)),
        "pitchvision.epochs": str(args.epochs if not args.iterations else f"{args.iterations} iterations"),
        "pitchvision.trained_at": commit,
    }


def export(model, variant, anchors, height, width, path, data=None, classes=None, info=None):
    import onnx

    model.eval()
    spec = VARIANTS[variant]
    dummy = torch.zeros(1, spec["inputs"], height, width)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.onnx.export(model, (dummy,), str(path), input_names=["images"], output_names=["head_32", "head_16"], opset_version=17, dynamo=False)
    m = onnx.load(str(path))
    fmt = lambda rows: ",".join(f"{v:g}" for row in rows for v in row)
    props = {
        "pitchvision.version": "1",
        "pitchvision.classes": ",".join(classes or CLASSES),
        "pitchvision.anchors": fmt(anchors[3:6].tolist()) + ";" + fmt(anchors[0:3].tolist()),
        "pitchvision.strides": "32,16",
        "pitchvision.input": spec["input"],
        "pitchvision.s_channel": S_CHANNEL_VERSION if spec["planes"] == 4 else "none",
        # Where S enters the network (none, input, stride8); for information.
        "pitchvision.s_fusion": spec["fusion"],
        "pitchvision.output": "yolo_heads",
        # How many unlabelled distractor balls a training frame held at most.
        "pitchvision.distractors_max": distractors_max(data),
    }
    # Where a detected ball's centre sits above the field.
    radius = ball_radius_m(data)
    if radius is not None:
        props["pitchvision.ball_radius_m"] = radius
    props.update(info or {})
    onnx.helper.set_model_props(m, props)
    onnx.checker.check_model(m)
    onnx.save(m, str(path))


def plot(log_rows, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [r["epoch"] for r in log_rows]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(epochs, [r["train_total"] for r in log_rows], label="train")
    axes[0].plot(epochs, [r["val_total"] for r in log_rows], label="val")
    axes[0].set_title(f"{title}: loss per image")
    axes[0].set_xlabel("epoch")
    axes[0].legend()
    for key in ("box", "obj", "cls"):
        axes[1].plot(epochs, [r[f"val_{key}"] for r in log_rows], label=f"val {key}")
    axes[1].set_title("validation loss terms")
    axes[1].set_xlabel("epoch")
    axes[1].set_yscale("log")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main():
    args = parse()
    processes = Processes()
    try:
        run(args, processes)
    finally:
        processes.close()


def run(args, processes):
    if args.shards < 1 or args.batch % args.shards:
        raise SystemExit(f"--shards {args.shards} must be at least 1 and divide --batch {args.batch}")
    if processes.world > 1:
        if args.shards not in (1, processes.world):
            raise SystemExit(f"--shards {args.shards} under torchrun with {processes.world} processes: "
                             "the processes are the shards")
        args.shards = processes.world
        if args.batch % args.shards:
            raise SystemExit(f"--batch {args.batch} does not split into {processes.world} processes")
    lead = processes.lead
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    limit = args.limit or None
    started = time.time()
    if args.weights is not None and len(args.weights) != len(args.data):
        raise SystemExit(f"{len(args.weights)} --weights for {len(args.data)} --data sets")
    if args.weights is not None and (min(args.weights) < 0 or sum(args.weights) <= 0):
        raise SystemExit("--weights must be at least 0 and not all 0")
    if args.s_pose_copies and args.channels != 4:
        raise SystemExit("--s-pose-copies needs a variant with S")
    train = Frames.concat([Frames(d, "train", args.channels, limit, args.s_pose_copies, args.seed)
                           for d in args.data])
    val_root = args.val or next((d for d in args.data if has_split(d, "val")), None)
    if val_root is None:
        raise SystemExit("no validation set: give --val (a rendered set with a val split, or a team's folder)")
    val = Frames(val_root, "val", args.channels, limit and max(limit // 4, 2))
    if lead:
        print(f"{len(train)} training frames from {len(args.data)} sets and {len(val)} validation frames "
              f"loaded in {time.time() - started:.0f} s" + (f", {processes.world} processes on "
                                                             f"{processes.device.type}" if processes.world > 1 else ""),
              flush=True)
    height, width = train.rgb[0].shape[:2]
    resumed = resumed_state(args.resume, args) if args.resume else None
    model = build_model(args.variant, args.width, darknet=args.init == "coco")
    source = args.resume or args.init
    if args.init == "coco" and resumed is None:
        model, anchors = coco_init(args)
        (out / "anchors.json").write_text(json.dumps({"anchors": anchors.tolist(), "from": "coco"}) + "\n")
    elif source:
        checkpoint = resumed if resumed is not None else read_checkpoint(args.init, "--init")
        try:
            model.load_state_dict(checkpoint["model"])
        except RuntimeError as error:
            raise SystemExit(f"{source}: not a checkpoint of this model (--channels, --width): {error}")
        anchors = checkpoint["anchors"]
        # A resumed run keeps the anchors file its first part wrote.
        if resumed is None or not (out / "anchors.json").exists():
            (out / "anchors.json").write_text(json.dumps({"anchors": anchors.tolist(), "from": str(source)}) + "\n")
    else:
        anchors = anchors_for(train, out, args.seed if args.anchor_seed is None else args.anchor_seed)
    anchors = anchors.to(processes.device)
    network = processes.wrap(model)
    decay = [p for n, p in model.named_parameters() if p.ndim == 4]
    no_decay = [p for n, p in model.named_parameters() if p.ndim != 4]
    optimiser = torch.optim.AdamW([{"params": decay, "weight_decay": 5e-4}, {"params": no_decay, "weight_decay": 0.0}], lr=args.lr)
    log_rows, iteration, first_epoch, earlier_wall = [], 0, 1, 0.0
    if resumed is not None:
        optimiser.load_state_dict(resumed["optimiser"])
        rng.bit_generator.state = resumed["rng"]
        train.pose_rng.bit_generator.state = resumed["pose_rng"]
        torch.set_rng_state(resumed["torch_rng"])
        log_rows, iteration, earlier_wall = resumed["log_rows"], resumed["iteration"], resumed["wall_s"]
        first_epoch = resumed["epoch"] + 1
        if lead:
            print(f"resumed after epoch {resumed['epoch']} (iteration {iteration}) from {args.resume}", flush=True)
    # Shards need whole batches: an epoch's last, short one is left out.
    per_epoch = math.ceil(len(train) / args.batch) if args.shards == 1 else max(len(train) // args.batch, 1)
    total = args.iterations or per_epoch * args.epochs
    warmup = min(200, total // 5 + 1)

    def lr_at(i):
        if i < warmup:
            return args.lr * (i + 1) / warmup
        progress = (i - warmup) / max(total - warmup, 1)
        return args.lr * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * progress)))

    epochs = math.ceil(total / per_epoch)
    loop_start, stopped = time.time(), False
    for epoch in range(first_epoch, epochs + 1):
        order = train.epoch_order(rng, args.weights)
        sums, seen, epoch_start = {"total": 0.0, "box": 0.0, "obj": 0.0, "cls": 0.0}, 0, time.time()
        for start in range(0, per_epoch * args.batch, args.batch):
            if iteration >= total:
                break
            for group in optimiser.param_groups:
                group["lr"] = lr_at(iteration)
            images, targets = train.batch(order[start : start + args.batch], rng)
            images, targets = images.to(processes.device), targets.to(processes.device)
            loss, whole, parts = sharded_step(network, images, targets, anchors, args.variant, args.shards, processes)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimiser.step()
            if not math.isfinite(whole):
                raise SystemExit(f"loss is {whole} at iteration {iteration}")
            n = len(images)
            sums["total"] += whole
            for k, v in parts.items():
                sums[k] += v * n
            seen += n
            iteration += 1
        seconds = time.time() - epoch_start
        if not lead:
            # Process 0 evaluates, logs and saves; the others wait for its
            # word on stopping.
            if processes.decide(False):
                stopped = True
                break
            continue
        val_loss = evaluate_loss(model, val, anchors, args.batch, args.variant, processes.device)
        row = {"epoch": epoch, "iterations": iteration, "images_per_s": seen / seconds, "lr": lr_at(iteration - 1)}
        row.update({f"train_{k}": v / max(seen, 1) for k, v in sums.items()})
        row.update({f"val_{k}": v for k, v in val_loss.items()})
        log_rows.append(row)
        print(json.dumps({k: round(v, 5) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
        with open(out / "log.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            writer.writeheader()
            writer.writerows(log_rows)
        wall = earlier_wall + time.time() - started
        # Written whole, then renamed: a run killed while saving keeps the
        # previous epoch's state.
        torch.save({"model": model.state_dict(), "anchors": anchors.cpu(), "args": vars(args), "epoch": epoch,
                    "iteration": iteration, "optimiser": optimiser.state_dict(), "rng": rng.bit_generator.state,
                    "pose_rng": train.pose_rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                    "log_rows": log_rows, "wall_s": wall}, out / "last.pt.partial")
        (out / "last.pt.partial").replace(out / "last.pt")
        per_epoch_s = (time.time() - loop_start) / (epoch - first_epoch + 1)
        expected_next = time.time() - started + per_epoch_s
        if processes.decide(epoch < epochs and (epoch == args.stop_after_epoch
                                                or (args.max_minutes and expected_next > args.max_minutes * 60))):
            stopped = True
            break
    if not lead:
        return
    if stopped:
        print(f"stopped after epoch {epoch} of {epochs}: continue with the same options and "
              f"--resume {out / 'last.pt'}", flush=True)
        return
    plot(log_rows, out / "curves.png", f"YOLOv3-tiny x{args.width:g} {args.variant}")
    wall = earlier_wall + time.time() - started
    summary = {"wall_s": wall, "iterations": iteration, "images_per_s": float(np.mean([r["images_per_s"] for r in log_rows]))}
    (out / "summary.json").write_text(json.dumps(summary) + "\n")
    print(json.dumps(summary), flush=True)
    if args.export:
        export(model.cpu(), args.variant, anchors.cpu(), height, width, args.export, args.data,
               info=provenance(args))
        print(f"exported {args.export}", flush=True)


if __name__ == "__main__":
    main()
