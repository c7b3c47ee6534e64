"""Demonstrations as Minari datasets: read a local dataset into our layout, write ours as one.

`Minari <https://minari.farama.org>`_ is the Farama Foundation's standard format for offline RL
and imitation data (the successor of D4RL). A dataset lives in a folder
``<root>/<dataset_id>/data/`` (``metadata.json`` plus ``main_data.hdf5`` or Arrow files);
``root`` is Minari's datasets folder, ``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``.

* :func:`load_minari_demonstrations` reads one into the flat transition layout of
  :mod:`torchrl_ndi.data.demonstrations` (an episode becomes one ``trajectory``), through
  TorchRL's :class:`~torchrl.data.datasets.MinariExperienceReplay` where it can read the
  dataset (HDF5 storage) and through Minari's own :class:`minari.MinariDataset` otherwise.
* :func:`save_minari_dataset` writes demonstrations as a Minari dataset, so the shipped
  experts' demonstrations (``torchrl-ndi export-minari``) open in any Minari tool.

Nothing is downloaded: a dataset that is not on disk is an error that says how to get it. Both
need ``pip install "torchrl-ndi[minari]"`` (Minari with its HDF5 storage).
"""
from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import tempfile
from enum import Enum
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase

from torchrl_ndi.data.demonstrations import TRAJECTORY_KEY, validate_transitions

__all__ = ["MinariReader", "load_minari_demonstrations", "save_minari_dataset", "minari_datasets_root"]

logger = logging.getLogger(__name__)


class MinariReader(str, Enum):
    """Which code reads a Minari dataset in :func:`load_minari_demonstrations`.

    * ``TORCHRL``: TorchRL's :class:`~torchrl.data.datasets.MinariExperienceReplay` (its TED
      layout, read from the local dataset only); HDF5 storage only. Its first episode is checked
      against Minari's own reading, and a difference is an error: TorchRL 0.15's reader returns
      all zeros for a local dataset (it builds its memory-mapped copy with ``memmap_like``,
      which keeps the shapes and drops the values).
    * ``MINARI``: Minari's :class:`minari.MinariDataset`, episode by episode; any storage.
    * ``AUTO`` (default): ``TORCHRL`` where the installed TorchRL reads local datasets
      correctly (:func:`torchrl_reads_local_minari`), ``MINARI`` otherwise.
    """

    TORCHRL = "torchrl"
    MINARI = "minari"
    AUTO = "auto"


def _import_minari():
    try:
        import minari
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError('Minari datasets need Minari: pip install "torchrl-ndi[minari]" '
                          '(or pip install "minari[hdf5]").') from err
    return minari


def minari_datasets_root(root: str | os.PathLike | None = None) -> Path:
    """The folder holding Minari datasets: ``root``, else ``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``."""
    if root is not None:
        return Path(root).expanduser()
    return Path(os.environ.get("MINARI_DATASETS_PATH", "~/.minari/datasets")).expanduser()


@contextlib.contextmanager
def _datasets_path(root: Path):
    """Points Minari (and TorchRL's Minari reader, which reads the variable) at ``root`` for a while."""
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def _dataset_dir(dataset_id: str, root: Path) -> Path:
    data_dir = root / dataset_id / "data"
    if not (data_dir / "metadata.json").is_file():
        raise FileNotFoundError(
            f"No Minari dataset {dataset_id!r} under {root} (looked for {data_dir / 'metadata.json'}). "
            "Nothing is downloaded at run time: fetch it beforehand (minari download "
            f"{dataset_id}), write one with torchrl_ndi.data.save_minari_dataset, or pass the folder that "
            "holds it as root (demonstrations.path=... in the examples)."
        )
    return data_dir


def _metadata(data_dir: Path) -> dict:
    raw = json.loads((data_dir / "metadata.json").read_text())
    env_spec = raw.get("env_spec")
    env_id = None
    if isinstance(env_spec, str):
        with contextlib.suppress(json.JSONDecodeError):
            env_spec = json.loads(env_spec)
    if isinstance(env_spec, dict):
        env_id = env_spec.get("id")
    return {"env_id": env_id, "source": "minari", "dataset_id": raw.get("dataset_id"),
            "algorithm_name": raw.get("algorithm_name"), "total_episodes": raw.get("total_episodes"),
            "data_format": raw.get("data_format", "hdf5")}


