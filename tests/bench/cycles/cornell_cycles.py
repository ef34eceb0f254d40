"""Render the renderer-neutral Cornell box (shared/scenes/cornell-pcg/scene.json)
with Blender Cycles, as an independent reference for rayd.

Render:
  blender -b --factory-startup --python tests/bench/cycles/cornell_cycles.py -- \
      --scene ../shared/scenes/cornell-pcg/scene.json --width 256 --height 256 \
      --spp N --seed S --out FILE.exr [--threads T] [--max-bounces B]

Inspect / compare EXRs (no rendering; uses Blender's own EXR reader):
  blender -b --factory-startup --python tests/bench/cycles/cornell_cycles.py -- \
      --stats A.exr [--compare B.exr] [--scene scene.json] [--block 32]
  Add --direct-checks for a render made with --max-bounces 0 (direct light
  only): the light's edge pixels must equal radiance x the coverage the ray
  formula gives (camera check), the ceiling must be exactly 0 (one-sided
  emitter), and the back wall must match the analytic polygon irradiance.
  --stats prints per-channel means, NaN/Inf count, the 8x8 grid of 32x32
  block means, and (with --scene) the pixels wholly inside the visible light,
  which must read the emitter radiance. --compare prints the per-block relative
  differences A vs B and the largest one.

Written for Blender 3.4.1 (Debian package `blender`); other versions refuse to
run unless --any-version is given, because Cycles settings and their meaning
move between releases (3.5 added the light tree and per-material emission
sampling, which would change the noise, not the expectation).

Every mapping from scene.json to Cycles, and why:
- Coordinates: the JSON is right-handed Y-up; Blender is right-handed Z-up.
  p_blender = R p_json with R = rotation of +90 deg about X, (x,y,z) -> (x,-z,y).
  det R = +1, so it is a proper rotation: handedness, triangle winding (hence
  face normals) and cross products are preserved. It is baked into the vertex
  coordinates; every object has the identity transform.
- Triangulation: each quad [v0,v1,v2,v3] becomes triangles (v0,v1,v2) and
  (v0,v2,v3), as scene.json prescribes (the walls are slightly non-planar).
  Flat shading (no smooth normals), so Cycles uses the geometric normal.
- Camera: rayd's ray formula is a pinhole whose image plane is spanned by
  right = normalize(cross(forward, up)) and up2 = cross(right, forward), with
  half-extent tan(vfov/2) vertically and tan(vfov/2)*W/H horizontally.
  A Blender camera looks down its local -Z with local +X = image right and
  local +Y = image up, so the camera's rotation matrix has columns
  (R right, R up2, -R forward), computed from the JSON (not hard-coded).
  sensor_fit = VERTICAL makes the vfov apply to the image height and the
  horizontal extent scale by W/H exactly as in the formula; sensor_height =
  25 mm (the original film) and lens = (25/2)/tan(vfov/2) give vfov_deg.
  No shift, no depth of field, clip_start = near_clip.
- Pixel filter: Cycles BOX with filter_width 1.0 = each sample uniformly
  inside its own pixel, contributing only to it (the JSON's 1-pixel box).
- Materials: lambert -> Diffuse BSDF, roughness 0 (pure Lambert, not
  Oren-Nayar), colour = albedo (linear Rec.709 = Blender scene linear).
- Emitter: black, non-reflecting, one-sided. Cycles' Emission closure is
  two-sided, so the strength is (1 - Geometry.Backfacing): radiance
  (17,12,4) on the front side (the side the triangle normal, (v1-v0)x(v2-v0),
  points to: -Y in the JSON, -Z in Blender), 0 on the back. The material has
  no BSDF at all, so a path that hits the light from either side ends there
  (albedo 0). Emission strength 1 with colour c is radiance c in Cycles.
  sample_as_light (MIS) stays on; Cycles 3.4 samples emissive triangles by
  area regardless of which side faces the shading point, so shadow rays from
  above the light (the 1 mm gap to the ceiling) are evaluated and return 0 --
  wasted samples, not bias.
- World: black background with strength 0 (nothing outside the box is lit).
- Integrator: max_bounces 8 and diffuse/glossy/transmission/transparent/
  volume bounces 8 (only diffuse matters here), Cycles semantics are the
  JSON's. Caustics on, no clamping (sample_clamp_direct/indirect 0),
  light_sampling_threshold 0, no filter_glossy, no fast GI, no path guiding,
  adaptive sampling off, denoising off, seed fixed and not animated.
- Film/output: no transparent film, exposure 0, view transform Standard (it
  does not affect EXR, which Blender always writes in scene-linear), EXR
  float32 RGB, ZIP (lossless). The EXR's row 0 is the top of the image.
- Device: CPU.
"""
import argparse
import json
import math
import sys
import time

