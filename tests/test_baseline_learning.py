"""Each SAC-era baseline learns PointReach from one demonstration: it beats the random policy.

The budgets are small ones at which every seed clears the margin on a 2-core CPU (each was the
smallest found when it was set); they are short next to the paper's, so these tests show that
each method learns, not how well.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

from conftest import assert_beats_random, point_reach_random_returns, run_scripts

ROOT = Path(__file__).resolve().parents[1]
COMMON = ["progress=false", "threads=1", "sac.hidden_sizes=[64,64]", "sac.batch_size=128",
          "sac.init_random_frames=500", "eval.episodes=5"]
METHODS = {
    # GAIL: the discriminator needs the gradient penalty to keep its reward informative here; its
    # seeds spread more than the others' at this budget (at 8k frames: -20, -43, -22), so its
    # t-test asks p < 0.01 rather than 1e-3 (with 3 seeds Welch's df is about 2)
    "gail_sac.py": ["sac.total_frames=10000", "eval.interval=10000", "discriminator.hidden_sizes=[64,64]",
                    "discriminator.gradient_penalty=10"],
    # RED: the median-heuristic sigma (about 660 here) leaves the reward 0 wherever random
    # exploration goes, as the paper reports for RED without BC; a hand-set sigma, as the public
    # code sets one per task, makes the support reward reachable. 5000 frames sufficed while the
    # built-in pool followed the caller's generator; on the fixed pool one seed was at -48 there
    "red_sac.py": ["sac.total_frames=8000", "eval.interval=8000", "red.hidden_sizes=[64,64]", "red.sigma=10"],
    "value_dice.py": ["sac.total_frames=1500", "eval.interval=1500", "sac.start_updates_frames=500",
                      "sac.utd_ratio=2", "value_dice.nu_hidden_sizes=[64,64]"],
}


P_VALUE = {"gail_sac.py": 1e-2}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(METHODS))
def test_baseline_beats_random_policy_with_margin(tmp_path, script):
    seeds = (0, 1, 2)
    run_scripts([[sys.executable, str(ROOT / "examples" / script), f"logger.log_dir={tmp_path}", f"seed={seed}",
                  *COMMON, *METHODS[script]] for seed in seeds])
    returns = []
    for seed in seeds:
        (final,) = tmp_path.rglob(f"seed{seed}/final_policy.pt")
        returns.append(torch.load(final, weights_only=True)["eval_return"])
    assert_beats_random(returns, point_reach_random_returns(), p_value=P_VALUE.get(script, 1e-3))
