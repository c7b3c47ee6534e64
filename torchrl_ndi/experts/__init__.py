"""Shipped experts and their demonstrations: manifests, checksums, loaders, export."""
from torchrl_ndi.experts.manifest import ExpertManifest, sha256_of
from torchrl_ndi.experts.minari_export import default_minari_id, export_minari
from torchrl_ndi.experts.reference import ReferenceReturns, reference_returns
from torchrl_ndi.experts.sources import BUILT_IN_EXPERT_SEED, expert_demonstrations
from torchrl_ndi.experts.store import (
    EXPERTS_DIR,
    available_experts,
    expert_directory,
    export_expert,
    load_shipped_demonstrations,
    load_expert_policy,
    record_filtered_trajectories,
)

__all__ = [
    "BUILT_IN_EXPERT_SEED",
    "expert_demonstrations",
    "EXPERTS_DIR",
    "ExpertManifest",
    "available_experts",
    "default_minari_id",
    "expert_directory",
    "export_minari",
    "export_expert",
    "load_shipped_demonstrations",
    "load_expert_policy",
    "record_filtered_trajectories",
    "ReferenceReturns",
    "reference_returns",
    "sha256_of",
]