import bpy

EXPECTED_VERSION = (3, 4, 1)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="cornell_cycles.py")
    p.add_argument("--scene")
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--height", type=int, default=256)
    p.add_argument("--spp", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out")
    p.add_argument("--threads", type=int, default=0, help="0 = all cores")
    p.add_argument("--max-bounces", type=int, default=None,
                   help="override integrator max_bounces (default: scene.json)")
    p.add_argument("--stats", help="print statistics of this EXR and exit")
    p.add_argument("--compare", help="with --stats: second EXR to compare")
    p.add_argument("--block", type=int, default=32)
    p.add_argument("--direct-checks", action="store_true",
                   help="with --stats and --scene, for a --max-bounces 0 render: "
                        "light edge coverage, black ceiling, analytic back-wall radiance")
    p.add_argument("--any-version", action="store_true")
    return p.parse_args(argv)


def check_version(args):
    v = tuple(bpy.app.version)
    print("blender_version=%s" % bpy.app.version_string)
    if v != EXPECTED_VERSION and not args.any_version:
        sys.exit("cornell_cycles.py: needs Blender %s, this is %s (pass --any-version to run anyway)"
                 % (".".join(map(str, EXPECTED_VERSION)), bpy.app.version_string))


# ---------------------------------------------------------------- geometry

def to_blender(p):
    """Y-up (JSON) -> Z-up (Blender): +90 deg about X, (x,y,z) -> (x,-z,y)."""
    x, y, z = p
    return (x, -z, y)


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / n, a[1] / n, a[2] / n)


def camera_basis(cam):
    """forward/right/up2 exactly as scene.json's ray_generation (JSON frame)."""
    forward = normalize(sub(cam["target"], cam["origin"]))
    right = normalize(cross(forward, cam["up"]))
    up2 = cross(right, forward)
    return forward, right, up2


def add_mesh(name, quads, material):
    verts, faces = [], []
    for q in quads:
        if len(q) != 4:
            raise ValueError("%s: quad with %d vertices" % (name, len(q)))
        base = len(verts)
        verts.extend(to_blender(v) for v in q)
        # The split scene.json prescribes: (v0,v1,v2), (v0,v2,v3).
        faces.append((base + 0, base + 1, base + 2))
        faces.append((base + 0, base + 2, base + 3))
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    for poly in me.polygons:
        poly.use_smooth = False
    me.materials.append(material)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


# ---------------------------------------------------------------- materials

