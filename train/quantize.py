#!/usr/bin/env python3
"""int8 weights and activations for an exported model: ONNX Runtime's static
quantisation in the QDQ format (QuantizeLinear / DequantizeLinear pairs
around each convolution, which ONNX Runtime's CPU provider fuses into
integer kernels), weights per output channel, activation ranges from
calibration frames.

    python3 train/quantize.py MODEL.onnx OUT.onnx --calibration DIR [--split train] [--count 64] \
        [--keep-float none|heads|ends] [--method minmax|percentile]

DIR is a rendered dataset (with S planes for an RGB-S model) or a team's
folder with `pitchvision dataset inputs`; its frames are read as training
reads them, without augmentation (`data.Frames`). Calibrate on frames the
model will be scored on and the score flatters it: take a split of its own.

`--keep-float` leaves convolutions in float: `heads`, the two that write
the heads (whose raw box offsets one int8 scale per tensor would round);
`ends`, those and the first, whose input holds RGB in [0, 1] and S in
another range under one scale.

`--method` is how an activation's range comes from the calibration
frames: their extremes (`minmax`), or the 99.999th percentile of its
magnitudes (`percentile`, ONNX Runtime's default for that method), which
clips rare outliers for a finer scale.

A model stored with float16 weights (`train/fp16.py`) is first turned back
into float32, exactly (every float16 is a float32). The input, the heads
and the pitchvision metadata are unchanged, so `pitchvision detect`, `run`
and `eval` take the result as they take the float model; the metadata
gains `pitchvision.weights = int8-qdq` and the calibration set.
"""
import argparse
import pathlib
import sys
import tempfile

import numpy as np
import onnx
from onnx import TensorProto, numpy_helper

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))


def to_fp32(model):
    """The model with `fp16.py`'s float16 initialisers and their Casts
    replaced by the float32 initialisers they stand for."""
    graph = model.graph
    halves = {i.name: i for i in graph.initializer if i.data_type == TensorProto.FLOAT16}
    casts = [n for n in graph.node if n.op_type == "Cast" and len(n.input) == 1 and n.input[0] in halves]
    if not casts:
        return model
    restored = {}
    for cast in casts:
        values = numpy_helper.to_array(halves[cast.input[0]]).astype(np.float32)
        restored[cast.output[0]] = numpy_helper.from_array(values, cast.output[0])
    kept = [i for i in graph.initializer if i.name not in halves] + list(restored.values())
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = [n for n in graph.node if n not in casts]
    del graph.node[:]
    graph.node.extend(nodes)
    onnx.checker.check_model(model)
    return model


def float_convs(model, keep):
    """Names of the Conv nodes `--keep-float` leaves in float."""
    if keep == "none":
        return []
    graph = model.graph
    outputs = {o.name for o in graph.output}
    inputs = {i.name for i in graph.input} - {t.name for t in graph.initializer}
    convs = [n for n in graph.node if n.op_type == "Conv"]
    names = [n.name for n in convs if set(n.output) & outputs]
    if keep == "ends":
        names += [n.name for n in convs if set(n.input) & inputs]
    if not names:
        raise SystemExit("no convolution writes a graph output or reads its input")
    return names


class Frames:
    """Calibration inputs: one frame a call, as `data.Frames` makes it."""

    def __init__(self, root, split, channels, count, input_name):
        from data import Frames as Loaded

        self.frames = Loaded(root, split, channels, limit=count)
        self.input_name = input_name
        self.next = 0

    def get_next(self):
        if self.next >= len(self.frames):
            return None
        tensor, _ = self.frames.sample(self.next)
        self.next += 1
        return {self.input_name: tensor.numpy()[None]}

    def rewind(self):
        self.next = 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=pathlib.Path)
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--calibration", type=pathlib.Path, required=True)
    parser.add_argument("--split", default="train")
    parser.add_argument("--count", type=int, default=64)
    parser.add_argument("--keep-float", choices=["none", "heads", "ends"], default="none")
    parser.add_argument("--method", choices=["minmax", "percentile"], default="minmax")
    args = parser.parse_args()

    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static

    method = {"minmax": CalibrationMethod.MinMax, "percentile": CalibrationMethod.Percentile}[args.method]
    model = to_fp32(onnx.load(str(args.source)))
    props = {p.key: p.value for p in model.metadata_props}
    (image,) = [i for i in model.graph.input if i.name not in {t.name for t in model.graph.initializer}]
    channels = image.type.tensor_type.shape.dim[1].dim_value
    reader = Frames(args.calibration, args.split, channels, args.count, image.name)
    if len(reader.frames) < args.count:
        raise SystemExit(f"{args.calibration}: {len(reader.frames)} frames in split {args.split}, "
                         f"{args.count} asked for")
    with tempfile.TemporaryDirectory() as scratch:
        float_model = pathlib.Path(scratch) / "float.onnx"
        quantised = pathlib.Path(scratch) / "int8.onnx"
        onnx.save(model, str(float_model))
        quantize_static(str(float_model), str(quantised), reader, quant_format=QuantFormat.QDQ,
                        per_channel=True, activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QInt8, calibrate_method=method,
                        nodes_to_exclude=float_convs(model, args.keep_float))
        result = onnx.load(str(quantised))
    props["pitchvision.weights"] = "int8-qdq"
    props["pitchvision.quantised_with"] = (f"{args.calibration.name}/{args.split}, {args.count} frames, "
                                           f"float convolutions: {args.keep_float}, ranges: {args.method}")
    onnx.helper.set_model_props(result, props)
    onnx.checker.check_model(result)
    onnx.save(result, str(args.out))
    print(f"{args.out}: {args.out.stat().st_size / 1e6:.1f} MB (from {args.source.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
