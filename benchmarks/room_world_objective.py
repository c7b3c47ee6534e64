"""What the SAELBO asks of a memoryless policy in Room World, computed exactly (no RL learner).

Table 4 of Kim et al. (NeurIPS 2021) measures rooms visited per 100-step episode by policies that
maximise policy entropy (``lambda_f = 0``) or the SAELBO. Whether a learner falls short of the
paper because of the learner, the MI reward's scale, or what the objective itself prefers on our
layout cannot be told from RL runs alone. Room World is small enough to answer the last question
exactly: for a tabular policy ``pi(a | cell)`` the state distribution at every step of the episode
is a matrix product, so the objective is a differentiable function of the policy's logits and can
be maximised by gradient ascent directly. For each ``lambda_f`` this script maximises

* ``saelbo`` (default): ``sum_t gamma^t (E_{s_t}[H(pi(. | s_t))] + lambda_f I(s_t; s_{t+1}))``,
  the SAELBO with the tightest critic (the exact mutual information of consecutive states under
  the policy's own step-``t`` marginals, appendix Eq. 8 and 14), and
* ``kernel``: the same with the NWJ bound of the critic ``examples/room_world.py`` uses
  (:meth:`~torchrl_ndi.transforms.GaussianKernelCritic.density_ratio_on_grid`) and its marginals
  pooled over the episode (``MIMarginals.RECENT``: a memory of whole recent episodes),

and reports, for the policy found, the expected number of rooms one episode enters (exact: each
room made absorbing in turn), the number of distinct rooms its episodes cover together (rooms
entered with probability above 5 %), the policy entropy per step and the occupancy entropy::

    python benchmarks/room_world_objective.py --results benchmarks/results/room_world_table4

writes ``objective.md`` there. The optimisation starts from the uniform policy (the maximum of the
``lambda_f = 0`` objective) and from random logits, and keeps the best of the starts.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.envs import ROOM_WORLD_LAYOUTS, RoomWorldEnv, room_world_expert_actions, room_world_layout  # noqa: E402
from torchrl_ndi.transforms import GaussianKernelCritic  # noqa: E402

MOVES = ((0, 1), (0, -1), (-1, 0), (1, 0))  # the env's actions: up, down, left, right
EPISODE_STEPS = 100


class RoomWorldChain:
    """Room World as a finite Markov chain under a tabular policy, in float64."""

    def __init__(self, layout: str = "pathway") -> None:
        cells, start, _ = room_world_layout(layout)
        self.cells = sorted(cells)
        index = {c: i for i, c in enumerate(self.cells)}
        self.n = len(self.cells)
        self.room = torch.tensor([cells[c] for c in self.cells])
        nxt = torch.empty(self.n, 4, dtype=torch.long)
        for i, (x, y) in enumerate(self.cells):
            for a, (dx, dy) in enumerate(MOVES):
                nxt[i, a] = index.get((x + dx, y + dy), i)  # a move into a wall stays
        # one-hot next cell of each (cell, action): [N * 4, N]
        self.step_matrix = torch.zeros(self.n * 4, self.n, dtype=torch.float64)
        self.step_matrix[torch.arange(self.n * 4), nxt.reshape(-1)] = 1.0
        self.next = nxt
        self.same_target = (nxt[:, :, None] == nxt[:, None, :]).double()  # [N, 4, 4]: actions that land together
        self.start = torch.zeros(self.n, dtype=torch.float64)
        self.start[index[start]] = 1.0
        self.layout = layout
        assert torch.equal(torch.tensor(self.cells, dtype=torch.float32),
                           torch.as_tensor(RoomWorldEnv(layout).free_cells))

    def marginals(self, pi: torch.Tensor, steps: int = EPISODE_STEPS) -> torch.Tensor:
        """``d_t`` for ``t = 0..steps``: ``[steps + 1, N]``; ``pi`` is ``[N, 4]`` or, per step, ``[steps, N, 4]``."""
        d = [self.start]
        for t in range(steps):
            pi_t = pi if pi.ndim == 2 else pi[t]
            d.append((d[-1][:, None] * pi_t).reshape(-1) @ self.step_matrix)
        return torch.stack(d)

    def next_cell_entropy(self, pi: torch.Tensor) -> torch.Tensor:
        """``H(s_{t+1} | s_t = s)`` for every cell (moves into a wall merge with staying): ``pi.shape[:-1]``."""
        merged = torch.einsum("...nb,nab->...na", pi, self.same_target)  # p(next(s, a) | s)
        return -(pi * torch.log(merged.clamp_min(1e-300))).sum(-1)

    @torch.no_grad()
    def rooms_per_episode(self, pi: torch.Tensor, steps: int = EPISODE_STEPS) -> tuple[float, torch.Tensor]:
        """Expected rooms entered in one episode (start room counted) and each side room's probability."""
        probs = []
        for room in range(1, int(self.room.max()) + 1):
            inside = self.room == room
            absorbing = pi.clone()
            step = self.step_matrix.reshape(self.n, 4, self.n).clone()
            step[inside] = 0.0
            step[inside, 0, inside.nonzero().squeeze(-1)[0]] = 1.0  # entered: parked in one of its cells
            absorbing[..., inside, :] = torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=torch.float64)
            d = self.start
            for t in range(steps):
                pi_t = absorbing if absorbing.ndim == 2 else absorbing[t]
                d = (d[:, None] * pi_t).reshape(-1) @ step.reshape(-1, self.n)
            probs.append(float(d[inside].sum()))
        probs_t = torch.tensor(probs)
        return 1.0 + float(probs_t.sum()), probs_t


