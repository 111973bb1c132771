"""What the training scripts and the studies share: the repository's paths,
a runner for the `pitchvision` binary, box IoU, and the real frames the
studies score on.

A study under train/studies/ imports it after putting train/ on its path:

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from common import ROOT, iou
"""
import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BINARY = ROOT / "target" / "release" / "pitchvision"
MODELS = ROOT / "fixtures" / "models"
# A real SPL frame that may be read but not copied here (../shared/real).
ROME = ROOT.parent / "shared/real/spl_rome_bottom_ball.png"
HULKS_BOXES = ROOT / "fixtures/real/hulks/boxes.coco.json"


def run(*args, **kwargs):
    """Runs a command from the repository's root, arguments as strings;
    an error if it fails."""
    return subprocess.run([str(a) for a in args], check=True, cwd=ROOT, **kwargs)


def iou(a, b):
    """IoU of two [x, y, w, h] boxes (0 when both are empty)."""
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(w, 0.0) * max(h, 0.0)
    union = max(a[2], 0) * max(a[3], 0) + max(b[2], 0) * max(b[3], 0) - inter
    return inter / union if union > 0 else 0.0


def evaluate(binary, model, extra):
    """`pitchvision eval --json` of a model, parsed."""
    out = run(binary, "eval", "--model", model, "--json", "--threads", "2", *extra,
              capture_output=True, text=True).stdout
    return json.loads(out)


def ap(report, iou_threshold, name):
    """darknet AP of class `name` (mAP when None) at one IoU threshold of an
    `eval --json` report."""
    at = next(a for a in report["darknet"] if abs(a["iou"] - iou_threshold) < 1e-9)
    if name is None:
        return at["map"]
    return dict(at["per_class"]).get(name, float("nan"))


def rome_detections(binary, model):
    """`pitchvision detect --json` of a model at 0.25 on the real Rome SPL
    frame (no labels: a ball about 80 px wide in the lower half), as text,
    or None without the frame."""
    if not ROME.exists():
        return None
    return run(binary, "detect", "--model", model, "--camera", "fixtures/cameras/nao_640x480.yaml",
               "--pose", "fixtures/poses/looking_down.json", "--threads", "2", "--json", ROME,
               capture_output=True, text=True).stdout


def describe(detect_json):
    """'ball 0.38, robot 0.25' of `detect --json` text ('nothing' when empty)."""
    found = json.loads(detect_json)["detections"]
    return ", ".join(f"{d['class']} {d['score']:.2f}" for d in found) or "nothing"


def real_truths():
    """'N balls, M robots; the K whole goals' of the HULKs boxes."""
    coco = json.loads(HULKS_BOXES.read_text())
    names = {c["id"]: c["name"] for c in coco["categories"]}
    count = {name: sum(names[a["category_id"]] == name for a in coco["annotations"])
             for name in ("ball", "robot", "goal")}
    return f"{count['ball']} balls, {count['robot']} robots; the {count['goal']} whole goals"
