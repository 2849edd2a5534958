"""Planar grasp analyses on polygons: graspable edge candidates, exact finger position regions and
finger-force cones (Yu, Li & Tsuji).  See :mod:`graspkit.planar.regions`."""

from .edge_candidates import EdgeCandidate, cone_edges, edge_candidate, edge_candidates, extreme_rays
from .finger_forces import FingerForces, finger_forces
from .regions import ConvexPolytope, FingerRegion, finger_position_region, finger_position_regions, pocket_edges

__all__ = [
    "EdgeCandidate",
    "cone_edges",
    "edge_candidate",
    "edge_candidates",
    "extreme_rays",
    "FingerForces",
    "finger_forces",
    "ConvexPolytope",
    "FingerRegion",
    "finger_position_region",
    "finger_position_regions",
    "pocket_edges",
]
