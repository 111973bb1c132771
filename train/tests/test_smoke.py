"""Smoke run of the training pipeline: a few frames from `pitchvision synth`
(with the core's S), a few iterations of both variants, ONNX export with the
detector's metadata, and the exported models loaded and run by the Rust
detector (`pitchvision detect`) and by onnxruntime."""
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


def test_a_few_iterations_train_export_and_load(tmp_path):
    data = tmp_path / "data"
    for split, count, seed in (("train", 6, 11), ("val", 2, 12)):
        run(BINARY, "synth", "--out", data, "--count", count, "--seed", seed, "--split", split,
            "--size", "160x128", "--s-channel", "--supersample", "1")
    frame = sorted((data / "images" / "val").glob("*.png"))[0]
    sidecar = data / "meta" / "val" / (frame.stem + ".json")
    for name, channels in (("rgb", 3), ("rgbs", 4)):
        model = tmp_path / f"{name}.onnx"
        out = tmp_path / name
        run(sys.executable, ROOT / "train" / "train.py", "--data", data, "--channels", channels, "--width", "0.125",
            "--batch", "2", "--iterations", "3", "--threads", "1", "--out", out, "--export", model)
        log = (out / "log.csv").read_text().splitlines()
        assert len(log) >= 2 and "val_total" in log[0]
        assert (out / "curves.png").stat().st_size > 1000
        session = onnxruntime.InferenceSession(str(model))
        heads = session.run(None, {"images": np.zeros((1, channels, 128, 160), np.float32)})
        assert [h.shape for h in heads] == [(1, 24, 4, 5), (1, 24, 8, 10)]
        meta = session.get_modelmeta().custom_metadata_map
        assert meta["pitchvision.s_channel"] == ("s-linear-512-v1" if channels == 4 else "none")
        # The renderer's default: up to two distractor balls a frame.
        assert meta["pitchvision.distractors_max"] == "2"
        detections = json.loads(run(BINARY, "detect", frame, "--model", model, "--camera", sidecar,
                                    "--pose", sidecar, "--confidence", "0.0001", "--json"))
        assert "detections" in detections
