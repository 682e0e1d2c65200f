"""``python -m lanepilot.tools.worldshots --timing``: CPU ms a frame of ``World.render`` in a world.

Apart from ``worldshots`` (the pictures) because it measures cost, not looks.
"""

from __future__ import annotations

import numpy as np


def timing(world_name: str, frames: int = 600, step_m: float = 0.017) -> dict[str, float]:
    """CPU ms a frame (``World.render``, its default camera model) driving the oval's first metres at 30 fps
    and 0.51 m/s: the median frame (floor tiles already drawn), the mean with the tiles drawn on the way,
    and the mean cost of the three tiles around the car (tape on them)."""
    import time

    from lanepilot.sim.texture import TILE as TILE_PX
    from lanepilot.sim.trackfile import load_track
    from lanepilot.sim.world import World, WorldParams

    world = World(load_track("oval"), WorldParams(world=world_name, world_from_track=False), None)
    spent = []
    for k in range(frames):
        i = world.line.index_of(1.0 + k * step_m)
        x, y = world.line.offset_xy(0.0, np.array([i]))[0]
        world.place(float(x), float(y), float(world.line.psi[i]))
        t0 = time.thread_time()
        world.render(k)
        spent.append(time.thread_time() - t0)
    tex = world.texture
    u, v = tex.to_pixels(np.array([[world.vehicle.state.x, world.vehicle.state.y]]))[0] // TILE_PX
    t0 = time.thread_time()
    for j in range(3):
        tex.render_tile(int(v), int(u) + j - 1)
    tile = (time.thread_time() - t0) / 3
    return {"median_ms": 1000 * float(np.median(spent)), "mean_ms": 1000 * float(np.mean(spent)),
            "tiles": float(tex.tiles_rendered), "tile_ms": 1000 * tile}
