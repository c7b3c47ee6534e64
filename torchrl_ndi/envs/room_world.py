"""Room World (Kim et al., NeurIPS 2021, appendix C.1, Figure 2): does the SAELBO spread the occupancy?

A start room sits in the middle of a narrow pathway that leads, left and right, past ten 5 x 5
rooms, each entered through a one-cell doorway. The agent moves up, down, left or right for
100 steps; there is no reward. Maximising policy entropy alone gives a near-uniform random walk
that seldom gets far from the start room; the SAELBO's MI term also asks the occupancy to
spread, so it should visit more rooms (Table 4).

The layout is calibrated on the paper's random row: a uniform random policy visits 1.3 +- 0.3
rooms in 100 steps there, counting the start room (its expert row, 10, counts the ten rooms the
expert was sent to). Here the uniform policy visits 1.23 rooms on average (4000 episodes)
counting the start room, 0.23 beside it
(``python benchmarks/room_world_table4.py --layout-only``: ``benchmarks/results/room_world_table4/random_policy.md``).

The appendix's words fit a second layout as well, ``"chain"`` (``torchrl_ndi/RoomWorld-v1``): the
pathway runs *through* the rooms, five to each side of the start room, each joined to the next by
a two-cell passage. On the first layout every side room is a dead end, and the SAELBO's optimum over
memoryless policies (computed exactly by ``benchmarks/room_world_objective.py``) picks one room
per episode and stays, about 2 rooms per episode at any ``lambda_f``; on the chain, the same kind
of optimum passes through rooms on its way out (docs: design, Room World).
"""
from __future__ import annotations

from functools import lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["RoomWorldEnv", "ROOM_WORLD_ID", "ROOM_WORLD_CHAIN_ID", "ROOM_WORLD_LAYOUTS", "ROOM_WORLD_ENV_LAYOUTS",
           "room_world_layout",
           "room_world_expert_actions", "rooms_visited", "ROOM_WORLD_ROOMS"]

ROOM_WORLD_ID = "torchrl_ndi/RoomWorld-v0"         # layout "pathway": side rooms off one pathway
ROOM_WORLD_CHAIN_ID = "torchrl_ndi/RoomWorld-v1"   # layout "chain": the pathway runs through the rooms
#: The layouts :func:`room_world_layout` builds.
ROOM_WORLD_LAYOUTS = ("pathway", "chain")
#: Each registered Room World id and its layout.
ROOM_WORLD_ENV_LAYOUTS = {ROOM_WORLD_ID: "pathway", ROOM_WORLD_CHAIN_ID: "chain"}

# actions: 0 up (+y), 1 down (-y), 2 left (-x), 3 right (+x)
_MOVES = np.array([[0, 1], [0, -1], [-1, 0], [1, 0]], dtype=np.int64)
_ROOM = 5                 # rooms are 5 x 5 (the paper's Figure 2)
_HALLWAY_Y = 2            # the pathway runs along the start room's middle row
_FIRST_DOOR = 3           # pathway cells between the start room and the first doorway column
_DOOR_SPACING = _ROOM + 1  # doorway columns one room width plus a wall apart
_CHAIN_PASSAGE = 2        # chain layout: passage cells between consecutive rooms
#: The rooms' count of Table 4's metric: the start room and the ten side rooms.
ROOM_WORLD_ROOMS = 11


@lru_cache(maxsize=None)
def _cell_rooms(layout: str) -> dict[tuple[int, int], int]:
    return room_world_layout(layout)[0]


