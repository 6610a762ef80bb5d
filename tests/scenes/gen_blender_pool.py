# writes scenes/blender_pool.gltf + scenes/blender_pool.bin: the thesis pool (tiny_pool.json's
# room) laid out as Blender's glTF exporter (Khronos glTF Blender I/O 3.6, "glTF Separate",
# +Y up, "Include > Custom Properties", "Cameras", "Punctual Lights") writes it: one node per
# object, TRS, flat-shaded meshes with POSITION / NORMAL / TEXCOORD_0 and unsigned-short
# indices, buffer views with targets, accessors with min/max, the Principled BSDF as
# pbrMetallicRoughness + KHR_materials_transmission / _ior / _emissive_strength, and the water
# plane's custom property "waterlight" = {"ocean": {...}} as its node's extras.
# Values are binary fractions where the twin tests/scenes/blender_pool_twin.json must match
# them exactly (tests/test_gltf_render.c). run: python3 tests/scenes/gen_blender_pool.py
import json, math, os, struct
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'scenes')
f32 = lambda x: struct.unpack('<f', struct.pack('<f', x))[0]  # Blender writes float32 values

def quad(corners, n):
    """4 corners (counter-clockwise seen from n): vertices, normals, uv (metres along the
    edges 0-1 and 0-3 from corner 0, v flipped as glTF stores it: Assimp flips it back)."""
    q0 = corners[0]
    e1 = [corners[1][k] - q0[k] for k in range(3)]
    e3 = [corners[3][k] - q0[k] for k in range(3)]
    l1, l3 = math.sqrt(sum(x * x for x in e1)), math.sqrt(sum(x * x for x in e3))
    uv = []
    for c in corners:
        d = [c[k] - q0[k] for k in range(3)]
        u = sum(d[k] * e1[k] for k in range(3)) / l1
        w = sum(d[k] * e3[k] for k in range(3)) / l3
        uv.append((u, 1 - w))
    return corners, [n] * 4, uv, [0, 1, 2, 0, 2, 3]

def join(quads):
    P, N, T, I = [], [], [], []
    for p, n, t, i in quads:
        I += [len(P) + k for k in i]
        P += p; N += n; T += t
    return P, N, T, I

meshes_src = [  # (object name, mesh name, material, geometry)
    ("Floor", "Plane", 0, join([quad([(-2, 0, -2), (-2, 0, 2), (2, 0, 2), (2, 0, -2)], (0, 1, 0))])),
    ("Walls", "Cube.001", 1, join([
        quad([(-2, 0, -2), (-2, 2, -2), (-2, 2, 2), (-2, 0, 2)], (1, 0, 0)),
        quad([(2, 0, 2), (2, 2, 2), (2, 2, -2), (2, 0, -2)], (-1, 0, 0)),
        quad([(-2, 0, -2), (2, 0, -2), (2, 2, -2), (-2, 2, -2)], (0, 0, 1)),
        quad([(-2, 2, 2), (2, 2, 2), (2, 0, 2), (-2, 0, 2)], (0, 0, -1))])),
    ("Water", "Plane.001", 2, join([quad([(-2, 0, -2), (-2, 0, 2), (2, 0, 2), (2, 0, -2)], (0, 1, 0))])),
    ("Lamp", "Plane.002", 3, join([quad([(-0.25, 0, -0.25), (0.25, 0, -0.25), (0.25, 0, 0.25),
                                         (-0.25, 0, 0.25)], (0, -1, 0))])),
]
translation = {"Water": [0, 1.5, 0], "Lamp": [0, 3.5, 0]}

buf, views, accessors, meshes = b'', [], [], []
def view(data, target):
    global buf
    views.append({"buffer": 0, "byteLength": len(data), "byteOffset": len(buf), "target": target})
    buf += data + b'\0' * (-len(data) % 4)
    return len(views) - 1
def acc(v, ctype, count, typ, **kw):
    accessors.append(dict({"bufferView": v, "componentType": ctype, "count": count, "type": typ}, **kw))
    return len(accessors) - 1