def objective(chain: RoomWorldChain, logits: torch.Tensor, *, lambda_f: float, gamma: float, kind: str,
              kernel: torch.Tensor | None) -> tuple[torch.Tensor, dict]:
    pi = torch.softmax(logits, -1)
    d = chain.marginals(pi)
    d_t, d_next = d[:-1], d[1:]
    disc = gamma ** torch.arange(EPISODE_STEPS, dtype=torch.float64)
    log_pi = torch.log_softmax(logits, -1)
    entropy_t = (d_t * -(pi * log_pi).sum(-1)).sum(-1)  # E_{s_t}[H(pi(. | s_t))], [T]
    value = (disc * entropy_t).sum()
    if lambda_f > 0:
        if kind == "saelbo":  # I(s_t; s_{t+1}) = H(s_{t+1}) - H(s_{t+1} | s_t), exact
            h_next = -(d_next * torch.log(d_next.clamp_min(1e-300))).sum(-1)
            h_cond = chain.next_cell_entropy(pi)  # [N] or [T, N]
            mi_t = h_next - (d_t * h_cond).sum(-1)
        else:  # NWJ with the kernel critic, marginals pooled over the episode
            m, m_next = d_t.mean(0), d_next.mean(0)
            product = m @ kernel.exp() @ m_next
            f_move = kernel.gather(1, chain.next)  # f(s, next(s, a)): [N, 4]
            mi_t = (d_t * (pi * f_move).sum(-1)).sum(-1) - product / math.e
        value = value + lambda_f * (disc * mi_t).sum()
    return value, {"policy_entropy": float((entropy_t.sum() / EPISODE_STEPS).detach())}


def occupancy_entropy(chain: RoomWorldChain, pi: torch.Tensor) -> float:
    """Entropy (nats) of the undiscounted state occupancy of the 100-step episode."""
    occ = chain.marginals(pi)[:-1].mean(0)
    return float(-(occ[occ > 0] * occ[occ > 0].log()).sum())


#: How often the scripted tour deviates from its action sequence (a deterministic tour has no entropy).
TOUR_EPS = (0.001, 0.05, 0.2)


def scripted_tour(chain: RoomWorldChain, eps: float) -> torch.Tensor:
    """The scripted expert's tour as a time-aware policy ``[T, N, 4]`` that deviates with probability ``eps``."""
    actions = room_world_expert_actions(chain.layout)
    actions = actions + [0] * (EPISODE_STEPS - len(actions))  # it stays in the last room: up, into the wall
    pi = torch.full((EPISODE_STEPS, chain.n, 4), eps / 3, dtype=torch.float64)
    pi[torch.arange(EPISODE_STEPS), :, torch.tensor(actions[:EPISODE_STEPS])] = 1.0 - eps
    return pi