def lambert_material(name, albedo):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    out.target = "CYCLES"
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (albedo[0], albedo[1], albedo[2], 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0  # Lambert, not Oren-Nayar
    nt.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def emitter_material(name, radiance, albedo):
    if any(a != 0.0 for a in albedo):
        raise ValueError("emitter with non-zero albedo is not supported by this script")
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.cycles.sample_as_light = True  # next-event estimation + MIS on this light
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    out.target = "CYCLES"
    geom = nt.nodes.new("ShaderNodeNewGeometry")
    onesided = nt.nodes.new("ShaderNodeMath")
    onesided.operation = "SUBTRACT"
    onesided.use_clamp = True
    onesided.inputs[0].default_value = 1.0
    nt.links.new(geom.outputs["Backfacing"], onesided.inputs[1])  # 1 - backfacing
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (radiance[0], radiance[1], radiance[2], 1.0)
    nt.links.new(onesided.outputs["Value"], em.inputs["Strength"])
    # Emission only: no BSDF closure, so the light reflects nothing.
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


# ---------------------------------------------------------------- scene

def build_scene(args, sj):
    scene = bpy.context.scene
    # --factory-startup gives the default cube, light and camera: remove all.
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for c in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras):
        for d in list(c):
            c.remove(d)

    mats = {}
    for mname, m in sj["materials"].items():
        if m["type"] == "lambert":
            mats[mname] = lambert_material(mname, m["albedo"])
        elif m["type"] == "emitter":
            mats[mname] = emitter_material(mname, m["radiance"], m.get("albedo", [0, 0, 0]))
        else:
            raise ValueError("unknown material type %r" % m["type"])

    for s in sj["shapes"]:
        add_mesh(s["name"], s["quads"], mats[s["material"]])
    for l in sj["lights"]:
        if l["type"] != "quad" or not l.get("one_sided", True):
            raise ValueError("only one-sided quad lights are supported")
        q = l["quad"]
        # The emitting side must be the triangles' normal side.
        n = normalize(cross(sub(q[1], q[0]), sub(q[2], q[0])))
        dot = sum(a * b for a, b in zip(n, l["normal"]))
        if dot < 0.999:
            raise ValueError("light %s: winding normal %r does not match normal %r"
                             % (l["name"], n, l["normal"]))
        m = dict(sj["materials"][l["material"]])
        if "radiance_W_m2_sr" in l and list(l["radiance_W_m2_sr"]) != list(m["radiance"]):
            raise ValueError("light radiance disagrees with its material")
        add_mesh(l["name"], [q], mats[l["material"]])

    # Camera (see the module docstring).
    cj = sj["camera"]
    if cj["type"] != "pinhole":
        raise ValueError("only pinhole cameras")
    forward, right, up2 = camera_basis(cj)
    fb, rb, ub = to_blender(forward), to_blender(right), to_blender(up2)
    from mathutils import Matrix
    mw = Matrix(((rb[0], ub[0], -fb[0], 0.0),
                 (rb[1], ub[1], -fb[1], 0.0),
                 (rb[2], ub[2], -fb[2], 0.0),
                 (0.0, 0.0, 0.0, 1.0)))
    mw.translation = to_blender(cj["origin"])
    camd = bpy.data.cameras.new("camera")
    camd.type = "PERSP"
    camd.sensor_fit = "VERTICAL"
    camd.sensor_height = 25.0
    camd.sensor_width = 25.0
    camd.lens_unit = "MILLIMETERS"
    camd.lens = (camd.sensor_height / 2.0) / math.tan(math.radians(cj["vfov_deg"]) / 2.0)
    camd.shift_x = camd.shift_y = 0.0
    camd.clip_start = cj.get("near_clip", 1e-4)
    camd.clip_end = 1000.0
    camd.dof.use_dof = False
    cam = bpy.data.objects.new("camera", camd)
    cam.matrix_world = mw
    scene.collection.objects.link(cam)
    scene.camera = cam

    # World: black, strength 0.
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world

    # Render / integrator settings.
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x = args.width
    r.resolution_y = args.height
    r.resolution_percentage = 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.use_border = False
    r.film_transparent = False
    r.use_motion_blur = False
    r.use_persistent_data = False
    r.threads_mode = "FIXED" if args.threads > 0 else "AUTO"
    if args.threads > 0:
        r.threads = args.threads

    c = scene.cycles
    c.device = "CPU"
    c.feature_set = "SUPPORTED"
    c.samples = args.spp
    c.seed = args.seed
    c.use_animated_seed = False
    c.sample_offset = 0
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.use_guiding = False
    c.use_fast_gi = False
    c.sampling_pattern = "PROGRESSIVE_MULTI_JITTER"
    c.scrambling_distance = 1.0
    c.auto_scrambling_distance = False
    c.use_layer_samples = "IGNORE"
    c.direct_light_sampling_type = "MULTIPLE_IMPORTANCE_SAMPLING"
    mb = sj["integrator_defaults"]["max_bounces"] if args.max_bounces is None else args.max_bounces
    c.max_bounces = mb
    c.diffuse_bounces = mb
    c.glossy_bounces = mb
    c.transmission_bounces = mb
    c.volume_bounces = mb
    c.transparent_max_bounces = mb
    c.min_light_bounces = 0
    c.min_transparent_bounces = 0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.blur_glossy = 0.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.film_exposure = 1.0
    c.use_auto_tile = False

    vl = scene.view_layers[0]
    vl.cycles.use_denoising = False
    vl.use_pass_combined = True

    vs = scene.view_settings
    vs.view_transform = "Standard"
    vs.look = "None"
    vs.exposure = 0.0
    vs.gamma = 1.0
    vs.use_curve_mapping = False
    scene.display_settings.display_device = "sRGB"
    scene.sequencer_colorspace_settings.name = "Linear"

    im = r.image_settings
    im.file_format = "OPEN_EXR"
    im.color_mode = "RGB"
    im.color_depth = "32"
    im.exr_codec = "ZIP"
    r.use_file_extension = False
    r.use_compositing = False
    r.use_sequencer = False
    return mb


