"""The helpers the training scripts and studies share (train/common.py)."""
import math
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from common import ROOT, ap, describe, iou  # noqa: E402


def test_iou_of_boxes_with_known_overlap():
    assert iou([0, 0, 2, 2], [0, 0, 2, 2]) == 1.0
    # Half of one box over a box of the same size: 2 / (4 + 4 - 2).
    assert math.isclose(iou([0, 0, 2, 2], [1, 0, 2, 2]), 1 / 3)
    assert iou([0, 0, 1, 1], [5, 5, 1, 1]) == 0.0
    # Touching edges share no area; empty boxes give 0, not a division by zero.
    assert iou([0, 0, 1, 1], [1, 0, 1, 1]) == 0.0
    assert iou([0, 0, 0, 0], [0, 0, 0, 0]) == 0.0


def test_ap_reads_the_darknet_table_of_an_eval_report():
    report = {"darknet": [
        {"iou": 0.5, "map": 0.6, "per_class": [["ball", 0.8], ["robot", 0.4]]},
        {"iou": 0.7, "map": 0.3, "per_class": [["ball", 0.5], ["robot", 0.1]]},
    ]}
    assert ap(report, 0.5, None) == 0.6
    assert ap(report, 0.7, "robot") == 0.1
    assert math.isnan(ap(report, 0.5, "goal_post"))


def test_describe_names_each_detection_with_its_score():
    text = '{"detections": [{"class": "ball", "score": 0.384}, {"class": "robot", "score": 0.25}]}'
    assert describe(text) == "ball 0.38, robot 0.25"
    assert describe('{"detections": []}') == "nothing"


def test_root_is_the_repository():
    assert (ROOT / "Cargo.toml").is_file() and (ROOT / "train" / "common.py").is_file()
