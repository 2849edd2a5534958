"""Shared fixtures: the worked examples of paper 003, built from arrays (independently of the grasp files)."""

import numpy as np
import pytest

from graspkit.grasp import Grasp

SQRT3 = np.sqrt(3.0)


def wedge_grasp() -> Grasp:
    """Paper 003, Example 1 (section 6): the wedge held by 7 contacts, mm."""
    return Grasp.from_arrays(
        [(-25, 25, 15), (25, 25, 25), (25, 50, 15), (-5, 0, 15), (-5, 25, 0), (0, 15 * SQRT3, 35), (0, 35 * SQRT3, 15)],
        [(1, 0, 0), (-1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, 0, 1), (0, -1, -SQRT3), (0, -1, -SQRT3)],
        ["soft_elliptic", "hard", "hard", "frictionless", "frictionless", "frictionless", "frictionless"],
        mu=0.2,
        mu_spin=0.2,
    )


def pipe_grasp() -> Grasp:
    """Paper 003, Example 2 (section 6): the L-shaped pipe held by 3 hard contacts, mu = 0.4."""
    r = 30.0 / np.sqrt(2.0)
    return Grasp.from_arrays(
        [(0, 30, 50), (0, -r, r), (0, -50, -40)],
        [(0, 0, -1), (0, -1, 1), (0, 1, 0)],
        "hard",
        mu=0.4,
    )


@pytest.fixture
def wedge() -> Grasp:
    return wedge_grasp()


@pytest.fixture
def pipe() -> Grasp:
    return pipe_grasp()
