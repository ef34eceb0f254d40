"""The files a scene file names stay under --scene-root: models, their side
files (an OBJ's .mtl, a glTF's .bin) and textures, and environment maps,
against the daemon test_service.sh starts for access_test.py (argv[2] its
root, argv[3] its server token; --max-sessions 2, so every session made
here is deleted again). Each reference that leaves the root by an absolute
path, by .. or by a symlink is refused with 400 bad_scene naming it,
although the same files load from inside the root; a scene whose
references all stay inside loads with its textures and environment. The
daemon keeps serving. Every wait bounded; nothing asserts speed."""
import json
import os
import shutil
import struct
import sys
import zlib

from svclib import check, http, summary

ROOT, TOKEN = sys.argv[2], sys.argv[3]
OUT = os.path.join(os.path.dirname(ROOT.rstrip("/")), "outside_files")  # beside the root
M = os.path.join(ROOT, "m")


def png(path, rgb):
    """A 4x4 8-bit RGB PNG of one colour."""
    raw = b"".join(b"\0" + bytes(rgb) * 4 for _ in range(4))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 4, 4, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def text(path, s):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(s)


OBJ = "mtllib %s\nv -1 0 -1\nv 1 0 -1\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n"
MTL = "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd %s\n"


def gltf(path, buffer_uri, image_uri):
    """One textured triangle; its buffer (positions, uvs, indices) in
    tri.bin beside path unless buffer_uri says otherwise."""
    pos = struct.pack("<9f", -1, 0, -1, 1, 0, -1, 0, 0, 1)
    uv = struct.pack("<6f", 0, 0, 1, 0, 0, 1)
    idx = struct.pack("<3H", 0, 1, 2) + b"\0\0"
    blob = pos + uv + idx
    with open(os.path.join(os.path.dirname(path), "tri.bin"), "wb") as f:
        f.write(blob)
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2,
                                       "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
           "textures": [{"source": 0}], "images": [{"uri": image_uri}],
           "buffers": [{"uri": buffer_uri, "byteLength": len(blob)}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                           {"buffer": 0, "byteOffset": 60, "byteLength": 6}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [-1, 0, -1], "max": [1, 0, 1]},
                         {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
                         {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}]}
    text(path, json.dumps(doc))


# --- the files: the same set inside the root and outside it
for d in (M, OUT):
    os.makedirs(d, exist_ok=True)
    png(os.path.join(d, "tex.png"), (200, 40, 40))
    png(os.path.join(d, "sky.png"), (90, 120, 200))
    text(os.path.join(d, "tri.mtl"), MTL % "tex.png")
    text(os.path.join(d, "tri.obj"), OBJ % "tri.mtl")
    gltf(os.path.join(d, "tri.gltf"), "tri.bin", "tex.png")
# files only outside: found there, or nowhere
shutil.copy(os.path.join(OUT, "tri.mtl"), os.path.join(OUT, "outonly.mtl"))
shutil.copy(os.path.join(OUT, "tri.bin"), os.path.join(OUT, "outonly.bin"))
os.symlink(os.path.join(OUT, "tri.obj"), os.path.join(M, "link_out.obj"))
os.symlink(os.path.join(OUT, "sky.png"), os.path.join(M, "link_sky.png"))
os.symlink(os.path.join(OUT, "tex.png"), os.path.join(M, "link_tex.png"))
os.symlink(os.path.join(OUT, "tri.mtl"), os.path.join(M, "link_mtl.mtl"))
os.symlink(os.path.join(OUT, "tri.bin"), os.path.join(M, "link_bin.bin"))
os.symlink("tex.png", os.path.join(M, "link_in.png"))  # a symlink that stays inside
os.symlink(OUT, os.path.join(M, "outdir"))
# textures that leave: an OBJ inside whose .mtl (inside) names them
for name, ref in {"abs": os.path.join(OUT, "tex.png"), "dotdot": "../../outside_files/tex.png",
                  "symlink": "link_tex.png", "symlink_dir": "outdir/tex.png", "in": "link_in.png"}.items():
    text(os.path.join(M, "tex_%s.mtl" % name), MTL % ref)
    text(os.path.join(M, "tex_%s.obj" % name), OBJ % ("tex_%s.mtl" % name))
# .mtl side files that leave
for name, ref in {"abs": os.path.join(OUT, "outonly.mtl"), "dotdot": "../../outside_files/outonly.mtl",
                  "symlink": "link_mtl.mtl"}.items():
    text(os.path.join(M, "mtl_%s.obj" % name), OBJ % ref)
# glTF buffers and images that leave
gl = {"bin_abs": (os.path.join(OUT, "outonly.bin"), "tex.png"),
      "bin_dotdot": ("../../outside_files/outonly.bin", "tex.png"),
      "bin_symlink": ("link_bin.bin", "tex.png"), "img_abs": ("tri.bin", os.path.join(OUT, "tex.png")),
      "img_dotdot": ("tri.bin", "../../outside_files/tex.png"), "img_symlink": ("tri.bin", "link_tex.png")}
for name, (b, i) in gl.items():
    gltf(os.path.join(M, "gl_%s.gltf" % name), b, i)
gltf(os.path.join(M, "gl_in.gltf"), "tri.bin", "link_in.png")  # rewrites m/tri.bin (the same bytes)


