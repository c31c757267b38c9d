#!/usr/bin/env python3
# Writes the seed corpus of every fuzz target (OUTDIR/<target>/) and a libFuzzer dictionary per target
# (OUTDIR/<target>.dict) from files in the repository; run through make_corpus.sh. Standard library only,
# except the checkpoint seeds, which read models/*.pt with torch when it is installed.
import base64
import hashlib
import json
import pathlib
import struct
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = pathlib.Path(sys.argv[1]).resolve()
counts = {}


def seed(target, data, name=None):
    if isinstance(data, str):
        data = data.encode()
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    # Content-named like libFuzzer's own corpus files, so reruns do not duplicate seeds.
    (d / (name or hashlib.sha1(data).hexdigest())).write_bytes(data)
    counts[target] = counts.get(target, 0) + 1


def dump(doc):
    return json.dumps(doc, indent=1)


def write_dict(target, tokens):
    lines = []
    for i, tok in enumerate(sorted(set(tokens))):
        if isinstance(tok, str):
            tok = tok.encode()
        if not tok or len(tok) > 64:
            continue
        esc = "".join(chr(b) if 32 <= b < 127 and b not in (34, 92) else "\\x%02x" % b for b in tok)
        lines.append('t%d="%s"' % (i, esc))
    (OUT / (target + ".dict")).write_text("\n".join(lines) + "\n")


