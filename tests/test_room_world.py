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


def test_exact_room_world_chain_matches_the_env():
    """``benchmarks/room_world_objective.py`` computes Table 4's metric and the SAELBO exactly for
    tabular policies; its chain must be the env's dynamics: the scripted tour taken exactly visits all
    ten side rooms, and the uniform policy's exact rooms per episode match a Monte-Carlo estimate."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from room_world_objective import RoomWorldChain, objective, scripted_tour

    chain = RoomWorldChain()
    rooms, probs = chain.rooms_per_episode(scripted_tour(chain, 0.0))
    assert rooms == pytest.approx(11.0) and torch.allclose(probs, torch.ones(10, dtype=probs.dtype))
    uniform = torch.full((chain.n, 4), 0.25, dtype=torch.float64)
    exact, _ = chain.rooms_per_episode(uniform)
    env, rng, visits = gym.make(ROOM_WORLD_ID), np.random.default_rng(1), []
    for _ in range(1000):
        env.reset()
        truncated = False
        while not truncated:
            *_, truncated, info = env.step(int(rng.integers(4)))
        visits.append(info["rooms_visited"])
    assert exact == pytest.approx(np.mean(visits), abs=4 * np.std(visits) / np.sqrt(len(visits)))
    # with lambda_f = 0 the objective is the discounted policy entropy: log 4 a step for the uniform policy
    value, info = objective(chain, uniform.log(), lambda_f=0.0, gamma=0.99, kind="saelbo", kernel=None)
    assert info["policy_entropy"] == pytest.approx(np.log(4))
    assert value.item() == pytest.approx(np.log(4) * (1 - 0.99**100) / (1 - 0.99))
    # the exact mutual information of consecutive cells adds to it: a random walk's next cell tells of its last
    value_mi, _ = objective(chain, uniform.log(), lambda_f=1.0, gamma=0.99, kind="saelbo", kernel=None)
    assert value_mi.item() > value.item() + 1.0


def test_chain_layout_runs_the_pathway_through_ten_rooms():
    from torchrl_ndi.envs import ROOM_WORLD_CHAIN_ID

    cells, start, entrances = room_world_layout("chain")
    sizes = Counter(cells.values())
    assert sizes[0] == 25 and all(sizes[r] == 25 for r in range(1, 11)) and sizes[-1] == 20  # 2 cells x 10 links
    assert cells[start] == 0 and all(y == 2 for (_, y), r in cells.items() if r == -1)  # the pathway: one row
    for room in range(1, 11):  # a room is 5 x 5, entered from its passage on the start room's side
        xs, ys = zip(*[c for c, r in cells.items() if r == room])
        assert max(xs) - min(xs) == 4 and max(ys) - min(ys) == 4
        assert cells[entrances[room]] == -1 and any(n in cells and cells[n] == room for n in _neighbours(entrances[room], cells))
    # walking right from the start passes rooms 1..5 in order (left: 6..10), every cell is reachable
    env = gym.make(ROOM_WORLD_CHAIN_ID)
    env.reset(seed=0)
    order = []
    for a in room_world_expert_actions("chain"):
        obs, *_ = env.step(a)
        room = cells[tuple(int(v) for v in obs)]
        if room > 0 and room not in order:
            order.append(room)
    assert order == list(range(1, 11)) and len(room_world_expert_actions("chain")) <= 100
    assert rooms_visited([[2, 2], [6, 2], [7, 2]], layout="chain") == 2
    with pytest.raises(ValueError, match="not a free cell"):
        rooms_visited([[36, 2]])  # in room 5 of the chain, beyond the pathway layout
    with pytest.raises(ValueError, match="layout must be one of"):
        room_world_layout("ring")
    # the paper's random row, 1.3 +- 0.3 rooms: ours 1.44 over 4000 episodes (results/room_world_table4_chain)
    rng, visits = np.random.default_rng(0), []
    for _ in range(400):
        env.reset()
        truncated = False
        while not truncated:
            *_, truncated, info = env.step(int(rng.integers(4)))
        visits.append(info["rooms_visited"])
    assert 1.2 < np.mean(visits) < 1.6
    check_env_specs(make_env(ROOM_WORLD_CHAIN_ID, seed=0))
