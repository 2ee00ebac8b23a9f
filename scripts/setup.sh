#!/usr/bin/env bash
# Installs what elumination needs to build and test on Debian 12, and nothing that is
# already there. Safe to run again: each step checks first.
#   - Debian packages: the FFmpeg 5.1 development libraries, clang/libclang and pkg-config
#     (for ffmpeg-next's bindings), the ffmpeg CLI (the video tests make their clips with it
#     and read frame types with its ffprobe), Node.js and npm (for the Khronos glTF validator
#     the tests run), Python 3 (for the tests' independent .fis evaluator, which uses only
#     the standard library), DejaVu Sans (fonts-dejavu-core: the PNG figures' text),
#     Blender 3.4 and numpy for its glTF add-on (blender, python3-numpy: the tests render
#     rigged glTF files in Blender to check their exposure), chromium (the studio's and the
#     study's pages are tested in a real browser, headless, with software WebGL),
#     libsqlite3-dev (the study server's answers database, through rusqlite).
#   - Python packages: numpy and scipy, pinned (the study statistics are checked against
#     scipy.stats), installed with pip into the python3 on PATH.
#   - npm packages from package-lock.json, into ./node_modules: gltf-validator, three (the
#     studio page embeds it at build time, so `cargo build` needs it) and playwright-core
#     (drives chromium in the browser tests).
#   - Rust: the machine's rustup toolchain is used as it is.
# The tests never skip a check whose tool is missing: they fail and name it
# (tests/suite/support/external.rs). This script is how to get every tool.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(pkg-config clang libclang-dev libavcodec-dev libavformat-dev libavutil-dev
          libswscale-dev ffmpeg make fonts-dejavu-core blender python3-numpy
          chromium libsqlite3-dev)
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)
# Any working python3 on PATH will do (a pyenv shim, say); otherwise Debian's.
python3 -c 'import json, sys; sys.exit(sys.version_info < (3, 6))' >/dev/null 2>&1 \
  || packages+=(python3)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

if ! command -v cargo >/dev/null 2>&1; then
  [ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
fi
command -v cargo >/dev/null 2>&1 || { echo "setup: cargo not found: install Rust with rustup (https://rustup.rs)" >&2; exit 1; }

if [ -f package-lock.json ] && { [ ! -d node_modules/gltf-validator ] \
     || [ ! -d node_modules/three ] || [ ! -d node_modules/playwright-core ] \
     || [ package-lock.json -nt node_modules/.package-lock.json ]; }; then
  echo "setup: installing npm packages (gltf-validator, three, playwright-core)" >&2
  npm ci --no-audit --no-fund --loglevel=error >&2
fi

# scipy is the independent reference of the study statistics; its rules changed between
# releases (wilcoxon's method='auto'), so the version is pinned.
if ! python3 -c 'import numpy, scipy, sys; sys.exit(scipy.__version__ != "1.17.1")' >/dev/null 2>&1; then
  echo "setup: installing numpy and scipy 1.17.1 for python3 ($(command -v python3))" >&2
  python3 -m pip --version >/dev/null 2>&1 || python3 -m ensurepip --upgrade >&2 \
    || { SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo";
         $SUDO apt-get update -qq;
         DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-pip >&2; }
  pip_install=(python3 -m pip install --quiet --disable-pip-version-check numpy scipy==1.17.1)
  "${pip_install[@]}" >&2 2>/dev/null || "${pip_install[@]}" --break-system-packages >&2
fi

# The external tools the tests run: each must work now.
missing_tools=()
for t in ffmpeg ffprobe node blender chromium; do
  command -v "$t" >/dev/null 2>&1 || missing_tools+=("$t")
done
python3 -c 'import json, sys' >/dev/null 2>&1 || missing_tools+=(python3)
python3 -c 'import numpy, scipy' >/dev/null 2>&1 || missing_tools+=("python3's numpy and scipy")
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf ] || missing_tools+=(fonts-dejavu-core)
if [ ${#missing_tools[@]} -gt 0 ]; then
  echo "setup: the tests need ${missing_tools[*]}, which still do not run after installing" >&2
  exit 1
fi
