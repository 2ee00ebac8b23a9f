#!/usr/bin/env bash
# The main job on embedded defaults: analyse the bundled reference still, print its light
# XML, then rig the bundled default scene (a room with a bust) from it and print the rig XML.
# The bundled set with the rig added is left in target/demo/rig.gltf (open it in Blender or
# three.js), its render in target/demo/render.png, and the contact sheet (the reference and
# the render side by side, with the reading and the fit's residuals) in target/demo/sheet.png.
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
echo "== render of the rig beside the reference (elum render --sheet) ==" >&2
"$elum" render -o target/demo/render.png --sheet target/demo/sheet.png
echo "== wrote target/demo/lighting.xml, rig.gltf, render.png and sheet.png ==" >&2
