"""Child script (the project's Python with bpy): write a small .blend that names files besides
itself, as a hostile or an ordinary real-world file would.

    python hostile_blend.py OUT.blend SPEC.json

SPEC: {"imports": [path, ...]}  a Geometry Nodes "Import Text" node per path, its text turned
      into filled glyphs joined to a plane (so what it reads becomes triangles);
      {"images": [{"name": N, "path": P, "source": "FILE" | "TILED", "tiles": [1001, ...]}]}
      image datablocks with those paths (kept with a fake user, not loaded);
      {"empties": true} a curve without splines, an empty text, a metaball and an empty mesh
      beside the plane. The scene: 64 x 36, a camera, a sun.
"""

import json
import sys

import bpy

out, spec = sys.argv[-2], json.loads(open(sys.argv[-1]).read())
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y = 64, 36
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
sc.collection.objects.link(cam)
cam.location = (0, 0, 8)
sc.camera = cam
sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
sc.collection.objects.link(sun)
bpy.ops.mesh.primitive_plane_add(size=6)
plane = bpy.context.object
plane.name = spec.get("plane_name", "Plane")

if spec.get("imports"):
    g = bpy.data.node_groups.new("Imp", "GeometryNodeTree")
    g.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    g.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    gi, go = g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")
    join = g.nodes.new("GeometryNodeJoinGeometry")
    g.links.new(gi.outputs[0], join.inputs[0])
    for k, path in enumerate(spec["imports"]):
        imp = g.nodes.new("GeometryNodeImportText")
        imp.name = f"Import Text {k}"
        imp.inputs["Path"].default_value = path
        s2c = g.nodes.new("GeometryNodeStringToCurves")
        s2c.inputs["Size"].default_value = 0.5
        real = g.nodes.new("GeometryNodeRealizeInstances")
        fill = g.nodes.new("GeometryNodeFillCurve")
        g.links.new(imp.outputs[0], s2c.inputs["String"])
        g.links.new(s2c.outputs["Curve Instances"], real.inputs[0])
        g.links.new(real.outputs[0], fill.inputs[0])
        g.links.new(fill.outputs[0], join.inputs[0])
    g.links.new(join.outputs[0], go.inputs[0])
    plane.modifiers.new("GN", "NODES").node_group = g

for im in spec.get("images", []):
    img = bpy.data.images.new(im["name"], 4, 4, tiled=im.get("source") == "TILED")
    img.source = im.get("source", "FILE")
    img.filepath = im["path"]
    for n in im.get("tiles", [])[1:]:
        img.tiles.new(tile_number=n)
    img.use_fake_user = True

if spec.get("empties"):
    curve = bpy.data.curves.new("NoSplines", "CURVE")
    sc.collection.objects.link(bpy.data.objects.new("NoSplines", curve))
    text = bpy.data.curves.new("EmptyText", "FONT")
    text.body = ""
    sc.collection.objects.link(bpy.data.objects.new("EmptyText", text))
    ball = bpy.data.metaballs.new("Ball")
    ball.elements.new()
    sc.collection.objects.link(bpy.data.objects.new("Ball", ball))
    nothing = bpy.data.metaballs.new("NoElements")
    sc.collection.objects.link(bpy.data.objects.new("NoElements", nothing))
    sc.collection.objects.link(bpy.data.objects.new("EmptyMesh", bpy.data.meshes.new("EmptyMesh")))

# as written: a relative remap would tidy the paths (an attacker's file keeps them)
bpy.ops.wm.save_as_mainfile(filepath=out, relative_remap=False)
