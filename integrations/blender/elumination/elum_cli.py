# Finding and running the `elum` binary: where it is, the command lines a run needs, and the
# one error line elum prints when it fails (`elum: FILE: cause`). Nothing here touches bpy,
# so it runs the same from the UI, from scripts and from the live link's thread.

import os
import shutil
import subprocess
import time

# Where to look when the preference `elum_path` is empty and `elum` is not on PATH: where
# `cargo install --path .` puts it (Blender started from a desktop menu often has a PATH
# without ~/.cargo/bin).
CARGO_BIN = os.path.join("~", ".cargo", "bin", "elum")

FIX = (
    "install it (`cargo install --path .` in the elumination repository) or set its path in "
    "Edit > Preferences > Add-ons > Elumination > elum path"
)


class ElumError(Exception):
    """A run that cannot go on: the message is one line for the user."""


def find_elum(preference_path):
    """The elum executable: the preference when set (it must exist), else `elum` on PATH,
    else ~/.cargo/bin/elum. Raises ElumError with the fix when there is none."""
    if preference_path:
        path = os.path.abspath(os.path.expanduser(preference_path))
        if not os.path.isfile(path):
            raise ElumError(f"elum not found: the add-on preference elum_path is '{path}', "
                            f"which is not a file; {FIX}")
        if not os.access(path, os.X_OK):
            raise ElumError(f"elum not found: the add-on preference elum_path '{path}' is not "
                            f"executable (chmod +x it); {FIX}")
        return path
    found = shutil.which("elum")
    if found:
        return found
    cargo = os.path.expanduser(CARGO_BIN)
    if os.path.isfile(cargo) and os.access(cargo, os.X_OK):
        return cargo
    raise ElumError(f"elum not found on PATH (nor in ~/.cargo/bin); {FIX}")


def error_line(stderr_text, fallback):
    """elum's one error line (`elum: FILE: cause`) from its standard error, else a usage
    error (`error: ...`), else the last line, else `fallback`."""
    lines = [l.strip() for l in stderr_text.splitlines() if l.strip()]
    errors = [l for l in lines if l.startswith("elum: ") and not l.startswith("elum: warning:")]
    if errors:
        return errors[-1]
    for l in lines:
        if l.startswith("error:"):
            return "elum: " + l[len("error:"):].strip()
    return lines[-1] if lines else fallback


def warning_lines(stderr_text):
    return [l.strip() for l in stderr_text.splitlines() if l.strip().startswith("elum: warning:")]


_help_cache = {}


def rig_flags(elum):
    """The long flags `elum rig --help` lists (cached per binary and modification time), so
    the add-on passes flags only an elum that has them understands."""
    try:
        key = (elum, os.path.getmtime(elum))
    except OSError:
        key = (elum, 0)
    if key not in _help_cache:
        try:
            out = subprocess.run([elum, "rig", "--help"], capture_output=True, text=True,
                                 timeout=30).stdout
        except (OSError, subprocess.SubprocessError):
            out = ""
        flags = set()
        for word in out.replace(",", " ").split():
            if word.startswith("--"):
                flags.add(word.split("=")[0].split("<")[0])
        _help_cache[key] = flags
    return _help_cache[key]


# What a reference is, told apart by content (as elum does), with the extension as the last
# resort: a light document elum analyze wrote, a clip, or a still.
CLIP_EXTENSIONS = {".mp4", ".m4v", ".mov", ".mkv", ".webm", ".avi", ".mpg", ".mpeg", ".ts",
                   ".mts", ".m2ts", ".flv", ".ogv", ".wmv", ".3gp", ".mxf", ".y4m"}


def reference_kind(path):
    """'lighting' (light XML or JSON), 'clip' or 'still'. Raises ElumError when the file
    cannot be read."""
    try:
        with open(path, "rb") as f:
            head = f.read(64)
    except FileNotFoundError:
        raise ElumError(f"{path}: no such file (choose a reference still or clip)") from None
    except IsADirectoryError:
        raise ElumError(f"{path}: is a directory, not a reference still or clip") from None
    except OSError as e:
        raise ElumError(f"{path}: cannot read: {e.strerror or e}") from None
    if not head:
        raise ElumError(f"{path}: is empty, not a reference still or clip")
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text[:1] in (b"<", b"{"):
        return "lighting"
    if (head[4:8] in (b"ftyp", b"moov", b"mdat", b"wide", b"free")  # MP4, MOV
            or head[:4] == b"\x1a\x45\xdf\xa3"  # Matroska, WebM
            or (head[:4] == b"RIFF" and head[8:12] == b"AVI ")
            or head[:3] == b"FLV"
            or head[:4] == b"OggS"
            or head[:4] in (b"\x00\x00\x01\xba", b"\x00\x00\x01\xb3")  # MPEG-PS, MPEG-1/2
            or head[:9] == b"YUV4MPEG2"):
        return "clip"
    if os.path.splitext(path)[1].lower() in CLIP_EXTENSIONS:
        return "clip"
    return "still"