for obj, mname, mat, (P, N, T, I) in meshes_src:
    a_p = acc(view(b''.join(struct.pack('<3f', *p) for p in P), 34962), 5126, len(P), "VEC3",
              max=[max(p[k] for p in P) for k in range(3)], min=[min(p[k] for p in P) for k in range(3)])
    a_n = acc(view(b''.join(struct.pack('<3f', *n) for n in N), 34962), 5126, len(N), "VEC3")
    a_t = acc(view(b''.join(struct.pack('<2f', *t) for t in T), 34962), 5126, len(T), "VEC2")
    a_i = acc(view(b''.join(struct.pack('<H', i) for i in I), 34963), 5123, len(I), "SCALAR")
    meshes.append({"name": mname, "primitives": [{"attributes": {"POSITION": a_p, "NORMAL": a_n,
                   "TEXCOORD_0": a_t}, "indices": a_i, "material": mat}]})

# the camera: tiny_pool's (at (0, 4.2, 3) towards (0, 0, -0.6)), as a rotation about x
tilt = -math.atan2(4.2, 3.6)
nodes = [
    {"name": "Camera", "camera": 0, "rotation": [f32(math.sin(tilt / 2)), 0, 0, f32(math.cos(tilt / 2))],
     "translation": [0, f32(4.2), 3]},
    {"name": "Light", "extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 3, 1]},
]
for k, (obj, mname, mat, _) in enumerate(meshes_src):
    nd = {"mesh": k, "name": obj}
    if obj == "Water":
        nd = {"extras": {"waterlight": {"ocean": {"size": 4, "resolution": 32, "wind_speed": 6,
              "wind_dir": 30, "rms_height": 0.015625, "choppiness": 0.5, "seed": 7}}}, **nd}
    if obj in translation: nd["translation"] = translation[obj]
    nodes.append(nd)

g = {
    "asset": {"generator": "waterlight tests/scenes/gen_blender_pool.py (the layout of Khronos "
              "glTF Blender I/O v3.6)", "version": "2.0"},
    "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior",
                       "KHR_materials_emissive_strength"],
    "extensions": {"KHR_lights_punctual": {"lights": [
        {"color": [1, 1, 1], "intensity": 8, "name": "Light", "type": "point"}]}},
    "scene": 0,
    "scenes": [{"name": "Scene", "nodes": list(range(len(nodes)))}],
    "nodes": nodes,
    "cameras": [{"name": "Camera", "perspective": {"aspectRatio": 1.0, "yfov": f32(math.radians(45)),
                 "zfar": 100, "znear": f32(0.1)}, "type": "perspective"}],
    "materials": [
        {"doubleSided": True, "name": "Tiles", "pbrMetallicRoughness": {
            "baseColorFactor": [0.75, 0.75, 0.75, 1], "metallicFactor": 0, "roughnessFactor": 0.5}},
        {"doubleSided": True, "name": "Walls", "pbrMetallicRoughness": {
            "baseColorFactor": [0.5, 0.625, 0.75, 1], "metallicFactor": 0, "roughnessFactor": 0.5}},
        {"doubleSided": True, "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1},
                                             "KHR_materials_ior": {"ior": f32(1.33)}},
         "name": "Water", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0,
                                                   "roughnessFactor": 0}},
        {"emissiveFactor": [1, 0.875, 0.75], "extensions": {
            "KHR_materials_emissive_strength": {"emissiveStrength": 16}}, "name": "Lamp",
         "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}},
    ],
    "meshes": meshes,
    "accessors": accessors,
    "bufferViews": views,
    "buffers": [{"byteLength": len(buf), "uri": "blender_pool.bin"}],
}
with open(os.path.join(root, 'blender_pool.gltf'), 'w') as f:
    json.dump(g, f, indent=4)
    f.write('\n')
with open(os.path.join(root, 'blender_pool.bin'), 'wb') as f:
    f.write(buf)
