#!/usr/bin/env bash
# The main job on embedded defaults: analyse the bundled reference still, print its light
# XML, then rig the bundled default scene (a Cornell box) from it and print the rig XML.
# The glTF of the rig is left in target/demo/rig.gltf (open it in Blender or three.js), and
# its render in target/demo/render.png (elum render).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --release --quiet
elum=target/release/elum
mkdir -p target/demo
echo "== light XML of the bundled still (elum analyze) ==" >&2
"$elum" analyze | tee target/demo/lighting.xml
echo "== rig of the bundled scene (elum rig --lighting target/demo/lighting.xml) ==" >&2
"$elum" rig --lighting target/demo/lighting.xml --report
"$elum" rig --lighting target/demo/lighting.xml -o target/demo/rig.gltf
echo "== render of the rig (elum render --lighting target/demo/lighting.xml) ==" >&2
"$elum" render --lighting target/demo/lighting.xml -o target/demo/render.png
echo "== wrote target/demo/lighting.xml, target/demo/rig.gltf and target/demo/render.png ==" >&2
