"""Vectorised analytic ray casting of a level spinning LiDAR against a :class:`World`.

The sensor is level (yaw only), so every beam of one firing column shares the column's
horizontal direction: footprints are intersected once per column in 2D, then each beam's
height along the column decides which wall, roof or underside it hits.
"""

import numpy as np

from lidartune_ros.simulate.world import BOX, World

_INF = np.inf


def _circle_spans(ox, oy, ux, uy, cx, cy, r):
    """Entry/exit horizontal distances of rays through circles, pair by pair (same shapes)."""
    rx, ry = ox - cx, oy - cy
    b = rx * ux + ry * uy
    disc = b * b - (rx * rx + ry * ry - r ** 2)
    root = np.sqrt(np.maximum(disc, 0.0))
    hit = disc > 0.0
    return np.where(hit, -b - root, _INF), np.where(hit, -b + root, -_INF)


def _box_spans(ox, oy, ux, uy, cx, cy, a, b, yaw):
    """Entry/exit horizontal distances of rays through rotated boxes, pair by pair."""
    c, s = np.cos(yaw), np.sin(yaw)
    rx, ry = ox - cx, oy - cy
    px, py = rx * c + ry * s, -rx * s + ry * c
    dx, dy = ux * c + uy * s, -ux * s + uy * c
    dx, dy = np.where(dx == 0, 1e-12, dx), np.where(dy == 0, 1e-12, dy)
    tx1, tx2 = (-a - px) / dx, (a - px) / dx
    ty1, ty2 = (-b - py) / dy, (b - py) / dy
    s_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    s_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    hit = s_in < s_out
    return np.where(hit, s_in, _INF), np.where(hit, s_out, -_INF)


