"""Shipped experts: the policy as a TorchRL actor and its demonstrations, checked on load."""
from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType
from torchrl.modules import ProbabilisticActor

from torchrl_ndi.nn.sac_networks import make_sac_actor
from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.data.collection import collect_demonstrations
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
    "load_shipped_demonstrations",
    "record_filtered_trajectories",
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
def _record(env: EnvBase, policy, *, indices, demo_seed: int, max_steps: int, exploration: str) -> TensorDict:
    """Trajectory ``i`` of ``indices`` with the env seeded ``demo_seed + i`` (``collect_demonstrations(seed_each=True)``)."""
    kind = {"deterministic": ExplorationType.DETERMINISTIC, "random": ExplorationType.RANDOM}[exploration]
    return collect_demonstrations(env, policy, indices=indices, seed=demo_seed, seed_each=True, max_steps=max_steps,
                                  exploration_type=kind)


def record_filtered_trajectories(
    env: EnvBase,
    policy,
    *,
    count: int,
    demo_seed: int,
    max_steps: int,
    exploration: str,
    max_attempts: int,
    full_length: bool = True,
    min_return: float | None = None,
) -> tuple[TensorDict, list[int]]:
    """Records ``count`` trajectories that pass a filter, skipping the others.

    Candidate ``i`` (``0, 1, ...``) is recorded as :func:`~torchrl_ndi.data.collect_demonstrations` with ``seed_each=True`` does, with env
    seed ``demo_seed + i``; the kept ones' ``i`` are returned for the manifest's
    ``demo_indices``, so any of them can be regenerated alone. For tasks whose expert
    sometimes ends an episode early (Ant-v5's torso leaving its healthy height) or gets stuck
    (an ant on its back runs all its steps at a low return), this gives demonstrations of the
    expert's successful episodes; the expert's return statistics are measured separately,
    on every episode.

    Keyword Args:
        count: trajectories to keep.
        demo_seed: the base seed (candidate ``i`` runs with ``demo_seed + i``).
        max_steps: the episode limit.
        exploration: ``"deterministic"`` (mean actions) or ``"random"`` (sampled ones).
        max_attempts: candidates to try before giving up.
        full_length: keep only trajectories that run all ``max_steps`` steps.
        min_return: keep only trajectories with at least this return (``None``: no bound).

    Raises:
        RuntimeError: fewer than ``count`` trajectories pass within ``max_attempts``.

    Examples:
        >>> from torchrl_ndi.agents import make_sac_actor
        >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
        >>> env = make_env(POINT_REACH_ID)
        >>> actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
        >>> demos, kept = record_filtered_trajectories(env, actor, count=2, demo_seed=0, max_steps=10,
        ...                                            exploration="deterministic", max_attempts=5)
        >>> kept, demos.shape
        ([0, 1], torch.Size([20]))

    Reference:
        Kim et al., "Imitation with Neural Density Models", NeurIPS 2021 (its experiments
        sub-sample 1, 4, 10 or 25 expert trajectories per task).
    """
    kept, indices = [], []
    for i in range(int(max_attempts)):
        rollout = _record(env, policy, indices=[i], demo_seed=demo_seed, max_steps=max_steps,
                                      exploration=exploration)
        if full_length and rollout.shape[0] < max_steps:
            continue
        if min_return is not None and rollout["next", "reward"].sum().item() < min_return:
            continue
        kept.append(rollout)
        indices.append(i)
        if len(kept) == count:
            return torch.cat(kept, 0), indices
    rule = " and ".join(([f"ran all {max_steps} steps"] if full_length else [])
                        + ([f"returned at least {min_return}"] if min_return is not None else [])) or "passed"
    raise RuntimeError(f"only {len(kept)} of {max_attempts} trajectories {rule}, fewer than the {count} asked for; "
                       "raise max_attempts, loosen the filter, or keep every trajectory (demo_filter=all).")


def _default_cache_dir() -> Path:
    return Path(os.environ.get("TORCHRL_NDI_CACHE", Path.home() / ".cache" / "torchrl_ndi"))


