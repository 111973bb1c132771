# The two commands of the README: `make demo` and `make test`.
.PHONY: demo test test-rust robot train train-run setup bench accuracy fixtures fuzz

CAMERA ?= fixtures/cameras/blackfly_wide.yaml
POSE ?= fixtures/poses/walking.json
MODEL ?= fixtures/models/yolov3_tiny_rgbs.onnx

setup:
	scripts/setup

# The main job on bundled data: `pitchvision run` replays every fixture frame
# (camera and pose from each frame's sidecar) through the obstacle detector
# and the trained RGB-S detector: JSON lines, overlays and a summary in
# out/run/; then the S and L maps of the Blackfly camera in out/.
demo: setup
	mkdir -p out
	cargo build --release
	./target/release/pitchvision run --source dir:fixtures/frames --model $(MODEL) --out out/run --overlay-every 1
	./target/release/pitchvision scale-map --camera $(CAMERA) --pose $(POSE) --out out/S.npy --line-width-out out/L.npy
	@echo "demo: JSON lines in out/run/frames.jsonl, overlays in out/run/overlays/, summary in out/run/summary.json, S and L maps in out/"
	@python3 -c 'import json; s = json.load(open("out/run/summary.json")); print("demo: {} frames, {} processed, latency p50 {:.1f} ms".format(s["frames"], s["processed"], s["latency_ms_p50"]))' 2>/dev/null || true

# The live capture backends, on in the tests and in `make robot`.
LIVE_FEATURES = pitchvision-host/aravis,pitchvision-host/v4l2
# What the tests build: the live backends and the ROS 2 output.
TEST_FEATURES = $(LIVE_FEATURES),pitchvision-host/ros2

# The Rust suite alone (no PyTorch download): unit, integration and doc
# tests, with the capture backends.
test-rust:
	scripts/setup --live
	cargo test --workspace --features $(TEST_FEATURES)

# The whole test suite: unit tests, integration tests over fixtures/, doc
# tests, the capture backends (Aravis against its fake GigE camera), the live
# view in headless Chromium, the ROS 2 output and pose input against Cyclone
# DDS, and the Python tests of train/ (installs PyTorch, about 3 GB, Debian's
# chromium and Cyclone DDS for Python, when missing).
test:
	scripts/setup --live --train --browser --ros2
	cargo test --workspace --features $(TEST_FEATURES)
	cargo build -q --features pitchvision-host/ros2
	python3 -m pytest -q train/tests tests/ros2

# Trains YOLOv3-tiny RGB and RGB-S on the synthetic set (rendered first when
# missing) and writes the ONNX models to fixtures/models/ (train/run_all.sh;
# EPOCHS, WIDTH and SEED override the defaults).
train:
	scripts/setup --train
	train/run_all.sh

# One run of the seed study from its seed: VARIANT (rgb, rgbs, rbs, late) and
# SEED on data rendered without distractor balls; the model, logs, test
# scores and predictions in fixtures/models/study/seeds/ (train/seed_run.sh).
train-run:
	scripts/setup --train
	train/seed_run.sh

# Coverage-guided fuzzing (AFL++ through cargo-afl) of every entry point,
# FUZZ_SECONDS a target (default 60): executions, edges and crashes per
# target; fails on any crash or broken oracle (scripts/fuzz,
# docs/reliability.md).
fuzz:
	scripts/fuzz

# The binary for the robot, with the V4L2 and Aravis backends and ROS 2.
robot:
	scripts/setup --live
	cargo build --release --features $(LIVE_FEATURES),pitchvision-host/ros2

bench:
	cargo bench --bench scale_map
	cargo bench --bench obstacles

accuracy:
	cargo run --release --example scale_accuracy

# Regenerates fixtures/frames and the golden outputs (read the diff after).
fixtures:
	cargo run --release --example make_fixture_frames
	REGENERATE=1 cargo test --test it obstacles_cli::golden_outputs_are_reproduced
	REGENERATE=1 cargo test --test it obstacles_cli::stage_images_are_reproduced
