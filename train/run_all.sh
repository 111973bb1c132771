#!/usr/bin/env bash
# `make train`: the dataset (if missing), then RGB and RGB-S on identical data,
# schedule and seed, side by side with one thread each (a 2-core CPU), then
# the ONNX models into fixtures/models/ with their logs and curves.
set -euo pipefail
cd "$(dirname "$0")/.."
EPOCHS=${EPOCHS:-12}
WIDTH=${WIDTH:-0.25}
SEED=${SEED:-0}
DATA=${DATA:-data/synth}
# Team folders (after `pitchvision dataset inputs DIR`) trained beside the
# rendered set, and each set's share of an epoch (default: by frame count).
TEAM=${TEAM:-}
WEIGHTS=${WEIGHTS:-}
SETS=("$DATA")
for dir in $TEAM; do SETS+=("$dir"); done
MIX=()
if [[ -n "$WEIGHTS" ]]; then MIX=(--weights $WEIGHTS); fi
BIN=./target/release/pitchvision
cargo build --release -q
# Disjoint seeds per split; frames at the network size; S from the core.
for split in "train 5000 101" "val 1000 202" "test 1000 303"; do
  set -- $split
  if [[ ! -f "$DATA/coco_$1.json" ]]; then
    "$BIN" synth --out "$DATA" --count "$2" --seed "$3" --split "$1" --size 416x320 --s-channel
  fi
done
for variant in "rgb 3" "rgbs 4"; do
  set -- $variant
  python3 train/train.py --data "${SETS[@]}" "${MIX[@]}" --channels "$2" --width "$WIDTH" --epochs "$EPOCHS" \
    --seed "$SEED" --threads 1 --out "train/runs/$1-seed$SEED" \
    --export "fixtures/models/yolov3_tiny_$1.onnx" > "train/runs/$1-seed$SEED.log" 2>&1 &
done
wait
# Logs and curves beside the models.
for variant in rgb rgbs; do
  mkdir -p "fixtures/models/train/$variant"
  cp "train/runs/$variant-seed$SEED"/{log.csv,curves.png,anchors.json,summary.json} "fixtures/models/train/$variant/"
  grep -v Warning "train/runs/$variant-seed$SEED.log" > "fixtures/models/train/$variant/train.log" || true
done