def scene_file(name, models=(), env=None):
    """A scene file at the root: a floor, a point light, the models and
    the environment map given."""
    s = {"camera": {"origin": [0, 2, 4], "target": [0, 0, 0], "vfov_deg": 40},
         "materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
         "shapes": [{"material": "w", "quads": [[[-2, -1, -2], [-2, -1, 2], [2, -1, 2], [2, -1, -2]]]}],
         "lights": [{"type": "point", "position": [0, 1.5, 0], "intensity_cd": 5}],
         "models": [{"file": f} for f in models]}
    if env:
        s["environment"] = {"file": env}
    text(os.path.join(ROOT, name), json.dumps(s))
    return name


def create(path):
    """(status, body, listing or None) of a session of that scene file,
    deleted again."""
    st, b, _ = http("POST", "/api/v1/sessions", {"scene": path, "width": 8, "height": 8}, token=TOKEN)
    if st != 201:
        return st, b, None
    sc = http("GET", "/api/v1/sessions/%s/scene" % b["id"], token=b["token"])[1]
    http("DELETE", "/api/v1/sessions/" + b["id"], token=b["token"])
    return st, b, sc


def refused(name, path, ref):
    st, b, _ = create(path)
    msg = b.get("message", "") if isinstance(b, dict) else ""
    check("confine_refuses_" + name, st == 400 and b.get("code") == "bad_scene" and
          "leaves the scene root" in msg and ref in msg, (st, b))


# --- a scene whose references all stay inside loads, textures and all
st, b, sc = create(scene_file("inside.json", ["m/tri.obj", "m/tri.gltf", "m/tex_in.obj", "m/gl_in.gltf"],
                              env="m/sky.png"))
feat = (sc or {}).get("features", {})
check("confine_inside_loads", st == 201 and feat.get("textures") is True and
      "environment" in feat.get("lights", []) and feat.get("triangles", 0) >= 6, (st, b, feat))

# --- models
refused("model_absolute", scene_file("model_abs.json", [os.path.join(OUT, "tri.obj")]), "models[0].file")
refused("model_dotdot", scene_file("model_dotdot.json", ["m/../../outside_files/tri.obj"]), "models[0].file")
refused("model_symlink", scene_file("model_symlink.json", ["m/link_out.obj"]), "models[0].file")
refused("model_symlink_dir", scene_file("model_symlink_dir.json", ["m/outdir/tri.gltf"]), "models[0].file")
# an absolute path that stays inside is the root's own file: it loads
st, b, _ = create(scene_file("model_abs_inside.json", [os.path.join(M, "tri.obj")]))
check("confine_model_absolute_inside_loads", st == 201, (st, b))

# --- environment maps
refused("env_absolute", scene_file("env_abs.json", env=os.path.join(OUT, "sky.png")), "environment.file")
refused("env_dotdot", scene_file("env_dotdot.json", env="../outside_files/sky.png"), "environment.file")
refused("env_symlink", scene_file("env_symlink.json", env="m/link_sky.png"), "environment.file")

# --- textures (named by an .mtl or a .gltf inside the root)
for name in ("abs", "dotdot", "symlink", "symlink_dir"):
    refused("texture_obj_" + name, scene_file("t_%s.json" % name, ["m/tex_%s.obj" % name]), "texture")
for name in ("img_abs", "img_dotdot", "img_symlink"):
    refused("texture_gltf_" + name, scene_file("g_%s.json" % name, ["m/gl_%s.gltf" % name]), "texture")

# --- side files: an OBJ's .mtl, a glTF's buffer. assimp opens them
# through the loader's IO system, relative to the model's directory:
# .. and symlinks out are refused there; an absolute name assimp itself
# makes relative (DIR//ABS, then the base name beside the model), so the
# file outside is never read: refused, or the model loads without it (the
# outside .mtl would bring a texture) or fails to
for name in ("dotdot", "symlink"):
    refused("mtl_" + name, scene_file("mtl_%s.json" % name, ["m/mtl_%s.obj" % name]), "side file")
st, b, sc = create(scene_file("mtl_abs.json", ["m/mtl_abs.obj"]))
check("confine_mtl_abs_not_read", (st == 201 and sc["features"]["textures"] is False) or
      (st == 400 and b.get("code") == "bad_scene"), (st, b, sc and sc["features"]))
for name in ("bin_dotdot", "bin_symlink"):
    refused("gltf_" + name, scene_file("g_%s.json" % name, ["m/gl_%s.gltf" % name]), "side file")
st, b, _ = create(scene_file("g_bin_abs.json", ["m/gl_bin_abs.gltf"]))
check("confine_gltf_bin_abs_not_read", st == 400 and b.get("code") == "bad_scene", (st, b))

# --- a model file given as the scene itself is confined the same way
refused("model_scene_texture", "m/tex_abs.obj", "texture")
refused("model_scene_mtl", "m/mtl_dotdot.obj", "side file")
st, b, sc = create("m/tri.gltf")
check("confine_model_scene_inside_loads", st == 201 and sc["features"].get("textures") is True, (st, b))

# --- a file named inside the root that is not there: bad_scene naming it
# (it was a 400 with code "internal", which the table keeps for 500/503)
for name, scene in {"model": scene_file("missing_model.json", ["m/nosuch.obj"]),
                    "env": scene_file("missing_env.json", env="m/nosuch.hdr")}.items():
    st, b, _ = create(scene)
    check("confine_missing_%s_bad_scene" % name, st == 400 and b.get("code") == "bad_scene" and
          "nosuch" in b.get("message", ""), (st, b))

# --- the daemon is still serving, the inside scene still loads
st, b, _ = create("inside.json")
check("confine_inside_after_refusals", st == 201, (st, b))
check("confine_still_serving", http("GET", "/healthz")[0] == 200)
shutil.rmtree(OUT, ignore_errors=True)
summary()
