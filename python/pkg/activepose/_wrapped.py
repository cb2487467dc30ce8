"""What the single-agent and the PettingZoo envs share as wrappers of one Rust `Env`."""

from __future__ import annotations

from . import _activepose
from ._activepose import StepResult


class WrapsEnv:
    """A mixin for a Python env over one Rust environment, held in `_env`, whose `reset` and
    `step` keep what they got from it in `_last`: gives the `raw` and `last_result` views."""

    _env: _activepose.Env
    _last: StepResult | None

    @property
    def raw(self) -> _activepose.Env:
        """The Rust environment underneath (for scripted policies and extra queries)."""
        return self._env

    @property
    def last_result(self) -> StepResult | None:
        """Everything the last `reset` or `step` returned, as numpy arrays (every camera's
        outputs, the target's estimate and truth included); `None` before the first reset."""
        return self._last
