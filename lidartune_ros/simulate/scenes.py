"""The scenes a simulated sequence drives through (urban, forest, highway, corridor): each
places its prisms along the path, on a terrain of its own roughness."""

import numpy as np

from lidartune_ros.simulate.world import (
    BOX,
    CIRCLE,
    Prisms,
    Profile,
    Terrain,
    World,
    frames_along,
)

SCENES = ('urban', 'forest', 'highway', 'corridor')
MARGIN_M = 100.0
ROAD_CLEARANCE_M = 1.5  # nothing stands nearer the path (half a car and some)
FOLIAGE = 0.15  # m, range spread of a return from leaves (the beam enters the crown)


def _beside(pts: np.ndarray, tangent: np.ndarray, lateral: np.ndarray,
            along: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    xy = pts + normal * lateral[:, None] + tangent * np.asarray(along)[..., None]
    return xy[:, 0], xy[:, 1], np.arctan2(tangent[:, 1], tangent[:, 0])


def make_world(scene: str, path_xy: np.ndarray, rng: np.random.Generator,
               heights: np.ndarray | None = None) -> World:
    """Generate the ``scene`` world along ``path_xy`` (N x 2, metres), ``MARGIN_M`` past both
    ends (a sensor sees that far behind its first pose and ahead of its last); ``heights``:
    the path's own height (a recording's z) under the terrain's roughness."""
    if scene not in SCENES:
        raise ValueError(f'scene must be one of {", ".join(SCENES)}, but got {scene!r}')
    if len(path_xy) > 1:
        before = path_xy[0] - MARGIN_M * _unit(path_xy[1] - path_xy[0])
        after = path_xy[-1] + MARGIN_M * _unit(path_xy[-1] - path_xy[-2])
        path_xy = np.vstack([before, path_xy, after])
        heights = None if heights is None else np.concatenate([heights[:1], heights,
                                                               heights[-1:]])
    profile = None if heights is None else Profile(path_xy, np.asarray(heights, float))
    world = {'urban': _urban, 'forest': _forest, 'highway': _highway,
             'corridor': _corridor}[scene](path_xy, rng, profile)
    return world.clear_of(path_xy, ROAD_CLEARANCE_M)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-9)