def room_world_layout(
    layout: str = "pathway",
) -> tuple[dict[tuple[int, int], int], tuple[int, int], dict[int, tuple[int, int]]]:
    """The grid: ``{cell: room id}``, the start cell, and each room's entrance on the pathway.

    ``layout="pathway"`` (``torchrl_ndi/RoomWorld-v0``): room ``0`` is the start room ``[0, 4] x [0, 4]``. The pathway (id ``-1``) is the row
    ``y = 2`` on both sides of it, from ``x = -16`` to ``x = 20``. Its doorway columns are
    ``x = 8, 14, 20`` on the right and ``x = -4, -10, -16`` on the left; at the nearer two of each
    side a room lies above and one below the pathway, at the farthest one above only, so rooms
    ``1..5`` are on the right and ``6..10`` on the left (nearest first). A room is ``5 x 5``,
    centred on its doorway column, joined to the pathway by a one-cell doorway (id ``-1``) at
    ``y = 3`` or ``y = 1``. Every other cell is wall; no room touches another or the start room.

    ``layout="chain"`` (``torchrl_ndi/RoomWorld-v1``): the same start room, and the pathway (id ``-1``,
    ``y = 2``) runs through the rooms: two passage cells, room ``1`` (``x = 7..11``), two passage cells,
    room ``2``, and so on to room ``5`` on the right (``x = 35`` its far wall), rooms ``6..10`` mirrored
    on the left. A room's entrance is the passage cell beside it on the start room's side.

    Raises:
        ValueError: for a layout not in :data:`ROOM_WORLD_LAYOUTS`.
    """
    if layout == "chain":
        return _chain_layout()
    if layout != "pathway":
        raise ValueError(f"layout must be one of {ROOM_WORLD_LAYOUTS}, got {layout!r}.")
    cells: dict[tuple[int, int], int] = {}
    for x in range(_ROOM):
        for y in range(_ROOM):
            cells[(x, y)] = 0
    doors: dict[int, tuple[int, int]] = {}
    room = 1
    for side in (1, -1):  # right, then left
        columns = [(_ROOM - 1 + _FIRST_DOOR + 1 + _DOOR_SPACING * k) if side > 0 else (-1 - _FIRST_DOOR - _DOOR_SPACING * k)
                   for k in range(3)]
        for k, door_x in enumerate(columns):
            for up in ((True, False) if k < 2 else (True,)):
                door_y = _HALLWAY_Y + 1 if up else _HALLWAY_Y - 1
                y0 = door_y + 1 if up else door_y - _ROOM
                for x in range(door_x - _ROOM // 2, door_x + _ROOM // 2 + 1):
                    for y in range(y0, y0 + _ROOM):
                        cells[(x, y)] = room
                cells[(door_x, door_y)] = -1
                doors[room] = (door_x, _HALLWAY_Y)
                room += 1
        end = columns[-1]
        for x in (range(_ROOM, end + 1) if side > 0 else range(end, 0)):
            cells[(x, _HALLWAY_Y)] = -1
    return cells, (_ROOM // 2, _ROOM // 2), doors


def _chain_layout() -> tuple[dict[tuple[int, int], int], tuple[int, int], dict[int, tuple[int, int]]]:
    cells = {(x, y): 0 for x in range(_ROOM) for y in range(_ROOM)}
    entrances: dict[int, tuple[int, int]] = {}
    room = 1
    for side in (1, -1):  # right, then left
        edge = _ROOM - 1 if side > 0 else 0  # the last room's wall on this side
        for _ in range(5):
            for i in range(1, _CHAIN_PASSAGE + 1):
                cells[(edge + side * i, _HALLWAY_Y)] = -1
            entrances[room] = (edge + side * _CHAIN_PASSAGE, _HALLWAY_Y)
            near = edge + side * (_CHAIN_PASSAGE + 1)
            for dx in range(_ROOM):
                for y in range(_ROOM):
                    cells[(near + side * dx, y)] = room
            edge = near + side * (_ROOM - 1)
            room += 1
    return cells, (_ROOM // 2, _ROOM // 2), entrances


def rooms_visited(positions, *, count_start_room: bool = True, layout: str = "pathway") -> int:
    """How many rooms a sequence of ``(x, y)`` cells enters (Table 4's metric).

    The start room counts (as the paper's random row, 1.3 rooms, implies) unless
    ``count_start_room=False``; the pathway and doorways never do. ``positions`` is any
    ``[T, 2]`` array-like (e.g. an episode's observations and next observations); a cell that
    is not free is an error, not a silent zero. ``layout``: see :func:`room_world_layout`.

    Examples:
        >>> from torchrl_ndi.envs import rooms_visited
        >>> rooms_visited([[2, 2], [8, 2], [8, 3], [8, 4]])
        2
        >>> rooms_visited([[2, 2], [8, 2], [8, 3], [8, 4]], count_start_room=False)
        1
    """
    cells = _cell_rooms(layout)  # built once: the metric runs on every collected batch
    rooms = set()
    for x, y in np.asarray(positions, dtype=np.float64).reshape(-1, 2):
        key = (int(round(x)), int(round(y)))
        if key not in cells:
            raise ValueError(f"{key} is not a free cell of Room World.")
        if cells[key] > 0 or (count_start_room and cells[key] == 0):
            rooms.add(cells[key])
    return len(rooms)


def room_world_expert_actions(layout: str = "pathway") -> list[int]:
    """An expert that visits all ten rooms: right along the pathway, one step into each room, then left.

    ``"pathway"``: 92 steps; the rest of the 100-step episode it stays in the last room (moving into
    a wall). ``"chain"``: right into the fifth room, then left into the tenth, 99 steps.
    """
    if layout == "chain":
        cells, start, entrances = room_world_layout("chain")
        right = entrances[5][0] + 1 - start[0]  # into room 5's nearest column
        left = right + start[0] - (entrances[10][0] - 1)  # back, into room 10's nearest column
        return [3] * right + [2] * left
    cells, start, doors = room_world_layout(layout)
    actions: list[int] = []
    pos = np.array(start)

    def walk(action: int, n: int) -> None:
        nonlocal pos
        for _ in range(n):
            actions.append(action)
            pos = pos + _MOVES[action]
            assert tuple(pos) in cells, "the scripted expert walked into a wall"

    columns = []  # (doorway column, rooms at it), right side then left, nearest first
    for side_rooms in (range(1, 6), range(6, 11)):
        for x in dict.fromkeys(doors[r][0] for r in side_rooms):
            columns.append((x, sum(doors[r][0] == x for r in side_rooms)))
    for k, (door_x, rooms_here) in enumerate(columns):
        walk(3 if door_x > pos[0] else 2, abs(int(door_x - pos[0])))  # along the pathway (the start cell is on it)
        walk(0, 2)  # doorway, then into the room above
        if k == len(columns) - 1:
            break  # the last room: stay
        if rooms_here == 2:
            walk(1, 4)  # back through the pathway into the room below
        walk(0 if rooms_here == 2 else 1, 2)  # back to the pathway
    return actions


class RoomWorldEnv(gym.Env):
    """The Room World grid (see :func:`room_world_layout`) as a Gymnasium env.

    * Observation: the agent's ``(x, y)`` cell as ``float32 [2]``.
    * Action: ``Discrete(4)``: up, down, left, right; a move into a wall leaves it in place.
    * Reward: always ``0`` (the task is the occupancy itself).
    * Start: the centre of the start room. Truncation after 100 steps (the registration).
    * ``layout``: ``"pathway"`` (default, ``torchrl_ndi/RoomWorld-v0``) or ``"chain"``
      (``torchrl_ndi/RoomWorld-v1``); see :func:`room_world_layout`.
    * ``info["rooms_visited"]``: how many rooms the episode has entered so far, the start room
      included (Table 4's metric, at most 11); ``info["side_rooms_visited"]``: the ten others only.
    """

    metadata = {"render_modes": []}

    def __init__(self, layout: str = "pathway") -> None:
        self.layout = layout
        self._cells, self._start, self._doors = room_world_layout(layout)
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
        side = len(self._visited - {0})
        return {"rooms_visited": len(self._visited), "side_rooms_visited": side}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._pos = np.array(self._start)
        self._visited = {0}  # it starts in the start room
        return self._pos.astype(np.float32), self._info()

    def step(self, action):
        if not self.action_space.contains(int(action)):
            raise ValueError(f"Room World actions are 0 (up), 1 (down), 2 (left) or 3 (right); got {action!r}.")
        target = self._pos + _MOVES[int(action)]
        if tuple(target) in self._cells:
            self._pos = target
        room = self._cells[tuple(self._pos)]
        if room >= 0:
            self._visited.add(room)
        return self._pos.astype(np.float32), 0.0, False, False, self._info()
