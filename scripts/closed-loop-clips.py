#!/usr/bin/env python3
"""The closed loop on clips (issue 19; docs/placement.md, "The fit", Clips).

Each clip's fitted track is rendered into the lamp room (`elum render --from CLIP`), the
movie analysed again as a new reference would be, and the image-plane direction of the
light compared, every half second, with the clip's own reading at the nearest time.

    ./scripts/fetch-references.sh
    python3 scripts/closed-loop-clips.py target/release/elum target/closed-loop-clips \
        target/references/clips/Megamind.avi target/references/clips/tree.avi

Options after the binary and the output folder: the clips. Set SCENE to light another
scene (default the room with its lamp). Prints one line per clip (share within 20 degrees,
median error, render time) and the total.
"""
import json
import math
import os
import subprocess
import sys
import time

elum, out, clips = sys.argv[1], sys.argv[2], sys.argv[3:]
here = os.path.dirname(os.path.abspath(__file__))
scene = os.environ.get(
    'SCENE', os.path.join(here, '..', 'fixtures', 'scenes', 'default-set', 'default-set-lamp.glb'))
os.makedirs(out, exist_ok=True)


def theta(a):
    d = a['light']['direction']
    if math.hypot(d[0], d[1]) < 1e-9:
        return None
    return math.degrees(math.atan2(d[1], d[0])) % 360


def analyse(path):
    r = subprocess.run([elum, 'analyze', path, '--format', 'json', '--step-ms', '500'],
                       capture_output=True, text=True, check=True)
    return json.loads(r.stdout)['analyses']


every = []
for clip in clips:
    name = os.path.splitext(os.path.basename(clip))[0]
    movie = os.path.join(out, f'{name}.mp4')
    started = time.time()
    r = subprocess.run([elum, 'render', '--from', clip, '--scene', scene, '--size', '320x180',
                        '-o', movie], capture_output=True, text=True)
    took = time.time() - started
    if r.returncode != 0:
        print(f'{name}: failed: {r.stderr.strip().splitlines()[-1]}')
        continue
    got = analyse(movie)
    errors = []
    for a in analyse(clip):
        want = theta(a)
        if want is None or a['light']['confidence']['subject'] <= 0:
            continue
        b = min(got, key=lambda g: abs(g['timing']['time'] - a['timing']['time']))
        seen = theta(b)
        errors.append(180.0 if seen is None else abs((seen - want + 540) % 360 - 180))
    every += errors
    errors.sort()
    median = errors[len(errors) // 2] if errors else float('nan')
    print(f'{name}: {sum(e <= 20 for e in errors)}/{len(errors)} within 20°, '
          f'median {median:.0f}°, render {took:.1f} s')
print(f'all: {sum(e <= 20 for e in every)}/{len(every)} within 20°')
