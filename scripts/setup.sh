#!/usr/bin/env bash
# Installs what elumination needs to build and test on Debian 12, and nothing that is
# already there. Safe to run again: each step checks first.
#   - Debian packages: the FFmpeg 5.1 development libraries, clang/libclang and pkg-config
#     (for ffmpeg-next's bindings), the ffmpeg CLI (the video tests make their clips with it
#     and read frame types with its ffprobe), Node.js and npm (for the Khronos glTF
#     validator and the browser tests), Python 3 (for the tests' independent .fis
#     evaluator, which uses only the standard library), DejaVu Sans (fonts-dejavu-core: the
#     PNG figures' text), Blender 3.4 and numpy for its glTF add-on (blender, python3-numpy:
#     the tests render rigged glTF files in Blender to check their exposure), chromium (the
#     studio's and the study's pages are tested in a real browser, headless, with software
#     WebGL), libsqlite3-dev (the study server's answers database, through rusqlite).
#   - Python packages: numpy and scipy, pinned (the study statistics are checked against
#     scipy.stats), installed with pip into the python3 on PATH.
#   - npm packages from package-lock.json, into ./node_modules: gltf-validator, three (the
#     studio page embeds it at build time, so `cargo build` needs it) and playwright-core
#     (drives chromium in the browser tests).
#   - Node.js 22 (the npm package node-linux-<arch>, the official binary, pinned) into
#     ./.tools/node, only when the node on PATH is older than playwright-core's
#     `engines.node` accepts (Debian 12's nodejs is 18; playwright-core 1.65 wants >=20).
#     The tests start Node through scripts/node, which picks .tools/node when it is there.
#   - Rust: the machine's rustup toolchain is used as it is.
# The tests never skip a check whose tool is missing: they fail and name it
# (tests/suite/support/external.rs). This script is how to get every tool.
set -euo pipefail
cd "$(dirname "$0")/.."

# The Node.js scripts/node starts when the node on PATH is too old for playwright-core.
node_pin=22.24.0

# Exit status 0 when Node.js version $1 (20.20.2) is in the npm semver range $2 (">=20",
# "^18.19 || >=20.5"), 1 when it is not or $1 is empty, 2 (with a message) for a range
# this does not read.
node_fits() {
  python3 - "$1" "$2" <<'PY'
import re, sys

def fail(why):
    print(f"setup: cannot read the Node.js range {sys.argv[2]!r}: {why}", file=sys.stderr)
    sys.exit(2)

def partial(text):  # "20" -> [20], "20.5.x" -> [20, 5], "*" -> []
    nums = []
    for part in text.lstrip("v=").split("."):
        if part in ("x", "X", "*", ""):
            break
        if not part.isdigit():
            fail(f"{text!r} is not a version")
        nums.append(int(part))
    return nums[:3]

def pad(nums):
    return tuple(nums + [0] * (3 - len(nums)))

def bump(nums):  # the first version past every one that starts with nums
    return pad(nums[:-1] + [nums[-1] + 1])

def comparators(text):  # one comparator as (op, version) pairs, all of which must hold
    op, rest = re.match(r"(<=|>=|<|>|=|\^|~>?|)(.*)", text).groups()
    nums = partial(rest)
    if not nums:
        return [] if op in ("", "=", ">=", "^", "~", "~>") else fail(f"{text!r}")
    if op in ("", "="):
        if len(nums) == 3:
            return [("==", pad(nums))]
        return [(">=", pad(nums)), ("<", bump(nums))]
    if op in (">=", "<"):
        return [(op, pad(nums))]
    if op == ">":
        return [(">", pad(nums))] if len(nums) == 3 else [(">=", bump(nums))]
    if op == "<=":
        return [("<=", pad(nums))] if len(nums) == 3 else [("<", bump(nums))]
    if op.startswith("~"):
        return [(">=", pad(nums)), ("<", bump(nums[:2]))]
    first = next((i for i, n in enumerate(nums) if n), len(nums) - 1)  # "^"
    return [(">=", pad(nums)), ("<", bump(nums[: first + 1]))]

def holds(version, op, bound):
    return {"==": version == bound, ">=": version >= bound, ">": version > bound,
            "<=": version <= bound, "<": version < bound}[op]

if not re.fullmatch(r"v?\d+\.\d+\.\d+", sys.argv[1]):
    sys.exit(1)
version = pad(partial(sys.argv[1]))
for alternative in sys.argv[2].split("||"):
    alternative = re.sub(r"(<=|>=|<|>|=|\^|~>?)\s+", r"\1", alternative.strip())
    hyphen = re.fullmatch(r"(\S+)\s+-\s+(\S+)", alternative)
    if hyphen:
        low, high = partial(hyphen[1]), partial(hyphen[2])
        pairs = [(">=", pad(low))] + ([("<=", pad(high))] if len(high) == 3
                                      else [("<", bump(high))] if high else [])
    else:
        pairs = [p for c in alternative.split() for p in comparators(c)]
    if all(holds(version, op, bound) for op, bound in pairs):
        sys.exit(0)
sys.exit(1)
PY
}

