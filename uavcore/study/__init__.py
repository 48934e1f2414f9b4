"""The study's protocol and admission.

* :mod:`uavcore.study.protocol`: the DVs, the base budgets and the budget rule
  (:func:`study_budget`, ``3 * DV * B``, and its inverse);
* :mod:`uavcore.study.preset`: the study as it was run (the study preset: per optimizer the
  options that reproduce the reference wrapper, with their reference lines) and the corrected
  variants, which are extra methods;
* :mod:`uavcore.study.method`: the method value type (:class:`Method`: an optimizer and its
  options, parsed once, labelled from its whole configuration);
* :mod:`uavcore.study.admission`: which run records count, and as what (upgrades of old
  records, dedup, superseded revisions, input rejections, early stops).
"""

from uavcore.study.admission import Admission, admit, base_budget_of, counted, upgrade
from uavcore.study.method import Method
from uavcore.study.protocol import STUDY_BASE_BUDGETS, STUDY_DIMS, base_budget_from, study_budget

__all__ = ["STUDY_BASE_BUDGETS", "STUDY_DIMS", "Admission", "Method", "admit", "base_budget_from", "base_budget_of",
           "counted", "study_budget", "upgrade"]