def render(args):
    with open(args.scene) as f:
        sj = json.load(f)
    mb = build_scene(args, sj)
    scene = bpy.context.scene
    scene.render.filepath = args.out
    print("settings: %dx%d spp=%d seed=%d max_bounces=%d threads=%s filter=%s/%.2f lens=%.6f mm"
          % (args.width, args.height, args.spp, args.seed, mb,
             scene.render.threads, scene.cycles.pixel_filter_type, scene.cycles.filter_width,
             scene.camera.data.lens))
    t0 = time.time()
    c0 = time.process_time()  # CPU time of every Blender thread
    bpy.ops.render.render(write_still=True)
    dt = time.time() - t0
    print("cycles_render_seconds=%.3f" % dt)
    # the render's CPU seconds (the EXR write included), steadier than wall
    # time on shared cores; compared with rayd's tick CPU seconds
    print("cycles_render_cpu_seconds=%.3f" % (time.process_time() - c0))
    sys.stdout.flush()


# ---------------------------------------------------------------- stats

def load_rgb(path):
    """Returns (w, h, rows) with rows[i] = list of (r,g,b) for image row i,
    row 0 = TOP (Blender's pixel buffer is bottom-up, so it is flipped)."""
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    ch = img.channels
    px = list(img.pixels[:])
    rows = []
    for i in range(h):
        src = h - 1 - i
        base = src * w * ch
        rows.append([(px[base + j * ch], px[base + j * ch + 1], px[base + j * ch + 2])
                     for j in range(w)])
    return w, h, rows


def block_means(w, h, rows, b):
    nb_y, nb_x = h // b, w // b
    out = [[None] * nb_x for _ in range(nb_y)]
    for by in range(nb_y):
        for bx in range(nb_x):
            s = [0.0, 0.0, 0.0]
            for i in range(by * b, by * b + b):
                r = rows[i]
                for j in range(bx * b, bx * b + b):
                    p = r[j]
                    s[0] += p[0]; s[1] += p[1]; s[2] += p[2]
            out[by][bx] = tuple(v / (b * b) for v in s)
    return out


def light_pixels(sj, w, h):
    """Pixels whose whole footprint lies inside the light's projection,
    found with scene.json's own ray formula (pixel corners)."""
    cj = sj["camera"]
    fwd, right, up2 = camera_basis(cj)
    t = math.tan(math.radians(cj["vfov_deg"]) / 2.0)
    o = cj["origin"]
    L = sj["lights"][0]["quad"]
    y = L[0][1]
    xs = [v[0] for v in L]; zs = [v[2] for v in L]
    x0, x1, z0, z1 = min(xs), max(xs), min(zs), max(zs)
    margin = 1e-4
    inside = []

    def hit(i, j):
        a = 2.0 * j / w - 1.0
        bb = 1.0 - 2.0 * i / h
        d = [fwd[k] + a * t * (w / h) * right[k] + bb * t * up2[k] for k in range(3)]
        if d[1] <= 1e-12:
            return None  # ray does not go up towards the light's plane
        s = (y - o[1]) / d[1]
        return o[0] + s * d[0], o[2] + s * d[2]

    for i in range(h):
        for j in range(w):
            ok = True
            for (ci, cj2) in ((i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)):
                hp = hit(ci, cj2)
                if hp is None:
                    ok = False
                    break
                X, Z = hp
                if not (x0 + margin < X < x1 - margin and z0 + margin < Z < z1 - margin):
                    ok = False
                    break
            if ok:
                inside.append((i, j))
    return inside


