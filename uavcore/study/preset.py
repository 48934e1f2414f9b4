"""The study as it was run: the options that make each of the twelve behave and report as the
reference code the study ran, and the corrected variants, which are methods of their own.

* :data:`STUDY` - per optimizer, the settings of the **study preset**: each one option of the
  optimizer with the reference line it reproduces. An optimizer without settings runs its
  defaults, which already are the reference's behaviour. Every other option keeps its default.
* :data:`VARIANTS` - named variants of the study preset (``EBOwithCMAR[fixed]``: the preset
  with the overrides of the variant ``fixed``); labels name them (:mod:`uavcore.study.method`).
* :data:`EXTRA` - the **extra methods**: the corrected variants a sweep of the study may add to
  the twelve (``-a study+fixed``), as labels. They are never one of the study's twelve in a
  ranking of the study (:func:`uavcore.study.method.Method.role`).

The option values are the optimizers' own (``faithful_bugs``, ``report``, ``cma_init``,
``pop_size``); the defaults of the optimizers stay what they are (the node and
``uav-bench solve`` run those), so the preset changes no default result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["EXTRA", "STUDY", "VARIANTS", "Setting", "study_options", "variant_options"]


@dataclass(frozen=True)
class Setting:
    """One setting of the study preset: ``option = value``, what it reproduces and where.

    Attributes:
        option, value: the optimizer's option and its value in the study preset.
        what: the reference behaviour it turns on, in words.
        reference: the reference line (file and line, or the source of a stated setting).
    """

    option: str
    value: Any
    what: str
    reference: str


_W = "JakubKudela89/Benchmarking_Black_Box_Optimization_Algorithms, Algorithms/"
_POP = ("the study's stated population, not a code fact: the paper's LaTeX source keeps the (commented) "
        "sentence 'identical parameters, including population size (fixed at 500)', and the SPSO reference "
        "runs nPop = 500 (duongpm/SPSO, SPSO_MAIN.m); the UAV study's driver is not public")

STUDY: dict[str, tuple[Setting, ...]] = {
    "APGSK-IMODE": (
        Setting("faithful_bugs", True,
                "every reference bug: IMODE's han_boun and the sharing check on the CEC box [-100, 100]^D "
                "(Par.xmin/xmax = -100/100, never set from the bounds; han_boun uses them), han_boun's upper "
                "formula, the empty IMODE archive, KF = -0.1, APGSK's row 1 shared",
                _W + "alg_APGSK_IMODE.m l. 279-280 (Par.xmin/xmax), l. 147-149 (IMODE called with them), "
                "l. 585-615 (han_boun)"),
        Setting("report", "population",
                "reports the minimum of both populations at the end of the last whole iteration",
                _W + "alg_APGSK_IMODE.m l. 219-234 (Fit = [EA_obj1; EA_obj2]; minima = Best_fit)"),
    ),
    "DE": (Setting("pop_size", 500, "population 500", _POP),),
    "EA4eig": (
        Setting("faithful_bugs", True,
                "Kudela's zrcad (a zero bound becomes -1 / +1 while mirroring, so points leave the box) and the "
                "jSO eigen-crossover branch without bound handling",
                _W + "alg_EA4eig.m l. 870-886 (zrcad, 'new version')"),
    ),
    "EBOwithCMAR": (
        Setting("faithful_bugs", True,
                "every reference bug: the CEC box [-100, 100]^D checks of bestold (EBO step, CMAR step) and of "
                "the sharing step, the x(ind(1),:) / x(1,:) row quirk, han_boun's upper formula, unbounded CMAR "
                "samples in the first half of the budget",
                _W + "alg_EBOwithCMAR.m l. 499-502 (EBO step), l. 690 (CMAR step), l. 142 (sharing); the true "
                "bounds only reach han_boun (l. 18)"),
        Setting("report", "bestold",
                "reports bestold (only in-box points update it), not the best evaluation",
                _W + "alg_EBOwithCMAR.m l. 233 (bsf_fit_var = bestold, also history(:,3)), l. 248 "
                "(minima = bsf_fit_var)"),
    ),
    "ELSHADE-SPACMA": (
        Setting("cma_init", "unit_cube",
                "the CMA mean starts at rand(D,1): U[0, 1] in every coordinate of the problem's own space (the "
                "wrapper passes the bounds unscaled, lu = bounds), not a point of the box scaled to [0, 1]",
                _W + "alg_ELSHADE_SPACMA.m l. 161 (CMAES_Par.xmean = rand(D,1)); l. 15 (lu from the bounds)"),
    ),
    "PSO": (Setting("pop_size", 500, "population 500", _POP),),
    "SPSO": (Setting("pop_size", 500, "population 500", _POP),),
}
"""The study preset's settings per optimizer (optimizers not named run their defaults)."""


@dataclass(frozen=True)
class Variant:
    """A named variant of the study preset: its overrides and what it is."""

    name: str
    overrides: tuple[tuple[str, Any], ...]
    what: str


VARIANTS: dict[str, tuple[Variant, ...]] = {
    "APGSK-IMODE": (
        Variant("fixed", (("faithful_bugs", False), ("report", "best")),
                "the corrected algorithm (the optimizer's defaults): the true box, every bug fixed, the best "
                "evaluation reported"),
        Variant("box", (("faithful_bugs", ["empty_archive", "han_boun_upper", "kf_minus", "share_row1"]),),
                "the study preset with the true box instead of [-100, 100]^D (cec_box off), all else as run"),
    ),
    "EA4eig": (
        Variant("fixed", (("faithful_bugs", False),),
                "the corrected algorithm (the optimizer's defaults): the original repeated mirroring, jSO's "
                "eigen branch mirrored"),
    ),
    "EBOwithCMAR": (
        Variant("fixed", (("faithful_bugs", False), ("report", "best")),
                "the corrected algorithm (the optimizer's defaults): the true box, every bug fixed, the best "
                "evaluation reported"),
    ),
}
"""Named variants per optimizer (``Optimizer[name]``)."""

EXTRA: dict[str, tuple[str, ...]] = {
    "fixed": ("APGSK-IMODE[fixed]", "APGSK-IMODE[box]", "DE[pop_size=100]", "EA4eig[fixed]", "EBOwithCMAR[fixed]",
              'ELSHADE-SPACMA[cma_init="population"]', "PSO[pop_size=100]", "SPSO[pop_size=100]"),
}
"""Named sets of extra methods (labels); ``-a study+fixed`` runs the twelve and the set ``fixed``."""


def study_options(optimizer: str) -> dict[str, Any]:
    """The study preset's option values of ``optimizer`` (empty for its defaults)."""
    return {s.option: s.value for s in STUDY.get(optimizer, ())}


def variant_options(optimizer: str, name: str) -> dict[str, Any] | None:
    """The overrides of the named variant ``name`` of ``optimizer`` (``None`` when it has none)."""
    for v in VARIANTS.get(optimizer, ()):
        if v.name == name:
            return dict(v.overrides)
    return None
