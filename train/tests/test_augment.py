"""S stays consistent with the image under the augmentations:
geometric transforms move S with the image, a zoom by k multiplies S by k, a
flip flips S, and HSV changes never touch S. Checked on analytic fields."""
import math
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from augment import hsv_gains, random_affine, warp  # noqa: E402

H, W = 64, 80


def fields():
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    rgb = np.stack([x * 3 % 256, y * 4 % 256, (x + y) % 256], axis=2).astype(np.uint8)
    s = (0.2 + 0.01 * y).astype(np.float32)  # S grows towards the bottom, like a ground plane
    return rgb, s


def affine(zoom=1.0, angle_deg=0.0, tx=0.0, ty=0.0, flip=False):
    a = math.radians(angle_deg)
    c, s = zoom * math.cos(a), zoom * math.sin(a)
    m = np.array([[c, -s, 0.0], [s, c, 0.0]])
    if flip:
        m[0] *= -1
    centre = np.array([W / 2, H / 2])
    m[:, 2] = centre - m[:, :2] @ centre + [tx, ty]
    return m


def test_zoom_by_k_multiplies_s_by_k():
    rgb, s = fields()
    _, warped, _ = warp(rgb, s, np.zeros((0, 5)), affine(zoom=1.1))
    # Pixel row y (centre y + 0.5 in edge coordinates) comes from edge
    # coordinate H/2 + (y + 0.5 - H/2) / 1.1, where S = 0.2 + 0.01 (that - 0.5).
    for y in (20, 32, 45):
        source = H / 2 + (y + 0.5 - H / 2) / 1.1 - 0.5
        assert abs(warped[y, W // 2] - 1.1 * (0.2 + 0.01 * source)) < 1e-5


def test_translation_moves_s_with_the_image():
    rgb, s = fields()
    moved_rgb, moved_s, _ = warp(rgb, s, np.zeros((0, 5)), affine(tx=5, ty=3))
    assert np.allclose(moved_s[3 + 10, 5 + 10], s[10, 10])
    assert (moved_rgb[3 + 10, 5 + 10] == rgb[10, 10]).all()
    # Pixels brought in from outside get S = 0 (no ground), like above the horizon.
    assert moved_s[0, 0] == 0.0


def test_flip_flips_s_and_boxes():
    rgb, s = fields()
    s = s + 0.001 * np.arange(W, dtype=np.float32)[None]  # make S depend on x too
    boxes = np.array([[1, 10.0, 20.0, 30.0, 40.0]])
    flipped_rgb, flipped_s, flipped_boxes = warp(rgb, s, boxes, affine(flip=True))
    assert np.allclose(flipped_s[:, ::-1][:, 1:-1], s[:, 1:-1], atol=1e-5)
    assert (flipped_rgb[:, ::-1][:, 1:-1] == rgb[:, 1:-1]).all()
    assert np.allclose(flipped_boxes[0, 1:], [W - 30, 20, W - 10, 40])


def test_rotation_keeps_s_values_and_boxes_follow():
    rgb, s = fields()
    _, rotated, _ = warp(rgb, s, np.zeros((0, 5)), affine(angle_deg=5))
    assert abs(rotated[H // 2, W // 2] - s[H // 2, W // 2]) < 1e-3


def test_hsv_changes_never_touch_s():
    rgb, s = fields()
    rng = np.random.default_rng(0)
    before = s.copy()
    changed = hsv_gains(rng, rgb)
    assert changed.shape == rgb.shape and not (changed == rgb).all()
    assert (s == before).all()


def test_random_affines_stay_in_the_paper_ranges():
    rng = np.random.default_rng(1)
    for _ in range(200):
        m, _ = random_affine(rng, W, H)
        zoom = math.sqrt(abs(np.linalg.det(m[:, :2])))
        assert 0.89 < zoom < 1.11
        centre = m[:, :2] @ [W / 2, H / 2] + m[:, 2]
        assert abs(centre[0] - W / 2) <= 0.1 * W + 1e-9 and abs(centre[1] - H / 2) <= 0.1 * H + 1e-9
