"""Writes meshopt_khr.gltf + meshopt_khr.bin from meshopt.glb (README.md): the same compressed
data as a .gltf whose binary chunk is a file beside it and whose fallback buffer (a placeholder
without a uri) is buffer 1, with EXT_meshopt_compression renamed KHR_meshopt_compression.

glTF Transform 4.5 writes only the EXT name; the KHR extension keeps its JSON and its bitstream
(version 0 of the attribute codec and the filters used here are the same), so the rename is a
valid KHR file.

    python khr_gltf.py [FOLDER]
"""
import json
import os
import struct
import sys

folder = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(folder, "meshopt.glb"), "rb") as fh:
    data = fh.read()
json_length = struct.unpack_from("<I", data, 12)[0]
text = data[20:20 + json_length].decode("utf-8").replace("EXT_meshopt_compression", "KHR_meshopt_compression")
document = json.loads(text)
offset = 20 + json_length
bin_length, kind = struct.unpack_from("<I4s", data, offset)
assert kind == b"BIN\0"
document["buffers"][0]["uri"] = "meshopt_khr.bin"
with open(os.path.join(folder, "meshopt_khr.bin"), "wb") as fh:
    fh.write(data[offset + 8:offset + 8 + bin_length])
with open(os.path.join(folder, "meshopt_khr.gltf"), "w") as fh:
    json.dump(document, fh, indent=1)
    fh.write("\n")
