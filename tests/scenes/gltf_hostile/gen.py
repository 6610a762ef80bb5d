# writes the hostile glTF files of tests/test_gltf.c (test_gltf_hostile_refused) next to itself,
# each a small sound file (base()) with one thing broken; the table in the test names each
# file's expected message. run: python3 tests/scenes/gltf_hostile/gen.py
import base64, copy, json, os, struct
here = os.path.dirname(os.path.abspath(__file__))

def payload(idx=(0, 1, 2)):
    pos = struct.pack('<9f', 0, 0, 0, 1, 0, 0, 0, 1, 0)
    ind = struct.pack('<3H', *idx) + b'\0\0'  # padded to 4 bytes
    return pos + ind

def base(data=None):
    data = payload() if data is None else data
    return {
        "asset": {"version": "2.0", "generator": "waterlight tests/scenes/gltf_hostile/gen.py"},
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "Tri", "mesh": 0}, {"name": "Cam", "camera": 0, "translation": [0, 0, 3]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"name": "M", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1]}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "buffers": [{"byteLength": len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
    }

def write(name, g):
    with open(os.path.join(here, name), 'w') as f:
        json.dump(g, f, indent=1)
        f.write('\n')

def glb(g, data):
    g = copy.deepcopy(g)
    g['buffers'] = [{"byteLength": len(data)}]
    js = json.dumps(g).encode()
    js += b' ' * (-len(js) % 4)
    data = data + b'\0' * (-len(data) % 4)
    body = struct.pack('<II', len(js), 0x4E4F534A) + js + struct.pack('<II', len(data), 0x004E4942) + data
    return bytearray(b'glTF' + struct.pack('<II', 2, 12 + len(body)) + body)

def mutate(name, fn, g=None):
    g = copy.deepcopy(g or base())
    fn(g)
    write(name, g)

write('sound.gltf', base())
mutate('abs_uri.gltf', lambda g: g['buffers'][0].update(uri='/etc/passwd'))
mutate('dotdot_uri.gltf', lambda g: g['buffers'][0].update(uri='../tri.bin'))
mutate('dotdot_inner_uri.gltf', lambda g: g['buffers'][0].update(uri='sub/../../tri.bin'))
mutate('scheme_uri.gltf', lambda g: g['buffers'][0].update(uri='file:///etc/passwd'))
mutate('http_uri.gltf', lambda g: g['buffers'][0].update(uri='http://example.com/tri.bin'))
mutate('missing_uri_file.gltf', lambda g: g['buffers'][0].update(uri='nowhere.bin'))
mutate('image_abs_uri.gltf', lambda g: g.update(images=[{"uri": "/etc/hostname"}]))
mutate('image_dotdot_uri.gltf', lambda g: g.update(images=[{"uri": "../x.png"}]))
mutate('accessor_past_view.gltf', lambda g: g['accessors'][0].update(count=4))
mutate('count_overflow.gltf', lambda g: g['accessors'][0].update(count=357913942))  # x 12 = 2^32 + 8
mutate('count_negative.gltf', lambda g: g['accessors'][0].update(count=-1))
mutate('count_huge.gltf', lambda g: g['accessors'][0].update(count=1e300))
mutate('view_past_buffer.gltf', lambda g: g['bufferViews'][1].update(byteLength=600))
mutate('offset_misaligned.gltf', lambda g: g['accessors'][0].update(byteOffset=2))
mutate('stride_odd.gltf', lambda g: g['bufferViews'][0].update(byteStride=13))
mutate('index_out_of_range.gltf', lambda g: None, base(payload((0, 1, 7))))
mutate('index_at_count.gltf', lambda g: None, base(payload((3, 1, 2))))
mutate('tris_not_multiple_of_3.gltf', lambda g: g['accessors'][1].update(count=2))
mutate('bad_b64.gltf', lambda g: g['buffers'][0].update(uri='data:application/octet-stream;base64,@@@@'))
mutate('bad_data_type.gltf', lambda g: g['buffers'][0].update(
    uri=g['buffers'][0]['uri'].replace('application/octet-stream', 'text/html')))
mutate('data_not_base64.gltf', lambda g: g['buffers'][0].update(uri='data:application/octet-stream,AAAA'))
mutate('data_short.gltf', lambda g: g['buffers'][0].update(byteLength=400))
mutate('mesh_ref.gltf', lambda g: g['nodes'][0].update(mesh=5))
mutate('view_ref.gltf', lambda g: g['accessors'][0].update(bufferView=9))
mutate('material_ref.gltf', lambda g: g['meshes'][0]['primitives'][0].update(material=-1))
mutate('texture_ref.gltf', lambda g: g['materials'][0]['pbrMetallicRoughness'].update(
    baseColorTexture={"index": 3}))
mutate('light_ref.gltf', lambda g: g['nodes'][1].update(extensions={"KHR_lights_punctual": {"light": 0}}))
mutate('indices_signed.gltf', lambda g: g['accessors'][1].update(componentType=5122))
mutate('position_vec2.gltf', lambda g: g['accessors'][0].update(type='VEC2'))
mutate('attr_count.gltf', lambda g: (g['accessors'].append(
    {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"}),
    g['meshes'][0]['primitives'][0]['attributes'].update(NORMAL=2)))
mutate('sparse.gltf', lambda g: g['accessors'][0].update(
    sparse={"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 0}}))
mutate('required_ext.gltf', lambda g: g.update(extensionsRequired=["KHR_draco_mesh_compression"]))
mutate('self_child.gltf', lambda g: g['nodes'][0].update(children=[0]))
mutate('two_parents.gltf', lambda g: (g['nodes'].append({"name": "P", "children": [0]}),
                                      g['nodes'][1].update(children=[0])))
mutate('cycle.gltf', lambda g: (g['nodes'].extend([{"name": "A", "children": [3]}, {"name": "B", "children": [2]}])))
mutate('root_is_child.gltf', lambda g: g['nodes'][1].update(children=[0]))
def deep(g):
    n0 = len(g['nodes'])
    for k in range(70):
        g['nodes'].append({"name": "D%d" % k, "children": [n0 + k + 1]} if k < 69 else {"name": "D69", "mesh": 0})
    g['scenes'][0]['nodes'].append(n0)
mutate('deep_nodes.gltf', deep)
mutate('version_1.gltf', lambda g: g['asset'].update(version='1.0'))
with open(os.path.join(here, 'not_json.gltf'), 'w') as f:
    f.write('{"asset": {"version": "2.0"}, "nodes": [\n')

good = glb(base(), payload())
open(os.path.join(here, 'sound.glb'), 'wb').write(good)
open(os.path.join(here, 'truncated.glb'), 'wb').write(good[:len(good) - 10])
b = bytearray(good); b[0:4] = b'glTX'; open(os.path.join(here, 'bad_magic.glb'), 'wb').write(b)
b = bytearray(good); b[4:8] = struct.pack('<I', 1); open(os.path.join(here, 'version1.glb'), 'wb').write(b)
b = bytearray(good); b[8:12] = struct.pack('<I', len(good) - 4); open(os.path.join(here, 'bad_length.glb'), 'wb').write(b)
b = bytearray(good); b[12:16] = struct.pack('<I', len(good)); open(os.path.join(here, 'chunk_past_end.glb'), 'wb').write(b)
b = bytearray(good); b[16:20] = b'BIN\0'; open(os.path.join(here, 'bin_first.glb'), 'wb').write(b)
g = base(); g['buffers'] = [{"byteLength": 400}]
js = json.dumps(g).encode(); js += b' ' * (-len(js) % 4); d = payload()
body = struct.pack('<II', len(js), 0x4E4F534A) + js + struct.pack('<II', len(d), 0x004E4942) + d
open(os.path.join(here, 'bin_short.glb'), 'wb').write(b'glTF' + struct.pack('<II', 2, 12 + len(body)) + body)
