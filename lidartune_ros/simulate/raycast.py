"""Vectorised analytic ray casting of a spinning LiDAR against a :class:`World`.

Every beam of one firing column is cast along the column's horizontal direction: footprints
are intersected once per column in 2D, then each beam's height along the column decides which
wall, roof or underside it hits. A tilted sensor (roll, pitch) gives each beam its own world
elevation and azimuth: the terrain is met along the beam's own azimuth, a prism along its
column's, which moves a hit on a prism by at most tilt x its height above or below the sensor
(3 cm at 1 deg and 1.7 m), along the prism's face where the beam meets it head on.
"""

from dataclasses import dataclass

import numpy as np

from lidartune_ros.simulate.ground_cast import ground_distance
from lidartune_ros.simulate.world import BOX, World

_INF = np.inf


def _circle_spans(ox, oy, ux, uy, cx, cy, r):
    """Entry/exit horizontal distances of rays through circles, pair by pair (same shapes)."""
    rx, ry = ox - cx, oy - cy
    b = rx * ux + ry * uy
    disc = b * b - (rx * rx + ry * ry - r ** 2)
    root = np.sqrt(np.maximum(disc, 0.0))
    hit = disc > 0.0
    facing = root / np.maximum(r, 1e-9)  # |ray . wall normal| where the ray enters
    return np.where(hit, -b - root, _INF), np.where(hit, -b + root, -_INF), facing


def _box_spans(ox, oy, ux, uy, cx, cy, a, b, yaw):
    """Entry/exit horizontal distances of rays through rotated boxes, pair by pair."""
    c, s = np.cos(yaw), np.sin(yaw)
    rx, ry = ox - cx, oy - cy
    px, py = rx * c + ry * s, -rx * s + ry * c
    dx, dy = ux * c + uy * s, -ux * s + uy * c
    dx, dy = np.where(dx == 0, 1e-12, dx), np.where(dy == 0, 1e-12, dy)
    tx1, tx2 = (-a - px) / dx, (a - px) / dx
    ty1, ty2 = (-b - py) / dy, (b - py) / dy
    x_in, y_in = np.minimum(tx1, tx2), np.minimum(ty1, ty2)
    s_in = np.maximum(x_in, y_in)
    s_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    hit = s_in < s_out
    facing = np.abs(np.where(x_in > y_in, dx, dy))  # the face the ray enters
    return np.where(hit, s_in, _INF), np.where(hit, s_out, -_INF), facing


