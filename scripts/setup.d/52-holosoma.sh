# holosoma's G1 29-DoF locomotion policies (PPO and FastSAC, ONNX) from the PyPI
# holosoma-inference==0.1.3 wheel (never pip-installed: only its model files are used), the
# yardstick `hexo controller eval --suite` runs beside hexo's controller. The wheel's metadata
# states no licence: the files are downloaded for local evaluation, never committed.
if [ ! -f "$HEXO_DEPS/holosoma/ppo_g1_29dof.onnx" ] || [ ! -f "$HEXO_DEPS/holosoma/fastsac_g1_29dof.onnx" ]; then
  echo "[setup] holosoma G1 locomotion policies (PyPI wheel holosoma-inference==0.1.3)"
  tmp="$(mktemp -d)"
  python3 -m pip download -q --no-deps --only-binary=:all: holosoma-inference==0.1.3 -d "$tmp"
  unzip -o -q "$tmp"/holosoma_inference-0.1.3-*.whl 'holosoma_inference/models/loco/g1_29dof/*' -d "$tmp/x"
  mkdir -p "$HEXO_DEPS/holosoma"
  cp "$tmp/x/holosoma_inference/models/loco/g1_29dof/"*.onnx "$HEXO_DEPS/holosoma/"
  rm -rf "$tmp"
fi