def polygon_irradiance(p, n, poly):
    """Irradiance at p (normal n) from a unit-radiance polygon, unoccluded
    (Lambert's formula: E = 1/2 sum_k theta_k n . unit(a_k x a_k+1))."""
    tot = 0.0
    for k in range(len(poly)):
        a = normalize(sub(poly[k], p))
        b = normalize(sub(poly[(k + 1) % len(poly)], p))
        g = normalize(cross(a, b))
        th = math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(a, b)))))
        tot += th * sum(x * y for x, y in zip(g, n))
    return abs(tot) / 2.0


def direct_checks(sj, w, h, rows):
    cj = sj["camera"]
    fwd, right, up2 = camera_basis(cj)
    t = math.tan(math.radians(cj["vfov_deg"]) / 2.0)
    o = cj["origin"]
    light = sj["lights"][0]
    L, Lr = light["quad"], light["radiance_W_m2_sr"]
    ly = L[0][1]
    xs = [v[0] for v in L]; zs = [v[2] for v in L]
    x0, x1, z0, z1 = min(xs), max(xs), min(zs), max(zs)

    def ray(i, j, u, v):
        a = 2.0 * (j + u) / w - 1.0
        bb = 1.0 - 2.0 * (i + v) / h
        return [fwd[k] + a * t * (w / h) * right[k] + bb * t * up2[k] for k in range(3)]

    # 1. Light edges. The near and far edges are image rows (horizontal lines):
    # their exact fractional row gives the coverage of the rows they cut.
    def row_of(z):
        return h / 2.0 * (1.0 - (ly - o[1]) / ((z - o[2]) * t))
    r_top, r_bot = row_of(z0), row_of(z1)
    col_l = w / 2.0 * (1.0 - (x1 - o[0]) / ((z0 - o[2]) * t * (w / h)))
    col_r = w / 2.0 * (1.0 - (x0 - o[0]) / ((z0 - o[2]) * t * (w / h)))
    cols = range(int(math.ceil(col_l)) + 2, int(math.floor(col_r)) - 2)
    for name, r, cover in (("near edge", r_top, math.ceil(r_top) - r_top),
                           ("far edge", r_bot, r_bot - math.floor(r_bot))):
        i = int(math.floor(r))
        m = sum(rows[i][j][0] for j in cols) / len(cols) / Lr[0]
        print("direct_check %s at row %.5f: expected coverage %.5f measured %.5f (diff %+.5f px)"
              % (name, r, cover, m, m - cover))
    # 2. Ceiling: between the top of the box and the light, centre columns.
    r_ceil0 = int(math.ceil(h / 2.0 * (1.0 - (ly - o[1]) / ((0.0 - o[2]) * t)))) + 2
    mx = max(max(rows[i][j]) for i in range(r_ceil0, int(math.floor(r_top)) - 1)
             for j in range(int(w * 0.3), int(w * 0.7)))
    print("direct_check ceiling rows %d..%d max value %.6g (one-sided emitter: must be 0)"
          % (r_ceil0, int(math.floor(r_top)) - 2, mx))
    # 3. Back wall (z = max z of the back wall), above the blocks: analytic.
    bw = [s for s in sj["shapes"] if s["name"] == "back_wall"][0]
    zb = max(v[2] for v in bw["quads"][0])
    alb = sj["materials"][bw["material"]]["albedo"]
    worst = 0.0
    for (i, j) in ((int(h * 0.25), w // 2), (int(h * 0.3), int(w * 0.4)),
                   (int(h * 0.33), int(w * 0.6)), (int(h * 0.37), w // 2)):
        ns, acc = 8, 0.0
        for su in range(ns):
            for sv in range(ns):
                d = ray(i, j, (su + 0.5) / ns, (sv + 0.5) / ns)
                s_ = (zb - o[2]) / d[2]
                p = [o[k] + s_ * d[k] for k in range(3)]
                acc += polygon_irradiance(p, [0.0, 0.0, -1.0], L)
        E = acc / (ns * ns)
        exp = [alb[k] / math.pi * E * Lr[k] for k in range(3)]
        m = rows[i][j]
        rel = [m[k] / exp[k] - 1.0 for k in range(3)]
        worst = max(worst, max(abs(x) for x in rel))
        print("direct_check back wall px(%d,%d): expected (%.5f, %.5f, %.5f) measured (%.5f, %.5f, %.5f)"
              % ((i, j) + tuple(exp) + tuple(m)))
    print("direct_check back wall max rel err %.5f" % worst)


def stats(args):
    w, h, rows = load_rgb(args.stats)
    print("stats_file=%s size=%dx%d" % (args.stats, w, h))
    bad = sum(1 for r in rows for p in r for v in p if not math.isfinite(v))
    neg = sum(1 for r in rows for p in r for v in p if v < 0)
    print("nonfinite_values=%d negative_values=%d" % (bad, neg))
    n = w * h
    means = [sum(p[k] for r in rows for p in r) / n for k in range(3)]
    print("channel_means=[%.6f, %.6f, %.6f]" % tuple(means))
    b = args.block
    bm = block_means(w, h, rows, b)
    for k, name in enumerate("RGB"):
        print("block_means_%s (%dx%d blocks, row 0 = top):" % (name, b, b))
        for row in bm:
            print("  " + " ".join("%8.5f" % v[k] for v in row))
    # Orientation: left and right columns of the image, mid-height.
    mid = h // 2
    lft = rows[mid][w // 16]
    rgt = rows[mid][w - 1 - w // 16]
    print("mid_left_pixel=(%.4f, %.4f, %.4f) mid_right_pixel=(%.4f, %.4f, %.4f)"
          % (lft + rgt))
    if args.scene:
        with open(args.scene) as f:
            sj = json.load(f)
        L = sj["lights"][0]["radiance_W_m2_sr"]
        pix = light_pixels(sj, w, h)
        worst = 0.0
        for (i, j) in pix:
            p = rows[i][j]
            for k in range(3):
                worst = max(worst, abs(p[k] / L[k] - 1.0))
        rs = sorted(set(i for i, _ in pix)); cs = sorted(set(j for _, j in pix))
        print("light_pixels=%d rows=%d..%d cols=%d..%d max_rel_err_vs_%r=%.3g"
              % (len(pix), rs[0], rs[-1], cs[0], cs[-1], L, worst))
        if args.direct_checks:
            direct_checks(sj, w, h, rows)
    if args.compare:
        w2, h2, rows2 = load_rgb(args.compare)
        assert (w2, h2) == (w, h)
        bm2 = block_means(w2, h2, rows2, b)
        means2 = [sum(p[k] for r in rows2 for p in r) / n for k in range(3)]
        print("compare_file=%s channel_means=[%.6f, %.6f, %.6f]" % ((args.compare,) + tuple(means2)))
        print("channel_mean_rel_diff=[%s]" % ", ".join(
            "%.5f" % (means2[k] / means[k] - 1.0) for k in range(3)))
        worst = (0.0, None)
        lum = lambda v: 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]
        print("block rel diff of luminance (B/A - 1):")
        for by in range(len(bm)):
            line = []
            for bx in range(len(bm[0])):
                for k in range(3):
                    a, c = bm[by][bx][k], bm2[by][bx][k]
                    if a > 1e-3:
                        d = abs(c / a - 1.0)
                        if d > worst[0]:
                            worst = (d, (by, bx, "RGB"[k]))
                la, lc = lum(bm[by][bx]), lum(bm2[by][bx])
                line.append("%+8.5f" % (lc / la - 1.0 if la > 1e-6 else 0.0))
            print("  " + " ".join(line))
        print("max_block_rel_diff=%.5f at block(row,col,channel)=%r" % worst)


def main():
    args = parse_args()
    check_version(args)
    if args.stats:
        stats(args)
    else:
        if not args.scene or not args.out:
            sys.exit("cornell_cycles.py: --scene and --out are required to render")
        render(args)


main()
