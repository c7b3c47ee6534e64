"""The manifest of a shipped expert: how it was made, how good it is, and file checksums."""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import MISSING, asdict, dataclass, field, fields
from pathlib import Path

from torchrl_ndi.atomic_io import atomic_write_text

__all__ = ["ExpertManifest", "sha256_of"]

MANIFEST_NAME = "manifest.json"


def sha256_of(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


@dataclass
class ExpertManifest:
    """Everything a user needs to trust (or reproduce) a shipped expert and its demonstrations.

    Attributes:
        env_id: Gymnasium id the expert was trained and recorded on.
        observation_dim, action_dim: sizes of the env's spaces.
        hidden_sizes: the SAC actor's hidden layer widths.
        gymnasium_version, mujoco_version, torchrl_version: library versions at recording time.
        training_frames, training_seed: the expert's SAC run.
        command: the command that trained the expert.
        expert_return_mean, expert_return_std: deterministic expert return over
            ``evaluation_episodes`` episodes.
        random_return_mean, random_return_std: uniform-random policy return, same episodes.
        evaluation_episodes: episodes behind both statistics.
        num_trajectories, max_steps, demo_seed, demo_exploration: how the demonstrations were
            recorded (``demo_exploration``: ``deterministic`` or ``random`` actions).
        shipped_trajectories: how many of them are in the shipped file (the rest are
            generated on first use from the expert with ``demo_seed``).
        demo_indices: the seed offsets of the demonstrations, trajectory ``k`` recorded with env
            seed ``demo_seed + demo_indices[k]``, where the export kept only some
            episodes (``demo_filter``) (``None``: ``0 .. num_trajectories - 1``, every episode kept).
        demo_filter: which recorded episodes were kept, in words (``"all"``, or e.g.
            ``"full_length, return >= 2000"``).
        files: ``{file name: sha256}`` of every file beside the manifest.
    """

    env_id: str
    observation_dim: int
    action_dim: int
    hidden_sizes: list[int]
    gymnasium_version: str
    mujoco_version: str
    torchrl_version: str
    training_frames: int
    training_seed: int
    command: str
    expert_return_mean: float
    expert_return_std: float
    random_return_mean: float
    random_return_std: float
    evaluation_episodes: int
    num_trajectories: int
    max_steps: int
    demo_seed: int
    demo_exploration: str
    shipped_trajectories: int
    demo_indices: list[int] | None = None
    demo_filter: str = "all"
    files: dict[str, str] = field(default_factory=dict)

    def trajectory_indices(self) -> list[int]:
        """Seed offsets of the demonstrations, in order (the shipped ones first)."""
        return list(range(self.num_trajectories)) if self.demo_indices is None else list(self.demo_indices)

    def write(self, directory: str | os.PathLike) -> Path:
        """Writes ``manifest.json`` atomically into ``directory``."""
        return atomic_write_text(json.dumps(asdict(self), indent=2, sort_keys=True) + "\n",
                                 Path(directory) / MANIFEST_NAME)

    @classmethod
    def read(cls, directory: str | os.PathLike) -> ExpertManifest:
        """Reads and validates ``directory/manifest.json``."""
        path = Path(directory) / MANIFEST_NAME
        if not path.is_file():
            raise FileNotFoundError(f"No expert manifest at {path}.")
        try:
            raw = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{path} is not valid JSON ({err}).") from err
        required = {f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING}
        missing = required - set(raw)
        if missing:
            raise ValueError(f"{path} lacks the fields {sorted(missing)}.")
        manifest = cls(**{k: raw[k] for k in cls.__dataclass_fields__ if k in raw})
        indices = manifest.demo_indices
        if indices is not None and (len(indices) != manifest.num_trajectories or len(set(indices)) != len(indices)):
            raise ValueError(f"{path}: demo_indices must list {manifest.num_trajectories} distinct seed offsets "
                             f"(num_trajectories), got {len(indices)} ({len(set(indices))} distinct).")
        return manifest

    def verify_file(self, directory: str | os.PathLike, name: str) -> Path:
        """Checks that ``name`` exists beside the manifest with the recorded checksum."""
        path = Path(directory) / name
        if name not in self.files:
            raise ValueError(f"{name} is not listed in the manifest of {self.env_id} ({Path(directory)}).")
        if not path.is_file():
            raise FileNotFoundError(f"{path} is listed in the manifest of {self.env_id} but missing.")
        actual = sha256_of(path)
        if actual != self.files[name]:
            raise ValueError(
                f"Checksum mismatch for {path}: the manifest says {self.files[name][:12]}..., the file has "
                f"{actual[:12]}...; the file is corrupted or was replaced."
            )
        return path
