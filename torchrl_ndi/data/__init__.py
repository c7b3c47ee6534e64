"""Demonstrations: validation, sub-sampling by seed, saving, Minari datasets, recording, replay beside the agent's data, and the random policy's transitions."""
from torchrl_ndi.data.collection import collect_demonstrations
from torchrl_ndi.data.demonstrations import (
    TRAJECTORY_KEY,
    drop_first_steps,
    load_demonstrations,
    save_demonstrations,
    select_trajectories,
    tensors_sha256,
    validate_transitions,
)
from torchrl_ndi.data.expert_replay import ExpertReplayMix, ExpertRows
from torchrl_ndi.data.lockstep_replay import LockstepExpertReplayMix, PerSeedSampler, interleave_seeds, make_lockstep_replay_buffer
from torchrl_ndi.data.minari_format import (
    MinariReader,
    load_minari_demonstrations,
    minari_datasets_root,
    save_minari_dataset,
)
from torchrl_ndi.data.perturbation import perturb_pairs
from torchrl_ndi.data.random_rollouts import random_policy_transitions

__all__ = [
    "TRAJECTORY_KEY",
    "ExpertReplayMix",
    "ExpertRows",
    "LockstepExpertReplayMix",
    "PerSeedSampler",
    "interleave_seeds",
    "make_lockstep_replay_buffer",
    "MinariReader",
    "collect_demonstrations",
    "drop_first_steps",
    "load_demonstrations",
    "load_minari_demonstrations",
    "minari_datasets_root",
    "perturb_pairs",
    "random_policy_transitions",
    "save_demonstrations",
    "save_minari_dataset",
    "select_trajectories",
    "tensors_sha256",
    "validate_transitions",
]