def is_track(path):
    """Whether a light document is a clip's timed track (elum makes no alternatives for one)."""
    try:
        with open(path, "rb") as f:
            data = f.read(1 << 20)
    except OSError:
        return False
    return b"DeltaTime" in data or b'"delta_time"' in data or b'"time"' in data


class Step:
    """One elum process of a run."""

    def __init__(self, label, argv):
        self.label = label
        self.argv = [str(a) for a in argv]


def rig_steps(elum, scene_glb, reference, kind, rig_out, work_dir, tweak_flags, alternatives,
              fps, extra_flags=()):
    """The elum processes that rig `scene_glb` from `reference` into `rig_out`.

    A still: `elum rig --scene S --from REF -o rig.gltf --lights-only` (+ tweaks).
    A clip: `elum analyze CLIP --fps F -o lighting.xml` first, so the track's keys fall on
    the scene's frames, then `elum rig --lighting lighting.xml`.
    A light document: `elum rig --lighting DOC`.
    """
    steps = []
    rig = [elum, "rig", "--scene", scene_glb]
    if kind == "clip":
        track = os.path.join(work_dir, "lighting.xml")
        steps.append(Step("analysing the clip",
                          [elum, "analyze", reference, "--fps", f"{fps:g}", "-o", track]))
        rig += ["--lighting", track]
    elif kind == "lighting":
        rig += ["--lighting", reference]
    else:
        rig += ["--from", reference]
    rig += ["-o", rig_out, "--lights-only"]
    if alternatives > 1 and (kind == "still" or (kind == "lighting" and not is_track(reference))):
        rig += ["--alternatives", str(alternatives)]
    rig += list(tweak_flags) + list(extra_flags)
    steps.append(Step("placing the lights" if kind != "still" else "reading the reference and placing the lights", rig))
    return steps


class Job:
    """The elum processes of one run, one after the other: blocking (`run`), or started and
    polled (`start`, `poll`) by a modal operator so Blender's UI never waits."""

    def __init__(self, steps, work_dir):
        self.steps = steps
        self.work_dir = work_dir
        self.index = 0
        self.proc = None
        self.err_file = None
        self.started = None
        self.warnings = []

    # Blocking: scripts and `blender -b`.
    def run(self):
        for i, step in enumerate(self.steps):
            self.index = i
            try:
                done = subprocess.run(step.argv, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True, errors="replace")
            except OSError as e:
                raise ElumError(f"cannot run {step.argv[0]}: {e.strerror or e}") from None
            self._finished(step, done.returncode, done.stderr)

    # Polled: the UI.
    def start(self):
        self.started = time.monotonic()
        self._launch()

    def _launch(self):
        step = self.steps[self.index]
        self.err_file = open(os.path.join(self.work_dir, f"step{self.index}.err"), "w+")
        try:
            self.proc = subprocess.Popen(step.argv, stdout=subprocess.DEVNULL,
                                         stderr=self.err_file)
        except OSError as e:
            self.err_file.close()
            raise ElumError(f"cannot run {step.argv[0]}: {e.strerror or e}") from None

    def poll(self):
        """True when every step is done; raises ElumError when one failed."""
        if self.proc is None:
            return True
        code = self.proc.poll()
        if code is None:
            return False
        self.err_file.seek(0)
        text = self.err_file.read()
        self.err_file.close()
        self.proc = None
        self._finished(self.steps[self.index], code, text)
        self.index += 1
        if self.index >= len(self.steps):
            return True
        self._launch()
        return False

    def cancel(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(2)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.err_file is not None and not self.err_file.closed:
            self.err_file.close()
        self.proc = None

    def label(self):
        step = self.steps[min(self.index, len(self.steps) - 1)]
        return step.label

    def _finished(self, step, code, stderr_text):
        self.warnings += warning_lines(stderr_text)
        if code != 0:
            raise ElumError(error_line(stderr_text, f"{os.path.basename(step.argv[0])} "
                                                    f"{step.argv[1]} failed (exit status {code})"))
