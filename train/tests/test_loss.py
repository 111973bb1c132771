"""Ignored regions in the loss (class -1 boxes, `dataset inputs --ignore`):
the objectness of the cells whose centre they hold gets no gradient, unless
a positive sits there, and nothing else changes."""
import pathlib
import sys

import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "train"))
from loss import yolo_loss  # noqa: E402

ANCHORS = torch.tensor([[10, 14], [23, 27], [37, 58], [81, 82], [135, 169], [344, 319]], dtype=torch.float32)


def objectness_gradients(targets):
    generator = torch.Generator().manual_seed(4)
    outputs = [torch.randn(1, 24, 10, 13, generator=generator).requires_grad_(),
               torch.randn(1, 24, 20, 26, generator=generator).requires_grad_()]
    loss, _ = yolo_loss(outputs, targets, ANCHORS)
    loss.backward()
    # [anchor][x, y, w, h, objectness, classes] -> objectness, 3 x gh x gw.
    return loss, [o.grad.view(3, 8, *o.shape[2:])[:, 4] for o in outputs]


def test_an_ignored_region_silences_the_objectness_of_its_cells_only():
    ball = [0, 0, 300, 200, 316, 216]
    plain_loss, plain = objectness_gradients(torch.tensor([ball], dtype=torch.float32))
    # A person beside the field: x 40..120, y 60..300 px.
    region = [0, -1, 40, 60, 120, 300]
    loss, ignored = objectness_gradients(torch.tensor([ball, region], dtype=torch.float32))
    assert loss < plain_loss
    for stride, grad, grad_plain in zip((32, 16), ignored, plain):
        cy = (torch.arange(grad.shape[1]) + 0.5) * stride
        cx = (torch.arange(grad.shape[2]) + 0.5) * stride
        inside = ((cy >= 60) & (cy < 300))[:, None] & ((cx >= 40) & (cx < 120))[None, :]
        assert inside.any()
        assert (grad[:, inside] == 0).all()
        assert (grad_plain[:, inside] != 0).all()
        assert torch.equal(grad[:, ~inside], grad_plain[:, ~inside])


def test_a_positive_inside_a_region_keeps_its_objectness():
    ball = [0, 0, 60, 100, 76, 116]
    region = [0, -1, 40, 60, 120, 300]
    _, grads = objectness_gradients(torch.tensor([ball, region], dtype=torch.float32))
    # The ball's centre (68, 108) is in stride-16 cell (4, 6); its best
    # anchor, 10x14 or 23x27, is owned by that head.
    assert (grads[1][:, 6, 4] != 0).any()
