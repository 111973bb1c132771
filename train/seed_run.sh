#!/usr/bin/env bash
# One run of the seed study: one variant, one training seed, on one rendered
# set, from the data to the committed result.
#
#   VARIANT=rgbs SEED=1 train/seed_run.sh        # or: make train-run VARIANT=rgbs SEED=1
#
# VARIANT: rgb, rgbs (S at the input), rbs (green replaced by S) or late (S
# joins after the stride-8 block). SEED sets the initialisation, the data
# order and every augmentation draw; the data, the anchors (k-means on the
# training boxes, seed 0) and the schedule are the same for every run. DATA
# (default data/synth_nd, the paper's setting of one ball: --distractors 0)
# is rendered when missing, with the seeds of `make train` (SPLITS, default
# train 101 × 5000, val 202 × 1000, test 303 × 1000) and RENDER's extra
# `synth` options (e.g. "--league spl --randomise"). Writes to
# RESULTS/VARIANT-seedSEED/ (default fixtures/models/study/seeds/SET/): the
# ONNX model, log.csv, summary.json, anchors.json, train.log, eval.json
# (`pitchvision eval --json` on the test split) and predictions_test.json.gz
# (its detections, for train/paired_bootstrap.py and train/seed_report.py).
# One thread each, so two runs go side by side on a 2-core machine.
#
# A run too long for one go: MINUTES=N stops it after the last epoch
# expected to end within N minutes and leaves its state in the results
# folder (last.pt, with train.log and log.csv so far); commit them, and the
# same command later resumes from there (train.py --resume) until the run
# ends, when last.pt is removed and the model is exported and scored.
set -euo pipefail
cd "$(dirname "$0")/.."
VARIANT=${VARIANT:?VARIANT=rgb|rgbs|rbs|late}
SEED=${SEED:?SEED=N}
DATA=${DATA:-data/synth_nd}
DISTRACTORS=${DISTRACTORS:-0}
EPOCHS=${EPOCHS:-12}
WIDTH=${WIDTH:-0.25}
EXTRA=${EXTRA:-}
RENDER=${RENDER:-}
SPLITS=${SPLITS:-train 5000 101;val 1000 202;test 1000 303}
MINUTES=${MINUTES:-}
SET=$(basename "$DATA")
RESULTS=${RESULTS:-fixtures/models/study/seeds/$SET}
NAME=$VARIANT-seed$SEED${TAG:-}
OUT=$RESULTS/$NAME
RUN=train/runs/$SET-$NAME
BIN=./target/release/pitchvision
cargo build --release -q
IFS=';' read -ra splits <<< "$SPLITS"
for split in "${splits[@]}"; do
  set -- $split
  if [[ ! -f "$DATA/coco_$1.json" ]]; then
    "$BIN" synth --out "$DATA" --count "$2" --seed "$3" --split "$1" --size 416x320 --s-channel \
      --distractors "$DISTRACTORS" $RENDER
  fi
done
mkdir -p "$OUT" "$RUN"
parts=() tee_flags=()
if [[ -n "$MINUTES" ]]; then
  parts=(--max-minutes "$MINUTES")
fi
if [[ -f "$OUT/last.pt" ]]; then
  parts+=(--resume "$OUT/last.pt")
  tee_flags=(-a)
fi
rm -f "$RUN/summary.json"
python3 train/train.py --data "$DATA" --variant "$VARIANT" --width "$WIDTH" --epochs "$EPOCHS" \
  --seed "$SEED" --anchor-seed 0 --threads 1 --out "$RUN" --export "$OUT/model.onnx" $EXTRA "${parts[@]}" \
  2>&1 | grep --line-buffered -v Warning | tee "${tee_flags[@]}" "$OUT/train.log"
if [[ ! -f "$RUN/summary.json" ]]; then
  cp "$RUN"/{log.csv,anchors.json} "$OUT/"
  cp "$RUN/last.pt" "$OUT/last.pt.tmp" && mv "$OUT/last.pt.tmp" "$OUT/last.pt"
  echo "$OUT: stopped, state in $OUT/last.pt; commit it and run the same command to go on"
  exit 0
fi
rm -f "$OUT/last.pt"
cp "$RUN"/{log.csv,summary.json,anchors.json} "$OUT/"
"$BIN" eval --model "$OUT/model.onnx" --dataset "$DATA" --split test --threads 1 --json \
  --predictions-out "$RUN/predictions_test.json" > "$OUT/eval.json"
gzip -9 -n -c "$RUN/predictions_test.json" > "$OUT/predictions_test.json.gz"
echo "$OUT: done"
