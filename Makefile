# The two commands of the README: `make demo` and `make test`.
.PHONY: demo test setup bench accuracy fixtures

CAMERA ?= fixtures/cameras/blackfly_wide.yaml
POSE ?= fixtures/poses/walking.json

setup:
	scripts/setup

# The main job on bundled data: `pitchvision run` replays every fixture frame
# (camera and pose from each frame's sidecar) through the obstacle detector:
# JSON lines, overlays and a summary in out/run/; then the S and L maps of
# the Blackfly camera in out/.
demo: setup
	mkdir -p out
	cargo build --release
	./target/release/pitchvision run --source dir:fixtures/frames --out out/run --overlay-every 1
	./target/release/pitchvision scale-map --camera $(CAMERA) --pose $(POSE) --out out/S.npy --line-width-out out/L.npy

# The whole test suite: unit tests, integration tests over fixtures/, doc tests.
test: setup
	cargo test --workspace

bench:
	cargo bench --bench scale_map
	cargo bench --bench obstacles

accuracy:
	cargo run --release --example scale_accuracy

# Regenerates fixtures/frames and the golden outputs (read the diff after).
fixtures:
	cargo run --release --example make_fixture_frames
	REGENERATE=1 cargo test --test obstacles_cli golden_outputs_are_reproduced
