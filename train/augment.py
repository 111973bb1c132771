"""The paper's augmentations, applied to RGB, S and boxes together.

One random affine per sample: translation +-10 % of the size, rotation +-5 deg,
shear +-2 deg, scale +-10 %, and a horizontal flip with probability 1/2; then
HSV saturation and value gains in [0.5, 1.5] on the RGB channels only.

S stays consistent with the image:
- the same warp moves S with the pixels (cv2.warpAffine, bilinear);
- S is in pixels per metre, so a warp with Jacobian A multiplies it by
  sqrt(|det A|): zooming by k multiplies S by k; rotation, flip and
  translation leave the values alone (shear: cos(shear), nearly 1);
- pixels the warp brings in from outside the frame get S = 0, the value the
  core writes where there is no ground (above the horizon);
- HSV changes never touch S.
Boxes: the four corners are warped and the axis-aligned hull kept, clipped to
the frame; boxes left with under 2 px or under 20 % of their warped area are
dropped.
"""
import math

import cv2
import numpy as np


def random_affine(rng, width, height, translate=0.1, degrees=5.0, shear=2.0, scale=0.1, flip=0.5):
    """A 2x3 matrix mapping source to destination pixels, and its flip flag."""
    angle = math.radians(rng.uniform(-degrees, degrees))
    zoom = rng.uniform(1 - scale, 1 + scale)
    shear_x = math.tan(math.radians(rng.uniform(-shear, shear)))
    shear_y = math.tan(math.radians(rng.uniform(-shear, shear)))
    flipped = rng.random() < flip
    centre = np.array([[1, 0, -width / 2], [0, 1, -height / 2], [0, 0, 1]], dtype=np.float64)
    rotate = np.array(
        [[zoom * math.cos(angle), -zoom * math.sin(angle), 0], [zoom * math.sin(angle), zoom * math.cos(angle), 0], [0, 0, 1]]
    )
    shear_m = np.array([[1, shear_x, 0], [shear_y, 1, 0], [0, 0, 1]])
    mirror = np.diag([-1.0 if flipped else 1.0, 1.0, 1.0])
    back = np.array(
        [
            [1, 0, width / 2 + rng.uniform(-translate, translate) * width],
            [0, 1, height / 2 + rng.uniform(-translate, translate) * height],
            [0, 0, 1],
        ]
    )
    matrix = back @ mirror @ shear_m @ rotate @ centre
    return matrix[:2], flipped


def warp(rgb, s, boxes, matrix):
    """Applies a 2x3 affine to RGB (uint8 HxWx3), S (float32 HxW or None) and
    boxes (N x [class, x0, y0, x1, y1] in pixels). The matrix is in edge
    coordinates (the frame spans 0..W, as the boxes do); OpenCV's warp works
    on pixel centres, so it gets the matrix shifted by half a pixel."""
    height, width = rgb.shape[:2]
    centres = matrix.copy()
    centres[:, 2] += matrix[:, :2] @ [0.5, 0.5] - 0.5
    rgb = cv2.warpAffine(rgb, centres, (width, height), flags=cv2.INTER_LINEAR, borderValue=(114, 114, 114))
    if s is not None:
        factor = math.sqrt(abs(np.linalg.det(matrix[:, :2])))
        s = cv2.warpAffine(s, centres, (width, height), flags=cv2.INTER_LINEAR, borderValue=0.0) * factor
    if len(boxes):
        corners = np.stack(
            [boxes[:, [1, 2]], boxes[:, [3, 2]], boxes[:, [1, 4]], boxes[:, [3, 4]]], axis=1
        )  # N x 4 x 2
        ones = np.ones(corners.shape[:2] + (1,))
        moved = np.concatenate([corners, ones], axis=2) @ matrix.T
        x0, y0 = moved[..., 0].min(1), moved[..., 1].min(1)
        x1, y1 = moved[..., 0].max(1), moved[..., 1].max(1)
        area = (x1 - x0) * (y1 - y0)
        x0, x1 = x0.clip(0, width), x1.clip(0, width)
        y0, y1 = y0.clip(0, height), y1.clip(0, height)
        keep = ((x1 - x0) > 2) & ((y1 - y0) > 2) & ((x1 - x0) * (y1 - y0) > 0.2 * area)
        boxes = np.stack([boxes[:, 0], x0, y0, x1, y1], axis=1)[keep]
    return rgb, s, boxes


def hsv_gains(rng, rgb, saturation=0.5, value=0.5):
    """Multiplies saturation and value by gains in [1 - x, 1 + x] (RGB only)."""
    gain_s = rng.uniform(1 - saturation, 1 + saturation)
    gain_v = rng.uniform(1 - value, 1 + value)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).astype(np.float32)
    hsv[..., 1] = np.clip(hsv[..., 1] * gain_s, 0, 255)
    hsv[..., 2] = np.clip(hsv[..., 2] * gain_v, 0, 255)
    return cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB)


def augment(rng, rgb, s, boxes):
    height, width = rgb.shape[:2]
    matrix, _ = random_affine(rng, width, height)
    rgb, s, boxes = warp(rgb, s, boxes, matrix)
    return hsv_gains(rng, rgb), s, boxes
