#!/usr/bin/env bash
# The controller's long training, resumed across sessions (issue 12).
#
#   scripts/controller-train.sh [--publish] [RUN_DIR]
#
# Trains crates/learn/hexo-control/configs/g1_cpu.toml in RUN_DIR (default out/g1), in the
# foreground (run it under nohup to keep it in the background). A fresh RUN_DIR starts from the
# committed run in crates/learn/hexo-control/runs/g1_cpu (its checkpoint with optimizer state and
# normalisation, and its logs, so the curve continues), or from scratch when there is none;
# an existing RUN_DIR resumes from its latest checkpoint (bit-for-bit). Stop it at any time:
# at most 25 iterations are lost.
#
# --publish copies RUN_DIR's latest checkpoint, train_log.csv, eval_log.csv and a fresh curve.png
# into the committed run, to be committed with the figures in its README.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# shellcheck source=env.sh
source scripts/env.sh
publish=0
if [ "${1:-}" = "--publish" ]; then publish=1; shift; fi
run="${1:-out/g1}"
committed=crates/learn/hexo-control/runs/g1_cpu
config=crates/learn/hexo-control/configs/g1_cpu.toml

if [ "$publish" = 1 ]; then
  latest="$run/checkpoints/$(cat "$run/checkpoints/latest")"
  mkdir -p "$committed/checkpoint"
  cp "$latest"/{model.safetensors,optimizer.safetensors,state.json,config.toml} "$committed/checkpoint/"
  cp "$run/train_log.csv" "$committed/"
  [ -f "$run/eval_log.csv" ] && cp "$run/eval_log.csv" "$committed/"
  if [ -x "$HEXO_DEPS/plot-venv/bin/python" ]; then
    "$HEXO_DEPS/plot-venv/bin/python" scripts/plot_train_log.py "$committed/train_log.csv" "$committed/curve.png"
  fi
  echo "published $latest to $committed"
  exit 0
fi

cargo build --release -q -p hexo-control --features train,mujoco --example train_g1
bin=target/release/examples/train_g1
if [ -f "$run/checkpoints/latest" ]; then
  exec "$bin" "$config" "$run" --resume
elif [ -f "$committed/checkpoint/model.safetensors" ]; then
  it="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["iteration"])' "$committed/checkpoint/state.json")"
  name="$(printf 'iter_%06d' "$it")"
  mkdir -p "$run/checkpoints/$name"
  cp "$committed/checkpoint/"* "$run/checkpoints/$name/"
  echo "$name" > "$run/checkpoints/latest"
  cp "$committed/train_log.csv" "$run/"
  [ -f "$committed/eval_log.csv" ] && cp "$committed/eval_log.csv" "$run/"
  exec "$bin" "$config" "$run" --resume
else
  exec "$bin" "$config" "$run"
fi
