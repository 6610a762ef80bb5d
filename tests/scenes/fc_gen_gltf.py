# writes tests/scenes/fc_basic.gltf (tests/test_gltf.c): 4 meshes, 4 materials, a camera, 2 punctual
# lights; run: python3 tests/scenes/fc_gen_gltf.py tests/scenes/fc_basic.gltf
import base64, json, struct
pos = []; idx = []
def add(verts, tris):
    pos.extend(verts); idx.extend([i for t in tris for i in t])
# mesh 0 floor: quad 4x4 at y=0 facing +y (2 tris)
add([(-2,0,-2),(-2,0,2),(2,0,2),(2,0,-2)], [(0,1,2),(0,2,3)])
# mesh 1 glass: tetrahedron (4 tris)
add([(0,0,0),(1,0,0),(0,1,0),(0,0,1)], [(0,2,1),(0,1,3),(0,3,2),(1,2,3)])
# mesh 2 lamp: quad at y=0 facing -y, 0.5 x 0.5 (2 tris); node puts it at y=3
add([(-0.25,0,-0.25),(0.25,0,-0.25),(0.25,0,0.25),(-0.25,0,0.25)], [(0,1,2),(0,2,3)])
# mesh 3 chrome: one triangle, two primitives? keep simple: one triangle
add([(0,0,0),(0.5,0,0),(0,0.5,0)], [(0,1,2)])
pb = b''.join(struct.pack('<3f', *p) for p in pos)
ib = b''.join(struct.pack('<I', i) for i in idx)
buf = pb + ib
def acc_pos(first, count):
    vs = pos[first:first+count]
    return {"bufferView": 0, "byteOffset": first*12, "componentType": 5126, "count": count, "type": "VEC3",
            "min": [min(v[k] for v in vs) for k in range(3)], "max": [max(v[k] for v in vs) for k in range(3)]}
def acc_idx(first, count):
    return {"bufferView": 1, "byteOffset": first*4, "componentType": 5125, "count": count, "type": "SCALAR"}
accs = [acc_pos(0,4), acc_idx(0,6), acc_pos(4,4), acc_idx(6,12), acc_pos(8,4), acc_idx(18,6), acc_pos(12,3), acc_idx(24,3)]
g = {
 "asset": {"version": "2.0", "generator": "waterlight tests (tests/scenes/fc_gen_gltf.py)"},
 "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_lights_punctual", "KHR_materials_emissive_strength"],
 "scene": 0,
 "scenes": [{"nodes": [0,1,2,3,4,5,6]}],
 "nodes": [
  {"name": "Floor", "mesh": 0},
  {"name": "Glass", "mesh": 1, "translation": [0.5, 0, -0.5], "scale": [2, 2, 2]},
  {"name": "Lamp", "mesh": 2, "translation": [0, 3, 0]},
  {"name": "Camera", "camera": 0, "translation": [0, 1, 5]},
  {"name": "Bulb", "extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [1, 2.5, 0.5]},
  {"name": "Sun", "extensions": {"KHR_lights_punctual": {"light": 1}},
   "rotation": [-0.7071067811865476, 0, 0, 0.7071067811865476]},
  {"name": "Chrome", "mesh": 3, "translation": [-1, 0.2, 0]}
 ],
 "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 1.5, "znear": 0.1, "zfar": 100}}],
 "meshes": [
  {"name": "floor", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]},
  {"name": "glass", "primitives": [{"attributes": {"POSITION": 2}, "indices": 3, "material": 1}]},
  {"name": "lamp", "primitives": [{"attributes": {"POSITION": 4}, "indices": 5, "material": 2}]},
  {"name": "chrome", "primitives": [{"attributes": {"POSITION": 6}, "indices": 7, "material": 3}]}
 ],
 "materials": [
  {"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.1, 0.1, 1], "metallicFactor": 0, "roughnessFactor": 0.9}},
  {"name": "Glass", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.95, 1.0, 1], "metallicFactor": 0, "roughnessFactor": 0},
   "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.45}}},
  {"name": "Lamp", "emissiveFactor": [1.0, 0.9, 0.8],
   "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 5.0}}},
  {"name": "Chrome", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.7, 0.75, 1], "metallicFactor": 1, "roughnessFactor": 0.5}}
 ],
 "extensions": {"KHR_lights_punctual": {"lights": [
   {"name": "bulb", "type": "point", "color": [1.0, 0.5, 0.25], "intensity": 20.0},
   {"name": "sun", "type": "directional", "color": [1, 1, 1], "intensity": 3.0}]}},
 "accessors": accs,
 "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pb)}, {"buffer": 0, "byteOffset": len(pb), "byteLength": len(ib)}]
}
import sys
open(sys.argv[1], 'w').write(json.dumps(g, indent=1) + "\n")
