# The encoder of the dataset videos: a static FFmpeg 9.0 (BtbN's build with libx264 and SVT-AV1
# 4.2) from the PyPI wheel imageio-ffmpeg==0.8.2, at .deps/ffmpeg/bin/ffmpeg (env.sh puts it first
# on PATH). Measured here on the 2-core machine, against Debian's ffmpeg 5.1 (which stays installed:
# its libraries are what torchcodec decodes with): it starts in 0.01 CPU-s instead of 0.13 (Debian's
# loads 215 shared libraries; conversion starts one encoder per camera and episode), and its SVT-AV1
# 4.2 encodes 320 × 240 frames at GOP 2 with 1.9× less CPU than Debian's SVT-AV1 1.4.1 (timed alone;
# whole conversions with three cameras: 1.5–1.8× faster).
# x86-64 only; elsewhere Debian's ffmpeg encodes.
FFMPEG_WHEEL_VERSION=0.8.2
if [ "$(uname -m)" = x86_64 ] && [ ! -f "$HEXO_DEPS/ffmpeg/.complete-$FFMPEG_WHEEL_VERSION" ]; then
  echo "[setup] static ffmpeg 9.0 (PyPI wheel imageio-ffmpeg==$FFMPEG_WHEEL_VERSION, ~68 MB)"
  rm -rf "$HEXO_DEPS/ffmpeg"
  ff_tmp="$(mktemp -d)"
  python3 -m pip download -q --disable-pip-version-check --no-deps --only-binary=:all: \
    --platform manylinux_2_28_x86_64 "imageio-ffmpeg==$FFMPEG_WHEEL_VERSION" -d "$ff_tmp"
  python3 -m zipfile -e "$ff_tmp"/imageio_ffmpeg-*.whl "$ff_tmp/wheel"
  ff_bin="$(find "$ff_tmp/wheel/imageio_ffmpeg/binaries" -name 'ffmpeg-linux-x86_64-*' -type f | head -1)"
  if [ -z "$ff_bin" ]; then
    echo "[setup] the imageio-ffmpeg wheel has no ffmpeg binary" >&2
    exit 1
  fi
  install -D -m 755 "$ff_bin" "$HEXO_DEPS/ffmpeg/bin/ffmpeg"
  ff_encoders="$("$HEXO_DEPS/ffmpeg/bin/ffmpeg" -hide_banner -encoders 2>/dev/null)"
  case "$ff_encoders" in
    *libsvtav1*libx264* | *libx264*libsvtav1*) ;;
    *) echo "[setup] the static ffmpeg lacks libsvtav1 or libx264" >&2; exit 1 ;;
  esac
  rm -rf "$ff_tmp"
  touch "$HEXO_DEPS/ffmpeg/.complete-$FFMPEG_WHEEL_VERSION"
fi
