"""Invalid settings are refused at start with one line that names the key (issue 16, case 5)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from torchrl_ndi.training import ConfigError, check_config

ROOT = Path(__file__).resolve().parents[1]


CONFIG_DIR = ROOT / "examples" / "config"
SCRIPT_CONFIGS = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
ENV_PRESETS = sorted(p.stem for p in (CONFIG_DIR / "env").glob("*.yaml"))


def _compose(name: str, overrides=()) -> dict:
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose(name, overrides=list(overrides))
    config = OmegaConf.to_container(cfg, resolve=True)
    config.pop("hydra", None)
    return config


@pytest.mark.parametrize("name", SCRIPT_CONFIGS)
def test_every_shipped_config_passes(name):
    overrides = ["run_dir=x"] if name in ("export_expert", "select_expert") else []  # their one required key
    check_config(_compose(name, overrides))


def _uses_env_group(name: str) -> bool:
    return "- env:" in (CONFIG_DIR / f"{name}.yaml").read_text()


@pytest.mark.parametrize("preset", ENV_PRESETS)
@pytest.mark.parametrize("name", [n for n in SCRIPT_CONFIGS if _uses_env_group(n)])
def test_env_presets_set_task_budget_and_intervals(name, preset):
    """``env=<preset>`` gives every script the task's episode limit, budget and intervals (issue 17)."""
    config = _compose(name, [f"env={preset}"])
    check_config(config)
    env = config["env"]
    if "sac" in config:
        assert config["sac"]["total_frames"] == env["frames"]
    if "interval" in config.get("eval", {}):
        assert config["eval"]["interval"] == env["eval_interval"]
    if "checkpoint" in config:
        assert config["checkpoint"]["interval"] == env["checkpoint_interval"]
    if preset != "point_reach":  # MuJoCo: 1000-step episodes, never the 50 of PointReach
        assert env["max_episode_steps"] == 1000


def test_env_preset_names_a_task_with_a_shipped_expert():
    from torchrl_ndi.experts import available_experts

    for preset in ENV_PRESETS:
        name = yaml.safe_load((CONFIG_DIR / "env" / f"{preset}.yaml").read_text())["name"]
        assert name in available_experts() or name.startswith("torchrl_ndi/"), (preset, name)


def test_demonstration_sources_compose():
    default = _compose("ndi_sac")["demonstrations"]
    assert default == {"source": "auto", "path": None, "dataset_id": None, "reader": "auto", "num_trajectories": 1,
                       "skip_first_steps": None}
    with pytest.raises(ConfigError, match="demonstrations.skip_first_steps=-1: must be an integer >= 0"):
        check_config(_compose("ndi_sac", ["demonstrations.skip_first_steps=-1"]))
    minari = _compose("gail_sac", ["demonstrations=minari", "demonstrations.dataset_id=mujoco/hopper/expert-v0"])
    assert minari["demonstrations"]["source"] == "minari"
    check_config(minari)
    with pytest.raises(ConfigError, match="dataset_id must be set"):
        check_config(_compose("bc", ["demonstrations=minari"]))


def test_overrides_beat_presets_and_shared_blocks():
    config = _compose("ndi_sac", ["env=hopper", "sac.total_frames=5000", "logger=tensorboard", "eval.episodes=3"])
    assert config["env"]["name"] == "Hopper-v5" and config["sac"]["total_frames"] == 5000
    assert config["logger"] == {"backend": "tensorboard", "log_dir": "runs", "exp_name": "ndi_sac"}
    assert config["eval"] == {"interval": 10000, "episodes": 3}
    # train_expert keeps its own collection schedule over the shared SAC block
    expert = _compose("train_expert")
    assert (expert["sac"]["init_random_frames"], expert["sac"]["frames_per_batch"]) == (10000, 1000)


