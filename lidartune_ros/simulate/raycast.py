"""Vectorised analytic ray casting of a level spinning LiDAR against a :class:`World`.

The sensor is level (yaw only), so every beam of one firing column shares the column's
horizontal direction: footprints are intersected once per column in 2D, then each beam's
height along the column decides which wall, roof or underside it hits.
"""

import numpy as np

from lidartune_ros.simulate.world import BOX, CIRCLE, World

_INF = np.inf


def _circle_spans(ox, oy, ux, uy, cx, cy, r):
    """Entry/exit horizontal distances of rays (C,) through circles (M,): (C, M) each."""
    rx, ry = ox[:, None] - cx[None], oy[:, None] - cy[None]
    b = rx * ux[:, None] + ry * uy[:, None]
    disc = b * b - (rx * rx + ry * ry - r[None] ** 2)
    root = np.sqrt(np.maximum(disc, 0.0))
    hit = disc > 0.0
    return np.where(hit, -b - root, _INF), np.where(hit, -b + root, -_INF)


def _box_spans(ox, oy, ux, uy, cx, cy, a, b, yaw):
    """Entry/exit horizontal distances of rays (C,) through rotated boxes (M,)."""
    c, s = np.cos(yaw)[None], np.sin(yaw)[None]
    rx, ry = ox[:, None] - cx[None], oy[:, None] - cy[None]
    px, py = rx * c + ry * s, -rx * s + ry * c
    dx, dy = ux[:, None] * c + uy[:, None] * s, -ux[:, None] * s + uy[:, None] * c
    dx, dy = np.where(dx == 0, 1e-12, dx), np.where(dy == 0, 1e-12, dy)
    tx1, tx2 = (-a[None] - px) / dx, (a[None] - px) / dx
    ty1, ty2 = (-b[None] - py) / dy, (b[None] - py) / dy
    s_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    s_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    hit = s_in < s_out
    return np.where(hit, s_in, _INF), np.where(hit, s_out, -_INF)


