"""The training loss, with YOLOv3's box decoding (the Rust detector's):
x = (sigmoid(tx) + gx) * stride, w = anchor_w * exp(tw), objectness and
classes through sigmoids.

Assignment: a ground-truth box is a positive for every anchor whose
width and height are both within a factor of 4 of its own (and always for its
best anchor by IoU), in the cell holding its centre, on the head that owns
the anchor. Terms: 1 - GIoU for positives' boxes (localisation, which the
strict-IoU mAP measures); objectness BCE over all cells, with the target the
positive's GIoU clipped at 0 (so the score ranks boxes by how well they fit);
class BCE for positives. Weights: box 0.05, objectness 1.0 (stride 16) and
0.4 (stride 32), class 0.02.
"""
import torch
import torch.nn.functional as F

BOX, OBJECT, CLASS = 0.05, (0.4, 1.0), 0.02  # objectness per head: (stride 32, stride 16)


def giou(a, b):
    """GIoU of boxes given as x0, y0, x1, y1 (N x 4 each)."""
    inter_w = (torch.min(a[:, 2], b[:, 2]) - torch.max(a[:, 0], b[:, 0])).clamp(min=0)
    inter_h = (torch.min(a[:, 3], b[:, 3]) - torch.max(a[:, 1], b[:, 1])).clamp(min=0)
    inter = inter_w * inter_h
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a + area_b - inter + 1e-9
    hull = (torch.max(a[:, 2], b[:, 2]) - torch.min(a[:, 0], b[:, 0])) * (
        torch.max(a[:, 3], b[:, 3]) - torch.min(a[:, 1], b[:, 1])
    ) + 1e-9
    iou = inter / union
    return iou - (hull - union) / hull


def yolo_loss(outputs, targets, anchors, strides=(32, 16), classes=3):
    """outputs: (head32, head16) raw logits; targets: M x [batch, class, x0, y0, x1, y1] px;
    anchors: 6 x 2 tensor sorted by area (the head at stride 32 owns 3..5).
    Returns (the batch's loss, its terms for the log)."""
    terms = loss_terms(outputs, targets, anchors, strides, classes)
    return combine(terms, outputs[0].shape[0], terms[3], 1)


def combine(terms, batch, positives, shards):
    """The loss of one of `shards` equal shards of a batch of `batch`
    images that holds `positives` positives in all, such that the mean of
    the shards' losses (what data-parallel training differentiates) is the
    whole batch's loss; with one shard, the batch's own. Returns (loss,
    the shard's terms for the log)."""
    loss_box, loss_obj, loss_cls, _ = terms
    positives = max(positives, 1)
    total = batch * (shards * BOX * loss_box / positives + loss_obj + shards * CLASS * loss_cls / positives)
    parts = {"box": float(loss_box.detach() / positives), "obj": float(loss_obj.detach()), "cls": float(loss_cls.detach() / positives)}
    return total, parts


def ignored_cells(regions, batch, gh, gw, stride, device):
    """Objectness weights (batch x 3 x gh x gw): 0 in the cells whose centre
    lies inside one of the image's `regions` (rows [image, -1, x0, y0, x1,
    y1] px), 1 elsewhere."""
    weight = torch.ones(batch, 3, gh, gw, device=device)
    cx = (torch.arange(gw, device=device) + 0.5) * stride
    cy = (torch.arange(gh, device=device) + 0.5) * stride
    for image, _, x0, y0, x1, y1 in regions.tolist():
        inside = ((cy >= y0) & (cy < y1))[:, None] & ((cx >= x0) & (cx < x1))[None, :]
        weight[int(image), :, inside] = 0.0
    return weight


def loss_terms(outputs, targets, anchors, strides=(32, 16), classes=3):
    """(box 1 - GIoU summed over positives, weighted objectness BCE as a
    mean over cells, class BCE summed over positives, the positives)."""
    device = outputs[0].device
    # Ignored regions (class -1: people beside the field, whole goals):
    # no objectness loss in the cells whose centre they hold, unless a
    # positive is there; nothing else.
    regions = targets[targets[:, 1] < 0]
    targets = targets[targets[:, 1] >= 0]
    head_anchors = (anchors[3:6], anchors[0:3])
    gt_wh = targets[:, 4:6] - targets[:, 2:4]
    gt_centre = (targets[:, 2:4] + targets[:, 4:6]) / 2
    # Best anchor over all six, by IoU of (w, h).
    inter = torch.min(gt_wh[:, None], anchors[None]).prod(2)
    wh_iou = inter / (gt_wh.prod(1)[:, None] + anchors.prod(1)[None] - inter)
    best = wh_iou.argmax(1)
    loss_box = torch.zeros((), device=device)
    loss_obj = torch.zeros((), device=device)
    loss_cls = torch.zeros((), device=device)
    positives = 0
    for h, (output, stride, owned) in enumerate(zip(outputs, strides, head_anchors)):
        b, _, gh, gw = output.shape
        pred = output.view(b, 3, 5 + classes, gh, gw).permute(0, 1, 3, 4, 2)
        obj_target = torch.zeros(pred.shape[:4], device=device)
        weight = ignored_cells(regions, b, gh, gw, stride, device) if len(regions) else None
        if len(targets):
            ratio = gt_wh[:, None] / owned[None]  # M x 3 x 2
            fits = torch.max(ratio, 1 / ratio).max(2).values < 4.0
            fits |= best[:, None] == torch.arange(3, device=device)[None] + (3 if h == 0 else 0)
            gt_index, anchor_index = fits.nonzero(as_tuple=True)
            if len(gt_index):
                t = targets[gt_index]
                gx = (gt_centre[gt_index, 0] / stride).long().clamp(0, gw - 1)
                gy = (gt_centre[gt_index, 1] / stride).long().clamp(0, gh - 1)
                bi = t[:, 0].long()
                p = pred[bi, anchor_index, gy, gx]
                cx = (torch.sigmoid(p[:, 0]) + gx) * stride
                cy = (torch.sigmoid(p[:, 1]) + gy) * stride
                w = owned[anchor_index, 0] * torch.exp(p[:, 2].clamp(max=4.0))
                hgt = owned[anchor_index, 1] * torch.exp(p[:, 3].clamp(max=4.0))
                boxes = torch.stack([cx - w / 2, cy - hgt / 2, cx + w / 2, cy + hgt / 2], 1)
                g = giou(boxes, t[:, 2:6])
                loss_box = loss_box + (1 - g).sum()
                obj_target[bi, anchor_index, gy, gx] = g.detach().clamp(min=0)
                if weight is not None:
                    weight[bi, anchor_index, gy, gx] = 1.0
                one_hot = F.one_hot(t[:, 1].long(), classes).float()
                loss_cls = loss_cls + F.binary_cross_entropy_with_logits(p[:, 5:], one_hot, reduction="sum")
                positives += len(gt_index)
        loss_obj = loss_obj + OBJECT[h] * F.binary_cross_entropy_with_logits(pred[..., 4], obj_target, weight=weight)
    return loss_box, loss_obj, loss_cls, positives
