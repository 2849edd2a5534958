# Paper 000 (Yu, Li & Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped
# Object"), section 5 and Figure 5: a quadrilateral held by three point fingers with Coulomb
# friction on edges 1, 2 and 4, at the finger position vector l_a = [l1 l2 l4] = [2.016 6.191 1.300]
# of eq. (68) (a point of the region V_34^2 of eq. 66). Units: the paper gives none.
#
# Vertex order and edge numbering, as in the paper: edge i runs from vertex r_0i to r_0(i+1) (the
# last edge back to r_01), and a finger on edge i sits at r_i = r_0i + l_i t_i (eq. 9). The paper's
# edge data confirm this order: t_1 = (0, -1), t_2 = (1, 0), t_3 = (-0.707, 0.707), t_4 = (-1, 0),
# L = (5, 11, 7.071, 6). The vertices are counter-clockwise (signed area +42.5), so the inward
# normal of edge i is t_i turned by +90 degrees: n_1 = (1, 0), n_2 = (0, 1), n_4 = (0, -1).
#
# Friction: the text says "the coefficient of friction ... is set as 0.5", and its friction-cone
# edges agree: e_11 = (0.894, -0.447) = (n_1 -/+ 0.5 t_1)/|.|, a half-angle of atan(0.5). So mu = 0.5
# on every finger (the paper's planar point contact with friction = graspkit's planar `hard`).
#
# The fingers are at r_1 = (2, 4.984), r_2 = (8.191, 2), r_4 = (6.7, 7).
name: quadrilateral
description: >-
  Paper 000 section 5: the quadrilateral with vertices (2, 7), (2, 2), (13, 2), (8, 7) and three
  hard fingers (mu = 0.5) on edges 1, 2 and 4 at l_a = (2.016, 6.191, 1.300).
object:
  polygon:
    vertices:
      - [2, 7]                                  # r_01
      - [2, 2]                                  # r_02
      - [13, 2]                                 # r_03
      - [8, 7]                                  # r_04
contacts:
  - model: hard                                 # finger on edge 1 (r_01 -> r_02), l_1 = 2.016
    on: {edge: 1, distance: 2.016}
    mu: 0.5
  - model: hard                                 # finger on edge 2 (r_02 -> r_03), l_2 = 6.191
    on: {edge: 2, distance: 6.191}
    mu: 0.5
  - model: hard                                 # finger on edge 4 (r_04 -> r_01), l_4 = 1.300
    on: {edge: 4, distance: 1.3}
    mu: 0.5
