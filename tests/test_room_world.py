"""Room World: the layout of appendix C.1, its metric, its expert, and the discrete SAC learner."""
from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.agents import make_discrete_sac_actor, make_discrete_sac_loss, make_discrete_sac_qvalue
from torchrl_ndi.envs import ROOM_WORLD_ID, make_env, room_world_expert_actions, room_world_layout, rooms_visited
from torchrl_ndi.training import SACUpdater


def _neighbours(cell, cells):
    x, y = cell
    return [c for c in ((x, y + 1), (x, y - 1), (x - 1, y), (x + 1, y)) if c in cells]


def test_layout_is_a_start_room_on_one_pathway_to_ten_5x5_rooms():
    cells, start, doors = room_world_layout()
    sizes = Counter(cells.values())
    assert sizes[0] == 25 and all(sizes[r] == 25 for r in range(1, 11)) and set(sizes) == {-1, *range(11)}
    assert cells[start] == 0
    for room in range(1, 11):  # each room touches the pathway cells through exactly one doorway
        room_cells = [c for c, r in cells.items() if r == room]
        exits = {n for c in room_cells for n in _neighbours(c, cells) if cells[n] != room}
        assert len(exits) == 1 and cells[exits.pop()] == -1
        xs, ys = zip(*room_cells)
        assert max(xs) - min(xs) == 4 and max(ys) - min(ys) == 4
    # the start room leaves through two pathway cells only (left and right), and every cell is reachable
    start_exits = {n for c, r in cells.items() if r == 0 for n in _neighbours(c, cells) if cells[n] != 0}
    assert start_exits == {(-1, 2), (5, 2)} and all(cells[n] == -1 for n in start_exits)
    seen, frontier = {start}, [start]
    while frontier:
        for n in _neighbours(frontier.pop(), cells):
            if n not in seen:
                seen.add(n)
                frontier.append(n)
    assert seen == set(cells)


def test_expert_visits_all_rooms_and_random_walk_rarely_leaves():
    env = gym.make(ROOM_WORLD_ID)
    env.reset(seed=0)
    actions = room_world_expert_actions()
    assert len(actions) <= 100
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        assert reward == 0.0 and not terminated
    assert info["rooms_visited"] == 11 and info["side_rooms_visited"] == 10
    rng = np.random.default_rng(0)
    visits, side = [], []
    for _ in range(400):
        env.reset()
        truncated = False
        while not truncated:
            *_, truncated, info = env.step(int(rng.integers(4)))
        visits.append(info["rooms_visited"])
        side.append(info["side_rooms_visited"])
    # the paper's random policy: 1.3 +- 0.3 rooms (counting the start room); ours 1.23 over 4000 episodes
    assert 1.1 < np.mean(visits) < 1.4 and np.mean(side) < 0.4


def test_rooms_visited_counts_rooms_not_the_pathway_and_rejects_walls():
    assert rooms_visited([[2, 2], [5, 2], [8, 2]]) == 1
    assert rooms_visited([[2, 2], [5, 2], [8, 2]], count_start_room=False) == 0
    assert rooms_visited(torch.tensor([[8.0, 4.0], [8.0, 5.0], [8.0, 0.0], [8.0, 4.0]])) == 2
    with pytest.raises(ValueError, match="not a free cell"):
        rooms_visited([[5, 5]])
    with pytest.raises(ValueError, match="actions are 0"):
        gym.make(ROOM_WORLD_ID).unwrapped.step(7)


def test_room_world_torchrl_env_and_discrete_sac_update():
    env = make_env(ROOM_WORLD_ID, seed=0)
    check_env_specs(env)
    obs_spec, action_spec = env.observation_spec["observation"], env.action_spec
    actor = make_discrete_sac_actor(obs_spec, action_spec, hidden_sizes=(16,))
    qvalue = make_discrete_sac_qvalue(obs_spec, action_spec, hidden_sizes=(16,))
    batch = env.rollout(100, actor).reshape(-1)
    assert batch.shape[0] == 100 and not batch["next", "done"][:-1].any() and batch["next", "truncated"][-1]
    for fixed_alpha in (None, 1.0):
        loss, target = make_discrete_sac_loss(actor, qvalue, action_spec, fixed_alpha=fixed_alpha)
        updater = SACUpdater(loss, target)
        assert ("alpha_opt" in updater.optimizers()) is (fixed_alpha is None)
        out = updater.step(batch)
        assert all(torch.isfinite(v) for v in out.values())
        if fixed_alpha is not None:
            assert out["alpha"].item() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="fixed_alpha"):
        make_discrete_sac_loss(actor, qvalue, action_spec, fixed_alpha=0.0)


def test_density_ratio_critic_charges_crowding_relative_to_uniform():
    from torchrl_ndi.envs import RoomWorldEnv
    from torchrl_ndi.transforms import GaussianKernelCritic, mi_reward_terms

    cells = torch.as_tensor(RoomWorldEnv().free_cells)
    critic = GaussianKernelCritic.density_ratio_on_grid(cells, bandwidth=0.5)
    n = cells.shape[0]
    # exp(f - 1) = N kappa(d): the kernel sums to N over the integer offsets around a cell
    ring = torch.tensor([[x, y] for x in range(-6, 7) for y in range(-6, 7)], dtype=torch.float32)
    assert critic.pairwise(torch.zeros(1, 2), ring).sub(1).exp().sum().item() == pytest.approx(n, rel=1e-4)
    gamma = 0.99
    start_room = cells[(cells[:, 0] >= 0) & (cells[:, 0] <= 4) & (cells[:, 1] >= 0) & (cells[:, 1] <= 4)]
    centre = torch.tensor([[2.0, 2.0]])

    def marginal_term(marginal):  # r_f minus its joint term, at the start room's centre
        r_f = mi_reward_terms(critic, centre, centre, gamma=gamma, marginal_states=marginal,
                              marginal_next_states=marginal)
        return (r_f - gamma * critic(centre, centre)).item()

    crowded, uniform = marginal_term(start_room), marginal_term(cells)
    # two marginal terms of -gamma * crowding each: about N / 25 in the start room, about 1 for uniform
    assert crowded == pytest.approx(-2 * gamma * n / 25, rel=0.25)
    assert -4 * gamma < uniform < 0 and crowded < 5 * uniform
