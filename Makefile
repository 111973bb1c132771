# The two commands of the README: `make demo` and `make test`.
.PHONY: demo test setup bench accuracy fixtures

CAMERA ?= fixtures/cameras/blackfly_wide.yaml
POSE ?= fixtures/poses/walking.json

setup:
	scripts/setup

# The main job on bundled data: the obstacle detector on every fixture frame
# (each frame's sidecar JSON is its camera and pose file; JSON results and
# stage images into out/), then the S and L maps of the Blackfly camera.
demo: setup
	mkdir -p out
	cargo build --release
	@for sidecar in fixtures/frames/*.json; do \
	  frame=$$(basename $$sidecar .json); \
	  ./target/release/pitchvision obstacles fixtures/frames/$$frame.png --camera $$sidecar --pose $$sidecar \
	    --json --dump-stages out/$$frame > out/$$frame.obstacles.json || exit 1; \
	  echo "$$frame: $$(grep -o '"x_m"' out/$$frame.obstacles.json | wc -l) obstacle points -> out/$$frame.obstacles.json, out/$$frame/overlay.png"; \
	done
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
