"""The script Blender runs for ``steamlab-export RUN_DIR --blend`` (pure ``bpy`` and the standard library).

Run as ``blender -b --factory-startup --python-exit-code 3 --python blender_scene.py -- SCENE.json``;
:mod:`steamlab.records.blend` writes ``SCENE.json`` and starts Blender.  Blender's Python is not
steamlab's, so this file imports neither steamlab nor numpy.  It builds, in an empty scene:

- ``steam``: the VDB files as one volume sequence (frame n = file n, frames 1..N), moved back
  half a voxel (see ``_steam``) so that world coordinates are the run's, with a Principled Volume
  material, white (scattering only), density = the ``density`` grid times ``density_multiplier``
  (per world unit: the optical depth of a ray is the multiplier times the integral of the grid
  along it);
- ``solid``: where the files carry a ``solid`` grid, its 0.5 level set as a mesh (a Volume to
  Mesh modifier), grey and diffuse;
- a camera framing the domain's box (``bounds``): ``perspective`` (50 mm, from the front, -y,
  20 degrees above, as near as keeps all 8 corners inside the picture shrunk by ``1 + margin``)
  or ``ortho`` (orthographic, looking along +y, image right = +x, image up = +z, the box's x-z
  face centred and spanning ``1 / (1 + margin)`` of the image where it is tightest);
- a sun of ``sun`` W m-2 from above, front and left, and a uniform world of linear grey
  ``world`` (the background: the lit steam reads light on grey);
- Cycles on the CPU, ``samples`` samples, ``resolution`` pixels, no denoising (Debian's Blender
  is built without OpenImageDenoise), the Standard view transform (pixel = sRGB of the radiance).

It saves the .blend with the VDB paths relative to it, then renders frame ``render`` to ``png``
if asked.  Errors are printed as one ``steamlab-blender: error: ...`` line on stderr and exit 3.
"""

import json
import math
import os
import sys

ERROR_TAG = "steamlab-blender: error: "


class SceneError(Exception):
    """A problem with the input the user can fix (missing files or grids)."""


def _clear(bpy):
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.cameras, bpy.data.lights, bpy.data.materials):
        for item in list(coll):
            coll.remove(item)


def _steam(bpy, cfg):
    files = cfg["vdb_files"]
    missing = [f for f in files if not os.path.exists(f)]
    if missing:
        raise SceneError(f"{len(missing)} VDB file(s) missing, first {missing[0]}")
    vol = bpy.data.volumes.new("steam")
    vol.filepath = files[0]
    vol.is_sequence = len(files) > 1
    vol.frame_start = 1
    vol.frame_duration = len(files)
    vol.frame_offset = 0
    vol.sequence_mode = "CLIP"
    vol.render.clipping = 0.0  # Blender's default 1e-3 would drop all of a steam in kg m-3
    obj = bpy.data.objects.new("steam", vol)
    # Blender (Cycles and Volume to Mesh, measured in 3.4.1) spreads voxel (i, j, k) over the index cube
    # [i, i+1] x [j, j+1] x [k, k+1], OpenVDB centres it on (i, j, k): shifted back half a voxel, the
    # cells are where the run had them
    half = cfg["voxel_size"] / 2
    obj.location = (-half, -half, -half)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.scene.frame_set(1)  # a volume finds its file of the current frame only on a frame change
    vol.grids.load()
    names = {g.name for g in vol.grids}
    if "density" not in names:
        problem = vol.grids.error_message or f"it has the grids {sorted(names)}"
        raise SceneError(f"no grid 'density' in {files[0]} ({problem}): re-export with --vdb")

    mat = bpy.data.materials.new("steam")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    pv = nodes.new("ShaderNodeVolumePrincipled")
    pv.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    pv.inputs["Density"].default_value = cfg["density_multiplier"]
    pv.inputs["Density Attribute"].default_value = "density"
    pv.inputs["Temperature Attribute"].default_value = ""  # no blackbody emission from the temperature grid
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(pv.outputs["Volume"], out.inputs["Volume"])
    vol.materials.append(mat)
    return obj, names


def _solid(bpy, steam_obj):
    mesh = bpy.data.meshes.new("solid")
    obj = bpy.data.objects.new("solid", mesh)
    bpy.context.scene.collection.objects.link(obj)
    mod = obj.modifiers.new("solid", "VOLUME_TO_MESH")
    mod.object = steam_obj
    mod.grid_name = "solid"
    mod.threshold = 0.5
    mat = bpy.data.materials.new("solid")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.12, 0.11, 0.1, 1.0)  # lit by the sun about as light as the world
    bsdf.inputs["Roughness"].default_value = 0.6
    mesh.materials.append(mat)
    return obj


