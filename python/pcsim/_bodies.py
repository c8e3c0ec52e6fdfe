"""Small rigid-body helpers shared by the model builders (pantograph, vehicle)."""

from __future__ import annotations


def box_inertia(m: float, a: float, b: float, c: float) -> list[float]:
    """Inertia tensor (row-major 3x3, about the centre) of a uniform box of mass m and edges
    a, b, c along the body's x, y, z axes."""
    return [m * (b * b + c * c) / 12, 0, 0, 0, m * (a * a + c * c) / 12, 0, 0, 0,
            m * (a * a + b * b) / 12]
