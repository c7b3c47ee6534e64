"""K lock-step SAC agents, one per seed, built from a script's ``sac`` config block."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torchrl.envs import EnvBase

from torchrl_ndi.agents import LockstepActor
from torchrl_ndi.objectives import FusedSACLoss, LockstepSACLoss, LockstepSoftUpdate
from torchrl_ndi.training.bc_fitting import fit_bc
from torchrl_ndi.training.checkpoint import ReplayBufferState
from torchrl_ndi.training.sac_agent import SACAgent
from torchrl_ndi.training.sac_updater import SACUpdater

__all__ = ["LockstepSACAgent", "seed_generators"]


def seed_generators(seed: int, device: torch.device | str = "cpu") -> tuple[torch.Generator, torch.Generator]:
    """Two independent generators for one seed of a lock-step run: ``(device noise, CPU sampling)``.

    A single run draws its actor noise and its replay indices from torch's one global
    generator; a lock-step seed needs its own streams, and the replay indices are drawn on the
    CPU while the noise is drawn where the parameters live. Their seeds are the two children of
    ``numpy.random.SeedSequence(seed)``, so they are independent of each other and of every other
    seed's, and the same for a seed whichever group it runs in.

    Examples:
        >>> from torchrl_ndi.training import seed_generators
        >>> a, b = seed_generators(3)
        >>> a.initial_seed() != b.initial_seed(), seed_generators(3)[0].initial_seed() == a.initial_seed()
        (True, True)
    """
    noise, sampling = (int(child.generate_state(1, np.uint64)[0]) for child in np.random.SeedSequence(int(seed)).spawn(2))
    return torch.Generator(device).manual_seed(noise), torch.Generator("cpu").manual_seed(sampling)


@dataclass
class LockstepSACAgent:
    """``K`` SAC agents of one configuration, stacked by seed (issue 20), with one agent per seed to evaluate.

    Attributes:
        seeds: the seeds, in row order.
        loss: the :class:`~torchrl_ndi.objectives.LockstepSACLoss` that trains them all.
        updater: its :class:`~torchrl_ndi.training.SACUpdater` (one Adam over the stacked parameters).
        policy: the :class:`~torchrl_ndi.agents.LockstepActor` that collects on a batched env of
            ``K`` copies (:func:`~torchrl_ndi.envs.make_lockstep_env`).
        seed_agents: one :class:`~torchrl_ndi.training.SACAgent` per seed, built as a single run
            of that seed builds it (same initial parameters). :meth:`sync_seed` writes the
            trained state of a seed into its agent, whose ``actor`` is then that seed's policy.
        sampling_generators: one CPU generator per seed for the replay buffer
            (:func:`~torchrl_ndi.data.make_lockstep_replay_buffer`).
    """

    seeds: list[int]
    loss: LockstepSACLoss
    updater: SACUpdater
    policy: LockstepActor
    seed_agents: list[SACAgent]
    sampling_generators: list[torch.Generator]

    @classmethod
    def from_config(cls, env: EnvBase, sac: Mapping[str, Any], *, seeds: Sequence[int],
                    device: torch.device | str = "cpu") -> LockstepSACAgent:
        """One :meth:`SACAgent.from_config <torchrl_ndi.training.SACAgent.from_config>` per seed
        (torch seeded with the seed first, as a single run seeds it), stacked.

        Args:
            env: one copy of the env (its specs are read).
            sac: the ``sac`` config block. ``implementation`` must be ``"fused"``.

        Keyword Args:
            seeds: the seeds, distinct.
            device: where the parameters live.

        Examples:
            >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
            >>> from torchrl_ndi.training import LockstepSACAgent
            >>> sac = dict(hidden_sizes=[32, 32], critic_layer_norm=False, gamma=0.99, tau=0.005,
            ...            implementation="fused", matmul_dtype="float32", actor_lr=3e-4, critic_lr=3e-4,
            ...            alpha_lr=3e-4, optimizer_layout="joint")
            >>> agent = LockstepSACAgent.from_config(make_env(POINT_REACH_ID), sac, seeds=[0, 1, 2])
            >>> agent.loss.num_seeds, len(agent.seed_agents)
            (3, 3)
        """
        seeds = [int(s) for s in seeds]
        if not seeds or len(set(seeds)) != len(seeds):
            raise ValueError(f"Lock-step seeds must be distinct and at least one, got {seeds}.")
        if sac["implementation"] != "fused":
            raise ValueError(f"Lock-step training stacks FusedSACLoss; sac.implementation={sac['implementation']!r} "
                             "must be 'fused' (or run the seeds one by one).")
        rng_state = torch.get_rng_state()
        seed_agents = []
        for seed in seeds:
            torch.manual_seed(seed)
            seed_agents.append(SACAgent.from_config(env, sac, device=device))
        torch.set_rng_state(rng_state)
        generators = [seed_generators(seed, device) for seed in seeds]
        loss = LockstepSACLoss([agent.loss for agent in seed_agents], generators=[g for g, _ in generators])
        updater = SACUpdater(loss, LockstepSoftUpdate(loss, tau=sac["tau"]), actor_lr=sac["actor_lr"],
                             critic_lr=sac["critic_lr"], alpha_lr=sac["alpha_lr"],
                             optimizer_layout=sac["optimizer_layout"])
        return cls(seeds=seeds, loss=loss, updater=updater, policy=LockstepActor(loss, env.action_spec),
                   seed_agents=seed_agents, sampling_generators=[g for _, g in generators])

    @property
    def num_seeds(self) -> int:
        return len(self.seeds)

    def sync_seed(self, index: int) -> SACAgent:
        """Copies the ``index``-th seed's trained state into its :class:`SACAgent` and returns it."""
        loss = self.seed_agents[index].loss
        if not isinstance(loss, FusedSACLoss):  # from_config builds fused losses only
            raise TypeError(f"Seed agent {index} has a {type(loss).__name__}, not a FusedSACLoss.")
        self.loss.copy_seed_to(index, loss)
        return self.seed_agents[index]

    def pretrain_bc(self, demonstrations: Sequence, *, epochs: int, lr: float, progress: bool = False) -> None:
        """BC pre-training (the paper's Table 8) of each seed's actor on that seed's demonstrations.

        Each seed's actor is fitted as :func:`~torchrl_ndi.training.fit_bc` fits a single run's
        (no early stop, seeded with the seed), then written into its row of the stacked loss.
        """
        if len(demonstrations) != self.num_seeds:
            raise ValueError(f"One demonstration set per seed: got {len(demonstrations)} for {self.num_seeds} seeds.")
        for index, (seed, seed_agent, demos) in enumerate(zip(self.seeds, self.seed_agents, demonstrations)):
            fit_bc(seed_agent.actor, demos, epochs=epochs, lr=lr, patience=None, seed=seed, progress=progress)
            self.loss.copy_seed_from(index, seed_agent.loss)

    def checkpoint_objects(self, replay_buffer, directory) -> dict:
        """What a lock-step checkpoint saves of the agent and its buffer: the stacked state and noise
        generators, the buffer's rows (in block files under ``directory``), the sampler's generators and
        the optimisers. Scripts add their own (evaluators, density critics, discriminators)."""
        return {"agent": self, "replay_buffer": ReplayBufferState(replay_buffer, directory=directory),
                "sampler": replay_buffer.sampler, **self.updater.optimizers()}

    def state_dict(self) -> dict:
        """The stacked parameters, targets and temperatures, and each seed's noise generator state."""
        return {"loss": self.loss.state_dict(), "noise_generators": [g.get_state() for g in self.loss.generators]}

    def load_state_dict(self, state: dict) -> None:
        states = state["noise_generators"]
        if len(states) != self.num_seeds:
            raise ValueError(f"The checkpoint holds {len(states)} seeds, this run {self.num_seeds} ({self.seeds}).")
        self.loss.load_state_dict(state["loss"])
        for gen, gen_state in zip(self.loss.generators, states):
            gen.set_state(gen_state)
