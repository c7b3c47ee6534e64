"""Small environments of the package, registered with Gymnasium on import."""
import gymnasium as gym

from torchrl_ndi.envs.point_reach import (
    POINT_REACH_ID,
    PointReachEnv,
    PointReachExpert,
    make_point_reach_expert,
)
from torchrl_ndi.envs.room_world import (
    ROOM_WORLD_CHAIN_ID,
    ROOM_WORLD_ENV_LAYOUTS,
    ROOM_WORLD_ID,
    ROOM_WORLD_LAYOUTS,
    RoomWorldEnv,
    room_world_expert_actions,
    room_world_layout,
    rooms_visited,
)

if POINT_REACH_ID not in gym.registry:
    gym.register(id=POINT_REACH_ID, entry_point="torchrl_ndi.envs.point_reach:PointReachEnv", max_episode_steps=50)
if ROOM_WORLD_ID not in gym.registry:
    gym.register(id=ROOM_WORLD_ID, entry_point="torchrl_ndi.envs.room_world:RoomWorldEnv", max_episode_steps=100)
if ROOM_WORLD_CHAIN_ID not in gym.registry:
    gym.register(id=ROOM_WORLD_CHAIN_ID, entry_point="torchrl_ndi.envs.room_world:RoomWorldEnv", max_episode_steps=100,
                 kwargs={"layout": "chain"})

from torchrl_ndi.envs.factory import episode_limit, make_env, make_lockstep_env  # noqa: E402

__all__ = ["make_env", "make_lockstep_env", "episode_limit", "POINT_REACH_ID", "PointReachEnv", "PointReachExpert", "make_point_reach_expert",
           "ROOM_WORLD_ID", "ROOM_WORLD_CHAIN_ID", "ROOM_WORLD_LAYOUTS", "ROOM_WORLD_ENV_LAYOUTS", "RoomWorldEnv", "room_world_layout", "room_world_expert_actions",
           "rooms_visited"]
