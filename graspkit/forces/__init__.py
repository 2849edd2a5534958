"""Least-friction equilibrium forces (Demmel & Lafferriere 1989, paper 002).

* :func:`three_finger_forces` -- three planar contacts, the section-6 Procedure (eqs. 8, 10, 11, 15).
* :func:`batch_three_finger` -- the same for N grasps at once, arrays (N, 3, 2).
* :func:`least_friction` -- n contacts, planar (exact LP) or spatial (pyramid bracket LPs), bisection on mu.
* :func:`three_finger_spatial` -- three spatial contacts by the plane reduction of section 7.1, complete.
* :mod:`graspkit.forces.pencil` -- the pencil M - mu Mbar, singular pencils, Kronecker forms (appendix A).
"""

from .batch import BatchResult, batch_three_finger
from .three_finger import Candidate, ThreeFingerResult, three_finger_forces

__all__ = ["three_finger_forces", "ThreeFingerResult", "Candidate", "batch_three_finger", "BatchResult"]

from .general import LeastFrictionResult, least_friction, three_finger_spatial  # noqa: E402

__all__ += ["least_friction", "three_finger_spatial", "LeastFrictionResult"]
