"""Checks of an example's settings at start: wrong types, sizes, counts, rates and devices, by key."""
from __future__ import annotations

import math
import numbers
import re
import sys
from collections.abc import Callable, Mapping
from typing import Any

import torch

from torchrl_ndi.data.minari_format import MinariReader
from torchrl_ndi.experts.sources import DEMONSTRATION_SOURCES
from torchrl_ndi.training.run_folder import flatten_config
from torchrl_ndi.transforms.mi_reward import MIStandardization
from torchrl_ndi.transforms.reward_shape import ABSORBING_MODES

__all__ = ["ConfigError", "check_config", "CONFIG_RULES"]


class ConfigError(ValueError):
    """A setting is invalid; the message names the key, the value and what it must be."""


def _int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _num(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _positive_int(v):
    return _int(v) and v > 0


def _non_negative_int(v):
    return _int(v) and v >= 0


def _positive(v):
    return _num(v) and v > 0


def _non_negative(v):
    return _num(v) and v >= 0


def _fraction(v):  # [0, 1)
    return _num(v) and 0 <= v < 1


def _discount(v):  # (0, 1)
    return _num(v) and 0 < v < 1


def _unit_interval(v):  # (0, 1]
    return _num(v) and 0 < v <= 1


def _sizes(v):
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(_positive_int(x) for x in v)


def _seed_list(v):
    return (isinstance(v, (list, tuple)) and len(v) > 0 and all(_non_negative_int(x) for x in v)
            and len(set(v)) == len(v))


def _scale(v):
    return v == "spread" or _positive(v)


#: ``(pattern on the dotted key, test, what the value must be)``; the first matching rule applies.
#: The patterns name settings the examples share, so one table checks every config.
CONFIG_RULES: tuple[tuple[str, Callable[[Any], bool], str], ...] = (
    (r"^bc_pretrain\.epochs$", _non_negative_int, "an integer >= 0 (0 = off)"),
    (r"(^|\.)(total_frames|frames|frames_per_batch|batch_size|buffer_size|[a-z_]*interval|[a-z_]*episodes|max_episode_steps"
     r"|max_steps|num_trajectories|epochs|num_components|patience|embedding_dim|saturation_window|update_every"
     r"|max_demo_attempts)$", _positive_int, "an integer > 0"),
    (r"(^|\.)(init_random_frames|start_updates_frames|min_frames|[a-z_]*seed|threads|finalists"
     r"|[a-z_]+_absorbing_transitions|min_updates|skip_first_steps)$", _non_negative_int, "an integer >= 0"),
    (r"(^|\.)(lr|[a-z_]+_lr)$", _positive, "a number > 0"),
    (r"(^|\.)(utd_ratio|bandwidth|sigma|fixed_alpha|spread_noise|dsm_noise)$", _positive, "a number > 0"),
    (r"(^|\.)(lambda_f|occupancy_entropy|floor_margin|gradient_penalty|replay_regularization|orthogonal_regularization"
     r"|exploration_sigma|saturation_tolerance)$", _non_negative, "a number >= 0"),
    (r"(^|\.)(validation_fraction|floor_quantile|absorbing_quantile|fraction)$", _fraction, "a number in [0, 1)"),
    (r"^reward\.absorbing_reward$", lambda v: v in ABSORBING_MODES, f"one of {', '.join(ABSORBING_MODES)}"),
    (r"^reward\.mi_standardization$", lambda v: v in [m.value for m in MIStandardization],
     f"one of {', '.join(m.value for m in MIStandardization)}"),
    (r"(^|\.)gamma$", _discount, "a number in (0, 1)"),
    (r"(^|\.)tau$", _unit_interval, "a number in (0, 1]"),
    (r"(^|\.)[a-z_]*hidden_sizes$", _sizes, "a non-empty list of integers > 0, e.g. [256,256]"),
    (r"^lockstep\.seeds$", _seed_list, "a non-empty list of distinct integers >= 0, e.g. [0,1,2]"),
    (r"^lockstep\.seed_dir$", lambda v: isinstance(v, str) and "{seed}" in v and "/" not in v,
     "one folder name holding {seed}, e.g. seed{seed}"),
    (r"^reward\.scale$", _scale, "a number > 0 or 'spread'"),
    (r"^reward\.ceiling_quantile$", lambda v: v is None or (_non_negative(v) and 0.5 <= v <= 1.0),
     "null or a number in [0.5, 1]"),
    (r"^demonstrations\.source$", lambda v: v in DEMONSTRATION_SOURCES, f"one of {', '.join(DEMONSTRATION_SOURCES)}"),
    (r"^demonstrations\.reader$", lambda v: v in [r.value for r in MinariReader],
     f"one of {', '.join(r.value for r in MinariReader)}"),
)


def _check_device(value: Any) -> None:
    try:
        device = torch.device(value)
    except (RuntimeError, TypeError) as err:
        raise ConfigError(f"device={value!r} is not a torch device ({err}); use cpu or cuda[:N].") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError(f"device={value!r} but this torch build sees no CUDA device "
                              f"(torch {torch.__version__}); use device=cpu or install a CUDA build.")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise ConfigError(f"device={value!r} but only {torch.cuda.device_count()} CUDA device(s) exist.")


def check_config(config: Mapping[str, Any], *, rules=CONFIG_RULES, exit_on_error: bool = False) -> None:
    """Refuses an invalid setting before anything runs, with one line that names the key.

    Every key of ``config`` (nested, as Hydra gives it) that matches a rule's pattern is tested;
    keys no rule names, and ``None`` values (an unset option), pass. ``device`` must be available.
    With ``exit_on_error`` (the examples' command lines), an invalid setting ends the process with
    that one line on stderr and exit status 2, as ``argparse`` does, instead of a traceback.

    Raises:
        ConfigError: the first invalid setting, e.g.
            ``sac.total_frames=-5: must be an integer > 0 (got -5)``.

    Examples:
        >>> from torchrl_ndi.training import check_config, ConfigError
        >>> check_config({"sac": {"total_frames": 1000, "actor_lr": 3e-4}, "device": "cpu"})
        >>> try:
        ...     check_config({"reward": {"lambda_f": "abc"}})
        ... except ConfigError as err:
        ...     print(err)
        reward.lambda_f='abc': must be a number >= 0 (got a str)
    """
    if exit_on_error:
        try:
            check_config(config, rules=rules)
        except ConfigError as err:
            sys.stderr.write(f"error: {err}\n")
            raise SystemExit(2) from None
        return
    flat = flatten_config(config)
    for key, value in flat.items():
        if key == "device" and value is not None:
            _check_device(value)
            continue
        if value is None:
            continue
        if value == "???":  # OmegaConf's mandatory value, left unset
            raise ConfigError(f"{key} must be set: it has no default (add {key}=... to the command line)")
        for pattern, test, what in rules:
            if re.search(pattern, key):
                if not test(value):
                    plain = isinstance(value, (numbers.Real, list, tuple)) and not isinstance(value, bool)
                    got = value if plain else f"a {type(value).__name__}"
                    raise ConfigError(f"{key}={value!r}: must be {what} (got {got})")
                break
