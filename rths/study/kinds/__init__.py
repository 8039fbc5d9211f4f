"""Study kinds: what ``kind:`` in a config names, one module each, registered here.

========================  ===============================================================
``tracking`` (default)    runs of the closed loop: J indicators per (case, controller,
                          sweep point) (:mod:`.tracking`)
``identify``              the offline identification test (:mod:`.identify`)
``tune``                  a robust calibration of one controller's parameters (:mod:`.tune`)
``sensitivity``           Sobol indices of an indicator to sampled parameters (:mod:`.sensitivity`)
========================  ===============================================================

A kind (:class:`.base.StudyKind`) holds its config's schema, its checks, its expansion into runs,
its execution and the files it writes; the loader (:mod:`rths.study.load`), ``rths validate`` and
``rths run`` ask it. A new kind is a module here with a subclass, added to :data:`KINDS`
(docs/architecture.md, "How to add a study kind").
"""

from .base import StudyKind
from .identify import IDENTIFY
from .sensitivity import SENSITIVITY
from .tracking import TRACKING
from .tune import TUNE

KINDS: dict[str, StudyKind] = {k.name: k for k in (TRACKING, IDENTIFY, TUNE, SENSITIVITY)}
"""Every study kind by its ``kind:`` name."""

__all__ = ["KINDS", "StudyKind"]
