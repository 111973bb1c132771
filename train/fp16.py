#!/usr/bin/env python3
"""Halves an exported model's size: its float32 weights stored as float16
initialisers, each behind a Cast back to float32, so the network still
computes in float32 and the detector's contract (float32 input and heads,
the pitchvision metadata) is unchanged.

    python3 train/fp16.py model.onnx model.fp16.onnx

Only the rounding of each weight to float16 (about 3 significant digits)
changes what the network computes; `tests/test_darknet.py` holds the COCO
model's detections through it, and docs/training.md gives the mAP of the
shipped models before and after.
"""
import argparse
import pathlib

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

# Tensors this small (biases, batch-norm vectors folded or not) stay float32.
MIN_ELEMENTS = 64


def to_fp16(model):
    """The model with its large float32 initialisers stored as float16."""
    graph = model.graph
    inputs = {i.name for i in graph.input}
    kept, casts = [], []
    for init in graph.initializer:
        values = numpy_helper.to_array(init)
        if init.data_type != TensorProto.FLOAT or values.size < MIN_ELEMENTS or init.name in inputs:
            kept.append(init)
            continue
        if not np.isfinite(values).all() or np.abs(values).max() > np.finfo(np.float16).max:
            raise ValueError(f"initialiser {init.name}: values float16 cannot hold")
        half = numpy_helper.from_array(values.astype(np.float16), init.name + "__fp16")
        kept.append(half)
        casts.append(helper.make_node("Cast", [half.name], [init.name], to=TensorProto.FLOAT,
                                      name=init.name + "__cast"))
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = casts + list(graph.node)
    del graph.node[:]
    graph.node.extend(nodes)
    props = {p.key: p.value for p in model.metadata_props}
    props["pitchvision.weights"] = "float16"
    onnx.helper.set_model_props(model, props)
    onnx.checker.check_model(model)
    return model


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=pathlib.Path)
    parser.add_argument("out", type=pathlib.Path)
    args = parser.parse_args()
    model = to_fp16(onnx.load(str(args.source)))
    onnx.save(model, str(args.out))
    print(f"{args.out}: {args.out.stat().st_size / 1e6:.1f} MB (from {args.source.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
