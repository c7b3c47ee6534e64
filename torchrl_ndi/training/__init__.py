"""Training-loop pieces shared by the examples: density fitting, evaluation, checkpoints, run folders."""
from torchrl_ndi.training.bc_fitting import fit_bc
from torchrl_ndi.training.config_checks import ConfigError, check_config
from torchrl_ndi.training.checkpoint import Checkpointer, CheckpointDataError, ReplayBufferState
from torchrl_ndi.training.progress import progress_bar
from torchrl_ndi.training.run_recorder import RunRecorder
from torchrl_ndi.training.run_start import RunStart, start_run
from torchrl_ndi.training.sac_agent import SACAgent
from torchrl_ndi.training.lockstep_agent import LockstepSACAgent, seed_generators
from torchrl_ndi.training.lockstep_run import LockstepRunStart, lockstep_seed_dirs, register_lockstep_resolver, seed_config, start_lockstep_run
from torchrl_ndi.training.density_fitting import DENSITY_MODELS, fit_density, make_density_loss
from torchrl_ndi.training.evaluation import EvaluationResult, evaluate_policy
from torchrl_ndi.training.final_evaluation import finish_run
from torchrl_ndi.training.policy_selection import PolicyScore, score_policies
from torchrl_ndi.training.ndi_setup import (density_from_config, diagnose_ndi_reward, mi_critic_from_config,
                                           ndi_reward_from_config)
from torchrl_ndi.training.red_setup import red_reward_from_config
from torchrl_ndi.training.gail_setup import GAILDiscriminator
from torchrl_ndi.training.loop import BestPolicyEvaluator, UpdateSchedule, is_due
from torchrl_ndi.training.run_folder import RunConfigMismatch, RunFolder, RunFolderError
from torchrl_ndi.training.run_pack import checkpoint_frames, pack_run, unpack_run, unpack_runs
from torchrl_ndi.training.run_setup import cut_csv_logs, learning_starts, make_collector, make_lockstep_collector, make_run_logger, resume_frames, resume_lockstep_frames
from torchrl_ndi.training.lockstep_recorder import LockstepRecorder, seed_evaluators
from torchrl_ndi.training.sac_updater import SACUpdater
from torchrl_ndi.training.saved_policy import load_policy, load_run_config
from torchrl_ndi.training.saturation import SaturationStopper
from torchrl_ndi.training.supervised import FitResult, fit_loss_module, split_data
from torchrl_ndi.training.value_dice_updater import ValueDICEUpdater

__all__ = ["BestPolicyEvaluator", "UpdateSchedule", "is_due", "Checkpointer", "CheckpointDataError", "ReplayBufferState", "progress_bar", "RunRecorder", "RunStart", "start_run", "SACAgent", "red_reward_from_config", "GAILDiscriminator", "density_from_config", "diagnose_ndi_reward", "mi_critic_from_config", "ndi_reward_from_config", "LockstepSACAgent", "seed_generators", "LockstepRunStart", "lockstep_seed_dirs", "seed_config", "register_lockstep_resolver", "start_lockstep_run", "FitResult", "fit_loss_module", "split_data", "EvaluationResult", "SACUpdater", "ValueDICEUpdater", "SaturationStopper", "evaluate_policy", "PolicyScore", "score_policies", "finish_run", "fit_bc", "DENSITY_MODELS", "fit_density", "make_density_loss", "make_collector", "make_lockstep_collector", "LockstepRecorder", "seed_evaluators", "resume_lockstep_frames", "make_run_logger", "learning_starts", "resume_frames", "RunFolder", "RunFolderError", "RunConfigMismatch", "ConfigError", "check_config", "cut_csv_logs", "load_policy", "load_run_config", "pack_run", "unpack_run", "unpack_runs", "checkpoint_frames"]
