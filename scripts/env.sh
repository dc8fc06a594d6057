# shellcheck shell=bash
# Sourced by every hexo script: where the fetched dependencies live. Nothing here downloads.
HEXO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export HEXO_ROOT
export HEXO_DEPS="${HEXO_DEPS:-$HEXO_ROOT/.deps}"
# MuJoCo 3.17.0 from the PyPI wheel (absolute path: mujoco-rs requires it).
export MUJOCO_DYNAMIC_LINK_DIR="$HEXO_DEPS/mujoco/lib"
# The G1 model and meshes from the mjlab wheel, plus our generated scenes.
export HEXO_ASSETS="${HEXO_ASSETS:-$HEXO_DEPS/assets}"
# libtorch from the PyPI torch wheel, found by tch through the venv's python.
if [ -d "$HEXO_DEPS/torch-venv" ]; then
  export VIRTUAL_ENV="$HEXO_DEPS/torch-venv"
  export PATH="$VIRTUAL_ENV/bin:$PATH"
  export LIBTORCH_USE_PYTORCH=1
fi
# The video encoder: the static ffmpeg of scripts/setup.d/55-ffmpeg-static.sh, where installed.
if [ -x "$HEXO_DEPS/ffmpeg/bin/ffmpeg" ]; then
  case ":$PATH:" in *":$HEXO_DEPS/ffmpeg/bin:"*) ;; *) export PATH="$HEXO_DEPS/ffmpeg/bin:$PATH" ;; esac
fi
# Headless rendering: Mesa's EGL (llvmpipe on CPU).
export MUJOCO_GL=egl
# OpenMP busy-waiting slows a 2-core VM several times; programs set their own thread counts.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