def cast(world: World, origins: np.ndarray, azimuths: np.ndarray, tan_el: np.ndarray,
         max_range: float, k_nearest: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal hit distance (C, B; inf for no return) and intensity of each ray.

    ``origins`` (C, 3) and world-frame ``azimuths`` (C,) per firing column, ``tan_el`` (B,)
    the tangents of the beam elevations.
    """
    ox, oy, oz = origins[:, 0], origins[:, 1], origins[:, 2]
    ux, uy = np.cos(azimuths), np.sin(azimuths)
    n_cols, n_beams = len(origins), len(tan_el)
    best = np.full((n_cols, n_beams), _INF)
    value = np.full((n_cols, n_beams), world.ground_intensity)
    if len(world):
        circle, box = world.kind == CIRCLE, world.kind == BOX
        spans = [_circle_spans(ox, oy, ux, uy, world.cx[circle], world.cy[circle],
                               world.a[circle]),
                 _box_spans(ox, oy, ux, uy, world.cx[box], world.cy[box], world.a[box],
                            world.b[box], world.yaw[box])]
        s_in = np.concatenate([s[0] for s in spans], axis=1)
        s_out = np.concatenate([s[1] for s in spans], axis=1)
        order = np.concatenate([np.flatnonzero(circle), np.flatnonzero(box)])
        s_in = np.where((s_out > 0) & (s_in < max_range), s_in, _INF)
        k = min(k_nearest, s_in.shape[1])
        near = np.argpartition(s_in, k - 1, axis=1)[:, :k] if s_in.shape[1] > k else \
            np.broadcast_to(np.arange(k), (n_cols, k))
        f32 = np.float32  # per ray and prism: float32 (um at 100 m) halves the memory traffic
        s_in = np.take_along_axis(s_in, near, 1)[:, None, :].astype(f32)
        s_out = np.take_along_axis(s_out, near, 1)[:, None, :].astype(f32)
        prism = order[near]
        zmin = world.zmin[prism][:, None, :].astype(f32)
        zmax = world.zmax[prism][:, None, :].astype(f32)
        tau, z0 = tan_el[None, :, None].astype(f32), oz[:, None, None].astype(f32)
        s0 = np.maximum(s_in, 0.0)
        z_at = z0 + s0 * tau
        with np.errstate(divide='ignore', invalid='ignore'):
            s_top = np.where(tau < 0, (zmax - z0) / tau, _INF)
            s_bottom = np.where(tau > 0, (zmin - z0) / tau, _INF)
        hit = np.where((z_at >= zmin) & (z_at <= zmax), s0,
                       np.where(z_at > zmax, s_top, s_bottom))
        hit = np.where(np.isfinite(s_in) & (hit >= s0) & (hit <= s_out), hit, _INF)
        first = np.argmin(hit, axis=2)
        best = np.take_along_axis(hit, first[..., None], 2)[..., 0].astype(np.float64)
        # a wall hit below the terrain means the ray met the ground first: no return there
        hx, hy = ox[:, None] + best * ux[:, None], oy[:, None] + best * uy[:, None]
        with np.errstate(invalid='ignore'):
            buried = oz[:, None] + best * tan_el[None] < world.terrain.height(hx, hy)
        best = np.where(buried, _INF, best)
        value = np.where(np.isfinite(best), world.intensity[prism][
            np.arange(n_cols)[:, None], first], value)
    ground = _ground(world, ox, oy, oz, ux, uy, tan_el, max_range)
    on_ground = ground < best
    return np.where(on_ground, ground, best), np.where(on_ground, world.ground_intensity, value)


def _ground(world: World, ox, oy, oz, ux, uy, tan_el, max_range: float,
            samples: int = 4, refinements: int = 6) -> np.ndarray:
    """Horizontal distance to the terrain along each ray (C, B), inf when missed.

    The terrain stays within +-A of its plane, which brackets the first crossing; it is found
    by sampling the bracket, then refined by bisection.
    """
    terrain = world.terrain
    # float32 is plenty for the ground (mm at km) and twice as fast in the sines below
    ox, oy, oz, ux, uy = (v[:, None].astype(np.float32) for v in (ox, oy, oz, ux, uy))
    tau = tan_el[None, :].astype(np.float32)
    descent = terrain.slope_x * ux + terrain.slope_y * uy - tau  # ray's drop toward the plane
    above = oz - terrain.slope_x * ox - terrain.slope_y * oy      # sensor height over the plane
    bound = float(np.abs(terrain.waves[:, 0]).sum()) if len(terrain.waves) else 0.0
    down = descent > 1e-6
    with np.errstate(divide='ignore', invalid='ignore'):
        near = np.where(down, np.maximum((above - bound) / descent, 0.0), np.nan)
        far = np.where(down, np.minimum((above + bound) / descent, 2.0 * max_range), np.nan)
    if not bound:
        return np.where(down & (far > 0), far, _INF)

    def clearance(dist):  # ray height over the terrain
        return oz[..., None] + dist * tau[..., None] - terrain.height(
            ox[..., None] + dist * ux[..., None], oy[..., None] + dist * uy[..., None])

    fractions = np.linspace(0, 1, samples + 1, dtype=np.float32)
    steps = near[..., None] + (far - near)[..., None] * fractions
    below = clearance(steps) <= 0
    found = below.any(axis=2) & down & (far > near)
    k = np.clip(np.argmax(below, axis=2), 1, samples)
    lo = np.take_along_axis(steps, (k - 1)[..., None], 2)[..., 0]
    hi = np.take_along_axis(steps, k[..., None], 2)[..., 0]
    for _ in range(refinements):
        mid = 0.5 * (lo + hi)
        under = clearance(mid[..., None])[..., 0] <= 0
        lo, hi = np.where(under, lo, mid), np.where(under, mid, hi)
    c_lo, c_hi = (clearance(v[..., None])[..., 0] for v in (lo, hi))
    for _ in range(2):  # regula falsi steps on the bracket
        with np.errstate(divide='ignore', invalid='ignore'):
            root = np.where(c_lo > c_hi, lo + (hi - lo) * c_lo / (c_lo - c_hi), hi)
        c_root = clearance(root[..., None])[..., 0]
        under = c_root <= 0
        lo, c_lo = np.where(under, lo, root), np.where(under, c_lo, c_root)
        hi, c_hi = np.where(under, root, hi), np.where(under, c_root, c_hi)
    return np.where(found, root.astype(np.float64), _INF)
