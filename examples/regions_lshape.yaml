# A non-convex L-shaped plate for `graspkit regions` (paper 000's method on a polygon with a reflex
# vertex at (1, 1)).  No contacts: the command needs only the polygon and --mu, e.g.
#
#   graspkit regions examples/regions_lshape.yaml --fingers 2 --mu 0.4
#   graspkit regions examples/regions_lshape.yaml --edges 1,3 --mu 0.4 --at 2,2 --json
#
# Edges (1-based, counter-clockwise): 1 bottom (0,0)->(4,0), 2 (4,0)->(4,1), 3 top of the foot
# (4,1)->(1,1), 4 inner side (1,1)->(1,3), 5 (1,3)->(0,3), 6 left side (0,3)->(0,0).  Edges 3 and 4
# lie in the pocket (not on the convex hull); graspkit lists them as `pocket_edges` and does not
# check whether a real finger reaches them.
name: regions_lshape
description: L-shaped plate, 4 x 3 with a 3 x 2 notch; polygon only (finger position regions).
object:
  polygon:
    vertices:
      - [0, 0]
      - [4, 0]
      - [4, 1]
      - [1, 1]
      - [1, 3]
      - [0, 3]