def _as_float(value: torch.Tensor, dtype: torch.dtype | None, what: str) -> torch.Tensor:
    if not value.is_floating_point() and what != "reward":
        raise TypeError(f"The dataset's {what} are {value.dtype}, not floating point: a continuous-control "
                        "demonstration is expected (discrete actions or image observations are not supported).")
    return value.to(dtype) if dtype is not None else value


def torchrl_reads_local_minari() -> bool:
    """Whether the installed TorchRL's ``MinariExperienceReplay`` keeps a local dataset's values.

    TorchRL 0.15 (the version this package pins) does not: it copies the data it read into its
    cache with ``memmap_like``, which allocates zeros of the same shapes. Later versions are
    trusted, and :class:`MinariReader` ``TORCHRL`` still checks the first episode of every read.
    """
    import torchrl
    from packaging.version import Version

    return Version(torchrl.__version__.split("+")[0]) >= Version("0.16")


def _check_first_episode(data: TensorDict, reference: TensorDict, dataset_id: str) -> None:
    import torchrl

    first = data[data[TRAJECTORY_KEY] == data[TRAJECTORY_KEY][0]]
    same = first.shape == reference.shape and all(
        torch.equal(first.get(k).to(reference.get(k).dtype), reference.get(k))
        for k in ("observation", "action", ("next", "observation")))
    if not same:
        raise ValueError(
            f"TorchRL {torchrl.__version__}'s MinariExperienceReplay read {dataset_id!r} wrongly: its first episode "
            "differs from Minari's own reading of it (TorchRL 0.15 returns zeros for a local dataset). Use "
            "reader='minari' (demonstrations.reader=minari), the default where TorchRL's reader is not trusted.")


def _read_with_torchrl(dataset_id: str, root: Path) -> TensorDict:
    from torchrl.data.datasets import MinariExperienceReplay

    with _datasets_path(root), tempfile.TemporaryDirectory(prefix="torchrl_ndi_minari_") as cache:
        # load_from_local_minari: TorchRL reads the local dataset and never downloads
        buffer = MinariExperienceReplay(dataset_id, batch_size=1, root=cache, download=True,
                                        load_from_local_minari=True)
        data = buffer[:].to_tensordict()  # a copy in memory: the cache folder goes away
    if any(not isinstance(data.get(k, None), torch.Tensor) for k in ("observation", "action")):
        raise TypeError(f"{dataset_id!r} has structured observations or actions; only flat arrays are supported.")
    out = TensorDict({"observation": data["observation"], "action": data["action"],
                      TRAJECTORY_KEY: data["episode"].to(torch.int64),
                      "next": {"observation": data["next", "observation"], "reward": data["next", "reward"],
                               "terminated": data["next", "terminated"], "truncated": data["next", "truncated"]}},
                     batch_size=data.batch_size)
    return out


def _read_with_minari(data_dir: Path, episodes: list[int] | None = None) -> TensorDict:
    minari = _import_minari()
    dataset = minari.MinariDataset(data_dir)
    parts = []
    for number, episode in enumerate(dataset.iterate_episodes(episodes)):
        obs, actions = episode.observations, episode.actions
        if not isinstance(obs, np.ndarray) or not isinstance(actions, np.ndarray):
            raise TypeError(f"Episode {episode.id} has structured observations or actions "
                            f"({type(obs).__name__}); only flat arrays are supported.")
        steps = actions.shape[0]
        if obs.shape[0] != steps + 1:
            raise ValueError(f"Episode {episode.id} has {obs.shape[0]} observations for {steps} actions; Minari "
                             "stores one more observation than actions per episode.")
        parts.append(TensorDict({
            "observation": torch.as_tensor(obs[:-1]), "action": torch.as_tensor(actions).reshape(steps, -1),
            TRAJECTORY_KEY: torch.full((steps,), number, dtype=torch.int64),
            "next": {"observation": torch.as_tensor(obs[1:]),
                     "reward": torch.as_tensor(episode.rewards).reshape(steps, 1),
                     "terminated": torch.as_tensor(episode.terminations).reshape(steps, 1).bool(),
                     "truncated": torch.as_tensor(episode.truncations).reshape(steps, 1).bool()}},
            batch_size=[steps]))
    if not parts:
        raise ValueError(f"The Minari dataset at {data_dir} holds no episode.")
    return torch.cat(parts)


