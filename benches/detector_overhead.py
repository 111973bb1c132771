#!/usr/bin/env python3
"""The cost of the S channel: a full-size YOLOv3-tiny (darknet's
yolov3-tiny.cfg, 3 classes, batch norm folded into the convolutions) with
random weights, exported once per variant, and timed with `pitchvision
bench --model` on the same frame (pre-processing, S, inference, decode and
NMS, medians), five times in turn because this machine is noisy: each
variant's ratio to RGB is taken within each back-to-back round and its
median over the rounds reported. The weights are random and every box is
switched off, so only the timings mean something; the models live in a
temporary directory.

Variants: RGB (3 channels); RGB-S (4: S at the input, the paper's); RBS (3
planes R, S, B: RGB's network, plus building S); late fusion (4 channels:
the RGB planes through the first three stages alone, S averaged over 8x8
cells joining their output as a 65th channel of the fourth conv).

    pip install onnx onnxruntime numpy
    python3 benches/detector_overhead.py [FRAME SIDECAR [NET_W NET_H]]
"""
import json
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = pathlib.Path(__file__).resolve().parent.parent
FRAME = sys.argv[1] if len(sys.argv) > 1 else "fixtures/frames/robots_near_1440x1088.png"
SIDECAR = sys.argv[2] if len(sys.argv) > 2 else "fixtures/frames/robots_near_1440x1088.json"
W, H = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) > 4 else (416, 320)
CLASSES = 3
RUNS = 5


VARIANTS = {
    # name: (input channels, pitchvision.input, S plane, late fusion)
    "RGB": (3, "rgb01-letterbox", False, False),
    "RGB-S": (4, "rgb01-letterbox", True, False),
    "RBS": (3, "rsb01-letterbox", True, False),
    "late fusion": (4, "rgb01-letterbox", True, True),
}


