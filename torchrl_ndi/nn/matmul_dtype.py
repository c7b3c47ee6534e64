"""Which dtype the matmuls of a network run in: parsing the option and the ``"auto"`` choice per device."""
from __future__ import annotations

import torch

__all__ = ["MatmulDtypeChoice", "default_matmul_dtype", "parse_matmul_dtype"]

_NAMES = {"auto": None, "bfloat16": torch.bfloat16, "float32": torch.float32}


def default_matmul_dtype(device: torch.device | str | None = None) -> torch.dtype:
    """``torch.bfloat16`` where the device multiplies it natively, else ``torch.float32``.

    On CPU that means oneDNN reports bfloat16 support (AVX-512 BF16 or AMX: a 256 x 256
    bfloat16 matmul then runs about 3-5x faster than float32); on CUDA, a device of compute
    capability 8.0 or newer.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.agents import default_matmul_dtype
        >>> default_matmul_dtype("cpu") in (torch.bfloat16, torch.float32)
        True
    """
    device = torch.device("cpu" if device is None else device)
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported(including_emulation=False) else torch.float32
    if device.type == "cpu":
        supported = torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()
        return torch.bfloat16 if supported else torch.float32
    return torch.float32


def parse_matmul_dtype(value: torch.dtype | str | None) -> torch.dtype | None:
    """``"float32"``, ``"bfloat16"`` or a torch dtype to that dtype; ``"auto"`` or ``None`` to ``None``.

    ``None`` means "decide on the parameters' device" (:func:`default_matmul_dtype`). Config
    files give the names; anything else is refused.

    Examples:
        >>> from torchrl_ndi.agents import parse_matmul_dtype
        >>> parse_matmul_dtype("bfloat16"), parse_matmul_dtype("auto")
        (torch.bfloat16, None)
    """
    if value is None:
        return None
    if isinstance(value, torch.dtype):
        if value not in (torch.float32, torch.bfloat16):
            raise ValueError(f"matmul_dtype must be torch.float32 or torch.bfloat16, got {value}.")
        return value
    if value not in _NAMES:
        raise ValueError(f"matmul_dtype must be one of {sorted(_NAMES)} or a torch dtype, got {value!r}.")
    return _NAMES[value]


class MatmulDtypeChoice:
    """A network's ``matmul_dtype`` option: a fixed dtype, or ``"auto"`` decided per device.

    Args:
        value: what :func:`parse_matmul_dtype` takes.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.agents import MatmulDtypeChoice, default_matmul_dtype
        >>> MatmulDtypeChoice("float32").on(torch.device("cpu"))
        torch.float32
        >>> MatmulDtypeChoice("auto").on(torch.device("cpu")) == default_matmul_dtype("cpu")
        True
    """

    def __init__(self, value: torch.dtype | str | None) -> None:
        self.requested = parse_matmul_dtype(value)
        self._auto: tuple[torch.device, torch.dtype] | None = None

    def on(self, device: torch.device) -> torch.dtype:
        """The dtype for parameters on ``device`` (``"auto"`` decides again when the device changes)."""
        if self.requested is not None:
            return self.requested
        if self._auto is None or self._auto[0] != device:
            self._auto = (device, default_matmul_dtype(device))
        return self._auto[1]
