"""Critics ``f(s_t, s_{t+1})`` of the NWJ mutual-information bound used by NDI's MI reward."""
from __future__ import annotations

import math

import torch
from torch import nn

from torchrl_ndi.nn.standardizer import Standardized

__all__ = ["MICritic", "GaussianKernelCritic", "AdaptiveKernelCritic", "LearnedCritic"]


class MICritic(Standardized, nn.Module):
    """Base class of a critic on consecutive states, with state standardisation.

    Any ``f`` gives a valid lower bound ``I_NWJ^f`` of ``I(s_{t+1}; s_t)`` (Kim et al.,
    NeurIPS 2021, Eq. 14); the tightest is ``f* = log p(s, s') / (p(s) p(s')) + 1``.

    Subclasses implement :meth:`pairwise_standardized`.

    Args:
        state_dim: size of the (flat) state.
    """

    def __init__(self, state_dim: int) -> None:
        super().__init__()
        if state_dim < 1:
            raise ValueError(f"state_dim must be >= 1, got {state_dim}.")
        self.state_dim = int(state_dim)
        self.add_standardizer(state_dim)

    @torch.no_grad()
    def fit_standardization(self, states: torch.Tensor, *, min_scale: float = 1e-3) -> None:
        """Sets the standardisation to the mean and std of ``states`` (e.g. the expert's)."""
        self.check_states(states)
        self.standardizer.fit_(states.reshape(-1, self.state_dim), min_scale=min_scale)

    def check_states(self, states: torch.Tensor) -> None:
        """Raises a ``ValueError`` unless ``states`` end in the critic's ``state_dim``."""
        if states.shape[-1:] != (self.state_dim,):
            raise ValueError(
                f"{type(self).__name__} was built for states of size {self.state_dim}, got shape "
                f"{tuple(states.shape)}."
            )

    def standardize(self, states: torch.Tensor) -> torch.Tensor:
        self.check_states(states)
        return self.standardizer(states)

    def pairwise_standardized(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """``F[..., j, i] = f(x_j, y_i)`` for standardised ``x: [..., B, D]``, ``y: [..., C, D]``."""
        raise NotImplementedError

    def pairwise(self, states: torch.Tensor, next_states: torch.Tensor) -> torch.Tensor:
        """``F[j, i] = f(states_j, next_states_i)`` for raw states ``[B, D]``, ``[C, D]`` -> ``[B, C]``."""
        return self.pairwise_standardized(self.standardize(states), self.standardize(next_states))

    def forward(self, states: torch.Tensor, next_states: torch.Tensor) -> torch.Tensor:
        """``f(s_i, s'_i)`` for aligned raw pairs ``[..., D]`` -> ``[...]``."""
        x, y = self.standardize(states), self.standardize(next_states)
        return self.pairwise_standardized(x.unsqueeze(-2), y.unsqueeze(-2)).squeeze(-1).squeeze(-1)


class GaussianKernelCritic(MICritic):
    """Fixed critic ``f(x, y) = offset - min(||y - x||^2 / (2 bandwidth^2 D), max_distance^2 / 2)``.

    On standardised states.

    The paper's fixed critic (its Eq. 12) is not given in the appendix; this is our
    choice, stated here. ``exp f`` is a Gaussian kernel of the standardised state
    difference, so in the MI reward

    * ``gamma f(s_t, s_{t+1})`` pays for predictable (small, smooth) transitions and
    * ``-(gamma / e) E[exp f(s~_t, s_{t+1}) + exp f(s_t, s~_{t+1})]`` is a kernel density
      estimate of how often the policy already visits the neighbourhood of ``s_{t+1}``
      (and of ``s_t``): it charges for crowding and so spreads the occupancy, which is
      what the entropy term of the SAELBO asks for.

    Dividing the squared distance by the state size ``D`` makes ``bandwidth`` a
    per-dimension width in standard deviations, so one default serves 11-D Hopper and
    376-D Humanoid. ``offset = 1`` matches the ``+1`` of the optimal NWJ critic, so
    ``exp(f) / e <= 1`` and the marginal term lies in ``[-2 gamma, 0]``.

    Beyond ``max_distance`` bandwidths (root mean square over dimensions) two states count as
    unrelated and ``f`` stops falling, so the MI reward is bounded below as well (by
    ``gamma (offset - max_distance^2 / 2) - 2 gamma e^(offset - 1)``: -13.4 for the defaults).
    Any critic gives a valid lower bound on the mutual information, and the kernel is already
    ``exp(-12.5)`` at the default of 5, so the truncation changes the marginal term by less
    than ``4e-6`` per pair. Without it, batch means of NDI's SAC reward reached ``-1e8`` on
    InvertedDoublePendulum-v5 (issue 15; a transition that moves in a coordinate where the
    policy's recent states barely vary is that many marginal units away), and SAC's critic
    never recovered.

    Args:
        state_dim: size of the state.

    Keyword Args:
        bandwidth: kernel width in (per-dimension) standard deviations. Default ``1.0``.
        offset: the constant ``c`` added to the critic. Default ``1.0``.
        max_distance: where the critic stops falling, in bandwidths. Default ``5.0``;
            ``math.inf`` gives the untruncated kernel.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.transforms import GaussianKernelCritic
        >>> f = GaussianKernelCritic(2)
        >>> f(torch.zeros(1, 2), torch.zeros(1, 2))
        tensor([1.])
    """

    def __init__(self, state_dim: int, *, bandwidth: float = 1.0, offset: float = 1.0,
                 max_distance: float = 5.0) -> None:
        super().__init__(state_dim)
        if bandwidth <= 0:
            raise ValueError(f"bandwidth must be > 0, got {bandwidth}.")
        if not max_distance > 0:
            raise ValueError(f"max_distance must be > 0 (math.inf: no truncation), got {max_distance}.")
        self.bandwidth = float(bandwidth)
        self.offset = float(offset)
        self.max_distance = float(max_distance)

    @classmethod
    def density_ratio_on_grid(cls, cells: torch.Tensor, *, bandwidth: float = 0.5) -> GaussianKernelCritic:
        """The fixed critic of a finite grid of states, scaled as a density ratio (Room World).

        The optimal NWJ critic is ``f* = 1 + log p(s' | s) / p(s')``. This critic is that
        ``f*`` for a policy whose moves spread like the kernel and whose occupancy is uniform
        over the ``N`` free cells, the occupancy that maximises the occupancy entropy::

            f(s, s') = 1 + log N + log kappa(s' - s),
            kappa(d) = exp(-||d||^2 / (2 bandwidth^2 D)) / Z,

        on raw cell coordinates (identity standardisation; use it with
        ``MIReward(..., standardization="critic")``), ``Z`` normalising ``kappa`` over the integer
        offsets. In the MI reward its marginal term is then ``-gamma`` times how crowded the
        policy's occupancy is around a state relative to the uniform one (about ``-gamma`` for a
        uniform occupancy, ``-gamma N / 25`` for one confined to a 5 x 5 room), so ``lambda_f``
        weighs a crowding ratio against the policy entropy, whatever the grid's size; with
        :class:`GaussianKernelCritic`'s default offset of 1 the term is bounded by ``2 gamma``
        and ``lambda_f = 0.01`` could not matter beside an entropy of up to ``log 4``.

        Args:
            cells: every free cell, ``[N, D]`` (e.g. :attr:`~torchrl_ndi.envs.RoomWorldEnv.free_cells`).

        Keyword Args:
            bandwidth: kernel width, in cells per ``sqrt(D)`` (as in the constructor): ``0.5`` on a
                2-D grid is a per-coordinate width of 0.71 cells, about one move. Default ``0.5``.

        Examples:
            >>> import torch
            >>> from torchrl_ndi.transforms import GaussianKernelCritic
            >>> cells = torch.tensor([[x, y] for x in range(10) for y in range(10)], dtype=torch.float32)
            >>> f = GaussianKernelCritic.density_ratio_on_grid(cells)
            >>> round(f.offset, 2)  # 1 + log 100 - log Z, Z = 3.14 for this bandwidth
            4.46
        """
        if cells.ndim != 2 or cells.shape[0] < 2:
            raise ValueError(f"cells must be [N, D] with N >= 2 free cells, got shape {tuple(cells.shape)}.")
        critic = cls(cells.shape[-1], bandwidth=bandwidth, max_distance=math.inf)  # a grid's distances are bounded
        dim = cells.shape[-1]
        radius = int(math.ceil(8 * bandwidth * math.sqrt(dim)))
        steps = torch.arange(-radius, radius + 1, dtype=torch.float64)
        per_axis = torch.exp(-steps.pow(2) / (2 * bandwidth**2 * dim)).sum()  # kappa factorises over axes
        critic.offset = 1.0 + math.log(cells.shape[0]) - dim * math.log(float(per_axis))
        return critic

    def pairwise_standardized(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        sq = torch.cdist(x, y).pow(2) / (2 * self.bandwidth**2 * self.state_dim)
        return self.offset - sq.clamp_max(self.max_distance**2 / 2)


#: The bandwidths :class:`AdaptiveKernelCritic` chooses among (per-dimension standard deviations).
ADAPTIVE_BANDWIDTHS = tuple(float(b) for b in torch.logspace(math.log10(0.02), math.log10(2.0), 15))


class AdaptiveKernelCritic(GaussianKernelCritic):
    """The Gaussian-kernel critic at the NWJ optimum of its family on the policy's own transitions.

    :class:`GaussianKernelCritic` with ``bandwidth`` and ``offset`` not fixed but re-chosen by
    :meth:`adapt` to maximise the NWJ bound of ``I(s_t; s_{t+1})`` (Kim et al., NeurIPS 2021,
    Eq. 14) on samples of the current marginals. For a bandwidth ``h`` the best offset has a
    closed form: with ``d_h`` the truncated squared distance of the critic and ``K_h`` the mean
    kernel ``exp(-d_h)`` over independent pairs ``(s~_t, s~_{t+1})``, the bound
    ``c - E[d_h] - e^(c - 1) K_h`` peaks at ``c = 1 - log K_h`` with value
    ``-log K_h - E_joint[d_h]``, so :meth:`adapt` takes the bandwidth of
    :data:`ADAPTIVE_BANDWIDTHS` with the largest value and its offset.

    Why: the appendix notes that the SAELBO's slack shrinks as the critic nears the optimal one
    (``f* = 1 + log p(s' | s) / p(s')``), and a fixed critic's scale decides how much ``lambda_f``
    weighs. The fixed kernel (bandwidth 1, offset 1) is a loose bound: on Hopper-v5 its
    ``r_f`` spans about 0.7 nats (5 %-95 %) over a policy's own transitions, against about
    5 nats for this critic, whose offset makes ``exp f / e`` the kernel density of a state
    relative to the policy's average one (as :meth:`GaussianKernelCritic.density_ratio_on_grid`
    does on a grid). It has no parameter to choose per task. Use it with
    :class:`~torchrl_ndi.transforms.MIReward`, which calls :meth:`adapt` whenever its memory of
    recent transitions changes.

    Args:
        state_dim: size of the state.

    Keyword Args:
        bandwidths: the candidate bandwidths, per-dimension standard deviations. Default
            :data:`ADAPTIVE_BANDWIDTHS` (15 geometric steps from 0.02 to 2).
        max_distance: as in :class:`GaussianKernelCritic`. Default ``5.0``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.transforms import AdaptiveKernelCritic
        >>> f = AdaptiveKernelCritic(2)
        >>> s = torch.randn(256, 2)
        >>> bound = f.adapt(s, s + 0.1 * torch.randn(256, 2))  # a predictable transition
        >>> bool(bound > 1.0) and f.bandwidth < 1.0
        True
    """

    def __init__(self, state_dim: int, *, bandwidths: tuple[float, ...] = ADAPTIVE_BANDWIDTHS,
                 max_distance: float = 5.0) -> None:
        bandwidths = tuple(float(b) for b in bandwidths)
        if not bandwidths or min(bandwidths) <= 0:
            raise ValueError(f"bandwidths must be a non-empty sequence of numbers > 0, got {bandwidths}.")
        super().__init__(state_dim, bandwidth=1.0, offset=1.0, max_distance=max_distance)
        self.bandwidths = bandwidths
        self.bound: float | None = None  # the NWJ bound (nats) at the last adapt(); None before it

    @torch.no_grad()
    def adapt(self, states: torch.Tensor, next_states: torch.Tensor) -> float:
        """Sets ``bandwidth`` and ``offset`` to the NWJ optimum on aligned standardised transitions.

        Args:
            states, next_states: ``[M, D]`` each, ``M >= 2``, already standardised (the units
                :meth:`pairwise_standardized` sees); row ``i`` of both is one transition, and
                rows ``j != i`` stand for independent draws of the marginals.

        Returns:
            The bound's value in nats at the chosen bandwidth.
        """
        if states.shape != next_states.shape or states.ndim != 2 or states.shape[0] < 2:
            raise ValueError(f"adapt needs aligned [M, D] transitions with M >= 2, got {tuple(states.shape)} "
                             f"and {tuple(next_states.shape)}.")
        self.check_states(states)
        m = states.shape[0]
        sq = torch.cdist(states.double(), next_states.double()).pow(2) / (2 * self.state_dim)
        h = torch.tensor(self.bandwidths, dtype=torch.float64, device=states.device)
        d = (sq / h.pow(2)[:, None, None]).clamp_max(self.max_distance**2 / 2)  # [H, M, M], all bandwidths at once
        joint = d.diagonal(dim1=-2, dim2=-1)  # aligned pairs
        k = torch.exp(-d)
        mean_kernel = (k.sum((-2, -1)) - torch.exp(-joint).sum(-1)) / (m * (m - 1))  # independent pairs j != i
        values = -torch.log(mean_kernel) - joint.mean(-1)
        best = int(values.argmax())
        self.bound, self.bandwidth = float(values[best]), self.bandwidths[best]
        self.offset = float(1.0 - torch.log(mean_kernel[best]))
        return self.bound


class LearnedCritic(MICritic):
    """A learned separable critic ``f(s, s') = <g(s), h(s')> / sqrt(k)``, trained to maximise NWJ.

    Separable critics (Poole et al., "On Variational Bounds of Mutual Information",
    ICML 2019) score all ``B x B`` pairs of a replay batch with one matrix product, so
    the MI reward costs almost nothing on top of the SAC update. Train it with
    :class:`~torchrl_ndi.objectives.NWJCriticLoss` on the policy's own replay data; a
    well-trained critic tightens the SAELBO (Kim et al., NeurIPS 2021, Eq. 14, tight at
    ``f* = log p(s, s')/(p(s)p(s')) + 1``).

    Args:
        state_dim: size of the state.

    Keyword Args:
        hidden_sizes: widths of the hidden layers of ``g`` and ``h``. Default ``(256, 256)``.
        embedding_dim: ``k``, the size of the embeddings. Default ``32``.
        max_value: ``f`` is soft-bounded to ``(-inf, max_value]`` by ``max_value - softplus``
            so that ``exp f`` cannot overflow. Default ``10.0``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.transforms import LearnedCritic
        >>> f = LearnedCritic(3, hidden_sizes=(16,))
        >>> f.pairwise(torch.randn(4, 3), torch.randn(5, 3)).shape
        torch.Size([4, 5])
    """

    def __init__(
        self,
        state_dim: int,
        *,
        hidden_sizes: tuple[int, ...] = (256, 256),
        embedding_dim: int = 32,
        max_value: float = 10.0,
    ) -> None:
        super().__init__(state_dim)
        self.g = _mlp(state_dim, hidden_sizes, embedding_dim)
        self.h = _mlp(state_dim, hidden_sizes, embedding_dim)
        self.embedding_dim = int(embedding_dim)
        self.max_value = float(max_value)

    def pairwise_standardized(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        raw = self.g(x) @ self.h(y).transpose(-1, -2) / self.embedding_dim**0.5
        return self.max_value - nn.functional.softplus(self.max_value - raw)


def _mlp(in_dim: int, hidden_sizes: tuple[int, ...], out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    prev = in_dim
    for h in hidden_sizes:
        layers += [nn.Linear(prev, h), nn.ReLU()]
        prev = h
    layers.append(nn.Linear(prev, out_dim))
    return nn.Sequential(*layers)
