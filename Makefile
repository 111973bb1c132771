# The two commands of the README: `make demo` and `make test`.
.PHONY: demo test setup bench accuracy

CAMERA ?= fixtures/cameras/blackfly_wide.yaml
POSE ?= fixtures/poses/walking.json

setup:
	scripts/setup

# The main job on bundled data: S and L maps of the Blackfly wide-angle camera.
demo: setup
	mkdir -p out
	cargo run --release -- scale-map --camera $(CAMERA) --pose $(POSE) --out out/S.npy --line-width-out out/L.npy

# The whole test suite: unit tests, integration tests over fixtures/, doc tests.
test: setup
	cargo test --workspace

bench:
	cargo bench --bench scale_map

accuracy:
	cargo run --release --example scale_accuracy