def _facing(world: World, origins: np.ndarray, azimuths: np.ndarray,
            ) -> tuple[np.ndarray, np.ndarray]:
    """(column, prism) pairs whose ray can meet the prism (a superset, never less).

    A ray from any origin within ``spread`` of the sweep's centre that meets a footprint of
    bounding radius r also meets, shifted to the centre, the disc of radius r + spread: the
    columns within the disc's half angle of its bearing. The columns sweep the azimuths in
    order, so each prism's columns are one run, found by bisection (modulo a turn).
    """
    centre = origins[len(origins) // 2, :2]
    spread = float(np.hypot(*(origins[:, :2] - centre).T).max())
    reach = np.where(world.kind == BOX, np.hypot(world.a, world.b), world.a) + spread
    dx, dy = world.cx - centre[0], world.cy - centre[1]
    dist = np.hypot(dx, dy)
    half = np.where(dist > reach, np.arcsin(np.minimum(reach / np.maximum(dist, 1e-9), 1.0)),
                    np.pi) + 1e-9
    turn = np.unwrap(azimuths)
    sign = 1.0 if turn[-1] >= turn[0] else -1.0
    turn = sign * turn  # increasing
    bearing = turn[0] + (sign * np.arctan2(dy, dx) - turn[0]) % (2 * np.pi)
    n_cols = len(turn)
    starts, stops = [], []
    for shift in (-2 * np.pi, 0.0, 2 * np.pi):
        starts.append(np.searchsorted(turn, bearing - half + shift, 'left'))
        stops.append(np.searchsorted(turn, bearing + half + shift, 'right'))
    everywhere = half >= np.pi  # the sweep's centre is inside the prism's reach
    starts, stops = np.stack(starts), np.stack(stops)
    starts[:, everywhere], stops[:, everywhere] = 0, 0
    starts[1, everywhere], stops[1, everywhere] = 0, n_cols
    counts = np.maximum(stops - starts, 0).ravel()
    pid = np.repeat(np.tile(np.arange(len(world)), 3), counts)
    first = np.repeat(starts.ravel(), counts)
    offset = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return first + offset, pid


@dataclass(frozen=True)
class Hits:
    """What each ray (C, B) met: horizontal distance (inf: no return), the surface's
    reflectivity and roughness [m], and the cosine of the incidence angle."""

    distance: np.ndarray
    intensity: np.ndarray
    roughness: np.ndarray
    cos_incidence: np.ndarray


def cast(world: World, origins: np.ndarray, azimuths: np.ndarray, tan_el: np.ndarray,
         max_range: float, beam_azimuths: np.ndarray | None = None,
         k_nearest: int = 12) -> Hits:
    """Cast every beam of every firing column.

    ``origins`` (C, 3) and world-frame ``azimuths`` (C,) per firing column; ``tan_el`` the
    tangents of the beams' world elevations, (B,) for a level sensor or (C, B), and then
    ``beam_azimuths`` (C, B) their world azimuths.
    """
    n_cols = len(origins)
    tan_el = np.broadcast_to(tan_el, (n_cols, np.shape(tan_el)[-1]))
    beam_az = azimuths[:, None] if beam_azimuths is None else beam_azimuths
    ox, oy, oz = origins.T
    prisms = _prisms(world, origins, azimuths, tan_el, max_range, k_nearest)
    bx, by = np.cos(beam_az), np.sin(beam_az)  # (C, B) or (C, 1)
    ground = ground_distance(world, ox, oy, oz, bx, by, tan_el, max_range, prisms.distance)
    on_ground = ground < prisms.distance
    cos_el = 1.0 / np.sqrt(1.0 + tan_el ** 2)
    sin_el = np.abs(tan_el) * cos_el
    # a wall, or a roof or underside
    cos_inc = np.where(prisms.cos_incidence < 1.0, prisms.cos_incidence * cos_el, sin_el)
    row, beam = np.nonzero(on_ground & np.isfinite(ground))
    if len(row):
        d = ground[row, beam]
        bx_, by_ = (np.broadcast_to(v, tan_el.shape)[row, beam] for v in (bx, by))
        gx, gy = world.terrain.gradient((ox[row] + d * bx_).astype(np.float32),
                                        (oy[row] + d * by_).astype(np.float32))
        along = gx * bx_ + gy * by_  # the ray . the terrain's normal (-gx, -gy, 1)
        cos_inc[row, beam] = np.abs(sin_el[row, beam] * np.sign(tan_el[row, beam])
                                    - cos_el[row, beam] * along) / np.sqrt(1 + gx ** 2 + gy ** 2)
    return Hits(np.where(on_ground, ground, prisms.distance),
                np.where(on_ground, world.ground_intensity, prisms.intensity),
                np.where(on_ground, world.ground_roughness, prisms.roughness), cos_inc)


def _slots(world: World, origins: np.ndarray, azimuths: np.ndarray, max_range: float,
           k_nearest: int) -> tuple[np.ndarray, ...]:
    """Per column (C, k): the horizontal entry and exit distances of the ``k`` prisms it
    enters first (nearest first; an empty slot: +inf, -inf), the |ray . wall normal| where it
    enters, and the prism's index (0 in an empty slot)."""
    ox, oy = origins[:, 0], origins[:, 1]
    ux, uy = np.cos(azimuths), np.sin(azimuths)
    n_cols = len(origins)
    col, pid = _facing(world, origins, azimuths)
    box = world.kind[pid] == BOX
    args = (ox[col], oy[col], ux[col], uy[col], world.cx[pid], world.cy[pid], world.a[pid])
    pair_in, pair_out, pair_cos = _circle_spans(*args)
    if box.any():
        box_in, box_out, box_cos = _box_spans(*(v[box] for v in args), world.b[pid[box]],
                                              world.yaw[pid[box]])
        pair_in[box], pair_out[box], pair_cos[box] = box_in, box_out, box_cos
    ahead = (pair_out > 0) & (pair_in < max_range)
    order = np.lexsort((pair_in[ahead], col[ahead]))  # by column, nearest entry first
    col, pid, pair_in, pair_out, pair_cos = (v[ahead][order] for v in (
        col, pid, pair_in, pair_out, pair_cos))
    rank = np.arange(len(col)) - np.searchsorted(col, col)  # within the column
    k = int(min(k_nearest, max(1, rank.max() + 1 if len(rank) else 1)))
    near = rank < k  # the k prisms a column enters first
    col, rank = col[near], rank[near]
    f32 = np.float32  # per ray and prism: float32 (um at 100 m) halves the memory traffic
    s_in = np.full((n_cols, k), _INF, f32)
    s_out = np.full((n_cols, k), -_INF, f32)
    wall = np.zeros((n_cols, k))
    prism = np.zeros((n_cols, k), int)
    s_in[col, rank], s_out[col, rank] = pair_in[near], pair_out[near]
    wall[col, rank], prism[col, rank] = pair_cos[near], pid[near]
    return s_in, s_out, wall, prism


def _prisms(world: World, origins: np.ndarray, azimuths: np.ndarray, tan_el: np.ndarray,
            max_range: float, k_nearest: int) -> Hits:
    """What each ray (C, B) meets of the prisms, the ground not yet looked at: the ground's
    intensity and roughness where it meets none, and in ``cos_incidence`` the |horizontal ray
    . wall normal| (1: a roof or an underside)."""
    shape = tan_el.shape
    hits = Hits(np.full(shape, _INF), np.full(shape, world.ground_intensity),
                np.full(shape, world.ground_roughness), np.ones(shape))
    if not len(world):
        return hits
    f32 = np.float32
    ox, oy, oz = origins.T
    s_in, s_out, wall, prism = _slots(world, origins, azimuths, max_range, k_nearest)
    s_in, s_out = s_in[:, None, :], s_out[:, None, :]
    zmin = world.zmin[prism][:, None, :].astype(f32)
    zmax = world.zmax[prism][:, None, :].astype(f32)
    tau, z0 = tan_el[:, :, None].astype(f32), oz[:, None, None].astype(f32)
    s0 = np.maximum(s_in, 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):  # an empty slot: inf x 0
        z_at = z0 + s0 * tau
        side = (z_at >= zmin) & (z_at <= zmax)  # where it crosses the roof's
        cap = (np.where(z_at > zmax, zmax, zmin) - z0) / tau  # or the underside's height
    hit = np.where(side, s0, cap)
    # inside the footprint (an empty slot's s_out is -inf; NaN compares False)
    hit = np.where((hit >= s0) & (hit <= s_out), hit, _INF)
    first = np.argmin(hit, axis=2)
    best = np.take_along_axis(hit, first[..., None], 2)[..., 0].astype(np.float64)
    # a wall hit below the terrain means the ray met the ground first: no return there
    col, beam = np.nonzero(np.isfinite(best))  # only the rays that hit a prism
    dist = best[col, beam]
    ux, uy = np.cos(azimuths), np.sin(azimuths)
    buried = oz[col] + dist * tan_el[col, beam] < world.terrain.height(
        (ox[col] + dist * ux[col]).astype(f32), (oy[col] + dist * uy[col]).astype(f32))
    best[col[buried], beam[buried]] = _INF
    met = np.isfinite(best)
    rows = np.arange(len(origins))[:, None]
    on_side = np.take_along_axis(side, first[..., None], 2)[..., 0]
    return Hits(best, np.where(met, world.intensity[prism][rows, first], hits.intensity),
                np.where(met, world.roughness[prism][rows, first], hits.roughness),
                np.where(met & on_side, wall[rows, first], hits.cos_incidence))