def json_tokens(doc, out):
    """Keys and short string values of a JSON document, quoted as they appear in JSON text."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.add(json.dumps(k))
            json_tokens(v, out)
    elif isinstance(doc, list):
        for v in doc:
            json_tokens(v, out)
    elif isinstance(doc, str) and len(doc) <= 40:
        out.add(json.dumps(doc))
    return out


JSON_PUNCTUATION = ["{", "}", "[", "]", ":", ",", "null", "true", "false", "-1", "0", "1e308", "-0.0", "2147483648",
                    "9223372036854775808", "1e-320", '"\\u0000"']

# ---- radar configs ---------------------------------------------------------------------------------------------
radars = {p.stem: json.loads(p.read_text()) for p in sorted((ROOT / "configs/radars").glob("*.json"))}
tokens = set(JSON_PUNCTUATION)
for name, doc in radars.items():
    seed("fuzz_radar_config", (ROOT / "configs/radars" / (name + ".json")).read_bytes())
    json_tokens(doc, tokens)
small = dict(radars["paper-16ch"])
minimal = {"waveform": small["waveform"], "array": small["array"]}  # optional sections left out
seed("fuzz_radar_config", dump(minimal))
real = json.loads(json.dumps(small))
real["waveform"]["sampling"] = "real"
real["antenna"] = {"pattern": "isotropic"}
seed("fuzz_radar_config", dump(real))
tokens |= {'"real"', '"complex"', '"isotropic"', '"cosine_power"'}
write_dict("fuzz_radar_config", tokens)

# ---- capture descriptions --------------------------------------------------------------------------------------
tokens = set(JSON_PUNCTUATION)
for p in sorted((ROOT / "configs/captures").glob("*.json")):
    seed("fuzz_capture_description", p.read_bytes())
    json_tokens(json.loads(p.read_text()), tokens)
usrr = radars.get("awr1843-usrr", small)
single = {
    "name": "embedded", "device": "fuzz seed",
    "sample_format": {"lvds_layout": "4-lane", "sampling": "complex", "iq_swap": True, "adc_bits": 16},
    "recording": {"files": "rec_*.bin", "file_format": "dca1000_raw_packets", "packet_payload_bytes": 1456,
                  "byte_offset": 0, "expected_frames": 2},
    "radar": usrr, "radar_patch": {"name": "patched", "waveform": {"idle_time_s": 2e-05}},
}
seed("fuzz_capture_description", dump(single))
preset = {
    "name": "preset", "sample_format": {"lvds_layout": "2-lane", "sampling": "complex", "offset_binary": True},
    "recording": {"files": "adc_data*.bin"}, "radar": "../radars/paper-16ch.json",
}
seed("fuzz_capture_description", dump(preset))
json_tokens(single, tokens)
tokens |= {'"../radars/%s.json"' % n for n in radars} | {'"2-lane"', '"4-lane"', '"plain"', '"dca1000_raw_packets"',
                                                         '"real"', '"complex"'}
write_dict("fuzz_capture_description", tokens)

# ---- dataset manifests -----------------------------------------------------------------------------------------
tokens = set(JSON_PUNCTUATION)
for name in ("paper-16ch", "awr1843-usrr", "iwr6843-corner"):
    if name not in radars:
        continue
    manifest = {
        "format": "r2s2-dataset", "format_version": 1, "radar": radars[name],
        "provenance": {"kind": "simulation", "seed": 1, "tool_version": "0.1.0",
                       "device": {"gain_error_db": [0.1, -0.2], "phase_error_deg": [1.5, -3.0]}},
        "frames": [
            {"index": 0, "split": "train", "group": "urban-1", "time_s": 0.0},
            {"index": 1, "split": "train", "group": "urban-1", "time_s": 0.1, "labels": True},
            {"index": 7, "split": "val", "group": "highway-2", "time_s": 0.0},
            {"index": 999999, "split": "test", "group": "highway-3"},
        ],
    }
    seed("fuzz_dataset_manifest", dump(manifest))
    json_tokens(manifest, tokens)
seed("fuzz_dataset_manifest", dump({"format": "r2s2-dataset", "format_version": 1, "radar": small,
                                    "provenance": {}, "frames": []}))
tokens |= {'"validation"', '"test"', '"val"', '"train"'}
write_dict("fuzz_dataset_manifest", tokens)

# ---- checkpoint metadata ---------------------------------------------------------------------------------------
# Input format of fuzz_checkpoint_meta: META_JSON [NUL CONFIG_JSON].
tokens = set(JSON_PUNCTUATION) | {"\x00", '"fixed"', '"input_rms"', '"superres"', '"sparse"', '"missing"',
                                  '"explicit"', '"unet"', '"local"'}
metas = []
try:
    import torch  # optional: the shipped models hold real metadata

    for p in sorted((ROOT / "models").glob("*.pt")):
        d = torch.load(str(p), map_location="cpu")
        metas.append((d["meta"], d["config"]))
except Exception as e:  # noqa: BLE001 - any failure only costs these seeds
    print("make_corpus: no checkpoint seeds from models/*.pt (%s); synthetic ones only" % e, file=sys.stderr)
synthetic = {
    "radar": small, "ula_channels": 16, "normalization": {"mode": "input_rms", "scale": 1.0}, "epoch": 1,
    "global_step": 10, "best_val_loss": None, "best_epoch": 0, "parameters": 18304,
    "partition": "superres: input [6 7 8 9] -> predict 12 of 16",
    "epochs": [{"epoch": 1, "train_loss": 1.5, "val_loss": None, "lr": 0.001, "seconds": 2.0,
                "val_terms": [0.1, 0.0, None, 0.2, 0.0, 0.1], "best": False}],
}
metas.append((json.dumps(synthetic), None))
for meta, config in metas:
    seed("fuzz_checkpoint_meta", meta)
    json_tokens(json.loads(meta), tokens)
    if config is not None:
        seed("fuzz_checkpoint_meta", meta.encode() + b"\x00" + config.encode())
        json_tokens(json.loads(config), tokens)
write_dict("fuzz_checkpoint_meta", tokens)


# ---- .npy ----------------------------------------------------------------------------------------------------------
def npy(descr, shape, payload, version=1, fortran=False):
    shape_text = "(" + "".join("%d, " % s for s in shape)[:-2] + ("," if len(shape) == 1 else "") + ")"
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }" % (descr, fortran, shape_text)
    prefix = 10 if version == 1 else 12
    header += " " * ((64 - (prefix + len(header) + 1) % 64) % 64) + "\n"
    size = struct.pack("<H", len(header)) if version == 1 else struct.pack("<I", len(header))
    return b"\x93NUMPY" + bytes([version, 0]) + size + header.encode("latin1") + payload


def count(shape):
    n = 1
    for s in shape:
        n *= s
    return n


# The empty cube is float32: an empty complex64 one is a known finding (regressions/fuzz_npy/), and seeds must
# not crash, or no fuzzing happens.
for descr, fmt, shape in (("<c8", "<ff", (2, 3, 4)), ("<f4", "<f", (2, 2, 2)), ("<i2", "<h", (4, 2, 6)),
                          ("|i2", "<h", (5,)), ("<f4", "<f", ()), ("<f4", "<f", (0, 3, 2))):
    n = count(shape)
    values = [struct.pack(fmt, *([(i % 7) - 3] * len(fmt[1:]))) for i in range(n)]
    seed("fuzz_npy", npy(descr, shape, b"".join(values)))
seed("fuzz_npy", npy("<f4", (1, 2, 2), struct.pack("<4f", 1, 2, 3, 4), version=2))
seed("fuzz_npy", npy("<f4", (1, 1, 2), struct.pack("<2f", 1, float("nan")), version=3))
seed("fuzz_npy", npy("<f4", (2, 2), struct.pack("<4f", 1, 2, 3, 4), fortran=True))
write_dict("fuzz_npy", ["\x93NUMPY\x01\x00", "\x93NUMPY\x02\x00", "'descr'", "'fortran_order'", "'shape'", "'<c8'",
                        "'<f4'", "'<i2'", "'|i2'", "True", "False", "(", ")", ", ", "18446744073709551616", "\x7f\xc0"])


# ---- DCA1000 recordings ------------------------------------------------------------------------------------------
# The 8-byte header of fuzz_dca1000.cpp; this mirrors its decoding so that the payload sizes come out right.
def find_h1(ntx, nrx, loops):
    return next(h for h in range(256) if (1 + h % 3, 1 + (h >> 2) % 4, 1 + (h >> 4) % 4) == (ntx, nrx, loops))


def find_h6(ntx, nrx, samples):
    return next(h for h in range(256) if (1 + h % 3, 1 + (h >> 2) % 4, 2 * (1 + (h >> 4) % 8)) == (ntx, nrx, samples))


def dca(four_lane=False, real=False, iq_swap=False, offset_binary=False, bits=16, raw=False, ntx=2, nrx=4, loops=2,
        samples=8, payload=64, offset=0, frames=2, second=None, lose_packet=False, split_at=None):
    h0 = (four_lane << 0) | (real << 1) | (iq_swap << 2) | (offset_binary << 3) | ({16: 0, 14: 1, 12: 2}[bits] << 4) \
        | (raw << 6)
    words = 1 if real else 2
    frame = loops * ntx * nrx * samples * words * 2
    h6 = 0
    if second:
        h6 = find_h6(*second)
        frame += second[0] * second[1] * second[2] * words * 2
    h5 = (1 if second else 0) | (frames << 1)
    h7 = 0 if split_at is None else 128 | split_at
    header = bytes([h0, find_h1(ntx, nrx, loops), samples // 2 - 1, payload // 2 - 1, offset, h5, h6, h7])
    stream = bytes((i * 37 + 11) % 256 for i in range(offset + frames * frame + 6))  # + a trailing part frame
    if not raw:
        return header + stream
    packets, seq, sent = [], 1, 0
    while sent < len(stream):
        chunk = stream[sent:sent + payload]
        if not (lose_packet and seq == 2):
            packets.append(struct.pack("<I", seq) + sent.to_bytes(6, "little") + chunk)
        seq, sent = seq + 1, sent + len(chunk)
    return header + b"".join(packets)


seed("fuzz_dca1000", dca())
seed("fuzz_dca1000", dca(four_lane=True, iq_swap=True, bits=12, offset_binary=True, ntx=3, nrx=4, loops=1))
seed("fuzz_dca1000", dca(real=True, bits=14, ntx=1, nrx=2, samples=6, offset=5))
seed("fuzz_dca1000", dca(raw=True, payload=48, frames=3))
seed("fuzz_dca1000", dca(raw=True, payload=32, lose_packet=True, second=(1, 2, 4), split_at=60))
seed("fuzz_dca1000", dca(raw=True, four_lane=True, real=True, payload=20, ntx=2, nrx=3, loops=1, samples=4, frames=1))
seed("fuzz_dca1000", dca(split_at=40, second=(2, 1, 2), frames=3))


# ---- glTF scenes -------------------------------------------------------------------------------------------------
def read_glb(path):
    data = path.read_bytes()
    json_len, = struct.unpack("<I", data[12:16])
    doc = json.loads(data[20:20 + json_len])
    rest = data[20 + json_len:]
    bin_len, = struct.unpack("<I", rest[:4])
    return doc, rest[8:8 + bin_len]


def glb(doc, binary):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    binary += b"\0" * ((4 - len(binary) % 4) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js
    if binary:
        body += struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def prune(doc, binary, keep_root):
    """A small scene from a reference one: the root nodes keep_root(i, node) picks, with their subtrees, and
    only the meshes, accessors, buffer views and animation channels these use."""
    nodes = doc["nodes"]
    keep, stack = [], [i for i in doc["scenes"][0]["nodes"] if keep_root(i, nodes[i])]
    roots = list(stack)
    while stack:
        i = stack.pop(0)
        keep.append(i)
        stack.extend(nodes[i].get("children", []))
    node_map = {old: new for new, old in enumerate(keep)}
    mesh_map, acc_map, view_map = {}, {}, {}
    new_binary = bytearray()
    out = {k: v for k, v in doc.items() if k not in ("nodes", "meshes", "accessors", "bufferViews", "buffers",
                                                      "animations", "scenes")}
    out.update(nodes=[], meshes=[], accessors=[], bufferViews=[])

    def view(old):
        if old not in view_map:
            v = dict(doc["bufferViews"][old])
            start = v.get("byteOffset", 0)
            while len(new_binary) % 8:
                new_binary.append(0)
            v["byteOffset"] = len(new_binary)
            new_binary.extend(binary[start:start + v["byteLength"]])
            view_map[old] = len(out["bufferViews"])
            out["bufferViews"].append(v)
        return view_map[old]

    def accessor(old):
        if old not in acc_map:
            a = json.loads(json.dumps(doc["accessors"][old]))
            if "bufferView" in a:
                a["bufferView"] = view(a["bufferView"])
            for part in ("indices", "values"):
                if part in a.get("sparse", {}):
                    a["sparse"][part]["bufferView"] = view(a["sparse"][part]["bufferView"])
            acc_map[old] = len(out["accessors"])
            out["accessors"].append(a)
        return acc_map[old]

    for old in keep:
        n = json.loads(json.dumps(nodes[old]))
        if "children" in n:
            n["children"] = [node_map[c] for c in n["children"]]
        if "mesh" in n:
            if n["mesh"] not in mesh_map:
                m = json.loads(json.dumps(doc["meshes"][n["mesh"]]))
                for prim in m["primitives"]:
                    prim["attributes"] = {k: accessor(v) for k, v in prim["attributes"].items()}
                    if "indices" in prim:
                        prim["indices"] = accessor(prim["indices"])
                mesh_map[n["mesh"]] = len(out["meshes"])
                out["meshes"].append(m)
            n["mesh"] = mesh_map[n["mesh"]]
        out["nodes"].append(n)
    animations = []
    for anim in doc.get("animations", []):
        channels = [c for c in anim["channels"] if c["target"].get("node") in node_map]
        if not channels:
            continue
        sampler_map, samplers = {}, []
        for c in channels:
            if c["sampler"] not in sampler_map:
                s = dict(anim["samplers"][c["sampler"]])
                s["input"], s["output"] = accessor(s["input"]), accessor(s["output"])
                sampler_map[c["sampler"]] = len(samplers)
                samplers.append(s)
        animations.append({"channels": [{"sampler": sampler_map[c["sampler"]],
                                         "target": dict(c["target"], node=node_map[c["target"]["node"]])}
                                        for c in channels], "samplers": samplers})
    if animations:
        out["animations"] = animations
    out["scenes"] = [{"nodes": [node_map[r] for r in roots]}]
    out["buffers"] = [{"byteLength": len(new_binary)}]
    return out, bytes(new_binary)


def role(n):
    return n.get("extras", {}).get("role") if isinstance(n.get("extras"), dict) else None


def sensor(n):
    return n.get("name") in ("radar", "camera")


gltf_tokens = {'"glTF"', "glTF", "JSON", "BIN\x00", '"r2s2"', '"radar"', '"camera"', '"extras"', '"class"',
               '"radar_material"', '"KHR_mesh_quantization"', '"CUBICSPLINE"', '"STEP"', '"LINEAR"', '"sparse"',
               '"data:application/octet-stream;base64,"'} | set(JSON_PUNCTUATION)
for path in sorted((ROOT / "scenes/reference").glob("*.glb"))[:2]:
    doc, binary = read_glb(path)
    json_tokens({k: v for k, v in doc.items() if k != "asset"}, gltf_tokens)
    firsts = {}  # the first root of each role: one parked car, one moving car, one static object, ...
    for i in doc["scenes"][0]["nodes"]:
        firsts.setdefault(role(doc["nodes"][i]), i)
    picked = set(firsts.values())
    small_doc, small_bin = prune(doc, binary, lambda i, n: sensor(n) or i in picked)
    seed("fuzz_gltf", glb(small_doc, small_bin))
    static_doc, static_bin = prune(doc, binary, lambda i, n: (n.get("name") == "radar") or
                                   (role(n) == "static" and i == firsts.get("static")))
    seed("fuzz_gltf", glb(static_doc, static_bin))
    # The same scene as .gltf text with the buffer in a data URI (the loader's other path).
    text_doc = json.loads(json.dumps(small_doc))
    text_doc["buffers"] = [{"byteLength": len(small_bin),
                            "uri": "data:application/octet-stream;base64," + base64.b64encode(small_bin).decode()}]
    seed("fuzz_gltf", json.dumps(text_doc))

# A hand-made triangle: sparse positions, u8 indices, a STEP rotation and a CUBICSPLINE translation.
positions = struct.pack("<9f", 0, 0, -5, 1, 0, -5, 0, 1, -5)
indices = bytes([0, 1, 2, 0])
times = struct.pack("<2f", 0, 1)
rotations = struct.pack("<8f", 0, 0, 0, 1, 0, 0.7071068, 0, 0.7071068)
spline = struct.pack("<18f", *([0, 0, 0] + [0, 0, 0] + [0, 0, 1] + [0, 0, 0] + [1, 0, 0] + [0, 0, 0]))
sparse_idx = struct.pack("<H", 1) + b"\0\0"
sparse_val = struct.pack("<3f", 2, 0, -5)
parts, views, off = [positions, indices, times, rotations, spline, sparse_idx, sparse_val], [], 0
for p in parts:
    views.append({"buffer": 0, "byteOffset": off, "byteLength": len(p)})
    off += len(p)
tri = {
    "asset": {"version": "2.0", "extras": {"r2s2": {"hardware": {"tx_power_dbm": 12.0}}}},
    "scene": 0, "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"name": "radar", "translation": [0, 1, 0]},
              {"name": "target", "mesh": 0, "extras": {"class": "car"}}],
    "materials": [{"name": "metal", "extras": {"r2s2": {"radar_material": "metal"}}}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0, "mode": 4}]}],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, -5], "max": [2, 1, -5],
         "sparse": {"count": 1, "indices": {"bufferView": 5, "componentType": 5123},
                    "values": {"bufferView": 6}}},
        {"bufferView": 1, "componentType": 5121, "count": 3, "type": "SCALAR"},
        {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
        {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC4"},
        {"bufferView": 4, "componentType": 5126, "count": 6, "type": "VEC3"},
    ],
    "bufferViews": views,
    "buffers": [{"byteLength": off}],
    "animations": [{"channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}},
                                 {"sampler": 1, "target": {"node": 1, "path": "translation"}}],
                    "samplers": [{"input": 2, "output": 3, "interpolation": "STEP"},
                                 {"input": 2, "output": 4, "interpolation": "CUBICSPLINE"}]}],
}
seed("fuzz_gltf", glb(tri, b"".join(parts)))
json_tokens(tri, gltf_tokens)
write_dict("fuzz_gltf", gltf_tokens)

for target in sorted(counts):
    print("make_corpus: %-26s %3d seeds" % (target, counts[target]))
