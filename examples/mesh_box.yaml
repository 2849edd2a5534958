# A box held by three hard fingers with friction, the object given as a triangle mesh.
#
# The mesh is meshes/box.stl (12 triangles, half extents 1.0 x 0.6 x 0.4, centred at the origin;
# the path is relative to this file's directory). Reading it needs the mesh extra:
#     pip install 'graspkit[mesh]'
#
# Each position must lie on the mesh surface within 1e-6 of the box's size (its bounding-box
# diagonal, 2.47): STL stores float32 coordinates, so the faces at y = +-0.6 sit at +-0.60000002,
# and a position written as 0.6 is 2.4e-8 away -- well inside. graspkit uses each position as
# written and takes the inward normal of the face it lies on; a normal written in the file (as for
# the first finger) is only checked against that face's, to 1e-4 rad.
#
# Two fingers pinch the end faces x = +-1 off-centre (y = 0.25), the third pushes up on the face
# y = -0.6: force-closure at mu = 0.5 (the same grasp given as arrays gives the same verdict; see
# tests/test_spec_mesh.py).
units: m
name: mesh_box
description: three hard fingers on a box given as an STL mesh
object:
  mesh:
    path: meshes/box.stl
contacts:
  - model: hard
    position: [1.0, 0.25, 0.0]
    normal: [-1, 0, 0]
    mu: 0.5
  - model: hard
    position: [-1.0, 0.25, 0.0]
    mu: 0.5
  - model: hard
    position: [0.0, -0.6, 0.1]
    mu: 0.5
