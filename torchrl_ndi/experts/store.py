"""Shipped experts: the policy as a TorchRL actor and its demonstrations, checked on load."""
from __future__ import annotations

import logging
import os
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_ndi.agents.sac import make_sac_actor
from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.data.demonstrations import (
    TRAJECTORY_KEY,
    load_demonstrations,
    save_demonstrations,
    select_trajectories,
    validate_transitions,
)
from torchrl_ndi.envs.factory import make_env
from torchrl_ndi.experts.manifest import ExpertManifest, sha256_of

__all__ = [
    "EXPERTS_DIR",
    "expert_directory",
    "available_experts",
    "load_expert_policy",
    "load_expert_demonstrations",
    "record_trajectories",
    "export_expert",
]

logger = logging.getLogger(__name__)

#: Where the package's shipped experts live (one folder per env id).
EXPERTS_DIR = Path(__file__).resolve().parent / "data"
POLICY_FILE = "policy.pt"
DEMOS_FILE = "demos.pt"


def _folder_name(env_id: str) -> str:
    return env_id.replace("/", "--")


def expert_directory(env_id: str, *, root: str | os.PathLike | None = None) -> Path:
    """The folder holding ``env_id``'s manifest, policy and demonstrations."""
    return Path(root or EXPERTS_DIR) / _folder_name(env_id)


def available_experts(*, root: str | os.PathLike | None = None) -> list[str]:
    """Env ids with a shipped expert manifest."""
    base = Path(root or EXPERTS_DIR)
    if not base.is_dir():
        return []
    return sorted(ExpertManifest.read(d).env_id for d in base.iterdir() if (d / "manifest.json").is_file())


def _manifest(env_id: str, root) -> tuple[ExpertManifest, Path]:
    directory = expert_directory(env_id, root=root)
    if not (directory / "manifest.json").is_file():
        known = available_experts(root=root)
        raise ValueError(f"There is no shipped expert for {env_id!r}; experts exist for {known}.")
    manifest = ExpertManifest.read(directory)
    if manifest.env_id != env_id:
        raise ValueError(f"{directory} holds the expert of {manifest.env_id!r}, not of {env_id!r}.")
    return manifest, directory


def _check_env(manifest: ExpertManifest, env: EnvBase) -> None:
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    if (obs_dim, act_dim) != (manifest.observation_dim, manifest.action_dim):
        raise ValueError(
            f"The expert of {manifest.env_id} was made for observations of size {manifest.observation_dim} "
            f"and actions of size {manifest.action_dim}, but this env has {obs_dim} and {act_dim} "
            f"(gymnasium {manifest.gymnasium_version} was used); install a matching environment version."
        )


def load_expert_policy(
    env_id: str, *, root: str | os.PathLike | None = None, device: torch.device | str | None = None
) -> ProbabilisticActor:
    """The shipped expert of ``env_id`` as a TorchRL tanh-Gaussian actor (checksum-verified).

    Deterministic actions (``ExplorationType.DETERMINISTIC``) are the expert's mean action;
    its Gaussian is what the imitation KL of the paper's Tables 6-7 compares against.
    """
    manifest, directory = _manifest(env_id, root)
    path = manifest.verify_file(directory, POLICY_FILE)
    env = make_env(env_id)
    _check_env(manifest, env)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec,
                           hidden_sizes=tuple(manifest.hidden_sizes), device=device)
    try:
        state = torch.load(path, map_location=device or "cpu", weights_only=True)
    except Exception as err:
        raise ValueError(f"{path} is not a readable policy file ({err}).") from err
    actor.load_state_dict(state)
    return actor


@torch.no_grad()
def record_trajectories(
    env: EnvBase, policy, *, indices, demo_seed: int, max_steps: int, exploration: str
) -> TensorDict:
    """Records trajectory ``i`` of ``indices`` with the env seeded ``demo_seed + i``.

    Seeding each trajectory on its own makes any subset reproducible without the others,
    so a shipped file can hold the first few and the rest be generated on demand.
    """
    kind = {"deterministic": ExplorationType.DETERMINISTIC, "random": ExplorationType.RANDOM}[exploration]
    episodes = []
    with set_exploration_type(kind):
        for i in indices:
            env.set_seed(int(demo_seed) + int(i))
            torch.manual_seed(int(demo_seed) + int(i))
            rollout = env.rollout(max_steps, policy, break_when_any_done=True).reshape(-1)
            rollout.set(TRAJECTORY_KEY, torch.full(rollout.shape, int(i), dtype=torch.int64))
            episodes.append(rollout.exclude("loc", "scale"))
    return torch.cat(episodes, 0)


