"""Procedural worlds: a terrain height field plus vertical prisms (cylinders and boxes), each
with a reflectivity and a surface roughness (vegetation scatters the range; walls do not)."""

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

CIRCLE, BOX = 0, 1  # a prism's kind


@dataclass(frozen=True)
class Profile:
    """The ground's height along a recorded path (its z), carried sideways: a point's height
    is its two nearest path samples', weighted by inverse distance."""

    xy: np.ndarray  # (N, 2)
    z: np.ndarray   # (N,)
    tree: cKDTree = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'tree', cKDTree(self.xy))

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        k = min(2, len(self.z))
        dist, index = self.tree.query(np.column_stack([np.ravel(x), np.ravel(y)]), k=k)
        dist, index = dist.reshape(-1, k), index.reshape(-1, k)
        weight = 1.0 / np.maximum(dist, 1e-6)
        return ((self.z[index] * weight).sum(1) / weight.sum(1)).reshape(np.shape(x))

    def plane(self, x: float, y: float, radius: float) -> tuple[float, float, float]:
        """(dz/dx, dz/dy, z) of the plane through the profile's height at (x, y) that fits it
        best within ``radius`` (weighted to the near samples; no cross-track slope where the
        path is straight)."""
        near = self.tree.query_ball_point([x, y], radius)
        centre = float(self.at(np.array([x]), np.array([y]))[0])
        if len(near) < 2:
            return 0.0, 0.0, centre
        d = self.xy[near] - (x, y)
        w = np.exp(-(np.hypot(*d.T) / (0.25 * radius)) ** 2)
        a = (d * w[:, None]).T @ d
        a += 0.05 * np.trace(a) * np.eye(2)  # ridge: no slope across a straight path
        slope = np.linalg.solve(a, (d * w[:, None]).T @ (self.z[near] - centre))
        return float(slope[0]), float(slope[1]), centre


@dataclass(frozen=True)
class Terrain:
    """Ground height: a sloped plane, plus plane waves ``sum a_i*sin(k_i . (x, y) +
    phase_i)``, plus a recorded path's height ``profile`` where there is one."""

    slope_x: float = 0.0
    slope_y: float = 0.0
    waves: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # a, kx, ky, phase
    offset: float = 0.0
    profile: Profile | None = None

    @classmethod
    def rough(cls, rng: np.random.Generator, slope: float, octaves: list[tuple[float, float]],
              profile: Profile | None = None, per_octave: int = 2) -> 'Terrain':
        """Random terrain; ``octaves`` are (amplitude m, wavelength m) pairs; a ``profile``
        replaces the random slope."""
        rows = []
        for amplitude, wavelength in octaves:
            angle = rng.uniform(0, np.pi, per_octave)
            k = 2 * np.pi / wavelength * rng.uniform(0.8, 1.25, per_octave)
            rows.append(np.column_stack([np.full(per_octave, amplitude / np.sqrt(per_octave)),
                                         k * np.cos(angle), k * np.sin(angle),
                                         rng.uniform(0, 2 * np.pi, per_octave)]))
        slope_x, slope_y = rng.uniform(-slope, slope, 2)
        if profile is not None:
            slope_x = slope_y = 0.0
        return cls(slope_x, slope_y, np.concatenate(rows) if rows else np.zeros((0, 4)),
                   profile=profile)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at (x, y), in the dtype of ``x``."""
        dtype = np.result_type(x, np.float32)
        h = (self.slope_x * x + self.slope_y * y + self.offset).astype(dtype, copy=False)
        for a, kx, ky, phase in self.waves.astype(dtype):
            h += a * np.sin(kx * x + ky * y + phase)
        if self.profile is not None:
            h += self.profile.at(x, y).astype(dtype)
        return h

    def local(self, x: float, y: float, radius: float) -> 'Terrain':
        """This terrain within ``radius`` of (x, y), its profile there a plane (what the
        ray caster solves for)."""
        if self.profile is None:
            return self
        slope_x, slope_y, z = self.profile.plane(x, y, radius)
        return Terrain(self.slope_x + slope_x, self.slope_y + slope_y, self.waves,
                       self.offset + z - slope_x * x - slope_y * y)

    def gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dh/dx, dh/dy) at (x, y)."""
        gx = np.full(np.shape(x), self.slope_x, dtype=np.result_type(x, np.float32))
        gy = np.full(np.shape(x), self.slope_y, dtype=gx.dtype)
        for a, kx, ky, phase in self.waves.astype(gx.dtype):
            c = a * np.cos(kx * x + ky * y + phase)
            gx += c * kx
            gy += c * ky
        return gx, gy

    def slope_along(self, x: np.ndarray, y: np.ndarray, ux: np.ndarray,
                    uy: np.ndarray) -> np.ndarray:
        """Directional derivative of the height along (ux, uy)."""
        d = self.slope_x * ux + self.slope_y * uy
        for a, kx, ky, phase in self.waves:
            d = d + a * np.cos(kx * x + ky * y + phase) * (kx * ux + ky * uy)
        return d


