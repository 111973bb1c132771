"""Data-parallel training (train.py under torchrun): two gloo processes on
the CPU train to the weights of one process that cuts each batch into the
same two shards (`--shards 2`), within float rounding; the shards' losses
average to the whole batch's; bad shard counts are refused."""
import os
import pathlib
import subprocess
import sys

import torch

from test_smoke import render, run

ROOT = pathlib.Path(__file__).resolve().parents[2]
TRAIN = ROOT / "train" / "train.py"
# Largest weight difference allowed after the steps, against the weights'
# own scale. The two runs differ only in where the shards' gradients are
# averaged (gloo's all-reduce, or autograd over the mean in one process);
# on x86-64 with PyTorch 2.15 they agree bit for bit (0 measured), and the
# bound leaves room for a library whose reduction order differs, which
# Adam's step can amplify near a zero gradient.
TOLERANCE = 1e-5


def options(data, out):
    return ["--data", data, "--variant", "rgbs", "--width", "0.125", "--batch", "4", "--iterations", "3",
            "--lr", "1e-3", "--seed", "3", "--threads", "1", "--out", out]


def weights(out):
    state = torch.load(out / "last.pt", weights_only=False, map_location="cpu")
    return state["model"], state["args"]


def test_two_gloo_processes_train_as_one_process_of_the_same_shards(tmp_path):
    data = tmp_path / "data"
    render(data, (("train", 8, 51), ("val", 2, 52)))
    one = tmp_path / "one"
    run(sys.executable, TRAIN, *options(data, one), "--shards", "2")
    two = tmp_path / "two"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                    str(TRAIN), *map(str, options(data, two))], check=True, capture_output=True, text=True,
                   env=env, timeout=600)
    (a, a_args), (b, b_args) = weights(one), weights(two)
    assert a_args["shards"] == b_args["shards"] == 2
    worst = 0.0
    for name, value in a.items():
        if not value.is_floating_point() or "running" in name:
            # Batch-norm running statistics: each process keeps its own
            # shard's (process 0's are saved), the one process both in turn.
            continue
        scale = value.abs().max().clamp(min=1e-3)
        worst = max(worst, float((value - b[name]).abs().max() / scale))
        assert (value - b[name]).abs().max() <= TOLERANCE * scale, name
    print(f"largest weight difference {worst:.2e} of the tensor's scale")
    # Process 0 alone writes the log: a header and two epochs (of two and
    # one iterations), with the one process's training loss.
    rows = [(two if k else one) / "log.csv" for k in range(2)]
    one_log, two_log = ([line.split(",") for line in r.read_text().splitlines()] for r in rows)
    assert len(one_log) == len(two_log) == 3
    column = one_log[0].index("train_total")
    for x, y in zip(one_log[1:], two_log[1:]):
        assert abs(float(x[column]) - float(y[column])) <= 1e-4 * abs(float(x[column]))


def test_the_shards_losses_average_to_the_whole_batchs():
    sys.path.insert(0, str(ROOT / "train"))
    from loss import combine, loss_terms, yolo_loss

    generator = torch.Generator().manual_seed(9)
    outputs = [torch.randn(4, 24, 10, 13, generator=generator), torch.randn(4, 24, 20, 26, generator=generator)]
    # M x [image, class, x0, y0, x1, y1] px on a 416x320 input.
    targets = torch.tensor([[0, 0, 10, 10, 30, 30], [1, 2, 100, 50, 160, 200], [1, 1, 200, 100, 215, 220],
                            [2, 0, 300, 200, 320, 222], [3, 2, 50, 40, 150, 300]], dtype=torch.float32)
    anchors = torch.tensor([[10, 14], [23, 27], [37, 58], [81, 82], [135, 169], [344, 319]], dtype=torch.float32)
    whole, _ = yolo_loss(outputs, targets, anchors)
    pieces = []
    for shard in range(2):
        keep = targets[:, 0].long() % 2 == shard
        shard_targets = targets[keep].clone()
        shard_targets[:, 0] //= 2
        pieces.append(loss_terms([o[shard::2] for o in outputs], shard_targets, anchors))
    positives = sum(p[3] for p in pieces)
    mean = sum(combine(p, 4, positives, 2)[0] for p in pieces) / 2
    assert abs(float(mean) - float(whole)) <= 1e-5 * float(whole)


def test_shard_counts_that_do_not_divide_the_batch_are_refused(tmp_path):
    data = tmp_path / "data"
    render(data, (("train", 2, 61), ("val", 2, 62)))
    failed = subprocess.run([sys.executable, str(TRAIN), *map(str, options(data, tmp_path / "x")), "--shards", "3"],
                            capture_output=True, text=True)
    assert failed.returncode != 0 and "--shards 3 must be at least 1 and divide --batch 4" in failed.stderr
