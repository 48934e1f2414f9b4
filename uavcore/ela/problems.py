"""The problems compared in feature space: UAV instances, BBOB and CEC 2022 (from ``ioh``).

A :class:`ProblemRef` is a small picklable description (``ioh`` problems are not picklable,
so each worker builds its own problem from the reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavcore.errors import InvalidOptionError
from uavcore.optim.problems import FunctionProblem

__all__ = ["CEC2022_DIMS", "SUITES", "ProblemRef", "bbob_refs", "cec2022_refs", "parse_selection", "uav_refs"]

SUITES = ("uav", "bbob", "cec2022")
CEC2022_DIMS = (2, 10, 20)
"""Dimensions for which ``ioh`` ships the CEC 2022 rotation/shift data."""
CEC2022_HYBRID = (6, 7, 8)
"""The hybrid functions F6-F8 are defined for D = 10 and 20 only (ioh: "Invalid n_variables: 2")."""


@dataclass(frozen=True, order=True)
class ProblemRef:
    """One problem of the comparison.

    Attributes:
        suite: ``"uav"``, ``"bbob"`` or ``"cec2022"``.
        fid: UAV instance index 0..55, BBOB function 1..24, or CEC 2022 function 1..12.
        instance: BBOB/CEC instance id (ignored for UAV: 1).
        dim: dimension (UAV: 3 x waypoints).
    """

    suite: str
    fid: int
    instance: int
    dim: int

    def __post_init__(self) -> None:
        if self.suite not in SUITES:
            msg = f"unknown suite {self.suite!r}; valid: {', '.join(SUITES)}"
            raise InvalidOptionError(msg)
        if self.suite == "uav":
            if not 0 <= self.fid < 56:
                msg = f"UAV instance index must be 0..55, got {self.fid}"
                raise InvalidOptionError(msg)
            if self.dim % 3 or self.dim < 3:
                msg = f"UAV dimension must be 3 x waypoints, got {self.dim}"
                raise InvalidOptionError(msg)
        elif self.suite == "bbob" and not 1 <= self.fid <= 24:
            msg = f"BBOB function id must be 1..24, got {self.fid}"
            raise InvalidOptionError(msg)
        elif self.suite == "cec2022":
            if not 1 <= self.fid <= 12:
                msg = f"CEC 2022 function id must be 1..12, got {self.fid}"
                raise InvalidOptionError(msg)
            if self.dim not in CEC2022_DIMS:
                msg = f"ioh's CEC 2022 supports dimensions {CEC2022_DIMS} only, got {self.dim}"
                raise InvalidOptionError(msg)
            if self.dim == 2 and self.fid in CEC2022_HYBRID:
                msg = f"CEC 2022 hybrid function F{self.fid} is defined for dimensions 10 and 20 only, not 2"
                raise InvalidOptionError(msg)

    @property
    def key(self) -> str:
        """Stable file-name-safe key, e.g. ``uav_i07_d30``, ``bbob_f21_i1_d30``."""
        if self.suite == "uav":
            return f"uav_i{self.fid:02d}_d{self.dim}"
        return f"{self.suite}_f{self.fid:02d}_i{self.instance}_d{self.dim}"

    @property
    def label(self) -> str:
        """Short label for plots (``UAV 07``, ``f21``, ``C03``)."""
        if self.suite == "uav":
            return f"UAV {self.fid:02d}"
        return f"f{self.fid}" if self.suite == "bbob" else f"C{self.fid:02d}"

    def build(self) -> FunctionProblem:
        """The problem as a box problem with a batch ``evaluate``."""
        if self.suite == "uav":
            from uavcore.model.problem import Problem
            from uavcore.suite import load_instance

            prob = Problem(load_instance(self.fid), self.dim // 3, parallel=False)
            return FunctionProblem(prob.evaluate, prob.lower, prob.upper, prob.name)
        import ioh

        cls = ioh.ProblemClass.BBOB if self.suite == "bbob" else ioh.ProblemClass.REAL
        pid = self.fid if self.suite == "bbob" else 1000 + self.fid
        p = ioh.get_problem(pid, self.instance, self.dim, cls)
        lb = np.array(p.bounds.lb, dtype=np.float64)
        ub = np.array(p.bounds.ub, dtype=np.float64)

        def f(X: np.ndarray) -> np.ndarray:
            return np.asarray(p(np.ascontiguousarray(X)), dtype=np.float64)

        return FunctionProblem(f, lb, ub, f"{self.suite}:{p.meta_data.name}:i{self.instance}:d{self.dim}")


def uav_refs(waypoints: int = 10, instances: list[int] | None = None) -> list[ProblemRef]:
    """The UAV instances (default all 56) at ``waypoints`` waypoints."""
    return [ProblemRef("uav", i, 1, 3 * waypoints) for i in (instances if instances is not None else range(56))]


def bbob_refs(dim: int, instances: tuple[int, ...] = (1, 2, 3), fids: tuple[int, ...] = tuple(range(1, 25))
              ) -> list[ProblemRef]:
    """BBOB f1-f24 (or ``fids``) x ``instances`` at ``dim``."""
    return [ProblemRef("bbob", f, i, dim) for f in fids for i in instances]


def cec2022_refs(dim: int, fids: tuple[int, ...] = tuple(range(1, 13))) -> list[ProblemRef]:
    """CEC 2022 F1-F12 (or ``fids``) at ``dim`` (2, 10 or 20), instance 1; at ``dim == 2`` the
    hybrid functions F6-F8 (undefined there) are left out."""
    return [ProblemRef("cec2022", f, 1, dim) for f in fids if not (dim == 2 and f in CEC2022_HYBRID)]


def parse_selection(text: str) -> list[int]:
    """``"0-3,7,10-11"`` -> ``[0, 1, 2, 3, 7, 10, 11]``."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                out.extend(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
        except ValueError:
            msg = f"cannot parse selection {text!r}: use comma-separated integers and ranges like 0-3,7"
            raise InvalidOptionError(msg) from None
    return out