def _default_cache_dir() -> Path:
    return Path(os.environ.get("TORCHRL_NDI_CACHE", Path.home() / ".cache" / "torchrl_ndi"))


def load_expert_demonstrations(
    env_id: str,
    *,
    num_trajectories: int,
    seed: int,
    root: str | os.PathLike | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> TensorDict:
    """``num_trajectories`` expert demonstrations of ``env_id``, sub-sampled by ``seed``.

    The shipped file is checksum-verified. Where the manifest records more trajectories
    than the file ships, the missing ones are generated from the shipped expert with
    their recorded seeds, cached under ``cache_dir`` (default ``~/.cache/torchrl_ndi`` or
    ``$TORCHRL_NDI_CACHE``), and their returns checked against the manifest's statistics.
    """
    manifest, directory = _manifest(env_id, root)
    data, _ = load_demonstrations(manifest.verify_file(directory, DEMOS_FILE))
    if manifest.shipped_trajectories < manifest.num_trajectories:
        data = torch.cat([data, _generated(manifest, root, cache_dir)], 0)
    validate_transitions(data, observation_dim=manifest.observation_dim, action_dim=manifest.action_dim,
                         require_next=True, name=f"demonstrations of {env_id}")
    return select_trajectories(data, num_trajectories, seed=seed)


def _generated(manifest: ExpertManifest, root, cache_dir) -> TensorDict:
    cache = Path(cache_dir or _default_cache_dir()) / _folder_name(manifest.env_id)
    policy_sha = manifest.files[POLICY_FILE][:16]
    path = cache / f"generated-{policy_sha}-{manifest.shipped_trajectories}-{manifest.num_trajectories}.pt"
    if path.is_file():
        try:
            data, meta = load_demonstrations(path)
            if meta.get("policy_sha256") == manifest.files[POLICY_FILE]:
                return data
        except ValueError:
            logger.warning("ignoring unreadable demonstration cache %s", path)
    env = make_env(manifest.env_id)
    policy = load_expert_policy(manifest.env_id, root=root)
    indices = range(manifest.shipped_trajectories, manifest.num_trajectories)
    data = record_trajectories(env, policy, indices=indices, demo_seed=manifest.demo_seed,
                               max_steps=manifest.max_steps, exploration=manifest.demo_exploration)
    returns = torch.stack([data["next", "reward"][data[TRAJECTORY_KEY] == i].sum() for i in indices])
    tolerance = 4 * manifest.expert_return_std + 0.05 * abs(manifest.expert_return_mean)
    if (returns - manifest.expert_return_mean).abs().max() > tolerance:
        raise ValueError(
            f"Demonstrations generated for {manifest.env_id} have returns {returns.tolist()} while the "
            f"manifest records {manifest.expert_return_mean:.1f} +- {manifest.expert_return_std:.1f}; this "
            "environment or library version does not reproduce the expert."
        )
    save_demonstrations(data, path, metadata={"env_id": manifest.env_id, "policy_sha256": manifest.files[POLICY_FILE]})
    return data


def export_expert(
    manifest: ExpertManifest, actor: ProbabilisticActor, demonstrations: TensorDict, directory: str | os.PathLike
) -> Path:
    """Writes ``policy.pt``, ``demos.pt`` (the first ``shipped_trajectories``) and the manifest with checksums."""
    directory = Path(directory)
    atomic_torch_save({k: v.detach().cpu() for k, v in actor.state_dict().items()}, directory / POLICY_FILE)
    shipped = demonstrations[demonstrations[TRAJECTORY_KEY] < manifest.shipped_trajectories]
    save_demonstrations(shipped, directory / DEMOS_FILE, metadata={"env_id": manifest.env_id})
    manifest.files = {name: sha256_of(directory / name) for name in (POLICY_FILE, DEMOS_FILE)}
    return manifest.write(directory)
