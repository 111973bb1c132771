"""Darknet's COCO YOLOv3-tiny in the project's network (train/darknet.py):
exported and run by `pitchvision detect`, it finds what OpenCV's darknet
reader finds (fixtures/reference/darknet_coco_opencv.json, written by
OpenCV 4.10 with make_darknet_reference.py); the RGB-S network started
from it computes the RGB one; its heads start from sports ball and person;
`train.py --init coco` trains and exports; float16 weights (fp16.py) keep
the detections; bad cfg and weights files are refused by name."""
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import torch
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "train"))
import darknet  # noqa: E402
import train  # noqa: E402
from test_smoke import BINARY, render, run  # noqa: E402

REFERENCE = ROOT / "fixtures" / "reference" / "darknet_coco_opencv.json"
# Box edges (px of the 416x416 input) and scores, against OpenCV's.
BOX_TOLERANCE_PX = 0.05
SCORE_TOLERANCE = 1e-3
CAMERA = """image_width: 416
image_height: 416
camera_name: crop
camera_matrix: {rows: 3, cols: 3, data: [300.0, 0.0, 207.5, 0.0, 300.0, 207.5, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.0, 0.0, 0.0, 0.0, 0.0]}
"""


@pytest.fixture(scope="module")
def coco():
    return darknet.coco_model()


def detections_match_opencv(onnx_path, tmp_path, size, box_tolerance, score_tolerance):
    """Asserts that `pitchvision detect` with the model finds OpenCV's
    detections on every crop; returns how many it compared."""
    width, height = size
    reference = json.loads(REFERENCE.read_text())
    camera = tmp_path / "camera.yaml"
    camera.write_text(CAMERA)
    pose = tmp_path / "pose.json"
    pose.write_text('{"height_m": 0.5, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}')
    score_min = reference["score_min"]
    compared = 0
    for name, expected in reference["frames"].items():
        image = Image.open(ROOT / "fixtures" / "real" / "hulks" / "images" / name).convert("RGB")
        x, y = (image.width - width) // 2, (image.height - height) // 2
        crop = tmp_path / name
        image.crop((x, y, x + width, y + height)).save(crop)
        found = json.loads(run(BINARY, "detect", crop, "--model", onnx_path, "--camera", camera, "--pose", pose,
                               "--confidence", score_min, "--containment", "1", "--json"))["detections"]
        unmatched = list(found)
        for want in expected:
            match = next((d for d in unmatched if d["class"] == want["class"]
                          and max(abs(a - b) for a, b in zip(d["bbox"], want["xyxy"])) <= box_tolerance
                          and abs(d["score"] - want["score"]) <= score_tolerance), None)
            if match is None:
                # Only a box at the threshold may fall on the other side.
                assert want["score"] < score_min + score_tolerance, f"{name}: OpenCV's {want} not found in {found}"
            else:
                unmatched.remove(match)
                compared += 1
        assert all(d["score"] < score_min + score_tolerance for d in unmatched), f"{name}: beyond OpenCV's: {unmatched}"
    assert compared == sum(len(v) for v in reference["frames"].values()) >= 8
    return compared


def test_the_coco_model_detects_what_opencv_detects_in_float32_and_float16_weights(tmp_path, coco):
    model, anchors, names, size = coco
    onnx_path = tmp_path / "coco.onnx"
    train.export(model, "rgb", anchors, size[1], size[0], onnx_path, classes=names)
    detections_match_opencv(onnx_path, tmp_path, size, BOX_TOLERANCE_PX, SCORE_TOLERANCE)
    # Half the file, the weights rounded to float16: within 0.5 px and
    # 0.01 of OpenCV's float32 network (measured: 0.059 px, 0.0013).
    import onnx
    from fp16 import to_fp16

    half = tmp_path / "coco.fp16.onnx"
    onnx.save(to_fp16(onnx.load(str(onnx_path))), str(half))
    assert half.stat().st_size < 0.55 * onnx_path.stat().st_size
    detections_match_opencv(half, tmp_path, size, 0.5, 0.01)