def _facing(world: World, origins: np.ndarray, azimuths: np.ndarray) -> np.ndarray:
    """(C, M) mask of the columns whose ray can meet each prism (a superset, never less).

    A ray from any origin within ``spread`` of the sweep's centre that meets a footprint of
    bounding radius r also meets, shifted to the centre, the disc of radius r + spread.
    """
    centre = origins[len(origins) // 2, :2]
    spread = float(np.hypot(*(origins[:, :2] - centre).T).max())
    reach = np.where(world.kind == BOX, np.hypot(world.a, world.b), world.a) + spread
    dx, dy = world.cx - centre[0], world.cy - centre[1]
    dist = np.hypot(dx, dy)
    half = np.where(dist > reach, np.arcsin(np.minimum(reach / np.maximum(dist, 1e-9), 1.0)),
                    np.pi)
    off = np.abs((azimuths[:, None] - np.arctan2(dy, dx)[None] + np.pi) % (2 * np.pi) - np.pi)
    return off <= half[None] + 1e-9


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
        col, pid = np.nonzero(_facing(world, origins, azimuths))
        box = world.kind[pid] == BOX
        args = (ox[col], oy[col], ux[col], uy[col], world.cx[pid], world.cy[pid], world.a[pid])
        pair_in, pair_out = _circle_spans(*args)
        if box.any():
            box_in, box_out = _box_spans(*(v[box] for v in args), world.b[pid[box]],
                                         world.yaw[pid[box]])
            pair_in[box], pair_out[box] = box_in, box_out
        s_in = np.full((n_cols, len(world)), _INF)
        s_out = np.full((n_cols, len(world)), -_INF)
        s_in[col, pid], s_out[col, pid] = pair_in, pair_out
        ahead = (s_out > 0) & (s_in < max_range)
        s_in = np.where(ahead, s_in, _INF)
        k = int(min(k_nearest, max(1, ahead.sum(axis=1).max())))  # prisms a column can meet
        near = np.argpartition(s_in, k - 1, axis=1)[:, :k] if s_in.shape[1] > k else \
            np.broadcast_to(np.arange(k), (n_cols, k))
        f32 = np.float32  # per ray and prism: float32 (um at 100 m) halves the memory traffic
        s_in = np.take_along_axis(s_in, near, 1)[:, None, :].astype(f32)
        s_out = np.take_along_axis(s_out, near, 1)[:, None, :].astype(f32)
        prism = near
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
        col, beam = np.nonzero(np.isfinite(best))  # only the rays that hit a prism
        dist = best[col, beam]
        buried = oz[col] + dist * tan_el[beam] < world.terrain.height(
            (ox[col] + dist * ux[col]).astype(f32), (oy[col] + dist * uy[col]).astype(f32))
        best[col[buried], beam[buried]] = _INF
        value = np.where(np.isfinite(best), world.intensity[prism][
            np.arange(n_cols)[:, None], first], value)
    ground = _ground(world, ox, oy, oz, ux, uy, tan_el, max_range)
    on_ground = ground < best
    return np.where(on_ground, ground, best), np.where(on_ground, world.ground_intensity, value)


def _pick(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` where ``mask`` is 1, ``b`` where 0, for finite values; faster than np.where,
    which branches per element on masks as irregular as these."""
    return b + mask * (a - b)


def _ground(world: World, ox, oy, oz, ux, uy, tan_el, max_range: float,
            samples: int = 4, bisections: int = 6, illinois: int = 3) -> np.ndarray:
    """Horizontal distance to the terrain along each ray (C, B), inf when missed.

    The terrain stays within +-A of its plane, which brackets the first crossing; the bracket
    is sampled, narrowed by bisection, then closed by Illinois (regula falsi) steps. Along a
    column every beam sees the same terrain profile, whose wave phases are linear in the
    horizontal distance: they are set up once per column, not per ray and step.
    """
    terrain = world.terrain
    f32 = np.float32  # plenty for the ground (mm at km) and twice as fast in the sines below
    ox, oy, oz, ux, uy = (v[:, None].astype(f32) for v in (ox, oy, oz, ux, uy))
    tau = tan_el[None, :].astype(f32)
    descent = terrain.slope_x * ux + terrain.slope_y * uy - tau  # ray's drop toward the plane
    above = oz - terrain.slope_x * ox - terrain.slope_y * oy      # sensor height over the plane
    bound = float(np.abs(terrain.waves[:, 0]).sum()) if len(terrain.waves) else 0.0
    down = descent > 1e-6
    with np.errstate(divide='ignore', invalid='ignore'):
        near = np.where(down, np.maximum((above - bound) / descent, 0.0), 0.0)
        far = np.where(down, np.minimum((above + bound) / descent, 2.0 * max_range), 0.0)
    if not bound:
        return np.where(down & (far > 0), far.astype(np.float64), _INF)
    waves = terrain.waves.astype(f32)
    phase0 = ox * waves[:, 1] + oy * waves[:, 2] + waves[:, 3]  # (C, W)
    omega = ux * waves[:, 1] + uy * waves[:, 2]                   # (C, W)

    def clearance(dist):  # (C, B): ray height over the terrain; in place, no temporaries
        c, wave = above - dist * descent, np.empty_like(dist)
        for w, amplitude in enumerate(waves[:, 0]):
            np.multiply(dist, omega[:, w, None], out=wave)
            wave += phase0[:, w, None]
            np.sin(wave, out=wave)
            wave *= amplitude
            c -= wave
        return c

    lo = hi = near
    c_lo = c_hi = clearance(near)
    found = np.zeros(near.shape, f32)  # 1.0 once the bracket [lo, hi] holds the crossing
    for i in range(1, samples + 1):  # the first sample at or below the terrain ends the bracket
        dist = near + (far - near) * (i / samples)
        c = clearance(dist)
        crossed = (1.0 - found) * (c <= 0)
        lo, c_lo = _pick(crossed, hi, lo), _pick(crossed, c_hi, c_lo)
        hi, c_hi = _pick(found, hi, dist), _pick(found, c_hi, c)
        found += crossed
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        c = clearance(mid)
        under = (c <= 0).astype(f32)
        lo, c_lo = _pick(under, lo, mid), _pick(under, c_lo, c)
        hi, c_hi = _pick(under, mid, hi), _pick(under, c, c_hi)

    def secant():  # inside a bracket c_lo > 0 >= c_hi
        return lo + (hi - lo) * c_lo / (c_lo - c_hi)

    kept_lo = kept_hi = np.zeros(near.shape, f32)  # Illinois: halve the value at an end
    with np.errstate(divide='ignore', invalid='ignore'):  # that stays twice in a row
        for _ in range(illinois):
            root = secant()
            c = clearance(root)
            under = (c <= 0).astype(f32)
            c_lo = c_lo * (1.0 - 0.5 * under * kept_lo)
            c_hi = c_hi * (1.0 - 0.5 * (1.0 - under) * kept_hi)
            kept_lo, kept_hi = under, 1.0 - under
            lo, c_lo = _pick(under, lo, root), _pick(under, c_lo, c)
            hi, c_hi = _pick(under, root, hi), _pick(under, c, c_hi)
        root = secant()
    return np.where((found > 0) & down & (far > near), root.astype(np.float64), _INF)
