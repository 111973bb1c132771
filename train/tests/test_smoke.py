"""Smoke run of the training pipeline: a few frames from `pitchvision synth`
(with the core's S), a few iterations of both variants, ONNX export with the
detector's metadata, and the exported models loaded and run by the Rust
detector (`pitchvision detect`) and by onnxruntime, for each variant (RGB, RGB-S,
RBS, late fusion); training on S planes of perturbed poses; and a team's
folder (after `pitchvision dataset inputs`) mixed with a rendered set."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import onnxruntime

ROOT = pathlib.Path(__file__).resolve().parents[2]
BINARY = pathlib.Path(os.environ.get("PITCHVISION", ROOT / "target" / "debug" / "pitchvision"))


def run(*args):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True).stdout


def render(data, splits):
    """A few small frames with S per (split, count, seed)."""
    for split, count, seed in splits:
        run(BINARY, "synth", "--out", data, "--count", count, "--seed", seed, "--split", split,
            "--size", "160x128", "--s-channel", "--supersample", "1")


def test_a_few_iterations_train_export_and_load(tmp_path):
    data = tmp_path / "data"
    render(data, (("train", 6, 11), ("val", 2, 12)))
    frame = sorted((data / "images" / "val").glob("*.png"))[0]
    sidecar = data / "meta" / "val" / (frame.stem + ".json")
    # Input channels, the input layout and the S plane per variant.
    variants = (("rgb", 3, "rgb01-letterbox", "none"), ("rgbs", 4, "rgb01-letterbox", "input"),
                ("rbs", 3, "rsb01-letterbox", "input"), ("late", 4, "rgb01-letterbox", "stride8"))
    for name, channels, layout, fusion in variants:
        model = tmp_path / f"{name}.onnx"
        out = tmp_path / name
        run(sys.executable, ROOT / "train" / "train.py", "--data", data, "--variant", name, "--width", "0.125",
            "--batch", "2", "--iterations", "3", "--threads", "1", "--out", out, "--export", model)
        log = (out / "log.csv").read_text().splitlines()
        assert len(log) >= 2 and "val_total" in log[0]
        assert (out / "curves.png").stat().st_size > 1000
        session = onnxruntime.InferenceSession(str(model))
        heads = session.run(None, {"images": np.zeros((1, channels, 128, 160), np.float32)})
        assert [h.shape for h in heads] == [(1, 24, 4, 5), (1, 24, 8, 10)]
        meta = session.get_modelmeta().custom_metadata_map
        assert meta["pitchvision.s_channel"] == ("none" if name == "rgb" else "s-linear-512-v1")
        assert (meta["pitchvision.input"], meta["pitchvision.s_fusion"]) == (layout, fusion)
        # The renderer's default: up to two distractor balls a frame, the
        # KidSize ball.
        assert meta["pitchvision.distractors_max"] == "2"
        assert meta["pitchvision.ball_radius_m"] == "0.11"
        detections = json.loads(run(BINARY, "detect", frame, "--model", model, "--camera", sidecar,
                                    "--pose", sidecar, "--confidence", "0.0001", "--json"))
        assert "detections" in detections


def test_s_planes_of_perturbed_poses_train(tmp_path):
    # Two pose-error copies of every training frame's S, from the core, and
    # an RGB-S run that draws one per sample; without them it names the file.
    data = tmp_path / "data"
    render(data, (("train", 4, 31), ("val", 2, 32)))
    common = ["--data", data, "--variant", "rgbs", "--width", "0.125", "--batch", "2", "--iterations", "2",
              "--threads", "1", "--s-pose-copies", "2"]
    failed = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), *map(str, common),
                             "--out", str(tmp_path / "missing")], capture_output=True, text=True)
    assert failed.returncode != 0 and "s.pose0.npy" in failed.stderr, failed.stderr
    report = run(BINARY, "dataset", "s-planes", data, "--split", "train", "--size", "160x128",
                 "--pose-noise-seed", "1", "--pitch-sigma-deg", "2", "--roll-sigma-deg", "2",
                 "--height-sigma-rel", "0.05", "--pose-copies", "2")
    assert "8 S planes" in report, report
    assert not list((data / "images" / "val").glob("*.s.pose0.npy"))
    run(sys.executable, ROOT / "train" / "train.py", *common, "--out", tmp_path / "noisy")
    assert (tmp_path / "noisy" / "last.pt").exists()
    sys.path.insert(0, str(ROOT / "train"))
    from data import Frames
    frames = Frames(data, "train", 4, s_pose_copies=2)
    copies = [np.load(c) for c in frames.s_copies[0]]
    assert not np.array_equal(copies[0], copies[1]) and not np.array_equal(copies[0], frames.s[0])


def test_a_team_folder_mixes_with_a_rendered_set(tmp_path):
    # A rendered set at the network size, and a team's folder of frames of
    # another camera size, flat (image, YOLO labels, sidecar side by side),
    # one frame without a pose.
    data, team = tmp_path / "data", tmp_path / "team"
    render(data, (("train", 4, 21), ("val", 2, 22)))
    other = tmp_path / "other"
    run(BINARY, "synth", "--out", other, "--count", 3, "--seed", 23, "--split", "train", "--size", "200x150",
        "--supersample", "1")
    team.mkdir()
    for k, image in enumerate(sorted((other / "images" / "train").glob("*.png"))):
        (team / f"f{k}.png").write_bytes(image.read_bytes())
        (team / f"f{k}.txt").write_bytes((other / "labels" / "train" / f"{image.stem}.txt").read_bytes())
        rendered = json.loads((other / "meta" / "train" / f"{image.stem}.json").read_text())
        sidecar = {"camera": rendered["camera"]}
        if k != 2:
            sidecar["pose"] = rendered["pose"]
        (team / f"f{k}.json").write_text(json.dumps(sidecar))
    report = run(BINARY, "dataset", "inputs", team, "--size", "160x128")
    assert "3 frames" in report and "2 with an S plane" in report
    common = ["--width", "0.125", "--batch", "2", "--iterations", "3", "--threads", "1"]
    out = tmp_path / "mixed"
    model = tmp_path / "mixed.onnx"
    log = run(sys.executable, ROOT / "train" / "train.py", "--data", data, team, "--weights", "1", "3",
              "--channels", "3", *common, "--out", out, "--export", model)
    assert "7 training frames from 2 sets and 2 validation frames" in log
    meta = onnxruntime.InferenceSession(str(model)).get_modelmeta().custom_metadata_map
    assert meta["pitchvision.distractors_max"] == "2"
    # Fine-tuning on the team's frames alone from that run, validated on them.
    tuned = tmp_path / "tuned"
    log = run(sys.executable, ROOT / "train" / "train.py", "--data", team, "--val", team, "--init", out / "last.pt",
              "--channels", "3", *common, "--out", tuned)
    assert json.loads((tuned / "anchors.json").read_text())["from"].endswith("last.pt")
    # RGB-S needs every frame's S: the frame without a pose is named.
    failed = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), "--data", str(data), str(team),
                             "--channels", "4", *common, "--out", str(tmp_path / "s")],
                            capture_output=True, text=True)
    assert failed.returncode != 0 and "f2.net.png: no S plane" in failed.stderr, failed.stderr
    # Mixing weights follow the shares asked for.
    sys.path.insert(0, str(ROOT / "train"))
    from data import Frames
    frames = Frames.concat([Frames(data, "train", 3), Frames(team, "train", 3)])
    sources = np.asarray(frames.sources)
    draws = np.concatenate([sources[frames.epoch_order(np.random.default_rng(s), [1, 3])] for s in range(400)])
    assert len(draws) == 400 * 7 and abs((draws == 1).mean() - 0.75) < 0.02
    assert sorted(frames.epoch_order(np.random.default_rng(0))) == list(range(7))


def test_a_stopped_run_resumes_to_the_weights_of_an_uninterrupted_one(tmp_path):
    # Two epochs in one go, and the same run stopped after the first and
    # resumed: identical weights, optimiser state and log. A resume with a
    # changed option is refused and names it.
    import torch
    data = tmp_path / "data"
    render(data, (("train", 6, 41), ("val", 2, 42)))
    common = ["--data", data, "--variant", "rgbs", "--width", "0.125", "--batch", "2", "--epochs", "2",
              "--threads", "1"]
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    run(sys.executable, ROOT / "train" / "train.py", *common, "--out", whole)
    log = run(sys.executable, ROOT / "train" / "train.py", *common, "--out", parts, "--stop-after-epoch", "1")
    assert "stopped after epoch 1 of 2" in log and not (parts / "summary.json").exists()
    assert torch.load(parts / "last.pt", weights_only=False)["epoch"] == 1
    failed = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), *map(str, common), "--seed", "1",
                             "--out", str(parts), "--resume", str(parts / "last.pt")], capture_output=True, text=True)
    assert failed.returncode != 0 and "--seed 0 -> 1" in failed.stderr, failed.stderr
    log = run(sys.executable, ROOT / "train" / "train.py", *common, "--out", parts, "--resume", parts / "last.pt")
    assert "resumed after epoch 1 (iteration 3)" in log
    a, b = (torch.load(d / "last.pt", weights_only=False) for d in (whole, parts))
    assert a["epoch"] == b["epoch"] == 2 and a["iteration"] == b["iteration"] == 6
    assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])
    moments = [(s["exp_avg"], s["exp_avg_sq"]) for s in a["optimiser"]["state"].values()]
    resumed = [(s["exp_avg"], s["exp_avg_sq"]) for s in b["optimiser"]["state"].values()]
    assert all(torch.equal(x, y) for m, n in zip(moments, resumed) for x, y in zip(m, n))
    drop = ("images_per_s",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in a["log_rows"]] == \
        [{k: v for k, v in r.items() if k not in drop} for r in b["log_rows"]]
    assert (parts / "summary.json").exists() and len((parts / "log.csv").read_text().splitlines()) == 3
