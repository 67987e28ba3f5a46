"""Collision primitives with exact signed distance functions (metres, negative inside).

Used for the simulator's ground-truth distance field and for checking sphere coverage. Each
primitive is expressed in its own frame: boxes centred, cylinders and capsules along z and
centred, cones with the base disc at z = 0 and the apex at z = height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telekit.geometry.transforms import invert_transform, transform_points

__all__ = ["Primitive", "union_sdf"]

KINDS = ("box", "sphere", "cylinder", "capsule", "cone")


@dataclass(frozen=True)
class Primitive:
    """A solid of one of ``KINDS`` placed at ``world_T_shape``.

    Attributes:
        kind: "box" (size = full extents x, y, z), "sphere" (radius), "cylinder"/"capsule"
            (radius, length along z; a capsule's length excludes its caps), "cone"
            (radius of the base, height).
        size: the kind's dimensions in metres as listed above.
        world_T_shape: 4×4 pose of the shape frame.
        label: who owns the shape (object or link name).
    """

    kind: str
    size: tuple[float, ...]
    world_T_shape: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown primitive kind {self.kind!r}; expected one of {KINDS}")

    def sdf(self, points_world: np.ndarray) -> np.ndarray:
        """Signed distance of (..., 3) world points."""
        p = transform_points(invert_transform(self.world_T_shape), points_world)
        return _SDF[self.kind](p, self.size)

    def sample_surface(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """(count, 3) world points on the surface (for coverage checks)."""
        candidates = rng.uniform(-1, 1, size=(count * 40, 3)) * self._half_extent()
        candidates = transform_points(self.world_T_shape, candidates + self._centre())
        d = self.sdf(candidates)
        near = candidates[np.argsort(np.abs(d))[:count * 4]]
        # project onto the surface along the numerical gradient
        for _ in range(3):
            grad = self._gradient(near)
            near = near - self.sdf(near)[:, None] * grad
        return near[rng.choice(len(near), size=count, replace=False)]

    def _gradient(self, points: np.ndarray, eps: float = 1e-5) -> np.ndarray:
        grad = np.stack([(self.sdf(points + eps * e) - self.sdf(points - eps * e)) / (2 * eps)
                         for e in np.eye(3)], axis=-1)
        return grad / np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-12)

    def _half_extent(self) -> np.ndarray:
        if self.kind == "box":
            return np.array(self.size) / 2 * 1.05
        if self.kind == "sphere":
            return np.full(3, self.size[0] * 1.05)
        if self.kind == "cone":
            r, h = self.size
            return np.array([r, r, h / 2]) * 1.05
        r, length = self.size
        extra = r if self.kind == "capsule" else 0.0
        return np.array([r, r, length / 2 + extra]) * 1.05

    def _centre(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.size[1] / 2]) if self.kind == "cone" else np.zeros(3)


def _box(p: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    q = np.abs(p) - np.asarray(size) / 2
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)


def _sphere(p: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    return np.linalg.norm(p, axis=-1) - size[0]


def _cylinder(p: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    r, length = size
    d = np.stack([np.linalg.norm(p[..., :2], axis=-1) - r, np.abs(p[..., 2]) - length / 2], -1)
    return np.minimum(d.max(axis=-1), 0) + np.linalg.norm(np.maximum(d, 0), axis=-1)


def _capsule(p: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    r, length = size
    axis_point = np.zeros_like(p)
    axis_point[..., 2] = np.clip(p[..., 2], -length / 2, length / 2)
    return np.linalg.norm(p - axis_point, axis=-1) - r


def _cone(p: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    """Exact distance to a solid cone: 2-D distance to its meridian triangle (q, z)."""
    r, h = size
    q = np.stack([np.linalg.norm(p[..., :2], axis=-1), p[..., 2]], axis=-1)
    vertices = np.array([[0.0, 0.0], [r, 0.0], [0.0, h]])
    dist = np.full(q.shape[:-1], np.inf)
    # the base and the slanted side only: the triangle's third edge is the axis, not a surface
    for a, b in ((vertices[0], vertices[1]), (vertices[1], vertices[2])):
        edge = b - a
        t = np.clip(((q - a) @ edge) / (edge @ edge), 0, 1)
        dist = np.minimum(dist, np.linalg.norm(q - (a + t[..., None] * edge), axis=-1))
    inside = (q[..., 1] >= 0) & (q[..., 0] * h + q[..., 1] * r <= r * h)
    return np.where(inside, -dist, dist)


_SDF = {"box": _box, "sphere": _sphere, "cylinder": _cylinder, "capsule": _capsule, "cone": _cone}


def union_sdf(primitives: list[Primitive], points_world: np.ndarray,
              chunk: int = 65536) -> np.ndarray:
    """Signed distance of the union of ``primitives`` at (N, 3) points (min over shapes)."""
    points_world = np.asarray(points_world, dtype=float).reshape(-1, 3)
    out = np.full(len(points_world), np.inf)
    for start in range(0, len(points_world), chunk):
        block = points_world[start:start + chunk]
        for primitive in primitives:
            out[start:start + chunk] = np.minimum(out[start:start + chunk], primitive.sdf(block))
    return out
