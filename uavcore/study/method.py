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

from uavcore.records.key import method_label, non_default_options, record_revision

__all__ = ["Method"]


@dataclass(frozen=True)
class Method:
    """An optimizer and its options.

    Attributes:
        optimizer: the registry's canonical name (``"DE"``).
        options: the options as given (JSON values; an option equal to its default is kept and
            drops out of the :attr:`label`).
        revision: the optimizer revision that made a record's run (``None``: the registered one).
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

        name = OPTIMIZERS[optimizer].name
        opts = dict(options or {})
        make_optimizer(name, **opts)  # the one validation, before any run
        return cls(name, tuple(sorted(opts.items())))

    @classmethod
    def of_record(cls, run: Any) -> Method:
        """The method a run record was made by (not validated: the code may have changed since)."""
        return cls(str(run.optimizer), tuple(sorted((run.options or {}).items())), record_revision(run))

    @property
    def option_dict(self) -> dict[str, Any]:
        """The options as a fresh dict (what ``uavcore.minimize(..., **options)`` takes)."""
        return dict(self.options)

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
