"""Anchors by k-means on the training boxes' (width, height), with
1 - IoU as the distance (YOLOv2's choice: large boxes do not dominate),
seeded deterministically; 6 anchors sorted by area: the three largest go to
the stride-32 head, the three smallest to the stride-16 head."""
import numpy as np


def wh_iou(wh, anchors):
    inter = np.minimum(wh[:, None, 0], anchors[None, :, 0]) * np.minimum(wh[:, None, 1], anchors[None, :, 1])
    return inter / (wh[:, None, 0] * wh[:, None, 1] + anchors[None, :, 0] * anchors[None, :, 1] - inter)


def kmeans_anchors(wh, k=6, seed=0, iterations=300):
    wh = wh[(wh[:, 0] > 1) & (wh[:, 1] > 1)]
    rng = np.random.default_rng(seed)
    anchors = wh[rng.choice(len(wh), k, replace=False)].astype(np.float64)
    for _ in range(iterations):
        nearest = wh_iou(wh, anchors).argmax(1)
        updated = np.array([np.median(wh[nearest == j], axis=0) if (nearest == j).any() else anchors[j] for j in range(k)])
        if np.allclose(updated, anchors):
            break
        anchors = updated
    anchors = anchors[np.argsort(anchors.prod(1))]
    mean_iou = wh_iou(wh, anchors).max(1).mean()
    return anchors, mean_iou
