"""The method value type: an optimizer and its options, parsed and validated once.

A *method* of the study is an optimizer of the registry with its options (and, for records of
older code, the optimizer revision that made them). A sweep, the scoring and the CLI hold a
:class:`Method` instead of passing a name and an options dict separately.

**Labels name a whole configuration, relative to the study as run.** The bare name is the
optimizer as the study ran it: its study preset (:data:`uavcore.study.preset.STUDY`), e.g.
``DE`` is DE with ``pop_size=500`` and ``EBOwithCMAR`` reports ``bestold`` with every reference
bug. Anything else names what differs from that preset, in brackets: a named variant
(:data:`uavcore.study.preset.VARIANTS`: ``EBOwithCMAR[fixed]``, ``APGSK-IMODE[box]``) and/or the
options that differ (``DE[pop_size=100]``, ``ELSHADE-SPACMA[cma_init="population"]``,
``EBOwithCMAR[fixed,ls_backend="scipy"]``; values as compact JSON, sorted by name), and
``@rev<k>`` for older code. :meth:`Method.from_label` reads a label back into the method. A
record's options that it lacks (written before the option existed) are its optimizer's
defaults then, so older EBOwithCMAR records (the evaluator's best, bugs fixed) are
``EBOwithCMAR[fixed]`` and older DE records (population 100) ``DE[pop_size=100]``.

The label is the method's name in tables; a run's *identity* (run ids of sweeps, the dedup key
of admission) stays :func:`uavcore.records.key.method_label`, the options that differ from the
optimizer's defaults (:attr:`Method.key_label`), so folders written before the study preset keep
their run ids.

:attr:`Method.role` tells the study's twelve (``"study"``: an optimizer of the study with its
preset) from the extra methods (``"extra"``: a label of :data:`uavcore.study.preset.EXTRA`) and
everything else (``"other"``: RS, VD, option sweeps).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from uavcore.errors import InvalidOptionError
from uavcore.records.key import (
    canonical_defaults,
    canonical_value,
    current_revision,
    method_label,
    non_default_options,
    record_revision,
    revision_suffix,
)
from uavcore.study.preset import EXTRA, VARIANTS, study_options, variant_options

__all__ = ["Method", "comparison_methods", "split_labels", "study_delta", "study_label"]


def study_delta(optimizer: str, options: Mapping[str, Any] | None) -> dict[str, str]:
    """The options of ``optimizer`` that differ from its study preset, as canonical JSON, sorted
    by name. Options the mapping lacks are the optimizer's defaults; options the registered
    optimizer no longer has are dropped; an unregistered optimizer keeps every option."""
    defaults = canonical_defaults(optimizer)
    if defaults is None:
        return {k: canonical_value(v) for k, v in sorted((options or {}).items())}
    preset = {**defaults, **{k: canonical_value(v) for k, v in study_options(optimizer).items()}}
    full = {**defaults, **{k: canonical_value(v) for k, v in (options or {}).items() if k in defaults}}
    return {k: full[k] for k in sorted(full) if full[k] != preset[k]}


def study_label(optimizer: str, options: Mapping[str, Any] | None = None, revision: int | None = None) -> str:
    """The label of a configuration relative to the study preset (see the module docstring)."""
    delta = study_delta(optimizer, options)
    parts: list[str] = []
    best: tuple[str, dict[str, str]] | None = None
    for v in VARIANTS.get(optimizer, ()):
        vd = study_delta(optimizer, {**study_options(optimizer), **dict(v.overrides)})
        if vd and all(delta.get(k) == c for k, c in vd.items()) and (best is None or len(vd) > len(best[1])):
            best = (v.name, vd)
    if best is not None:
        parts.append(best[0])
        delta = {k: c for k, c in delta.items() if k not in best[1]}
    parts += [f"{k}={c}" for k, c in delta.items()]
    return (f"{optimizer}[{','.join(parts)}]" if parts else optimizer) + revision_suffix(optimizer, revision)


def split_labels(inner: str) -> list[str]:
    """``inner`` split at the commas outside brackets and strings (``A[x=1,y=2],B`` -> two parts)."""
    parts, depth, quoted, cur = [], 0, False, ""
    for i, ch in enumerate(inner):
        if ch == '"' and (i == 0 or inner[i - 1] != "\\"):
            quoted = not quoted
        elif not quoted and ch in "[{":
            depth += 1
        elif not quoted and ch in "]}":
            depth -= 1
        if ch == "," and depth == 0 and not quoted:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts if p.strip()]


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
    def study(cls, optimizer: str, overrides: Mapping[str, Any] | None = None) -> Method:
        """The method as the study ran it (:data:`uavcore.study.preset.STUDY`), with ``overrides``."""
        from uavcore.optim.registry import OPTIMIZERS

        name = OPTIMIZERS[optimizer].name
        return cls.parse(name, {**study_options(name), **dict(overrides or {})})

    @classmethod
    def from_label(cls, label: str) -> Method:
        """The method a label names: ``DE`` (the study preset), ``EBOwithCMAR[fixed]`` (a named
        variant), ``DE[pop_size=100]`` (options over the preset, JSON values), or both.

        Raises:
            UnknownOptimizerError: an unknown optimizer.
            InvalidOptionError: an unknown variant, a malformed part or an invalid option.
        """
        from uavcore.optim.registry import OPTIMIZERS

        text = label.strip()
        if "@rev" in text:
            msg = f"{label!r}: a label with @rev names older code, which cannot be run"
            raise InvalidOptionError(msg)
        head, sep, rest = text.partition("[")
        if sep and not rest.endswith("]"):
            msg = f"{label!r}: a method label is NAME or NAME[variant,key=value,...]"
            raise InvalidOptionError(msg)
        name = OPTIMIZERS[head.strip()].name
        opts: dict[str, Any] = dict(study_options(name))
        for part in split_labels(rest[:-1]) if sep else []:
            key, eq, value = part.partition("=")
            if not eq:
                over = variant_options(name, key.strip())
                if over is None:
                    known = ", ".join(v.name for v in VARIANTS.get(name, ())) or "none"
                    msg = f"{label!r}: {name} has no variant {key.strip()!r} (variants: {known})"
                    raise InvalidOptionError(msg)
                opts.update(over)
                continue
            try:
                opts[key.strip()] = json.loads(value)
            except json.JSONDecodeError:
                msg = f"{label!r}: the value of {key.strip()} is not JSON ({value!r}; strings are quoted)"
                raise InvalidOptionError(msg) from None
        return cls.parse(name, {k: tuple(v) if isinstance(v, list) else v for k, v in opts.items()})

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
        """The name in tables, relative to the study preset: ``DE`` (as the study ran it),
        ``EBOwithCMAR[fixed]``, ``DE[pop_size=100]``, ``EBOwithCMAR@rev1`` (module docstring)."""
        return study_label(self.optimizer, self.option_dict, self.revision)

    @property
    def key_label(self) -> str:
        """The identity label of runs (sweep run ids): the options that differ from the
        optimizer's defaults (:func:`uavcore.records.key.method_label`)."""
        return method_label(self.optimizer, self.option_dict, self.revision)

    @property
    def role(self) -> str:
        """``"study"`` (one of the study's twelve as it ran them), ``"extra"`` (a corrected
        variant of :data:`uavcore.study.preset.EXTRA`) or ``"other"``."""
        from uavcore.optim.registry import OPTIMIZERS

        if self.revision is not None:
            return "other"
        label = self.label
        try:
            in_study = OPTIMIZERS[self.optimizer].in_study
        except Exception:
            return "other"
        if in_study and label == self.optimizer:
            return "study"
        return "extra" if any(label in labels for labels in EXTRA.values()) else "other"

    def __str__(self) -> str:
        return self.label


def comparison_methods(labels: Iterable[str]) -> list[str] | None:
    """The methods a report ranks together: every label but the study's extra methods
    (:data:`uavcore.study.preset.EXTRA`, e.g. ``EBOwithCMAR[fixed]``), which are listed beside
    them but never ranked with the twelve. ``None`` (rank all) when there is no extra method, or
    when fewer than two methods would be left (a folder of extras only compares them).

    Labels that do not parse as a current method (``EBOwithCMAR@rev1``, another package's
    optimizer) take part like any other.
    """
    labels = list(labels)
    extra = set()
    for lab in labels:
        try:
            if Method.from_label(lab).role == "extra":
                extra.add(lab)
        except Exception:  # noqa: BLE001 - an unparseable label is an ordinary participant
            continue
    rest = [lab for lab in labels if lab not in extra]
    return rest if extra and len(rest) >= 2 else None
