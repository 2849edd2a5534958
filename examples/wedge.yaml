# Paper 003 (Zheng & Qian, "Coping with the grasping uncertainties in force-closure analysis",
# IJRR 24(4), 2005), section 6, EXAMPLE 1 and Figure 7: a wedge held by a seven-fingered hand.
# In the paper's own frame and units (mm). The paper reports zeta* = -6.1697e-2 at rho = 0 and
# kappa = 1 (force-closure).
#
# 50*sqrt(3) = 86.60254037844386, 15*sqrt(3) = 25.980762113533157, 35*sqrt(3) = 60.6217782649107.
units: mm
name: wedge
description: >-
  Paper 003 Example 1: a wedge with one soft finger (C1), two hard fingers with friction
  (C2, C3) and four frictionless fingers (C4-C7); mu0 = 0.2, mu_s0 = 0.2 mm.
object:
  polyhedron:
    vertices:                                   # the paper's V1..V6 (0-based indices 0..5 here)
      - [25, 86.60254037844386, 0]              # 0: V1 (25, 50 sqrt3, 0)
      - [-25, 86.60254037844386, 0]             # 1: V2 (-25, 50 sqrt3, 0)
      - [-25, 0, 50]                            # 2: V3
      - [25, 0, 50]                             # 3: V4
      - [25, 0, 0]                              # 4: V5
      - [-25, 0, 0]                             # 5: V6
    faces:                                      # counter-clockwise seen from outside
      - [1, 5, 2]                               # face 0: x = -25 (V2 V6 V3), C1
      - [0, 3, 4]                               # face 1: x = 25 (V1 V4 V5), C2 and C3
      - [5, 4, 3, 2]                            # face 2: y = 0 (V6 V5 V4 V3), C4
      - [4, 5, 1, 0]                            # face 3: z = 0 (V5 V6 V2 V1), C5
      - [0, 1, 2, 3]                            # face 4: y + sqrt3 z = 50 sqrt3 (V1 V2 V3 V4), C6 and C7
contacts:
  # The normals are optional here (the face supplies them); they are given so the file states the
  # paper's inward normals, and the reader checks them against the faces.
  - model: soft_elliptic                        # C1, SFC (elliptic torsion limit, eq. 9)
    position: [-25, 25, 15]
    normal: [1, 0, 0]
    mu: 0.2
    mu_spin: 0.2                                # mm
  - model: hard                                 # C2, PCwF
    position: [25, 25, 25]
    normal: [-1, 0, 0]
    mu: 0.2
  - model: hard                                 # C3, PCwF
    position: [25, 50, 15]
    normal: [-1, 0, 0]
    mu: 0.2
  - model: frictionless                         # C4, FPC
    position: [-5, 0, 15]
    normal: [0, 1, 0]
  - model: frictionless                         # C5, FPC
    position: [-5, 25, 0]
    normal: [0, 0, 1]
  - model: frictionless                         # C6, FPC at (0, 15 sqrt3, 35)
    position: [0, 25.980762113533157, 35]
    normal: [0, -0.5, -0.8660254037844386]      # -(0, 1, sqrt3)/2
  - model: frictionless                         # C7, FPC at (0, 35 sqrt3, 15)
    position: [0, 60.6217782649107, 15]
    normal: [0, -0.5, -0.8660254037844386]