# playwright-core's `engines.node` (empty when it is not installed or names none).
playwright_node_range() {
  python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("engines", {}).get("node", ""))' \
    node_modules/playwright-core/package.json 2>/dev/null || true
}

# libjpeg-turbo-progs (djpeg) and bc: the baseline of scripts/bench-jpeg-batch.sh.
packages=(pkg-config clang libclang-dev libavcodec-dev libavformat-dev libavutil-dev
          libswscale-dev ffmpeg make fonts-dejavu-core blender python3-numpy
          chromium libsqlite3-dev libjpeg-turbo-progs bc)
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

# playwright-core refuses to start on a Node.js older than its `engines.node` (1.65 wants
# >=20; Debian 12's nodejs is 18). Then the official binary of a pinned Node.js LTS, from the
# npm registry's node-linux-<arch> package, goes into .tools/node (a global install with that
# prefix: .tools/node/bin/node), and scripts/node, which the tests start, runs it. When the
# node on PATH is good enough, it is used and .tools/node is not needed.
node_range="$(playwright_node_range)"
if [ -n "$node_range" ]; then
  system_node="$(node -p process.versions.node 2>/dev/null || true)"
  if node_fits "$system_node" "$node_range"; then
    if [ -e .tools/node ]; then
      echo "setup: node $system_node on PATH satisfies playwright-core ($node_range):" \
           "removing .tools/node" >&2
      rm -rf .tools/node
    fi
  elif [ "$(.tools/node/bin/node -p process.versions.node 2>/dev/null || true)" != "$node_pin" ]; then
    case "$(uname -m)" in
      x86_64 | amd64) node_arch=x64 ;;
      aarch64 | arm64) node_arch=arm64 ;;
      *) echo "setup: no npm package of Node.js $node_pin for $(uname -m):" \
              "install a Node.js that satisfies $node_range" >&2
         exit 1 ;;
    esac
    echo "setup: node ${system_node:-(none)} on PATH is too old for playwright-core ($node_range):" \
         "installing Node.js $node_pin (npm package node-linux-$node_arch) into .tools/node" >&2
    rm -rf .tools/node
    npm install --global --prefix .tools/node --no-audit --no-fund --loglevel=error \
      "node-linux-$node_arch@$node_pin" >&2
  fi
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

# Pixar's own USD library (the usd-core wheel) checks every USD output in the tests
# (tests/suite/usd/, docs/usd.md): its validators are the reference, so the version is pinned.
if ! python3 -c 'import sys; from pxr import Usd; sys.exit(Usd.GetVersion() != (0, 26, 11))' >/dev/null 2>&1; then
  echo "setup: installing usd-core 26.11 for python3 ($(command -v python3))" >&2
  python3 -m pip --version >/dev/null 2>&1 || python3 -m ensurepip --upgrade >&2
  pip_install=(python3 -m pip install --quiet --disable-pip-version-check usd-core==26.11)
  "${pip_install[@]}" >&2 2>/dev/null || "${pip_install[@]}" --break-system-packages >&2
fi

# The external tools the tests run: each must work now.
missing_tools=()
for t in ffmpeg ffprobe blender chromium; do
  command -v "$t" >/dev/null 2>&1 || missing_tools+=("$t")
done
scripts/node --version >/dev/null 2>&1 || missing_tools+=(node)
python3 -c 'import json, sys' >/dev/null 2>&1 || missing_tools+=(python3)
python3 -c 'import numpy, scipy' >/dev/null 2>&1 || missing_tools+=("python3's numpy and scipy")
python3 -c 'from pxr import Usd, UsdValidation' >/dev/null 2>&1 || missing_tools+=("python3's usd-core")
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf ] || missing_tools+=(fonts-dejavu-core)
if [ ${#missing_tools[@]} -gt 0 ]; then
  echo "setup: the tests need ${missing_tools[*]}, which still do not run after installing" >&2
  exit 1
fi
# The browser tests' Node.js (scripts/node) must be one that playwright-core accepts.
node_range="$(playwright_node_range)"
[ -n "$node_range" ] || {
  echo "setup: node_modules/playwright-core/package.json names no engines.node: run npm ci" >&2
  exit 1
}
test_node="$(scripts/node -p process.versions.node)"
node_fits "$test_node" "$node_range" || {
  echo "setup: the browser tests' Node.js ($test_node, scripts/node) does not satisfy" \
       "playwright-core's engines.node ($node_range): raise node_pin in scripts/setup.sh" >&2
  exit 1
}
