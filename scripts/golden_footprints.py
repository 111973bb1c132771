#!/usr/bin/env python3
"""How far each golden's obstacle points lie from the true footprints.

Every rendered fixture frame's sidecar (fixtures/frames/*.json) holds the
exact footprint rectangle of each obstacle in the robot frame. For each
golden (fixtures/golden/*.obstacles.json) that differs between a git
revision and the working tree, this prints, for both versions, the points
that are not flagged as shadows and lie within 0.3 m of a footprint: their
count, the median distance to the nearest footprint's boundary, the share
within 2 cm, and per footprint the nearest point's signed distance to it
(negative: inside, positive: in front of or beside it).

    scripts/golden_footprints.py [REVISION]   # default HEAD

It explains a golden change with the ground truth the renderer knows, not
with the code that produced the golden.
"""

import json
import math
import pathlib
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "fixtures" / "golden"
FRAMES = ROOT / "fixtures" / "frames"
NEAR_M = 0.3


def signed_distance(footprint, x, y):
    """Distance from (x, y) to the rectangle's boundary, negative inside."""
    dx = max(footprint["x_min_m"] - x, x - footprint["x_max_m"])
    dy = max(footprint["y_min_m"] - y, y - footprint["y_max_m"])
    if dx <= 0 and dy <= 0:
        return max(dx, dy)
    return math.hypot(max(dx, 0.0), max(dy, 0.0))


def summary(golden, footprints):
    errors = []
    nearest = {}
    for point in golden["points"]:
        if point["shadow"]:
            continue
        best = min(
            (signed_distance(f, point["x_m"], point["y_m"]), i)
            for i, f in enumerate(footprints)
        )
        if abs(best[0]) > NEAR_M:
            continue
        errors.append(abs(best[0]))
        # The point nearest the robot on this footprint.
        held = nearest.get(best[1])
        if held is None or point["distance_m"] < held[0]:
            nearest[best[1]] = (point["distance_m"], best[0])
    if not errors:
        return "no point near a footprint"
    within = sum(e <= 0.02 for e in errors) / len(errors)
    parts = [
        f"{len(errors)} points, median {1000 * statistics.median(errors):.1f} mm, "
        f"{100 * within:.0f} % within 2 cm"
    ]
    for index in sorted(nearest):
        kind = footprints[index]["kind"]
        distance, signed = nearest[index]
        parts.append(f"{kind} {index}: nearest {distance:.3f} m at {100 * signed:+.1f} cm")
    return "; ".join(parts)


def main():
    revision = sys.argv[1] if len(sys.argv) > 1 else "HEAD"
    for path in sorted(GOLDEN.glob("*.obstacles.json")):
        name = path.name.removesuffix(".obstacles.json")
        relative = path.relative_to(ROOT)
        try:
            old_text = subprocess.run(
                ["git", "show", f"{revision}:{relative}"],
                cwd=ROOT,
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        except subprocess.CalledProcessError:
            old_text = None
        new_text = path.read_text()
        if old_text is not None and json.loads(old_text) == json.loads(new_text):
            continue
        sidecar = json.loads((FRAMES / f"{name}.json").read_text())
        footprints = sidecar.get("obstacle_footprints") or []
        print(name)
        if old_text is not None:
            print(f"  {revision}: {summary(json.loads(old_text), footprints)}")
        print(f"  now: {summary(json.loads(new_text), footprints)}")


if __name__ == "__main__":
    main()