def load_minari_demonstrations(
    dataset_id: str,
    *,
    root: str | os.PathLike | None = None,
    reader: MinariReader | str = MinariReader.AUTO,
    dtype: torch.dtype | None = torch.float32,
) -> tuple[TensorDict, dict]:
    """Reads a local Minari dataset as demonstrations; returns ``(transitions, metadata)``.

    Each episode becomes one trajectory (``"trajectory"`` = its order in the dataset), so
    :func:`~torchrl_ndi.data.select_trajectories` sub-samples whole episodes as the paper's
    protocol does. ``next/done`` is ``terminated | truncated``.

    Args:
        dataset_id: the dataset's id, e.g. ``"mujoco/hopper/expert-v0"``.

    Keyword Args:
        root: the folder holding Minari datasets (see :func:`minari_datasets_root`).
        reader: :class:`MinariReader` (or its value). Default ``"auto"``.
        dtype: the floating dtype of observations, actions and rewards. Default
            ``torch.float32``, the dtype of the envs' specs in TorchRL (Minari stores MuJoCo
            observations as float64); ``None`` keeps the dataset's own. A value that does not
            fit (infinite after the conversion) is refused by the validation, never kept.

    Returns:
        The transitions (validated: finite, flat, with ``next``) and ``metadata`` with the
        dataset's ``env_id``, ``dataset_id``, ``algorithm_name`` and ``source="minari"``.

    Raises:
        FileNotFoundError: the dataset is not under ``root`` (nothing is downloaded).
        TypeError: structured (dict or tuple) observations or actions, or non-float observations.

    Examples:
        >>> import tempfile, torch
        >>> from torchrl_ndi.data import load_minari_demonstrations, save_minari_dataset
        >>> from torchrl_ndi.experts import expert_demonstrations
        >>> demos = expert_demonstrations("torchrl_ndi/PointReach-v0", num_trajectories=2, seed=0)
        >>> root = tempfile.mkdtemp()
        >>> _ = save_minari_dataset(demos, "pointreach/expert-v0", root=root, env_id="torchrl_ndi/PointReach-v0")
        >>> data, meta = load_minari_demonstrations("pointreach/expert-v0", root=root)
        >>> meta["env_id"], data.shape == demos.shape, torch.equal(data["action"], demos["action"])
        ('torchrl_ndi/PointReach-v0', True, True)
    """
    root_dir = minari_datasets_root(root)
    data_dir = _dataset_dir(dataset_id, root_dir)
    metadata = _metadata(data_dir)
    try:
        reader = MinariReader(reader)
    except ValueError:
        raise ValueError(f"reader must be one of {[r.value for r in MinariReader]}, got {reader!r}.") from None
    if reader is MinariReader.AUTO:
        hdf5 = (data_dir / "main_data.hdf5").is_file()
        reader = MinariReader.TORCHRL if hdf5 and torchrl_reads_local_minari() else MinariReader.MINARI
    if reader is MinariReader.TORCHRL and not (data_dir / "main_data.hdf5").is_file():
        raise ValueError(f"TorchRL's Minari reader needs HDF5 storage, and {data_dir} has none "
                         f"({metadata['data_format']}); use reader='minari'.")
    if reader is MinariReader.TORCHRL:
        data = _read_with_torchrl(dataset_id, root_dir)
        _check_first_episode(data, _read_with_minari(data_dir, episodes=[0]), dataset_id)
    else:
        data = _read_with_minari(data_dir)
    for key, what in (("observation", "observations"), ("action", "actions"), (("next", "observation"),
                      "observations"), (("next", "reward"), "reward")):
        data.set(key, _as_float(data.get(key), dtype, what))
    data.set(("next", "done"), data["next", "terminated"] | data["next", "truncated"])
    validate_transitions(data, require_next=True, name=f"Minari dataset {dataset_id!r}")
    metadata["reader"] = reader.value
    logger.info("read %d transitions in %d episodes from the Minari dataset %s (%s reader)", data.shape[0],
                int(data[TRAJECTORY_KEY].unique().numel()), dataset_id, reader.value)
    return data, metadata