def load_shipped_demonstrations(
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
    ``$TORCHRL_NDI_CACHE``), and their mean return checked against the manifest's (within 4 standard errors plus 5 %).
    """
    manifest, directory = _manifest(env_id, root)
    data, _ = load_demonstrations(manifest.verify_file(directory, DEMOS_FILE), warn_unverified=False)  # sha256 in manifest
    if manifest.shipped_trajectories < manifest.num_trajectories:
        data = torch.cat([data, _generated(manifest, root, cache_dir)], 0)
    validate_transitions(data, observation_dim=manifest.observation_dim, action_dim=manifest.action_dim,
                         require_next=True, name=f"demonstrations of {env_id}")
    return select_trajectories(data, num_trajectories, seed=seed)


def _generated(manifest: ExpertManifest, root, cache_dir) -> TensorDict:
    cache = Path(cache_dir or _default_cache_dir()) / _folder_name(manifest.env_id)
    # the cache key names everything that decides the generated trajectories, so a re-exported
    # expert (same policy, other seeds or filter) never reads a stale file
    indices = manifest.trajectory_indices()[manifest.shipped_trajectories:]
    recipe = {"policy_sha256": manifest.files[POLICY_FILE], "demo_seed": manifest.demo_seed, "indices": indices,
              "max_steps": manifest.max_steps, "exploration": manifest.demo_exploration}
    key = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:16]
    path = cache / f"generated-{key}.pt"
    if path.is_file():
        try:
            data, meta = load_demonstrations(path)
            if meta.get("recipe") == recipe:
                return data
        except ValueError as err:  # unreadable, or fails its checksum: generated again below
            logger.warning("ignoring the demonstration cache %s (%s); generating it again", path, err)
    logger.info("generating %d demonstrations of %s from its shipped expert (not in the shipped file; cached in %s)",
                len(indices), manifest.env_id, path)
    env = make_env(manifest.env_id)
    policy = load_expert_policy(manifest.env_id, root=root)
    data = _record(env, policy, indices=indices, demo_seed=manifest.demo_seed,
                   max_steps=manifest.max_steps, exploration=manifest.demo_exploration)
    returns = torch.stack([data["next", "reward"][data[TRAJECTORY_KEY] == i].sum() for i in indices])
    # the mean of the generated returns against the manifest's: within 4 standard errors (from the
    # manifest's std) plus 5 % of the mean. A test on the mean, not on each trajectory, because a
    # task whose episodes can end early (Ant-v5, Humanoid-v5) has a long lower tail: one short
    # episode is the expert behaving as measured, while a broken env or version moves the mean.
    mean = returns.mean().item()
    tolerance = 4 * manifest.expert_return_std / len(indices) ** 0.5 + 0.05 * abs(manifest.expert_return_mean)
    if abs(mean - manifest.expert_return_mean) > tolerance:
        raise ValueError(
            f"Demonstrations generated for {manifest.env_id} average {mean:.1f} over {len(indices)} trajectories "
            f"(returns {[round(r, 1) for r in returns.tolist()]}) while the manifest records "
            f"{manifest.expert_return_mean:.1f} +- {manifest.expert_return_std:.1f} (allowed difference "
            f"{tolerance:.1f}); this environment or library version does not reproduce the expert."
        )
    save_demonstrations(data, path, metadata={"env_id": manifest.env_id, "recipe": recipe})
    return data


def export_expert(
    manifest: ExpertManifest, actor: ProbabilisticActor, demonstrations: TensorDict, directory: str | os.PathLike
) -> Path:
    """Writes ``policy.pt``, ``demos.pt`` (the first ``shipped_trajectories``) and the manifest with checksums."""
    directory = Path(directory)
    atomic_torch_save({k: v.detach().cpu() for k, v in actor.state_dict().items()}, directory / POLICY_FILE)
    first = torch.tensor(manifest.trajectory_indices()[:manifest.shipped_trajectories], dtype=torch.int64)
    shipped = demonstrations[torch.isin(demonstrations[TRAJECTORY_KEY], first)]
    save_demonstrations(shipped, directory / DEMOS_FILE, metadata={"env_id": manifest.env_id})
    manifest.files = {name: sha256_of(directory / name) for name in (POLICY_FILE, DEMOS_FILE)}
    return manifest.write(directory)
