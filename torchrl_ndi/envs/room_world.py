"""Room World (Kim et al., NeurIPS 2021, appendix C.1, Figure 2): does the SAELBO spread the occupancy?

A start room is joined by one narrow pathway to ten 5 x 5 rooms. The agent moves up, down,
left or right for 100 steps; there is no reward. Maximising policy entropy alone gives a
near-uniform random walk that seldom leaves the start room; the SAELBO's MI term also asks
the occupancy to spread, so it should visit more rooms (Table 4).
"""
from __future__ import annotations

from functools import lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["RoomWorldEnv", "ROOM_WORLD_ID", "room_world_layout", "room_world_expert_actions", "rooms_visited"]

ROOM_WORLD_ID = "torchrl_ndi/RoomWorld-v0"

# actions: 0 up (+y), 1 down (-y), 2 left (-x), 3 right (+x)
_MOVES = np.array([[0, 1], [0, -1], [-1, 0], [1, 0]], dtype=np.int64)
_ROOM = 5
_ROOMS_PER_SIDE = 5
_HALLWAY_Y = 2


@lru_cache(maxsize=1)
def _cell_rooms() -> dict[tuple[int, int], int]:
    return room_world_layout()[0]


def room_world_layout() -> tuple[dict[tuple[int, int], int], tuple[int, int], dict[int, tuple[int, int]]]:
    """The grid: ``{cell: room id}``, the start cell, and each room's door cell on the pathway.

    Room ``0`` is the start room ``[0, 4] x [0, 4]``; the pathway (id ``-1``) is the row
    ``y = 2`` from ``x = 5`` to the last door; rooms ``1..5`` sit above it and ``6..10`` below,
    each ``5 x 5``, one column apart, reached through a one-cell doorway (id ``-1``) from the
    pathway. Every other cell is wall.
    """
    cells: dict[tuple[int, int], int] = {}
    for x in range(_ROOM):
        for y in range(_ROOM):
            cells[(x, y)] = 0
    doors: dict[int, tuple[int, int]] = {}
    for k in range(_ROOMS_PER_SIDE):
        x0 = _ROOM + 1 + (_ROOM + 1) * k  # rooms at x in [6 + 6k, 10 + 6k]
        door_x = x0 + _ROOM // 2
        for room, y0, door_y in ((1 + k, _HALLWAY_Y + 2, _HALLWAY_Y + 1),
                                 (1 + _ROOMS_PER_SIDE + k, _HALLWAY_Y - 2 - (_ROOM - 1), _HALLWAY_Y - 1)):
            for x in range(x0, x0 + _ROOM):
                for y in range(y0, y0 + _ROOM):
                    cells[(x, y)] = room
            cells[(door_x, door_y)] = -1
            doors[room] = (door_x, _HALLWAY_Y)
    last = max(x for x, _ in doors.values())
    for x in range(_ROOM, last + 1):
        cells[(x, _HALLWAY_Y)] = -1
    return cells, (_ROOM // 2, _ROOM // 2), doors


def rooms_visited(positions) -> int:
    """How many of the ten rooms a sequence of ``(x, y)`` cells enters (Table 4's metric).

    The start room and the pathway do not count. ``positions`` is any ``[T, 2]`` array-like
    (e.g. an episode's observations and next observations); a cell that is not free is an
    error, not a silent zero.

    Examples:
        >>> from torchrl_ndi.envs import rooms_visited
        >>> rooms_visited([[2, 2], [8, 2], [8, 3], [8, 4]])
        1
    """
    cells = _cell_rooms()  # built once: the metric runs on every collected batch
    rooms = set()
    for x, y in np.asarray(positions, dtype=np.float64).reshape(-1, 2):
        key = (int(round(x)), int(round(y)))
        if key not in cells:
            raise ValueError(f"{key} is not a free cell of Room World.")
        if cells[key] > 0:
            rooms.add(cells[key])
    return len(rooms)


def room_world_expert_actions() -> list[int]:
    """An expert that visits all ten rooms: along the pathway, one step into each room and back.

    68 steps; the rest of the 100-step episode it stays in the last room (moving into a wall).
    """
    cells, start, doors = room_world_layout()
    actions: list[int] = []
    pos = np.array(start)

    def walk(action: int, n: int) -> None:
        nonlocal pos
        for _ in range(n):
            actions.append(action)
            pos = pos + _MOVES[action]
            assert tuple(pos) in cells, "the scripted expert walked into a wall"

    walk(3, int(doors[1][0] - pos[0]))  # to the first pair of doors
    for k in range(_ROOMS_PER_SIDE):
        if k > 0:
            walk(3, int(doors[1 + k][0] - pos[0]))
        walk(0, 2)  # doorway, then into the room above
        walk(1, 4)  # back to the pathway, doorway, into the room below
        if k < _ROOMS_PER_SIDE - 1:
            walk(0, 2)  # back to the pathway
    return actions


class RoomWorldEnv(gym.Env):
    """The Room World grid (see :func:`room_world_layout`) as a Gymnasium env.

    * Observation: the agent's ``(x, y)`` cell as ``float32 [2]``.
    * Action: ``Discrete(4)``: up, down, left, right; a move into a wall leaves it in place.
    * Reward: always ``0`` (the task is the occupancy itself).
    * Start: the centre of the start room. Truncation after 100 steps (the registration).
    * ``info["rooms_visited"]``: how many of the ten rooms the episode has entered so far
      (the start room and the pathway do not count), Table 4's metric.
    """

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self._cells, self._start, self._doors = room_world_layout()
        xs = np.array([c[0] for c in self._cells]), np.array([c[1] for c in self._cells])
        self.observation_space = spaces.Box(
            low=np.array([xs[0].min(), xs[1].min()], dtype=np.float32),
            high=np.array([xs[0].max(), xs[1].max()], dtype=np.float32), dtype=np.float32,
        )
        self.action_space = spaces.Discrete(4)
        self._pos = np.array(self._start)
        self._visited: set[int] = set()

    @property
    def free_cells(self) -> np.ndarray:
        """Every cell the agent can occupy, ``[N, 2]`` float32 (to standardise a critic on)."""
        return np.array(sorted(self._cells), dtype=np.float32)

    def _info(self) -> dict:
        return {"rooms_visited": len(self._visited)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._pos = np.array(self._start)
        self._visited = set()
        return self._pos.astype(np.float32), self._info()

    def step(self, action):
        if not self.action_space.contains(int(action)):
            raise ValueError(f"Room World actions are 0 (up), 1 (down), 2 (left) or 3 (right); got {action!r}.")
        target = self._pos + _MOVES[int(action)]
        if tuple(target) in self._cells:
            self._pos = target
        room = self._cells[tuple(self._pos)]
        if room > 0:
            self._visited.add(room)
        return self._pos.astype(np.float32), 0.0, False, False, self._info()