def save_minari_dataset(
    data: TensorDictBase,
    dataset_id: str,
    *,
    root: str | os.PathLike | None = None,
    env_id: str | None = None,
    algorithm_name: str = "expert",
    author: str | None = None,
    description: str | None = None,
) -> Path:
    """Writes demonstrations as a Minari dataset (HDF5 storage); returns its folder.

    Each trajectory becomes one episode: its observations followed by the last next
    observation (Minari's ``T + 1`` observations for ``T`` steps), its actions, rewards,
    terminations and truncations. The last step of an episode that did not terminate is
    marked truncated. The dataset is built in a temporary folder beside ``root`` and moved
    into place, so a dataset folder is complete or absent.

    Args:
        data: demonstrations in the layout of :mod:`torchrl_ndi.data.demonstrations`, with
            ``"trajectory"`` and ``("next", "reward")``; the transitions of a trajectory must
            follow each other (``next/observation[t] == observation[t + 1]``).
        dataset_id: ``"<namespace>/<name>-v<version>"`` (Minari's id rule), e.g. ``"ndi/hopper/expert-v0"``.

    Keyword Args:
        root: the folder holding Minari datasets (see :func:`minari_datasets_root`).
        env_id: the Gymnasium id the data was recorded on (``gymnasium.make``-able: Minari
            records its spec). Default: none recorded.
        algorithm_name, author, description: Minari's metadata fields.

    Raises:
        FileExistsError: the dataset exists already.
        ValueError: missing trajectory or reward keys, or transitions that do not chain.
    """
    minari = _import_minari()
    from minari.data_collector.episode_buffer import EpisodeBuffer

    validate_transitions(data, require_next=True)
    if data.get(TRAJECTORY_KEY, None) is None or data.get(("next", "reward"), None) is None:
        raise ValueError(f"Minari episodes need {TRAJECTORY_KEY!r} and ('next', 'reward') in the demonstrations.")
    root_dir = minari_datasets_root(root)
    final = root_dir / dataset_id
    if final.exists():
        raise FileExistsError(f"A Minari dataset {dataset_id!r} exists already at {final}; choose another id "
                              "(bump its -v<version>) or delete it first.")
    terminated = data.get(("next", "terminated"), None)
    ids = data[TRAJECTORY_KEY]
    buffers = []
    for number, trajectory in enumerate(torch.unique_consecutive(ids)):
        rows = (ids == trajectory).nonzero().squeeze(-1)
        if rows.numel() != int(rows[-1] - rows[0]) + 1:
            raise ValueError(f"The transitions of trajectory {int(trajectory)} are not contiguous; sort the "
                             "demonstrations by trajectory first.")
        episode = data[rows]
        obs, nxt = episode["observation"], episode["next", "observation"]
        if not torch.equal(obs[1:], nxt[:-1]):
            raise ValueError(f"Trajectory {int(trajectory)} does not chain (next/observation[t] != "
                             "observation[t + 1]): Minari episodes are sequences of steps.")
        done = (episode["next", "terminated"].reshape(-1).bool() if terminated is not None
                else torch.zeros(episode.shape[0], dtype=torch.bool))
        truncated = torch.zeros_like(done)
        truncated[-1] = not bool(done[-1])
        buffers.append(EpisodeBuffer(
            id=number, observations=torch.cat([obs, nxt[-1:]]).numpy(), actions=episode["action"].numpy(),
            rewards=episode["next", "reward"].reshape(-1).tolist(), terminations=done.tolist(),
            truncations=truncated.tolist(), infos={}))
    root_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".minari_tmp_", dir=root_dir) as tmp, _datasets_path(Path(tmp)):
        minari.create_dataset_from_buffers(
            dataset_id, buffers, env=env_id, eval_env=env_id, algorithm_name=algorithm_name, author=author,
            author_email=None, code_permalink=None, data_format="hdf5",
            description=description or f"{len(buffers)} demonstrations written by torchrl-ndi",
            action_space=None if env_id else _box_like(data["action"]),
            observation_space=None if env_id else _box_like(data["observation"]))
        final.parent.mkdir(parents=True, exist_ok=True)
        os.replace(Path(tmp) / dataset_id, final)
        namespace = dataset_id.split("/")[0]
        meta = Path(tmp) / namespace / "namespace_metadata.json"
        if "/" in dataset_id and meta.is_file() and not (root_dir / namespace / "namespace_metadata.json").exists():
            shutil.copyfile(meta, root_dir / namespace / "namespace_metadata.json")
    logger.info("wrote %d episodes (%d transitions) as the Minari dataset %s in %s", len(buffers), data.shape[0],
                dataset_id, final)
    return final


def _box_like(values: torch.Tensor):
    from gymnasium import spaces

    return spaces.Box(low=-np.inf, high=np.inf, shape=tuple(values.shape[1:]), dtype=values.numpy().dtype)
