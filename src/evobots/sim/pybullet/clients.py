"""The pool of PyBullet ``DIRECT`` clients that compiled worlds take and hand back.

Each compiled world owns one client (no GUI, no renderer); a closed world's client is reset
and kept for the next compile, because evolution builds a world per individual and opening
a client costs more than building the creature in it.
"""

from __future__ import annotations

from .build import p

#: Clients of closed worlds, emptied by ``resetSimulation`` and waiting for the next
#: compile: evolution builds a world per individual, and opening a DIRECT client costs more
#: than building the creature in it.
_IDLE: list[int] = []
#: Idle clients kept at most (each holds about 25 MB); beyond that a closed world's client
#: is disconnected. A generation of the creature presets (20 bodies) fits, so a run (or a
#: sweep's next run) that closes a generation's worlds builds the next one in their clients
#: instead of connecting anew (about 20 ms each, more than building a creature).
POOL_SIZE = 24


def connect() -> int:
    """An empty DIRECT client: an idle one if there is one, else a new one."""
    while _IDLE:
        client = _IDLE.pop()
        if p.isConnected(physicsClientId=client):
            return client
    client = int(p.connect(p.DIRECT))
    _drop_renderer(client)
    return client


def _drop_renderer(client: int) -> None:
    """Unload the TinyRenderer plugin a DIRECT client starts with. It turns the shapes of
    every new body into render meshes (the ground plane's textured mesh alone costs more
    than a whole creature) for camera images this backend never takes; physics never reads
    it. Best effort: a PyBullet without the plugin just keeps what it has."""
    try:
        uid = int(p.loadPlugin("tinyRendererPlugin", physicsClientId=client))
        if uid >= 0:
            p.unloadPlugin(uid, physicsClientId=client)
    except Exception:
        pass


def release(client: int) -> None:
    """A world's client back to the pool, emptied (or disconnected when the pool is full).
    ``resetSimulation`` rebuilds Bullet's dynamics world from scratch (bodies, shapes,
    saved states and body ids all go), and :func:`~evobots.sim.pybullet.compile_world` sets
    every engine parameter it relies on again, so a pooled client steps exactly as a new
    one does."""
    try:
        if not p.isConnected(physicsClientId=client):
            return
        if len(_IDLE) < POOL_SIZE:
            p.resetSimulation(physicsClientId=client)
            _IDLE.append(client)
        else:
            p.disconnect(physicsClientId=client)
    except Exception:  # at interpreter shutdown: nothing left to release
        pass
