"""Where rays meet a simulated world's terrain: a height field of waves over a plane, the
first crossing along each ray bracketed and solved in float32, all rays at once."""

from collections.abc import Callable

import numpy as np

from lidartune_ros.simulate.world import World


def _pick(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` where ``mask`` is 1, ``b`` where 0, for finite values; faster than np.where,
    which branches per element on masks as irregular as these."""
    return b + mask * (a - b)


def ground_distance(world: World, ox, oy, oz, ux, uy, tan_el, max_range: float,
            limit: np.ndarray | None = None, samples: int = 4, bisections: int = 6,
            illinois: int = 3) -> np.ndarray:
    """Horizontal distance to the terrain along each ray (C, B), inf when missed; ``ux``,
    ``uy`` its horizontal direction, (C, B) or (C, 1) (a level sensor's column). Rays whose
    bracket starts past ``limit`` (C, B) (a prism met first) are not solved: inf.

    The terrain stays within +-A of its plane, which brackets the first crossing
    (:func:`_first_crossing`). The wave phases are linear in the horizontal distance along a
    ray: they are set up once per ray, not per step.
    """
    terrain = world.terrain
    f32 = np.float32  # plenty for the ground (mm at km) and twice as fast in the sines below
    tau = np.asarray(tan_el, dtype=f32)  # (C, B)
    ox, oy, oz = (np.broadcast_to(v.astype(f32)[:, None], tau.shape) for v in (ox, oy, oz))
    ux, uy = (np.broadcast_to(v.astype(f32), tau.shape) for v in (ux, uy))
    # NumPy scalars are not weak: a float64 slope would turn every array below into float64
    slope_x, slope_y, offset = (f32(v) for v in (terrain.slope_x, terrain.slope_y,
                                                 terrain.offset))
    descent = slope_x * ux + slope_y * uy - tau  # ray's drop toward the plane
    above = oz - slope_x * ox - slope_y * oy - offset  # over the plane
    bound = float(np.abs(terrain.waves[:, 0]).sum()) if len(terrain.waves) else 0.0
    down = descent > 1e-6
    with np.errstate(divide='ignore', invalid='ignore'):
        near = np.where(down, np.maximum((above - bound) / descent, 0.0), 0.0)
        far = np.where(down, np.minimum((above + bound) / descent, 2.0 * max_range), 0.0)
    if not bound:
        return np.where(down & (far > 0), far.astype(np.float64), np.inf)
    solve = down & (far > near)
    if limit is not None:
        solve &= near < limit
    rays = np.nonzero(solve)
    out = np.full(tau.shape, np.inf)
    if not len(rays[0]):
        return out
    ox, oy, ux, uy, above, descent, near, far = (v[rays] for v in (
        ox, oy, ux, uy, above, descent, near, far))
    waves = terrain.waves.astype(f32)
    phase0 = ox * waves[:, 1:2] + oy * waves[:, 2:3] + waves[:, 3:4]  # (W, rays)
    omega = ux * waves[:, 1:2] + uy * waves[:, 2:3]

    def clearance(dist):  # ray height over the terrain; in place, no temporaries
        c, wave = above - dist * descent, np.empty_like(dist)
        for w, amplitude in enumerate(waves[:, 0]):
            np.multiply(dist, omega[w], out=wave)
            wave += phase0[w]
            np.sin(wave, out=wave)
            wave *= amplitude
            c -= wave
        return c

    root, found = _first_crossing(clearance, near, far, samples, bisections, illinois)
    out[rays] = np.where(found > 0, root, np.inf)
    return out


def _first_crossing(clearance: Callable[[np.ndarray], np.ndarray], near: np.ndarray,
                    far: np.ndarray, samples: int, bisections: int,
                    illinois: int) -> tuple[np.ndarray, np.ndarray]:
    """The first distance in [near, far] where ``clearance`` (> 0 above the terrain) drops
    to 0, and 1.0 where one was found (0.0: none): the bracket sampled, narrowed by
    bisection, then closed by Illinois (regula falsi) steps."""
    f32 = np.float32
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
    return root, found
