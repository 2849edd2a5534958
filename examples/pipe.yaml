# Paper 003 (Zheng & Qian, IJRR 24(4), 2005), section 6, EXAMPLE 2 and Figure 11: an L-shaped pipe
# held by three hard fingers with friction (PCwF), mu0 = 0.4. In the paper's own frame and units
# (mm). The paper reports zeta* = -1.4525e-1 at rho = 0 and kappa = 1 (force-closure).
#
# The pipe is three surface patches of radius 10:
#   S1 (cylinder)  r = (10 cos t, s, 10 sin t + 40),  0 <= s <= 40             params (t, s)
#   S2 (torus)     r = (10 sin a, (10 cos a + 40) cos b, (10 cos a + 40) sin b),
#                  pi/2 <= b <= pi                                              params (a, b)
#   S3 (cylinder)  r = (10 cos t, 10 sin t - 40, s),  -50 <= s <= 0             params (t, s)
# NOTE: the paper's text (converted from PDF) prints S2 as r22 = (10 cos(varphi2) + 40) cos(varphi2),
# with the same angle twice: a conversion error that swaps the torus's two angles. The minor angle
# a (around the tube, the paper's phi2) belongs inside the bracket and the major angle b (around
# the bend axis x, the paper's varphi2, in [pi/2, pi]) outside, as written above; only this
# reading reproduces the paper's r02 = (0, -21.2132, 21.2132) from (phi02, varphi02) = (pi, 3pi/4).
# graspkit's torus parameters are (minor_angle, major_angle) = (phi, varphi) in the paper's order.
units: mm
name: pipe
description: >-
  Paper 003 Example 2: an L-shaped pipe (cylinder, torus section, cylinder) with three hard
  fingers with friction, mu0 = 0.4.
object:
  surfaces:
    - type: cylinder                            # surface 0 = S1
      center: [0, 0, 40]
      axis: [0, 1, 0]
      radius: 10
      axial_range: [0, 40]
      x_axis: [1, 0, 0]
      y_axis: [0, 0, 1]
    - type: torus                               # surface 1 = S2, the bend
      center: [0, 0, 0]
      axis: [1, 0, 0]
      major_radius: 40
      minor_radius: 10
      major_range: [1.5707963267948966, 3.141592653589793]   # [pi/2, pi]
      x_axis: [0, 1, 0]
      y_axis: [0, 0, 1]
    - type: cylinder                            # surface 2 = S3
      center: [0, -40, 0]
      axis: [0, 0, 1]
      radius: 10
      axial_range: [-50, 0]
      x_axis: [1, 0, 0]
      y_axis: [0, 1, 0]
contacts:
  - model: hard                                 # C1 on S1: (phi01, varphi01) = (pi/2, 30), r01 = (0, 30, 50)
    on: {surface: 0, params: [1.5707963267948966, 30]}
    mu: 0.4
  - model: hard                                 # C2 on S2: (phi02, varphi02) = (pi, 3 pi/4), r02 = (0, -21.2132, 21.2132)
    on: {surface: 1, params: [3.141592653589793, 2.356194490192345]}
    mu: 0.4
  - model: hard                                 # C3 on S3: (phi03, varphi03) = (-pi/2, -40), r03 = (0, -50, -40)
    on: {surface: 2, params: [-1.5707963267948966, -40]}
    mu: 0.4
