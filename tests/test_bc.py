import pytest
import torch
from scipy import stats

from torchrl_ndi.agents import Standardizer, make_sac_actor
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.training import evaluate_policy, fit_bc


def _actor(demos, env, standardize=True):
    std = Standardizer.from_data(demos["observation"]) if standardize else None
    return make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(64, 64),
                          observation_standardizer=std)


@pytest.mark.parametrize("loss_function", [None, "mse"])
def test_bc_from_one_demonstration_beats_random(loss_function):
    env = make_env(POINT_REACH_ID, seed=77)
    bc_returns = []
    for seed in range(3):
        torch.manual_seed(seed)
        demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=seed)
        actor = _actor(demos, env)
        # 5 held-out pairs: their loss can stay flat for 30 epochs while the fit improves, so no early stop
        fit_bc(actor, demos, loss_function=loss_function, epochs=300, patience=None, seed=seed, progress=False)
        bc_returns.append(evaluate_policy(env, actor, num_episodes=5, max_steps=50).mean_return)
    random = evaluate_policy(env, lambda td: td.set("action", env.action_spec.rand()), num_episodes=20, max_steps=50)
    print("BC returns", bc_returns, "random mean", random.mean_return)
    assert min(bc_returns) > random.returns.max(), (bc_returns, random.returns)
    assert stats.ttest_ind(bc_returns, random.returns.tolist(), equal_var=False, alternative="greater").pvalue < 0.05


def test_an_early_stop_on_the_first_epochs_weights_is_warned(caplog):
    env = make_env(POINT_REACH_ID)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)
    actor = _actor(demos, env)
    with caplog.at_level("WARNING", logger="torchrl_ndi"):
        result = fit_bc(actor, demos, epochs=50, patience=3, lr=0.0, seed=0, progress=False)  # nothing can improve
    assert result.stopped_early and result.best_epoch == 0
    assert "never improved on the first epoch" in caplog.text and "patience=None" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="torchrl_ndi"):
        fit_bc(actor, demos, epochs=50, patience=3, lr=1e-3, seed=0, progress=False)
    assert "never improved" not in caplog.text


def test_min_updates_keeps_early_stopping_from_ending_a_short_demonstrations_fit():
    """One PointReach demonstration (45 training pairs: one Adam step an epoch) under ``patience=20``: the 5
    held-out pairs' loss stays flat for 20 epochs, and the fit keeps the first epoch's (untrained) weights.
    With ``min_updates`` the same rule runs at least that many steps and the policy reaches the goal."""
    env = make_env(POINT_REACH_ID, seed=77)
    random = evaluate_policy(env, lambda td: td.set("action", env.action_spec.rand()), num_episodes=20, max_steps=50)
    returns = {}
    for min_updates in (0, 400):
        torch.manual_seed(2)
        demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=2)
        actor = _actor(demos, env)
        result = fit_bc(actor, demos, epochs=1000, patience=20, min_updates=min_updates, seed=2, progress=False)
        returns[min_updates] = evaluate_policy(env, actor, num_episodes=5, max_steps=50).mean_return
        if min_updates:
            assert result.updates == len(result.train_loss) >= min_updates, result  # one step an epoch
            assert result.best_epoch > 20, result
        else:
            assert result.stopped_early and result.best_epoch == 0, result
    assert returns[0] < random.returns.max() < returns[400], (returns, random.returns)


def test_min_updates_raises_too_few_epochs_and_rejects_a_negative_budget():
    env = make_env(POINT_REACH_ID)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)  # 90 training pairs: 1 step an epoch
    result = fit_bc(_actor(demos, env), demos, epochs=5, patience=None, min_updates=30, seed=0, progress=False)
    assert len(result.train_loss) == 30 and result.updates == 30
    result = fit_bc(_actor(demos, env), demos, epochs=5, patience=None, min_updates=3, seed=0, progress=False)
    assert len(result.train_loss) == 5 and result.updates == 5  # enough epochs already: min_updates only ever adds
    with pytest.raises(ValueError, match="min_updates must be >= 0"):
        fit_bc(_actor(demos, env), demos, epochs=5, min_updates=-1, progress=False)


def test_bc_early_stopping_and_gradients_only_to_actor():
    env = make_env(POINT_REACH_ID)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)
    actor = _actor(demos, env)
    std_before = actor.module[0].module[0].loc.clone()
    result = fit_bc(actor, demos, epochs=2000, patience=3, lr=1e-2, seed=0, progress=False)
    assert result.stopped_early and len(result.train_loss) < 2000
    assert result.validation_loss[result.best_epoch] == min(result.validation_loss)
    # the standardisation statistics are buffers, not trained
    assert torch.equal(actor.module[0].module[0].loc, std_before)


def test_standardizer_and_bc_bad_input():
    x = torch.randn(100, 3) * torch.tensor([1.0, 10.0, 0.0]) + 5
    s = Standardizer.from_data(x)
    z = s(x)
    torch.testing.assert_close(z[:, :2].mean(0), torch.zeros(2), atol=1e-5, rtol=0)
    assert torch.isfinite(z).all()  # the constant feature hits the scale floor, not a division by 0
    with pytest.raises(ValueError, match="N >= 2"):
        Standardizer.from_data(torch.randn(1, 3))
    env = make_env(POINT_REACH_ID)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0)
    with pytest.raises(ValueError, match="empty"):
        fit_bc(_actor(demos, env), demos[:0], epochs=1, progress=False)
    with pytest.raises(ValueError, match="patience"):
        fit_bc(_actor(demos, env), demos, epochs=1, patience=0, progress=False)
