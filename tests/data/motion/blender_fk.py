"""Global joint positions of a BVH file computed by Blender's own BVH importer (an independent
implementation of BVH forward kinematics), for tests/motion/bvh_test.cpp.

Run (Blender 3.4, headless):
  blender -b --factory-startup --python tests/data/motion/blender_fk.py -- \
      tests/data/motion/pymo_walk_120fps.bvh tests/data/motion/pymo_walk_blender_fk.csv 4
Imports with axis conversion off (file axes = Blender axes, forward Y up Z, scale 1), native
Euler orders, then for every STEP-th frame (0-based frame index f, Blender frame f + 1) writes
the world-space head of every pose bone (= the joint's global position). Columns: frame, then
<joint>_X,<joint>_Y,<joint>_Z in file order.
"""
import sys

import builtins

import bpy

# Debian's Blender 3.4 importer opens the file with mode "rU", which Python 3.11 rejects;
# drop the obsolete "U" (same meaning) and leave the importer otherwise untouched.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

argv = sys.argv[sys.argv.index("--") + 1:]
src, out, step = argv[0], argv[1], int(argv[2])
bpy.ops.import_anim.bvh(filepath=src, axis_forward="Y", axis_up="Z", global_scale=1.0,
                        rotate_mode="NATIVE", frame_start=1, use_fps_scale=False,
                        update_scene_fps=False, update_scene_duration=True)
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
# Joint order as in the file: Blender keeps the armature's bones in creation (file) order.
names = [b.name for b in arm.data.bones]
with open(src) as f:
    frames = int(next(l for l in f if l.strip().startswith("Frames:")).split()[1])
rows = []
for fi in range(0, frames, step):
    bpy.context.scene.frame_set(fi + 1)
    row = [str(fi)]
    for n in names:
        p = arm.matrix_world @ arm.pose.bones[n].head
        row += ["%.9g" % p.x, "%.9g" % p.y, "%.9g" % p.z]
    rows.append(",".join(row))
with open(out, "w") as f:
    f.write(",".join(["frame"] + ["%s_%s" % (n, a) for n in names for a in "XYZ"]) + "\n")
    f.write("\n".join(rows) + "\n")
print("wrote", out, len(rows), "frames", len(names), "joints")