def yolov3_tiny(variant, path):
    # The same weights for the input variants (a 4-channel model has one more
    # input channel; late fusion draws its own after the first conv); the
    # heads' biases switch every box off, so decode and NMS see none and the
    # comparison is pre-processing + S + inference.
    channels, layout, has_s, late = VARIANTS[variant]
    rng = np.random.default_rng(1)
    nodes, inits = [], []
    count = [0]

    def conv(x, cin, cout, k, activate=True):
        count[0] += 1
        n = count[0]
        w = (rng.standard_normal((cout, 4 if n == 1 else cin, k, k)) * np.sqrt(2.0 / (cin * k * k))).astype(np.float32)
        w = w[:, :cin]
        bias = np.zeros(cout, np.float32) if activate else np.full(cout, -30.0, np.float32)
        inits.extend([numpy_helper.from_array(np.ascontiguousarray(w), f"w{n}"), numpy_helper.from_array(bias, f"b{n}")])
        out = f"c{n}"
        nodes.append(helper.make_node("Conv", [x, f"w{n}", f"b{n}"], [out], pads=[k // 2] * 4))
        if activate:
            nodes.append(helper.make_node("LeakyRelu", [out], [out + "a"], alpha=0.1))
            out += "a"
        return out

    def pool(x, stride):
        out = x + "p"
        if stride == 1:
            nodes.append(helper.make_node("Pad", [x, "pad_br"], [x + "pad"], mode="edge"))
            x = x + "pad"
        nodes.append(helper.make_node("MaxPool", [x], [out], kernel_shape=[2, 2], strides=[stride, stride]))
        return out

    inits.append(numpy_helper.from_array(np.array([0, 0, 0, 0, 0, 0, 1, 1], np.int64), "pad_br"))
    x, cin = "images", channels
    if late:
        nodes.append(helper.make_node("Split", ["images", "split_sizes"], ["rgb", "s"], axis=1))
        inits.append(numpy_helper.from_array(np.array([3, 1], np.int64), "split_sizes"))
        nodes.append(helper.make_node("AveragePool", ["s"], ["s8"], kernel_shape=[8, 8], strides=[8, 8]))
        x, cin = "rgb", 3
    for n, cout in enumerate((16, 32, 64, 128)):
        if late and n == 3:
            nodes.append(helper.make_node("Concat", [x, "s8"], ["late"], axis=1))
            x, cin = "late", cin + 1
        x = pool(conv(x, cin, cout, 3), 2)
        cin = cout
    route16 = conv(x, 128, 256, 3)
    x = pool(route16, 2)
    x = pool(conv(x, 256, 512, 3), 1)
    x = conv(x, 512, 1024, 3)
    neck = conv(x, 1024, 256, 1)
    x = conv(neck, 256, 512, 3)
    head32 = conv(x, 512, 3 * (5 + CLASSES), 1, activate=False)
    x = conv(neck, 256, 128, 1)
    nodes.append(helper.make_node("Resize", [x, "", "scales"], ["up"], mode="nearest"))
    inits.append(numpy_helper.from_array(np.array([1, 1, 2, 2], np.float32), "scales"))
    nodes.append(helper.make_node("Concat", ["up", route16], ["cat"], axis=1))
    x = conv("cat", 384, 256, 3)
    head16 = conv(x, 256, 3 * (5 + CLASSES), 1, activate=False)
    nodes.append(helper.make_node("Identity", [head32], ["head_32"]))
    nodes.append(helper.make_node("Identity", [head16], ["head_16"]))
    outputs = [
        helper.make_tensor_value_info("head_32", TensorProto.FLOAT, [1, 24, H // 32, W // 32]),
        helper.make_tensor_value_info("head_16", TensorProto.FLOAT, [1, 24, H // 16, W // 16]),
    ]
    graph = helper.make_graph(nodes, "yolov3-tiny", [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, channels, H, W])], outputs, inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    helper.set_model_props(model, {
        "pitchvision.version": "1",
        "pitchvision.classes": "ball,goalpost,robot",
        "pitchvision.anchors": "81,82,135,169,344,319;10,14,23,27,37,58",
        "pitchvision.strides": "32,16",
        "pitchvision.input": layout,
        "pitchvision.s_channel": "s-linear-512-v1" if has_s else "none",
        "pitchvision.output": "yolo_heads",
    })
    onnx.checker.check_model(model)
    onnx.save(model, path)


def bench(model):
    out = subprocess.run(
        ["cargo", "run", "--release", "-q", "--", "bench", FRAME, "--camera", SIDECAR, "--pose", SIDECAR,
         "--model", str(model), "--iterations", "30", "--json"],
        cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


with tempfile.TemporaryDirectory() as tmp:
    paths = {}
    for variant in VARIANTS:
        paths[variant] = pathlib.Path(tmp) / f"yolov3_tiny_{variant.replace(' ', '_')}.onnx"
        yolov3_tiny(variant, paths[variant])
    ratios, shares = {v: [] for v in VARIANTS if v != "RGB"}, []
    for run in range(RUNS):
        # Each round runs back to back, so the ratios within a round see the
        # same machine load; the median over the rounds is what is reported.
        results = {variant: bench(paths[variant]) for variant in VARIANTS}
        print(f"run {run + 1}: frame {FRAME}, network input {W}x{H}, 30 frames each, medians in ms")
        for key in ("preprocess_ms", "s_channel_ms", "inference_ms", "decode_ms", "nms_ms", "total_ms"):
            print(f"  {key:14} " + "   ".join(f"{v} {results[v][key]:8.3f}" for v in VARIANTS))
        for variant in ratios:
            ratios[variant].append(results[variant]["total_ms"] / results["RGB"]["total_ms"])
            print(f"  {variant} / RGB total: {ratios[variant][-1]:.3f}")
        pre_post = sum(results["RGB-S"][k] for k in ("preprocess_ms", "s_channel_ms", "decode_ms", "nms_ms"))
        shares.append(pre_post / results["RGB-S"]["inference_ms"])
        print(f"  RGB-S pre- and post-processing / inference: {shares[-1]:.3f}")
    for variant, values in ratios.items():
        print(f"median over {RUNS} rounds: {variant} / RGB total {np.median(values):.3f} "
              f"(range {min(values):.3f} to {max(values):.3f})")
    print(f"RGB-S pre- and post-processing / inference {np.median(shares):.3f}")
