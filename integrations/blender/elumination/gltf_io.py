# Reading the rig glTF elum writes (JSON, buffers in data: URIs or a GLB binary chunk, float
# accessors) and patching the GLB Blender's exporter writes. Plain Python: no bpy.

import base64
import json
import os
import struct

COMPONENTS = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4),
              5126: ("f", 4)}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class GltfError(Exception):
    pass


def read_glb_bytes(data, name):
    """(JSON dict, binary chunk or None) of a GLB."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise GltfError(f"{name}: not a GLB file")
    length = struct.unpack_from("<I", data, 8)[0]
    at, doc, binary = 12, None, None
    while at + 8 <= min(length, len(data)):
        size, kind = struct.unpack_from("<I4s", data, at)
        chunk = data[at + 8:at + 8 + size]
        if kind == b"JSON":
            doc = json.loads(chunk.decode("utf-8"))
        elif kind == b"BIN\x00":
            binary = bytes(chunk)
        at += 8 + size
    if doc is None:
        raise GltfError(f"{name}: GLB without a JSON chunk")
    return doc, binary


def glb_bytes(doc, binary):
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    out = [b"", struct.pack("<I4s", len(text), b"JSON"), text]
    if binary is not None:
        binary = binary + b"\x00" * (-len(binary) % 4)
        out += [struct.pack("<I4s", len(binary), b"BIN\x00"), binary]
    body = b"".join(out)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


class Gltf:
    """A glTF document and its buffers' bytes."""

    def __init__(self, path):
        self.path = path
        name = os.path.basename(path)
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise GltfError(f"{path}: cannot read: {e.strerror or e}") from None
        binary = None
        if data[:4] == b"glTF":
            self.doc, binary = read_glb_bytes(data, name)
        else:
            try:
                self.doc = json.loads(data.decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as e:
                raise GltfError(f"{path}: not glTF JSON ({e})") from None
        self.buffers = []
        for i, b in enumerate(self.doc.get("buffers", [])):
            uri = b.get("uri")
            if uri is None:
                if binary is None:
                    raise GltfError(f"{path}: buffer {i} has no data")
                self.buffers.append(binary)
            elif uri.startswith("data:"):
                self.buffers.append(base64.b64decode(uri.split(",", 1)[1]))
            else:
                with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                    self.buffers.append(f.read())

    def accessor(self, index):
        """The accessor's elements as tuples of numbers."""
        a = self.doc["accessors"][index]
        fmt, size = COMPONENTS[a["componentType"]]
        n = WIDTH[a["type"]]
        if "bufferView" not in a:
            return [tuple([0] * n)] * a["count"]
        view = self.doc["bufferViews"][a["bufferView"]]
        data = self.buffers[view["buffer"]]
        stride = view.get("byteStride") or size * n
        base = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        unpack = struct.Struct("<" + fmt * n).unpack_from
        return [unpack(data, base + k * stride) for k in range(a["count"])]

    def lights(self):
        return self.doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])


def patch_export(path, active_camera, drop_light_nodes):
    """Rewrites the GLB Blender's exporter wrote at `path`: the default scene names the
    scene's camera as `extras.activeCamera` (elum's way of telling the active camera), and
    nodes named in `drop_light_nodes` (a rig elumination made earlier) lose their light, so
    an old rig never counts as the artist's lights. The add-on's own settings (the scene
    property `elumination`, exported as extras) are taken out: elum reads an `elumination`
    key in extras as the marker of a rig it wrote."""
    with open(path, "rb") as f:
        doc, binary = read_glb_bytes(f.read(), os.path.basename(path))
    names = {n.get("name") for n in doc.get("nodes", [])}
    scenes = doc.get("scenes", [])
    if active_camera and active_camera in names and scenes:
        scene = scenes[doc.get("scene", 0)]
        extras = scene.get("extras")
        if not isinstance(extras, dict):
            extras = {}
        extras["activeCamera"] = active_camera
        scene["extras"] = extras
    for item in doc.get("scenes", []) + doc.get("nodes", []):
        extras = item.get("extras")
        if isinstance(extras, dict) and "elumination" in extras:
            del extras["elumination"]
            if not extras:
                del item["extras"]
    for node in doc.get("nodes", []):
        if node.get("name") in drop_light_nodes:
            node.pop("extras", None)
            ext = node.get("extensions", {})
            ext.pop("KHR_lights_punctual", None)
            if not ext:
                node.pop("extensions", None)
    with open(path, "wb") as f:
        f.write(glb_bytes(doc, binary))
