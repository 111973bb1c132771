"""int8 QDQ quantisation (quantize.py) of a small exported RGB-S model with
float16 weights: the float16 weights come back as float32 exactly, the
quantised model keeps the detector's contract and metadata and the
convolutions asked to stay float, and `pitchvision detect` runs it."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import onnx
import onnxruntime
from onnx import numpy_helper

ROOT = pathlib.Path(__file__).resolve().parents[2]
BINARY = pathlib.Path(os.environ.get("PITCHVISION", ROOT / "target" / "debug" / "pitchvision"))
sys.path.insert(0, str(ROOT / "train"))


def run(*args):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True).stdout


def test_int8_qdq_keeps_the_contract(tmp_path):
    from fp16 import to_fp16
    from quantize import float_convs, to_fp32

    data = tmp_path / "data"
    for split, count, seed in (("train", 6, 41), ("val", 2, 42)):
        run(BINARY, "synth", "--out", data, "--count", count, "--seed", seed, "--split", split,
            "--size", "160x128", "--s-channel", "--supersample", 1)
    model = tmp_path / "rgbs.onnx"
    run(sys.executable, ROOT / "train" / "train.py", "--data", data, "--variant", "rgbs", "--width", "0.125", "--batch", "2", "--iterations", "2", "--threads", "1",
        "--out", tmp_path / "run", "--export", model)
    original = onnx.load(str(model))
    half = tmp_path / "rgbs.fp16.onnx"
    onnx.save(to_fp16(onnx.load(str(model))), str(half))

    # float16 → float32 is exact: each weight is its float16 rounding.
    restored = to_fp32(onnx.load(str(half)))
    weights = {i.name: numpy_helper.to_array(i) for i in restored.graph.initializer}
    assert not [w for w in weights.values() if w.dtype == np.float16]
    assert not [n for n in restored.graph.node if n.op_type == "Cast" and n.input[0] in weights]
    for init in original.graph.initializer:
        values = numpy_helper.to_array(init)
        if values.size >= 64:
            assert weights[init.name].dtype == np.float32
            assert np.array_equal(weights[init.name], values.astype(np.float16).astype(np.float32))

    quantised = tmp_path / "rgbs.int8.onnx"
    run(sys.executable, ROOT / "train" / "quantize.py", half, quantised, "--calibration", data,
        "--count", 4, "--keep-float", "ends", "--method", "percentile")
    result = onnx.load(str(quantised))
    ops = [n.op_type for n in result.graph.node]
    assert "QuantizeLinear" in ops and "DequantizeLinear" in ops
    # The first convolution and the two head convolutions keep float weights.
    kept = float_convs(restored, "ends")
    assert len(kept) == 3
    dequantised = {n.output[0] for n in result.graph.node if n.op_type == "DequantizeLinear"}
    initialisers = {i.name for i in result.graph.initializer}
    convs = {n.name: n for n in result.graph.node if n.op_type == "Conv"}
    for name in kept:
        assert convs[name].input[1] in initialisers and convs[name].input[1] not in dequantised, name
    assert sum(c.input[1] in dequantised for c in convs.values()) == len(convs) - 3

    session = onnxruntime.InferenceSession(str(quantised))
    meta = session.get_modelmeta().custom_metadata_map
    for key in ("pitchvision.classes", "pitchvision.anchors", "pitchvision.s_channel", "pitchvision.input"):
        assert meta[key] == {p.key: p.value for p in original.metadata_props}[key]
    assert meta["pitchvision.weights"] == "int8-qdq"
    assert [i.type for i in session.get_inputs()] == ["tensor(float)"]
    assert [o.type for o in session.get_outputs()] == ["tensor(float)", "tensor(float)"]

    frame = sorted((data / "images" / "train").glob("*.png"))[0]
    sidecar = data / "meta" / "train" / (frame.stem + ".json")
    detections = json.loads(run(BINARY, "detect", frame, "--model", quantised, "--camera", sidecar,
                                "--pose", sidecar, "--confidence", "0.0001", "--json"))
    assert "detections" in detections
