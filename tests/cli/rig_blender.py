# Blender side of tests/cli/rig_blender.sh (and of the rendered frames in docs/RIGS.md):
#   blender -b --factory-startup --python rig_blender.py -- dump SRC.bvh OUT.json
#       imports SRC with Blender's own BVH importer and writes every bone's head (the joint)
#       per frame, in Blender world coordinates (Z up, file units: global_scale 1)
#   blender -b --factory-startup --python rig_blender.py -- render SRC.bvh OUT_#.png F1,F2
#       a workbench render of frames F1, F2 (0-based BVH frames), one thin cylinder per bone,
#       side view; '#' in OUT becomes the frame number
import builtins
import json
import sys

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1:]
mode, src, out = argv[0], argv[1], argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
# Debian's Blender 3.4.1 runs on Python 3.11, where open(..., 'rU') is gone, and its BVH
# importer still asks for it: give that module an open() that drops the 'U'.
import io_anim_bvh.import_bvh as _ib  # noqa: E402

_ib.open = lambda f, m="r", *a, **k: builtins.open(f, m.replace("U", ""), *a, **k)
bpy.ops.import_anim.bvh(filepath=src, global_scale=1.0 if mode == "dump" else 0.01,
                        frame_start=1, use_fps_scale=False, update_scene_fps=True,
                        rotate_mode='NATIVE', axis_forward='-Z', axis_up='Y')
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
sc = bpy.context.scene

if mode == "dump":
    f0, f1 = [int(round(x)) for x in arm.animation_data.action.frame_range]
    names = [b.name for b in arm.pose.bones]
    frames = []
    for f in range(f0, f1 + 1):
        sc.frame_set(f)
        frames.append([list(arm.matrix_world @ arm.pose.bones[n].head) for n in names])
    json.dump({"names": names, "first": f0, "fps": sc.render.fps, "frames": frames},
              open(out, "w"))
    print("blender: %d frames of %d bones from %s" % (len(frames), len(names), src))
    sys.exit(0)

# render: armatures do not render, so every bone gets a thin cylinder that follows it.
arm.data.pose_position = 'REST'
bpy.context.view_layer.update()
for b in arm.data.bones:
    h, t = arm.matrix_world @ b.head_local, arm.matrix_world @ b.tail_local
    if (t - h).length < 1e-4:
        continue
    bpy.ops.mesh.primitive_cylinder_add(radius=0.012, depth=(t - h).length, location=(h + t) / 2)
    cyl = bpy.context.active_object
    cyl.rotation_mode = 'QUATERNION'
    cyl.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(t - h)
    bpy.context.view_layer.update()
    mw = cyl.matrix_world.copy()
    cyl.parent, cyl.parent_type, cyl.parent_bone = arm, 'BONE', b.name
    cyl.matrix_world = mw
arm.data.pose_position = 'POSE'
bpy.ops.mesh.primitive_plane_add(size=40, location=(0, 0, 0))
sc.render.engine = 'BLENDER_WORKBENCH'
sc.render.film_transparent = True
sc.display.shading.light = 'STUDIO'
sc.render.resolution_x, sc.render.resolution_y = 360, 480
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
cam.data.type, cam.data.ortho_scale = 'ORTHO', 2.2
sc.collection.objects.link(cam)
sc.camera = cam
for f in [int(x) for x in argv[3].split(",")]:
    sc.frame_set(f + 1)
    hips = arm.matrix_world @ arm.pose.bones[1].head
    cam.location = (hips.x + 6, hips.y - 1.5, 1.0)
    cam.rotation_euler = (Vector((hips.x, hips.y, 0.95)) - cam.location).to_track_quat(
        '-Z', 'Y').to_euler()
    sc.render.filepath = out.replace("#", str(f))
    bpy.ops.render.render(write_still=True)
