"""A progress bar that log lines do not break."""
from __future__ import annotations

import logging

from tqdm.auto import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

__all__ = ["progress_bar"]


class _ProgressBar(tqdm):
    """``tqdm`` that, while open, sends the console's log lines through ``tqdm.write``."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._redirect = None
        if not self.disable:
            # the root logger's console handler (Hydra's) and TorchRL's own
            self._redirect = logging_redirect_tqdm(loggers=[logging.root, logging.getLogger("torchrl")],
                                                   tqdm_class=tqdm)
            self._redirect.__enter__()

    def close(self) -> None:
        try:
            super().close()
        finally:
            if getattr(self, "_redirect", None) is not None:
                redirect, self._redirect = self._redirect, None
                redirect.__exit__(None, None, None)


def progress_bar(*, total: int, desc: str, initial: int = 0, disable: bool = False):
    """A ``tqdm`` bar over env frames (or epochs) during which log lines print above the bar.

    A plain ``tqdm`` bar is broken by every ``logging`` line written to the console (an
    evaluation, a checkpoint): each one leaves a half-drawn bar behind. While this bar is open,
    the console handlers of the root logger and of TorchRL's logger write through ``tqdm.write`` instead
    (``tqdm.contrib.logging.logging_redirect_tqdm``); closing the bar puts them back. Files the
    loggers write (Hydra's run log) are unaffected.

    Examples:
        >>> import logging
        >>> from torchrl_ndi.training import progress_bar
        >>> bar = progress_bar(total=3, desc="demo", disable=True)
        >>> for _ in range(3):
        ...     bar.update(1)
        >>> bar.close()
    """
    return _ProgressBar(total=total, initial=initial, desc=desc, disable=disable)