@dataclass(frozen=True)
class World:
    """Terrain plus prisms: footprint (circle radius ``a`` or box half sizes ``a``, ``b``
    rotated by ``yaw``) extruded from ``zmin`` to ``zmax``; ``roughness`` [m] spreads the
    range of a return from it."""

    terrain: Terrain
    kind: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    a: np.ndarray
    b: np.ndarray
    yaw: np.ndarray
    zmin: np.ndarray
    zmax: np.ndarray
    intensity: np.ndarray
    roughness: np.ndarray
    ground_intensity: float = 0.15
    ground_roughness: float = 0.01

    def __len__(self) -> int:
        return len(self.kind)

    def near(self, x: float, y: float, radius: float) -> 'World':
        """The prisms whose footprint comes within ``radius`` of (x, y)."""
        reach = np.hypot(self.a, self.b) + radius
        keep = np.hypot(self.cx - x, self.cy - y) <= reach
        return self._only(keep, self.terrain.local(x, y, radius))

    def clear_of(self, path_xy: np.ndarray, clearance: float) -> 'World':
        """Without the prisms whose footprint comes within ``clearance`` of the path: where
        what was placed beside one stretch stands on another (a corner, a loop)."""
        samples, _ = frames_along(path_xy, 0.5)
        reach = np.where(self.kind == BOX, np.hypot(self.a, self.b), self.a) + clearance
        near = cKDTree(samples).query_ball_point(np.column_stack([self.cx, self.cy]), reach)
        prism = np.repeat(np.arange(len(self)), [len(n) for n in near])
        if not len(prism):
            return self
        d = samples[np.concatenate(near).astype(int)] - np.column_stack(
            [self.cx[prism], self.cy[prism]])
        c, s = np.cos(self.yaw[prism]), np.sin(self.yaw[prism])
        box = np.abs(np.column_stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c]))
        box -= np.column_stack([self.a[prism], self.b[prism]])
        dist = np.where(self.kind[prism] == BOX, np.hypot(*np.maximum(box, 0.0).T),
                        np.hypot(*d.T) - self.a[prism])
        closest = np.full(len(self), np.inf)
        np.minimum.at(closest, prism, dist)
        return self._only(closest >= clearance, self.terrain)

    def _only(self, keep: np.ndarray, terrain: Terrain) -> 'World':
        return World(terrain, *(getattr(self, f)[keep] for f in
                                ('kind', 'cx', 'cy', 'a', 'b', 'yaw', 'zmin', 'zmax',
                                 'intensity', 'roughness')),
                     self.ground_intensity, self.ground_roughness)


class Prisms:
    """Accumulates prisms placed relative to the path."""

    def __init__(self, terrain: Terrain) -> None:
        self.terrain = terrain
        self.rows: list[np.ndarray] = []

    def add(self, kind: int, x: np.ndarray, y: np.ndarray, a: np.ndarray, b: np.ndarray,
            yaw: np.ndarray, height: np.ndarray, intensity: np.ndarray,
            base: np.ndarray | float = 0.0, roughness: float = 0.0) -> None:
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        ground = self.terrain.height(x, y)
        n = len(x)
        base = np.broadcast_to(base, (n,))
        zmin = ground + np.where(base > 0, base, -0.5)  # grounded prisms reach below the ground
        cols = [np.full(n, kind, float), x, y, *(np.broadcast_to(v, (n,)) for v in (a, b, yaw)),
                zmin, ground + base + height, np.broadcast_to(intensity, (n,)),
                np.full(n, roughness)]
        self.rows.append(np.column_stack(cols))

    def world(self) -> World:
        data = np.concatenate(self.rows) if self.rows else np.zeros((0, 10))
        return World(self.terrain, data[:, 0].astype(int), *(data[:, i] for i in range(1, 10)))


def frames_along(path_xy: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing`` m along the path and their unit tangents."""
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    q = np.arange(0.0, s[-1] + 1e-9, spacing)
    pts = np.column_stack([np.interp(q, s, path_xy[:, 0]), np.interp(q, s, path_xy[:, 1])])
    tangent = np.gradient(pts, axis=0) if len(pts) > 1 else np.array([[1.0, 0.0]])
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    return pts, tangent
