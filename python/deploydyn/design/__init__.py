"""Programme design: the design file (:mod:`deploydyn.design.spec`), its expressions
(:mod:`deploydyn.design.expr`), the search (:mod:`deploydyn.design.search`, re-exported here:
:func:`design`; its batches run on the abandonable engine thread of :mod:`deploydyn.design.engine`)
and the files it writes (:mod:`deploydyn.design.output`).

    import deploydyn as dd
    res = dd.design("examples/design_sequence.toml", out="out/design")
"""

from __future__ import annotations

from .search import LEDGER_NAME, DesignInterrupted, DesignResult, design

__all__ = ["LEDGER_NAME", "DesignInterrupted", "DesignResult", "design"]
