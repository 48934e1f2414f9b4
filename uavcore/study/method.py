"""The method value type: an optimizer and its options, parsed and validated once.

A *method* of the study is an optimizer of the registry with its options (and, for records of
older code, the optimizer revision that made them). Its label is computed from that whole
configuration (:func:`uavcore.records.key.method_label`): ``DE`` for default options,
``DE[pop_size=20]`` otherwise, ``EBOwithCMAR@rev1`` for older code. A sweep, the scoring and
the CLI hold a :class:`Method` instead of passing a name and an options dict separately.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from uavcore.records.key import current_revision, method_label, non_default_options, record_revision

__all__ = ["Method"]


@dataclass(frozen=True)
class Method:
    """An optimizer and its options.

    Attributes:
        optimizer: the registry's canonical name (``"DE"``).
        options: the canonical options, sorted by name: every option of the optimizer with its
            value (defaults filled in, JSON values), as run records hold them. Options equal to
            their defaults drop out of the :attr:`label`.
        revision: the revision of the optimizer's code when it is not the registered one (a
            record of older code, labelled ``@rev<k>``); ``None``: the registered code.

    Two methods are equal when they run the same code with the same options:
    ``Method.parse("DE") == Method.parse("DE", {"F": 0.5})``, and a record made by the current
    code has the method it was run with.
    """

    optimizer: str
    options: tuple[tuple[str, Any], ...] = ()
    revision: int | None = None

    @classmethod
    def parse(cls, optimizer: str, options: Mapping[str, Any] | None = None) -> Method:
        """A method of the registered code: ``optimizer`` resolved to its canonical name (case and
        aliases as the registry takes them) and ``options`` validated by the optimizer itself.

        Raises:
            UnknownOptimizerError: ``optimizer`` is not registered.
            InvalidOptionError: an unknown option name or an invalid value.
        """
        from uavcore.optim.registry import OPTIMIZERS, make_optimizer

        info = OPTIMIZERS[optimizer]
        opt = make_optimizer(info.name, **dict(options or {}))  # the one validation, before any run
        return cls(info.name, tuple(sorted(opt.options().items())))

    @classmethod
    def of_record(cls, run: Any) -> Method:
        """The method a run record was made by (not validated: the code may have changed since)."""
        rev = record_revision(run)
        return cls(str(run.optimizer), tuple(sorted((run.options or {}).items())),
                   None if rev == current_revision(str(run.optimizer)) else rev)

    @property
    def option_dict(self) -> dict[str, Any]:
        """The options as a fresh dict (what ``uavcore.minimize(..., **options)`` takes)."""
        return dict(self.options)

    def make(self) -> Any:
        """A fresh optimizer instance of this method (for ``uavcore.minimize(problem, method.make(), ...)``)."""
        from uavcore.optim.registry import make_optimizer

        return make_optimizer(self.optimizer, **self.option_dict)

    @property
    def non_default(self) -> dict[str, str]:
        """The options that differ from the optimizer's defaults, as canonical JSON, sorted by name."""
        return non_default_options(self.optimizer, self.option_dict)

    @property
    def label(self) -> str:
        """``DE``, ``DE[pop_size=20]``, ``EBOwithCMAR@rev1``: see the module docstring."""
        return method_label(self.optimizer, self.option_dict, self.revision)

    def __str__(self) -> str:
        return self.label
