# The two commands of the README: `make demo` and `make test`.
.PHONY: demo test setup bench accuracy

CAMERA ?= fixtures/cameras/blackfly_wide.yaml
POSE ?= fixtures/poses/walking.json

setup:
	scripts/setup

FRAMES := lines_only_640x480:wide_640x480 robots_640x480:wide_640x480 robots_1440x1088:blackfly_wide

# The main job on bundled data: the obstacle detector on every fixture frame
# (JSON and stage images into out/), then the S and L maps of the Blackfly camera.
demo: setup
	mkdir -p out
	cargo build --release
	@for pair in $(FRAMES); do \
	  frame=$${pair%%:*}; camera=$${pair##*:}; \
	  ./target/release/pitchvision obstacles fixtures/frames/$$frame.png \
	    --camera fixtures/cameras/$$camera.yaml --pose fixtures/frames/$$frame.pose.json \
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