@pytest.mark.parametrize("config, message", [
    ({"sac": {"total_frames": -5}}, "sac.total_frames=-5: must be an integer > 0"),
    ({"sac": {"actor_lr": -3e-4}}, "sac.actor_lr=-0.0003: must be a number > 0"),
    ({"sac": {"hidden_sizes": []}}, "sac.hidden_sizes=[]: must be a non-empty list"),
    ({"reward": {"lambda_f": "abc"}}, "reward.lambda_f='abc': must be a number >= 0 (got a str)"),
    ({"reward": {"occupancy_entropy": -1.0}}, "reward.occupancy_entropy=-1.0: must be a number >= 0"),
    ({"reward": {"ceiling_quantile": 0.2}}, "reward.ceiling_quantile=0.2: must be null or a number in [0.5, 1]"),
    ({"density": {"dsm_noise": 0.0}}, "density.dsm_noise=0.0: must be a number > 0"),
    ({"eval": {"interval": 0}}, "eval.interval=0"),
    ({"checkpoint": {"interval": 0}}, "checkpoint.interval=0"),
    ({"sac": {"frames_per_batch": 0}}, "sac.frames_per_batch=0"),
    ({"env": {"max_episode_steps": 0}}, "env.max_episode_steps=0"),
    ({"demonstrations": {"num_trajectories": 2.7}}, "demonstrations.num_trajectories=2.7"),
    ({"sac": {"gamma": 1.0}}, "sac.gamma=1.0: must be a number in (0, 1)"),
    ({"expert_replay": {"fraction": 1.0}}, "expert_replay.fraction=1.0"),
    ({"density": {"epochs": True}}, "density.epochs=True: must be an integer > 0 (got a bool)"),
    ({"density": {"min_updates": -1}}, "density.min_updates=-1: must be an integer >= 0"),
    ({"reward": {"mi_standardization": "expert"}}, "reward.mi_standardization='expert': must be one of marginals, critic"),
    ({"reward": {"scale": "wide"}}, "reward.scale='wide': must be a number > 0 or 'spread'"),
    ({"sac": {"utd_ratio": float("nan")}}, "sac.utd_ratio=nan"),
    ({"demonstrations": {"source": "d4rl"}}, "demonstrations.source='d4rl': must be one of auto, file, expert, minari"),
    ({"demonstrations": {"reader": "h5"}}, "demonstrations.reader='h5': must be one of torchrl, minari, auto"),
    ({"demonstrations": {"dataset_id": "???"}}, "demonstrations.dataset_id must be set: it has no default"),
])
def test_bad_settings_name_the_key(config, message):
    with pytest.raises(ConfigError) as err:
        check_config(config)
    assert message in str(err.value)


def test_zero_means_off_where_documented_and_none_is_unset():
    check_config({"bc_pretrain": {"epochs": 0}, "sac": {"init_random_frames": 0}, "red": {"sigma": None},
                  "expert_replay": {"fraction": 0.0}, "reward": {"scale": "spread"}})


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a build without CUDA")
def test_unavailable_device_is_refused():
    with pytest.raises(ConfigError, match="device='cuda' but this torch build sees no CUDA device"):
        check_config({"device": "cuda"})


def test_example_exits_with_one_line(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "ndi_sac.py"), "sac.total_frames=-5",
                           f"logger.log_dir={tmp_path}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: sac.total_frames=-5: must be an integer > 0 (got -5)"
    assert not list(tmp_path.rglob("run_config.json"))  # refused before the run folder was claimed


def test_episode_limit_defaults_to_the_registration():
    from torchrl_ndi.envs import POINT_REACH_ID, episode_limit

    assert episode_limit("Hopper-v5") == 1000 and episode_limit(POINT_REACH_ID) == 50
    assert episode_limit("Hopper-v5", 200) == 200
    with pytest.raises(ValueError, match="positive integer"):
        episode_limit("Hopper-v5", 0)
    with pytest.raises(ValueError, match="Unknown Gymnasium env"):
        episode_limit("NoSuchEnv-v0")


@pytest.mark.parametrize("name", [n for n in SCRIPT_CONFIGS if n != "export_expert"])
def test_every_script_runs_on_one_thread_by_default(name, tmp_path):
    """One torch thread unless asked: a thread per core collapses beside any busy process (issue 16,
    case 9; ``benchmarks/results/contention.md``), and ``start_run`` applies the setting."""
    from torchrl_ndi.training import start_run

    overrides = ["run_dir=x"] if name == "select_expert" else []
    config = _compose(name, overrides)
    assert config["threads"] == 1
    if "env" not in config:
        return
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        start = start_run(config, run_dir=tmp_path / name)
        start.folder.release()
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