def _side(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.choice([-1.0, 1.0], n)


def _urban(path_xy: np.ndarray, rng: np.random.Generator, profile: Profile | None) -> World:
    prisms = Prisms(Terrain.rough(rng, 0.02, [(0.12, 18.0), (0.04, 4.0), (0.02, 1.2)], profile))
    pts, tan = frames_along(path_xy, 14.0)
    n = len(pts)
    for side in (-1.0, 1.0):  # building rows with gaps, their façades with depth
        keep = rng.random(n) > 0.2
        lat, depth = side * rng.uniform(11.0, 16.0, n), rng.uniform(6.0, 12.0, n)
        half, height = rng.uniform(4.0, 7.5, n), rng.uniform(6.0, 25.0, n)
        x, y, yaw = _beside(pts, tan, lat + side * depth)
        prisms.add(BOX, x[keep], y[keep], half[keep], depth[keep], yaw[keep], height[keep],
                   rng.uniform(0.3, 0.6, n)[keep])
        _facade(prisms, rng, pts[keep], tan[keep], lat[keep], half[keep], height[keep], side)
        x, y, yaw = _beside(pts, tan, side * rng.uniform(30.0, 45.0, n), 7.0)  # a row behind
        prisms.add(BOX, x, y, rng.uniform(4.0, 8.0, n), rng.uniform(4.0, 8.0, n), yaw,
                   rng.uniform(8.0, 30.0, n), rng.uniform(0.3, 0.6, n))
    pts, tan = frames_along(path_xy, 19.0)  # poles
    n = len(pts)
    x, y, _ = _beside(pts, tan, _side(rng, n) * rng.uniform(5.5, 7.0, n))
    prisms.add(CIRCLE, x, y, rng.uniform(0.12, 0.25, n), 0.0, 0.0, rng.uniform(4.0, 8.0, n), 0.8)
    pts, tan = frames_along(path_xy, 8.0)  # street trees: a trunk under a crown
    keep = rng.random(len(pts)) < 0.7
    pts, tan = pts[keep], tan[keep]
    n = len(pts)
    x, y, _ = _beside(pts, tan, _side(rng, n) * rng.uniform(6.0, 9.5, n), rng.uniform(-2, 2, n))
    base = rng.uniform(2.0, 3.5, n)
    prisms.add(CIRCLE, x, y, rng.uniform(0.12, 0.3, n), 0.0, 0.0, base + 0.5, 0.35)
    prisms.add(CIRCLE, x, y, rng.uniform(1.5, 3.5, n), 0.0, 0.0, rng.uniform(3.0, 7.0, n),
               rng.uniform(0.2, 0.4, n), base=base, roughness=FOLIAGE)
    pts, tan = frames_along(path_xy, 9.0)  # parked cars: body over the road, cabin on it
    keep = rng.random(len(pts)) < 0.45
    pts, tan = pts[keep], tan[keep]
    n = len(pts)
    x, y, yaw = _beside(pts, tan, _side(rng, n) * rng.uniform(3.5, 4.5, n))
    yaw, paint = yaw + rng.normal(0, 0.05, n), rng.uniform(0.05, 0.9, n)
    prisms.add(BOX, x, y, 2.2, 0.9, yaw, 0.8, paint, base=0.3)
    prisms.add(BOX, x, y, 1.2, 0.8, yaw, 0.45, 0.1, base=1.1)  # windows: dark
    pts, tan = frames_along(path_xy, 3.0)  # sidewalk clutter: bins, bollards
    n = len(pts)
    x, y, _ = _beside(pts, tan, _side(rng, n) * rng.uniform(5.0, 10.5, n), rng.uniform(-1, 1, n))
    bush = rng.random(n) < 0.5
    for foliage, sel in ((0.0, ~bush), (FOLIAGE, bush)):
        prisms.add(CIRCLE, x[sel], y[sel], rng.uniform(0.1, 0.7, n)[sel], 0.0, 0.0,
                   rng.uniform(0.4, 1.6, n)[sel], rng.uniform(0.1, 0.9, n)[sel],
                   roughness=foliage)
    pts, tan = frames_along(path_xy, 6.0)  # hedges in front of the houses
    keep = rng.random(len(pts)) < 0.6
    n = int(keep.sum())
    x, y, yaw = _beside(pts[keep], tan[keep], _side(rng, n) * rng.uniform(9.0, 10.5, n))
    prisms.add(BOX, x, y, rng.uniform(1.5, 3.0, n), rng.uniform(0.3, 0.6, n), yaw,
               rng.uniform(0.6, 1.4, n), 0.3, roughness=FOLIAGE)
    pts, tan = frames_along(path_xy, 2.0)  # curbs
    for side in (-1.0, 1.0):
        x, y, yaw = _beside(pts, tan, np.full(len(pts), side * 4.8))
        prisms.add(BOX, x, y, 1.05, 0.12, yaw, 0.15, 0.3)
    return prisms.world()


def _facade(prisms: Prisms, rng: np.random.Generator, pts: np.ndarray, tan: np.ndarray,
            lat: np.ndarray, half: np.ndarray, height: np.ndarray, side: float) -> None:
    """Pilasters and bays (0.3 m out of the façade, full height, up to three a building, at
    random: a regular row would alias registration) and balconies (1.2 m deep parapets from
    the second floor up: overhangs) on buildings of façade ``lat``."""
    per = rng.integers(0, 4, len(pts))
    index = np.repeat(np.arange(len(pts)), per)
    along = rng.uniform(-0.9, 0.9, len(index)) * half[index]
    x, y, yaw = _beside(pts[index], tan[index], lat[index] - side * 0.15, along)
    prisms.add(BOX, x, y, rng.uniform(0.2, 1.5, len(x)), 0.15, yaw, height[index],
               rng.uniform(0.3, 0.6, len(x)))
    floors = np.maximum(((height - 4.0) / 3.0).astype(int), 0)
    has = rng.random(len(pts)) < 0.5
    index = np.repeat(np.arange(len(pts))[has], floors[has])
    if not len(index):
        return
    level = np.concatenate([np.arange(k) for k in floors[has]])
    along = rng.uniform(-0.5, 0.5, len(index)) * half[index]
    x, y, yaw = _beside(pts[index], tan[index], lat[index] - side * 0.6, along)
    prisms.add(BOX, x, y, rng.uniform(1.0, 2.0, len(index)), 0.6, yaw, 1.0,
               rng.uniform(0.2, 0.7, len(index)), base=3.0 + 3.0 * level)


def _forest(path_xy: np.ndarray, rng: np.random.Generator, profile: Profile | None) -> World:
    prisms = Prisms(Terrain.rough(rng, 0.03, [(0.8, 30.0), (0.2, 6.0), (0.06, 1.5)], profile))
    pts, tan = frames_along(path_xy, 2.5)
    n = len(pts)
    lat = _side(rng, n) * (4.5 + rng.exponential(15.0, n))
    x, y, _ = _beside(pts, tan, lat, rng.uniform(-1.2, 1.2, n))
    radius = rng.uniform(0.12, 0.45, n)
    height = rng.uniform(6.0, 18.0, n)
    prisms.add(CIRCLE, x, y, radius, 0.0, 0.0, height, 0.35)
    crown = rng.random(n) < 0.5  # canopy clutter: crowns above the trunks
    base = height[crown] * rng.uniform(0.35, 0.6, crown.sum())
    prisms.add(CIRCLE, x[crown], y[crown], rng.uniform(1.2, 3.0, crown.sum()), 0.0, 0.0,
               height[crown] - base, 0.25, base=base, roughness=FOLIAGE)
    _scatter(prisms, rng, path_xy, 1.5, (3.0, 12.0), (0.2, 0.8), (0.3, 1.2), 0.2)  # undergrowth
    return prisms.world()


def _scatter(prisms: Prisms, rng: np.random.Generator, path_xy: np.ndarray, spacing: float,
             lateral: tuple[float, float], radius: tuple[float, float],
             height: tuple[float, float], intensity: float) -> None:
    """Foliage every ``spacing`` m along the path, on a random side (ranges in metres)."""
    pts, tan = frames_along(path_xy, spacing)
    n = len(pts)
    x, y, _ = _beside(pts, tan, _side(rng, n) * rng.uniform(*lateral, n))
    prisms.add(CIRCLE, x, y, rng.uniform(*radius, n), 0.0, 0.0, rng.uniform(*height, n),
               intensity, roughness=FOLIAGE)


def _highway(path_xy: np.ndarray, rng: np.random.Generator, profile: Profile | None) -> World:
    prisms = Prisms(Terrain.rough(rng, 0.01, [(0.05, 25.0), (0.02, 3.0)], profile))
    pts, tan = frames_along(path_xy, 4.0)  # guard rails
    for side in (-1.0, 1.0):
        x, y, yaw = _beside(pts, tan, np.full(len(pts), side * 9.0))
        prisms.add(BOX, x, y, 2.1, 0.1, yaw, 0.8, 0.6)
    pts, tan = frames_along(path_xy, 45.0)  # sparse poles and signs
    n = len(pts)
    x, y, _ = _beside(pts, tan, _side(rng, n) * rng.uniform(10.0, 12.0, n))
    prisms.add(CIRCLE, x, y, 0.2, 0.0, 0.0, rng.uniform(6.0, 10.0, n), 0.8)
    _scatter(prisms, rng, path_xy, 30.0, (20.0, 45.0), (1.0, 3.0), (5.0, 12.0), 0.3)  # trees
    return prisms.world()


def _corridor(path_xy: np.ndarray, rng: np.random.Generator, profile: Profile | None) -> World:
    prisms = Prisms(Terrain(profile=profile))
    pts, tan = frames_along(path_xy, 2.0)
    for side in (-1.0, 1.0):
        x, y, yaw = _beside(pts, tan, np.full(len(pts), side * 3.2))
        prisms.add(BOX, x, y, 1.1, 0.15, yaw, 3.0, 0.5)
    pts, tan = frames_along(path_xy, 37.0)  # rare door recesses: nearly degenerate
    n = len(pts)
    x, y, yaw = _beside(pts, tan, _side(rng, n) * 2.9)
    prisms.add(BOX, x, y, 0.5, 0.2, yaw, 2.2, 0.7)
    return prisms.world()
