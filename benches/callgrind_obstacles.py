#!/usr/bin/env python3
"""Instructions per pixel of each obstacle stage, counted by callgrind.

    python3 benches/callgrind_obstacles.py [FRAME SIDECAR] [--no-lut] [--config DETECTOR.toml] [--threads N]

Runs `pitchvision bench --iterations 1` (a warm-up frame and one timed frame;
the green filter is the tools' default, the field model, unless `--config`
says `mode = "fixed"`)
under `valgrind --tool=callgrind`, takes the inclusive count of each stage's
function and divides it by the two frames and the frame's pixels. Unlike
timings, the counts are the same on every run of the same binary, so they
compare builds on a noisy machine. The total is the sum of the stages (the
compiler inlines the pipeline into its caller, so no single function holds
it; the start-up work, lookup and ray tables, is not part of it). A stage
whose function has no frame of its own in the profile (inlined) fails the
run instead of reading 0.
"""
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
argv = sys.argv[1:]
CONFIG = []
for option in ("--config", "--threads"):
    if option in argv:
        at = argv.index(option)
        CONFIG += [option, argv[at + 1]]
        del argv[at:at + 2]
args = [a for a in argv if a != "--no-lut"]
NO_LUT = "--no-lut" in argv
FRAME, SIDECAR = (args[0], args[1]) if len(args) >= 2 else (
    "fixtures/frames/robots_near_1440x1088.png",
    "fixtures/frames/robots_near_1440x1088.json",
)
STAGES = {
    # The field model (the default `[green] mode = "auto"`): sampling,
    # seed, regions and colours; then the one pass that filters with the
    # seed's test and the model (the green filter of auto mode).
    # A method reads `Type::method` or, in an impl block of another module
    # than the type's, `<impl crate::path::Type>::method`.
    "field model samples": ["FieldModelParts::sample_frame", "FieldModelParts>::sample_frame"],
    "field model build": ["FieldModelParts::build", "FieldModelParts>::build"],
    "field model filter": ["FieldModel::filter", "FieldModel>::filter",
                           "FieldModel::filter_with_table", "FieldModel>::filter_with_table"],
    "green filter": ["obstacle::stages::colour::green_mask"],
    "opening": ["obstacle::stages::opening::open"],
    "distance transform": ["obstacle::stages::distance::distance_transform"],
    "scale grid": ["scale_map::grid::ScaleGrid<_>::compute"],
    "line removal spans": ["ScaleGrid<_>>::visit_line_width_rows"],
    # With --threads above 1 the strips remove the lines of their rows
    # (counted in "pixel stages in strips"); the rows above the band here.
    "line removal above the band": ["obstacle::drivers::pass::lines_above_band"],
    "clusters": ["obstacle::stages::clusters::label_clusters"],
    "boundary scan": ["obstacle::stages::points::scan_boundaries"],
    "objects": ["obstacle::stages::objects::find_objects"],
    # With --threads above 1: the green filter, opening, distance
    # transform and line removal of every strip, summed over the threads.
    "pixel stages in strips": ["obstacle::drivers::strips::strip_pixel_stages::{{closure}}"],
}
PIXEL_STAGES = ("green filter", "opening", "distance transform", "line removal spans")
# Counted only with --threads above 1.
SERIAL_ONLY = ("pixel stages in strips", "line removal above the band")

subprocess.run(["cargo", "build", "--release", "-q"], cwd=ROOT, check=True)
binary = ROOT / "target/release/pitchvision"
width, height = (int(v) for v in re.search(r"_(\d+)x(\d+)\.", FRAME).groups())
with tempfile.TemporaryDirectory() as tmp:
    out = f"{tmp}/callgrind.out"
    command = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(binary), "bench",
               FRAME, "--camera", SIDECAR, "--pose", SIDECAR, "--iterations", "1"] + CONFIG
    subprocess.run(command + (["--no-lut"] if NO_LUT else []), cwd=ROOT, check=True, capture_output=True)
    report = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", out], check=True,
                            capture_output=True, text=True).stdout
# Lines read "  12,345 (1.23%)  path/file.rs:crate::module::function [binary]"; a
# method of an impl block reads "crate::module::<impl crate::Type<_>>::method".
counts = {}
for line in report.splitlines():
    m = re.match(r"\s*([\d,]+) \(\s*[\d.]+%\)\s+\S+?:(.+?)(?: \[.*\])?$", line)
    if not m:
        continue
    value, function = int(m.group(1).replace(",", "")), m.group(2)
    for stage, names in STAGES.items():
        if any(function.endswith(name + suffix) for name in names for suffix in ("", "_lut", "_hs")):
            counts[stage] = max(counts.get(stage, 0), value)
pixels = 2 * width * height
print(f"{FRAME}: {width}x{height}, {'HSV direct' if NO_LUT else 'lookup tables'} {' '.join(CONFIG)}, "
      "instructions per pixel")
total = 0.0
in_strips = counts.get("pixel stages in strips", 0) > 0
for stage in STAGES:
    if in_strips and stage in PIXEL_STAGES or not in_strips and stage in SERIAL_ONLY:
        continue
    per_pixel = counts.get(stage, 0) / pixels
    total += per_pixel
    print(f"  {stage:20} {per_pixel:6.1f}")
print(f"  {'total (sum)':20} {total:6.1f}")
# A stage the compiler inlined into its caller has no frame of its own and
# would read 0, leaving the sum short without a word: refuse the figure.
required = ["scale grid", "clusters", "boundary scan"]
required += list(SERIAL_ONLY) if in_strips else list(PIXEL_STAGES)
if counts.get("field model filter", 0) > 0 and "green filter" in required:
    # The field model's one pass holds the green filter.
    required.remove("green filter")
missing = [stage for stage in required if counts.get(stage, 0) == 0]
if missing:
    sys.exit(f"no profile frame for {', '.join(missing)} (inlined?): the total above is short; "
             "mark the stage's function #[inline(never)] or add the function it was inlined into")