def maximise(chain: RoomWorldChain, *, lambda_f: float, gamma: float, kind: str, kernel, starts: int, iters: int,
             lr: float, seed: int, time_aware: bool) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    best, best_value = None, -math.inf
    for k in range(starts):
        shape = (EPISODE_STEPS, chain.n, 4) if time_aware else (chain.n, 4)
        init = torch.zeros(shape, dtype=torch.float64)
        if k > 0:
            init = 2.0 * torch.randn(shape, generator=gen, dtype=torch.float64)
        logits = init.requires_grad_(True)
        opt = torch.optim.Adam([logits], lr=lr)
        for _ in range(iters):
            value, _ = objective(chain, logits, lambda_f=lambda_f, gamma=gamma, kind=kind, kernel=kernel)
            opt.zero_grad()
            (-value).backward()
            opt.step()
        with torch.no_grad():
            value, _ = objective(chain, logits, lambda_f=lambda_f, gamma=gamma, kind=kind, kernel=kernel)
        if float(value) > best_value:
            best, best_value = logits.detach().clone(), float(value)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lambdas", type=float, nargs="+", default=[0.0, 0.001, 0.01, 0.1, 1.0, 10.0])
    parser.add_argument("--kinds", nargs="+", default=["saelbo", "kernel"], choices=["saelbo", "kernel"])
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--bandwidth", type=float, default=0.5, help="kernel critic's bandwidth (room_world.yaml)")
    parser.add_argument("--starts", type=int, default=3)
    parser.add_argument("--iters", type=int, default=400)
    parser.add_argument("--lr", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--layout", default="pathway", choices=ROOM_WORLD_LAYOUTS)
    parser.add_argument("--time-aware", action="store_true",
                        help="policies see the step count as well as the cell (pi_t(a | s)); default: memoryless")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--results", type=Path, default=None, help="folder for objective.md (default: print)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    chain = RoomWorldChain(args.layout)
    cells = torch.tensor(chain.cells, dtype=torch.float32)
    critic = GaussianKernelCritic.density_ratio_on_grid(cells, bandwidth=args.bandwidth)
    kernel = critic.pairwise(cells, cells).double()  # f(s, s') on every pair of cells
    tours = {eps: scripted_tour(chain, eps) for eps in TOUR_EPS}
    tour_rooms = {eps: chain.rooms_per_episode(pi)[0] for eps, pi in tours.items()}
    uniform = torch.full((chain.n, 4), 0.25, dtype=torch.float64)
    rows = [f"| uniform policy | | {chain.rooms_per_episode(uniform)[0]:.2f} | | {math.log(4):.3f} | "
            f"{occupancy_entropy(chain, uniform):.2f} | | |"]
    for kind in args.kinds:
        for lam in args.lambdas:
            logits = maximise(chain, lambda_f=lam, gamma=args.gamma, kind=kind, kernel=kernel, starts=args.starts,
                              iters=args.iters, lr=args.lr, seed=args.seed, time_aware=args.time_aware)
            pi = torch.softmax(logits, -1)
            rooms, probs = chain.rooms_per_episode(pi)
            value, info = objective(chain, logits, lambda_f=lam, gamma=args.gamma, kind=kind, kernel=kernel)
            tour_values = {eps: float(objective(chain, tour.log(), lambda_f=lam, gamma=args.gamma, kind=kind,
                                                kernel=kernel)[0]) for eps, tour in tours.items()}
            covered = int((probs > 0.05).sum())
            rows.append(f"| {kind} | {lam:g} | {rooms:.2f} | {covered} | {info['policy_entropy']:.3f} | "
                        f"{occupancy_entropy(chain, pi):.2f} | {float(value):.1f} | "
                        + " / ".join(f"{v:.1f}" for v in tour_values.values()) + " |")
            print(rows[-1], flush=True)

    policies = "time-aware policies pi_t(a | s)" if args.time_aware else "memoryless policies pi(a | s)"
    _, _, header = report_header("Room World: the SAELBO's optimum over tabular policies, computed exactly",
                                 "room_world_objective.py", args.threads)
    lines = header + [
        "",
        f"{policies.capitalize()} on the `{args.layout}` layout of `torchrl_ndi.envs.room_world_layout` ({chain.n} "
        "free cells), "
        f"100-step episodes, gamma {args.gamma}; each objective maximised by Adam (lr {args.lr}, {args.iters} steps) "
        f"from {args.starts} starts (the uniform policy, then random logits), the best kept. `saelbo`: policy "
        "entropy + lambda_f x the exact mutual information of consecutive states under the step-t marginals (the "
        "tightest critic); `kernel`: the NWJ bound of `examples/room_world.py`'s critic (`density_ratio_on_grid`, "
        f"bandwidth {args.bandwidth}) with marginals pooled over the episode. Rooms per episode: exact expectation, "
        "start room counted (Table 4's metric); covered: side rooms one episode enters with probability above 5 %. "
        "Tour: the scripted expert's action sequence (`room_world_expert_actions`, a time-aware policy) taken with "
        f"probability 1 - eps, each other action with eps / 3; the tours' column gives their objective values for eps "
        + " / ".join(f"{eps:g} ({tour_rooms[eps]:.2f} rooms per episode)" for eps in TOUR_EPS) + ". A memoryless policy is a time-aware one too, so wherever the "
        "optimum's value exceeds the tour's, the objective prefers the optimum's behaviour to touring the rooms.",
        "",
        "| objective | lambda_f | rooms per episode | side rooms covered | policy entropy per step (nats) "
        "| occupancy entropy (nats) | objective value | tours' values |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    text = "\n".join(lines) + "\n"
    if args.results is None:
        print(text)
    else:
        args.results.mkdir(parents=True, exist_ok=True)
        name = f"objective_{args.layout}" + ("_time_aware" if args.time_aware else "") + ".md"
        atomic_write_text(text, args.results / name)


if __name__ == "__main__":
    main()
