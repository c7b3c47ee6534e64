"""
GAIL and RED from NDI's parts
=============================

NDI, GAIL and RED (the paper's baselines, Kim et al., NeurIPS 2021, appendix B) differ in one
place only: the reward transform in the replay buffer's slot. This tutorial builds the three
rewards side by side, scores the same stored transitions with each, and runs a short GAIL loop
whose discriminator step follows each SAC update.
"""

# %%
# Shared parts: demonstrations, random-policy data, SAC
# -----------------------------------------------------
import matplotlib.pyplot as plt
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import Compose

from torchrl_ndi.agents import StateActionMLP, make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.objectives import DensityNLLLoss, GAILDiscriminatorLoss, REDPredictorLoss
from torchrl_ndi.training import SACUpdater, fit_density, fit_loss_module, make_collector, split_data
from torchrl_ndi.transforms import (
    AbsorbingStateReward,
    DiscriminatorReward,
    GaussianKernelCritic,
    SupportReward,
    density_reward_floor,
    median_sigma,
    ndi_reward,
)

torch.manual_seed(0)
demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=4, seed=0)
env = make_env(POINT_REACH_ID, seed=0)
random_data = torch.cat([env.rollout(50).reshape(-1) for _ in range(8)])

# %%
# Three rewards for the same slot
# -------------------------------
# NDI: a density fitted to the expert pairs (phase 1), then log q + lambda_f r_f.
density = MADE(2, 2, hidden_sizes=(64, 64))
fit_density(DensityNLLLoss(density), demos, epochs=100, lr=1e-3, progress=False)
critic = GaussianKernelCritic(2)
critic.fit_standardization(demos["observation"])
ndi = ndi_reward(density, critic, reward_floor=density_reward_floor(density, demos, margin=20.0))

# RED: a predictor fitted to a frozen random network on the expert pairs (its phase 1).
target = StateActionMLP(2, 2, out_features=16, hidden_sizes=(64, 64))
predictor = StateActionMLP(2, 2, out_features=16, hidden_sizes=(64, 64))
for net in (target, predictor):
    net.fit_standardization(demos["observation"], demos["action"])
train, val = split_data(demos.select("observation", "action"), 0.1, torch.Generator().manual_seed(0))
fit_loss_module(REDPredictorLoss(predictor, target), train, val, parameters=predictor.parameters(),
                state_module=predictor, epochs=200, batch_size=256, lr=1e-3, seed=0, progress=False)
sigma = median_sigma(predictor, target, demos["observation"], demos["action"])
red = Compose(SupportReward(predictor, target, sigma=sigma), AbsorbingStateReward(0.0))

# GAIL: a discriminator, trained online against the policy's data (below).
discriminator = StateActionMLP(2, 2, hidden_sizes=(64, 64))
discriminator.fit_standardization(demos["observation"], demos["action"])
gail = Compose(DiscriminatorReward(discriminator), AbsorbingStateReward(0.0))

# %%
# The same transitions, three scores. A replay buffer stores them raw; each transform
# computes its reward when a batch is sampled.
fig, axes = plt.subplots(1, 3, figsize=(10, 3))
for ax, (name, transform) in zip(axes, [("NDI", ndi), ("RED", red), ("GAIL (untrained D)", gail)]):
    for label, data in [("expert", demos), ("random", random_data)]:
        scored = transform(data.clone())["next", "reward"].squeeze(-1)
        ax.hist(scored.numpy(), bins=30, alpha=0.6, label=label)
    ax.set_title(name)
axes[0].legend()
fig.tight_layout()

# %%
# A short GAIL loop
# -----------------
# The loop of ``examples/ndi_sac.py`` with the GAIL reward in the buffer's transform slot and
# one discriminator step (expert batch vs the same policy batch) after each SAC update.
obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(64, 64))
loss, target_updater = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec, hidden_sizes=(64, 64)),
                                     action_spec=act_spec)
sac = SACUpdater(loss, target_updater)
buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=128, transform=gail)
expert_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(demos.shape[0]), batch_size=128)
expert_buffer.extend(demos.select("observation", "action"))
disc_loss = GAILDiscriminatorLoss(discriminator, gradient_penalty=10.0)
disc_opt = torch.optim.Adam(discriminator.parameters(), lr=3e-4)

accuracy = []
collector = make_collector(env, actor, frames_done=0, total_frames=1000, frames_per_batch=50,
                           init_random_frames=300, device="cpu")
for data in collector:
    buffer.extend(data.reshape(-1))
    if len(buffer) < 300:
        continue
    for _ in range(data.numel()):
        batch = buffer.sample()  # scored by the current discriminator
        sac.step(batch)
        batch["expert"] = expert_buffer.sample()
        out = disc_loss(batch)
        disc_opt.zero_grad()
        (out["loss_discriminator"] + out["loss_gradient_penalty"]).backward()
        disc_opt.step()
    accuracy.append(0.5 * (out["expert_accuracy"] + out["policy_accuracy"]).item())
collector.shutdown()
print(f"discriminator accuracy after the loop: {accuracy[-1]:.2f}")

# %%
# GAIL is adversarial: the discriminator separates expert from policy pairs quickly, and the
# policy must then chase a moving reward. It needs far more environment steps than NDI, whose
# reward is fixed after phase 1 (the paper's Table 9).
fig, ax = plt.subplots(figsize=(4, 3))
ax.plot(accuracy, marker="o")
ax.set_xlabel("collector batch (50 frames)")
ax.set_ylabel("discriminator accuracy")
fig.tight_layout()