def test_rgbs_from_coco_starts_as_rgb_and_its_heads_from_ball_and_person(coco):
    model, _, names, _ = coco

    def start(inputs, late_s=False):
        network = train.YoloV3Tiny(inputs, 3, 1.0, late_s=late_s, darknet=True)
        return darknet.transfer(model, network, names, train.CLASSES).eval()

    rgb, rgbs, late = start(3), start(4), start(4, late_s=True)
    # Every head row but the goal post's, which start fresh in each model.
    per, per_coco = 5 + 3, 5 + len(names)
    kept = [a * per + k for a in range(3) for k in range(per) if k != 6]
    generator = torch.Generator().manual_seed(5)
    images = torch.rand(2, 4, 96, 128, generator=generator)
    images[:, 3] *= 500  # S in pixels a metre, far from zero
    no_s = images.clone()
    no_s[:, 3] = 0
    with torch.no_grad():
        want = rgb(images[:, :3])
        for network in (rgbs, late):
            heads = network(images)
            # S meets only zero kernels: RGB's outputs, bit for bit,
            # whatever S holds.
            for got, same, head in zip(heads, network(no_s), want):
                assert torch.equal(got, same)
                assert torch.equal(got[:, kept], head[:, kept])
        coco_heads = model(images[:, :3])
    ball, person = names.index("sports ball"), names.index("person")
    for got, head in zip(want, coco_heads):
        for anchor in range(3):
            assert torch.equal(got[:, anchor * per:anchor * per + 5], head[:, anchor * per_coco:anchor * per_coco + 5])
            assert torch.equal(got[:, anchor * per + 5], head[:, anchor * per_coco + 5 + ball])
            assert torch.equal(got[:, anchor * per + 7], head[:, anchor * per_coco + 5 + person])
            # The goal post starts fresh: the model's own start (bias -2).
            assert not torch.equal(got[:, anchor * per + 6], head[:, anchor * per_coco + 5 + ball])


def test_init_coco_trains_and_exports_with_cocos_anchors(tmp_path, coco):
    _, anchors, _, _ = coco
    data = tmp_path / "data"
    render(data, (("train", 4, 41), ("val", 2, 42)))
    model = tmp_path / "rgbs.onnx"
    run(sys.executable, ROOT / "train" / "train.py", "--data", data, "--variant", "rgbs", "--init", "coco",
        "--width", "1", "--batch", "2", "--iterations", "2", "--threads", "2", "--out", tmp_path / "run",
        "--export", model)
    import onnxruntime

    meta = onnxruntime.InferenceSession(str(model)).get_modelmeta().custom_metadata_map
    fmt = lambda rows: ",".join(f"{v:g}" for row in rows for v in row)
    assert meta["pitchvision.anchors"] == fmt(anchors[3:6].tolist()) + ";" + fmt(anchors[0:3].tolist())
    # How it was trained.
    assert meta["pitchvision.init"] == "coco"
    assert meta["pitchvision.data_mix"] == f"{data}=frames"
    assert meta["pitchvision.epochs"] == "2 iterations"
    assert len(meta["pitchvision.trained_at"].split("+")[0]) == 40
    refused = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), "--data", str(data), "--variant",
                              "rgbs", "--init", "coco", "--width", "0.5", "--out", str(tmp_path / "half")],
                             capture_output=True, text=True)
    assert refused.returncode != 0 and "--width 1" in refused.stderr, refused.stderr


def test_bad_cfg_and_weights_are_refused_by_name(tmp_path):
    cfg, weights, _ = darknet.coco_files()
    text = cfg.read_text()
    wrong = tmp_path / "wrong.cfg"
    wrong.write_text(text.replace("filters=1024", "filters=512", 1))
    with pytest.raises(darknet.DarknetError, match=r"wrong\.cfg: layer 12 \(convolutional\): filters 512"):
        darknet.load(wrong, weights)
    short = tmp_path / "short.weights"
    short.write_bytes(weights.read_bytes()[:-400])
    with pytest.raises(darknet.DarknetError, match=r"short\.weights: \d+ values, the model needs more"):
        darknet.load(cfg, short)
    long = tmp_path / "long.weights"
    long.write_bytes(weights.read_bytes() + np.zeros(3, np.float32).tobytes())
    with pytest.raises(darknet.DarknetError, match=r"long\.weights: 3 values left over"):
        darknet.load(cfg, long)
    odd = tmp_path / "odd.weights"
    odd.write_bytes(weights.read_bytes()[:-1])
    with pytest.raises(darknet.DarknetError, match="not whole float32 values"):
        darknet.load(cfg, odd)
    broken = tmp_path / "broken.cfg"
    broken.write_text("[net\nwidth=416\n")
    with pytest.raises(darknet.DarknetError, match=r"broken\.cfg:1: a section name without its"):
        darknet.load(broken, weights)