def _camera(bpy, cfg):
    from mathutils import Vector

    lo, hi = Vector(cfg["bounds"][0]), Vector(cfg["bounds"][1])
    centre, size = (lo + hi) / 2, hi - lo
    w, h = cfg["resolution"]
    margin = cfg["margin"]
    cam = bpy.data.cameras.new("camera")
    obj = bpy.data.objects.new("camera", cam)
    bpy.context.scene.collection.objects.link(obj)
    radius = size.length / 2
    cam.clip_start = radius * 1e-3
    cam.clip_end = radius * 100
    if cfg["camera"] == "ortho":
        cam.type = "ORTHO"
        cam.sensor_fit = "AUTO"  # ortho_scale spans the image's larger side
        # the x-z face: width size.x over height size.z, into w over h pixels
        cam.ortho_scale = (1 + margin) * max(size.x, size.z * w / h) * max(w, h) / w
        obj.location = (centre.x, lo.y - 2 * radius, centre.z)
        obj.rotation_euler = (math.pi / 2, 0.0, 0.0)  # the camera's -z onto +y, its +y onto +z
    else:
        cam.type = "PERSP"
        cam.lens = 50.0
        cam.sensor_fit = "AUTO"  # sensor_width spans the image's larger side
        tan_big = cam.sensor_width / 2 / cam.lens / (1 + margin)
        tan_x, tan_y = (tan_big, tan_big * h / w) if w >= h else (tan_big * w / h, tan_big)
        back = Vector((0.0, -math.cos(math.radians(20)), math.sin(math.radians(20))))  # towards the camera
        rot = (-back).to_track_quat("-Z", "Y")
        right, up = rot @ Vector((1.0, 0.0, 0.0)), rot @ Vector((0.0, 1.0, 0.0))
        # the nearest distance at which every corner of the box is in the picture
        dist = 0.0
        for corner in ((x, y, z) for x in (lo.x, hi.x) for y in (lo.y, hi.y) for z in (lo.z, hi.z)):
            p = Vector(corner) - centre
            dist = max(dist, p.dot(back) + abs(p.dot(right)) / tan_x, p.dot(back) + abs(p.dot(up)) / tan_y)
        obj.location = centre + back * dist
        obj.rotation_euler = rot.to_euler()
    bpy.context.scene.camera = obj
    return obj


def _light_and_world(bpy, cfg):
    sun = bpy.data.lights.new("sun", "SUN")
    sun.energy = cfg["sun"]
    sun.angle = math.radians(5)
    obj = bpy.data.objects.new("sun", sun)
    bpy.context.scene.collection.objects.link(obj)
    # rotated from straight down towards the camera's side (-y) and the left (-x): light from above, front, left
    obj.rotation_euler = (math.radians(40), math.radians(-30), 0.0)
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (cfg["world"], cfg["world"], cfg["world"], 1.0)
    bg.inputs["Strength"].default_value = 1.0
    bpy.context.scene.world = world


def _render_settings(bpy, cfg, n_frames):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = cfg["samples"]
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.resolution_x, scene.render.resolution_y = cfg["resolution"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.frame_start = 1
    scene.frame_end = n_frames
    scene.frame_current = n_frames


def build(cfg):
    """Build the scene of ``cfg`` (the parsed SCENE.json), save the .blend and render if asked."""
    import bpy

    if bpy.app.version < (2, 83, 0):
        raise SceneError(f"Blender {bpy.app.version_string} has no volume objects: 2.83 or later is needed")
    _clear(bpy)
    steam, grids = _steam(bpy, cfg)
    if "solid" in grids:
        _solid(bpy, steam)
    _camera(bpy, cfg)
    _light_and_world(bpy, cfg)
    n = len(cfg["vdb_files"])
    _render_settings(bpy, cfg, n)
    blend = os.path.abspath(cfg["blend"])
    os.makedirs(os.path.dirname(blend), exist_ok=True)
    bpy.context.preferences.filepaths.save_version = 0  # no steam.blend1 backups
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False)
    steam.data.filepath = bpy.path.relpath(cfg["vdb_files"][0])  # "//../vdb/...": the run directory can move
    bpy.ops.wm.save_mainfile()
    if cfg.get("render"):
        frame = int(cfg["render"])
        if not 1 <= frame <= n:
            raise SceneError(f"frame {frame} is outside the sequence 1..{n}")
        bpy.context.scene.frame_set(frame)
        bpy.context.scene.render.filepath = os.path.abspath(cfg["png"])
        bpy.ops.render.render(write_still=True)
        if not os.path.exists(cfg["png"]):
            raise SceneError(f"Blender rendered frame {frame} but wrote no {cfg['png']}")


def main(argv):
    """Entry point inside Blender: ``argv`` is ``sys.argv``, the scene file after ``--``."""
    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    if len(args) != 1:
        print(ERROR_TAG + "usage: blender -b --python blender_scene.py -- SCENE.json", file=sys.stderr)
        sys.exit(3)
    try:
        with open(args[0]) as fh:
            build(json.load(fh))
    except (SceneError, OSError, KeyError, ValueError) as exc:
        print(ERROR_TAG + str(exc), file=sys.stderr)
        sys.stderr.flush()
        sys.exit(3)


if __name__ == "__main__":
    main(sys.argv)
