"""
Bring your own demonstrations
=============================

NDI needs only state-action pairs of an expert. This tutorial records demonstrations from a
controller of our own in a plain Gymnasium loop (no TorchRL inside), puts them in the
package's transition layout, checks them, and hands them to the examples in both formats the
package reads: its own checksummed ``.pt`` file and a `Minari <https://minari.farama.org>`_
dataset, Farama's standard for offline and imitation data. Nothing here downloads anything.
"""

# %%
# Record: any loop that yields (s, a, r, s') per step
# ---------------------------------------------------
# PointReach's point must reach (0.5, 0.5); our "expert" is a proportional controller with a
# little noise. Any source works the same way: a robot log, a planner, another library's agent.
import tempfile
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict

import torchrl_ndi.envs  # noqa: F401  (registers PointReach)
from torchrl_ndi.data import (
    load_demonstrations,
    load_minari_demonstrations,
    save_demonstrations,
    save_minari_dataset,
    validate_transitions,
)
from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.experts import expert_demonstrations

env = gym.make(POINT_REACH_ID)
rng = np.random.default_rng(0)
episodes = []
for episode in range(5):
    obs, _ = env.reset(seed=episode)
    rows = []
    done = False
    while not done:
        action = np.clip(4.0 * (np.array([0.5, 0.5]) - obs) + 0.1 * rng.standard_normal(2), -1, 1).astype(np.float32)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        rows.append((obs, action, reward, next_obs, terminated, truncated))
        obs, done = next_obs, terminated or truncated
    episodes.append(rows)
print([len(e) for e in episodes], "steps per episode")

# %%
# The layout: one flat TensorDict of transitions
# ----------------------------------------------
# TorchRL's convention, with a ``trajectory`` index per transition (so demonstrations can be
# sub-sampled whole, as the paper's 1 / 4 / 10 / 25-demonstration protocol does).


def to_transitions(episodes):
    parts = []
    for k, rows in enumerate(episodes):
        obs, act, rew, nxt, term, trunc = (np.stack(col) for col in zip(*rows))
        n = len(rows)
        parts.append(TensorDict({
            "observation": torch.as_tensor(obs), "action": torch.as_tensor(act),
            "trajectory": torch.full((n,), k, dtype=torch.int64),
            "next": {"observation": torch.as_tensor(nxt),
                     "reward": torch.as_tensor(rew, dtype=torch.float32).reshape(n, 1),
                     "terminated": torch.as_tensor(term).reshape(n, 1),
                     "truncated": torch.as_tensor(trunc).reshape(n, 1),
                     "done": torch.as_tensor(term | trunc).reshape(n, 1)}}, batch_size=[n]))
    return torch.cat(parts)


demos = to_transitions(episodes)
validate_transitions(demos, require_next=True)  # shapes, dtypes, NaN: a clear error if anything is off
print(demos)

# %%
# A bad value is refused with the key and the rows named, never kept or cast:
broken = demos.clone()
broken["observation"][7, 1] = float("nan")
try:
    validate_transitions(broken, require_next=True)
except ValueError as err:
    print(err)

# %%
# Format 1: the package's own file
# --------------------------------
# ``save_demonstrations`` writes atomically and records a SHA-256 of the tensors, which
# ``load_demonstrations`` verifies; the metadata's ``env_id`` stops a run on the wrong task.
folder = Path(tempfile.mkdtemp())
path = save_demonstrations(demos, folder / "my_demos.pt", metadata={"env_id": POINT_REACH_ID})
again, meta = load_demonstrations(path)
print(meta, torch.equal(again["action"], demos["action"]))

# %%
# Format 2: a Minari dataset
# --------------------------
# One trajectory becomes one Minari episode. ``root`` is the folder that holds Minari datasets
# (by default Minari's own, ``~/.minari/datasets`` or ``$MINARI_DATASETS_PATH``), so a dataset
# made by Minari's tools, or fetched beforehand with ``minari download``, reads the same way.
root = folder / "minari"
with warnings.catch_warnings():
    warnings.simplefilter("ignore", UserWarning)  # Minari's advice to fill in the author's e-mail etc.
    save_minari_dataset(demos, "tutorial/pointreach-controller-v0", root=root, env_id=POINT_REACH_ID,
                        author="the tutorial", algorithm_name="proportional controller")
data, meta = load_minari_demonstrations("tutorial/pointreach-controller-v0", root=root)
print(meta)
print("identical:", all(torch.equal(data[k], demos[k]) for k in ("observation", "action", ("next", "observation"))))

# %%
# The package's shipped experts export the same way, for use in any Minari tool::
#
#     torchrl-ndi export-minari Hopper-v5 --root ~/.minari/datasets
#
# writes ``torchrl-ndi/hopper-v5/expert-v0`` with all 25 recorded demonstrations.

# %%
# Use them in a run
# -----------------
# ``expert_demonstrations`` is what every example calls: the source decides where the data
# comes from, and ``num_trajectories`` / ``seed`` sub-sample whole demonstrations.
one = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0, source="minari",
                            dataset_id="tutorial/pointreach-controller-v0", path=root)
print(one.shape, one["trajectory"].unique())

# %%
# On the command line, the ``demonstrations`` config group picks the source::
#
#     python examples/ndi_sac.py demonstrations.path=my_demos.pt
#     python examples/ndi_sac.py demonstrations=minari \
#         demonstrations.dataset_id=tutorial/pointreach-controller-v0 demonstrations.path=/path/to/minari
#
# TorchRL's own :class:`~torchrl.data.datasets.MinariExperienceReplay` is used to read HDF5
# datasets where the installed TorchRL reads local datasets correctly; TorchRL 0.15 (the
# version pinned here) returns zeros for them, so Minari's own reader is the default there and
# ``demonstrations.reader=torchrl`` is refused with that explanation.
