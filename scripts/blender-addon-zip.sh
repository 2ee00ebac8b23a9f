#!/usr/bin/env bash
# Builds the Blender add-on's installable zip from integrations/blender/elumination/:
#
#   ./scripts/blender-addon-zip.sh                 # target/elumination-blender.zip
#   ./scripts/blender-addon-zip.sh OUT.zip
#
# Install it in Blender: Edit > Preferences > Add-ons > Install..., pick the zip, tick
# "Lighting: Elumination" (docs/blender.md). The zip holds one folder, elumination/, with the
# add-on's .py files (no __pycache__). Needs python3 (standard library only).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/target/elumination-blender.zip}"
mkdir -p "$(dirname "$out")"
python3 - "$root/integrations/blender/elumination" "$out" <<'PY'
import os, sys, tempfile, zipfile
src, out = sys.argv[1], os.path.abspath(sys.argv[2])
files = sorted(f for f in os.listdir(src) if f.endswith(".py"))
if "__init__.py" not in files:
    sys.exit(f"blender-addon-zip: {src}: no __init__.py")
fd, tmp = tempfile.mkstemp(dir=os.path.dirname(out), suffix=".zip.tmp")
os.close(fd)
with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
    for f in files:
        z.write(os.path.join(src, f), f"elumination/{f}")
os.replace(tmp, out)  # never a half-written zip
print(out)
PY
