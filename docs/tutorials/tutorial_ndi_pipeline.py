"""
Composing NDI from its parts
============================

This tutorial builds Neural Density Imitation (Kim et al., NeurIPS 2021) in user code from
the package's parts and TorchRL's own SAC: a density model fitted to one demonstration, the
density and MI reward transforms on a replay buffer, and ``SACLoss`` reading the reward they
write. It runs on the built-in PointReach task, whose analytic expert needs no training.
"""

# %%
# Demonstrations
# --------------
# One expert demonstration (50 transitions), sub-sampled by seed from a recorded pool.
import matplotlib.pyplot as plt
import torch
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.data import random_policy_transitions
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID, make_env, make_point_reach_expert
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import SACUpdater, evaluate_policy, fit_density
from torchrl_ndi.transforms import AdaptiveKernelCritic, DensityRewardShape, ndi_reward

torch.manual_seed(0)
demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0)
print(demos.shape, demos["observation"].shape, demos["action"].shape)

# %%
# Phase 1: the density q(s, a)
# ----------------------------
# A MADE with the paper's architecture (2 x 256 tanh, spectral normalisation). We use a
# larger learning rate than the paper's 1e-4 so the tutorial builds quickly.
density = MADE(2, 2)
fit = fit_density(DensityNLLLoss(density), demos, epochs=100, lr=1e-3, progress=False)
print(f"best validation NLL {min(fit.validation_loss):.3f} at epoch {fit.best_epoch}")

# %%
# The density reward on a grid of positions, for the expert-like action "towards the goal"
# (up and to the right): the expert's path from the start square to the goal lights up.
xs = torch.linspace(-1, 1, 80)
grid = torch.stack(torch.meshgrid(xs, xs, indexing="xy"), -1).reshape(-1, 2)
with torch.no_grad():
    log_q = density.log_prob(grid, torch.ones_like(grid)).reshape(80, 80)
fig, ax = plt.subplots(figsize=(4, 4))
ax.imshow(log_q.clamp_min(-30), origin="lower", extent=(-1, 1, -1, 1))
ax.plot(demos["observation"][:, 0], demos["observation"][:, 1], "w.", ms=3)
ax.set_title("log q(s, a=(1, 1)) and the demonstration")

# %%
# Phase 2: SAC on the NDI reward
# ------------------------------
# The reward transform is a ``Compose`` of ``DensityReward`` (log q through the robust
# ``DensityRewardShape``: about 0 to -1 on the expert's pairs, sloped everywhere, bounded
# below at -13.8), ``MIReward`` (lambda_f * r_f with the examples' default critic, the Gaussian
# kernel at the NWJ optimum of the policy's recent transitions, refitted as they change; its
# marginals the last transitions written) and ``AbsorbingStateReward`` (falling off the table
# is worth, forever, the lower of the perturbed expert's median reward and a uniform random
# policy's 5 % quantile). It runs when the replay buffer is sampled, so the buffer holds the
# env's raw transitions.
env = make_env(POINT_REACH_ID, seed=0)
critic = AdaptiveKernelCritic(2)
critic.fit_standardization(demos["observation"])
shape = DensityRewardShape.from_demonstrations(density, demos, random_transitions=random_policy_transitions(env))
reward = ndi_reward(density, critic, lambda_f=0.005, reward_shape=shape)
buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=128, transform=reward)

eval_env = make_env(POINT_REACH_ID, seed=1)
obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(64, 64))
# implementation="torchrl": TorchRL's SACLoss itself (the examples' default, "fused", is FusedSACLoss,
# the same losses in one pass of tensor code, pinned to SACLoss by tests/test_fast_path.py)
loss, target_updater = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec, hidden_sizes=(64, 64)),
                                     action_spec=act_spec, implementation="torchrl")
sac = SACUpdater(loss, target_updater)

random_return = evaluate_policy(eval_env, actor, num_episodes=5, max_steps=50).mean_return
curve = []
collector = Collector(env, actor, frames_per_batch=50, total_frames=2000, init_random_frames=500,
                      auto_register_policy_transforms=False)
for i, data in enumerate(collector):
    buffer.extend(data.reshape(-1))
    if len(buffer) >= 500:
        for _ in range(data.numel()):
            sac.step(buffer.sample())  # SACLoss reads ("next", "reward") written by the transforms
    if (i + 1) % 5 == 0:
        result = evaluate_policy(eval_env, actor, num_episodes=3, max_steps=50)
        curve.append(((i + 1) * 50, result.mean_return))
collector.shutdown()

# %%
# The true task return (never seen by the learner) climbs from the untrained policy's
# towards the expert's, learned from one demonstration and no env reward.
expert = evaluate_policy(eval_env, make_point_reach_expert(), num_episodes=5, max_steps=50).mean_return
fig, ax = plt.subplots(figsize=(5, 3))
ax.plot(*zip(*curve), marker="o", label="NDI+MADE")
ax.axhline(expert, color="g", ls="--", label="expert")
ax.axhline(random_return, color="r", ls=":", label="untrained policy")
ax.set_xlabel("env frames")
ax.set_ylabel("true return")
ax.legend()
fig.tight_layout()
print(f"untrained {random_return:.1f}, NDI {curve[-1][1]:.1f}, expert {expert:.1f}")
