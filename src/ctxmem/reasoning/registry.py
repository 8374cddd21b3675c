"""The reasoners selectable by name: ``reasoner="probabilistic"``, ``--reasoner product``.

Register a reasoner of one's own by adding a factory to :data:`REASONERS`; a database
then stores it by that name.
"""

from __future__ import annotations

from collections.abc import Callable

from ctxmem._validation import must
from ctxmem.exceptions import ValidationError
from ctxmem.predict import Reasoner
from ctxmem.reasoning.probabilistic import ProbabilisticReasoner
from ctxmem.reasoning.product import ProductReasoner

__all__ = ["REASONERS", "make_reasoner"]


#: Factories of the reasoners selectable by name (``--reasoner NAME``).
REASONERS: dict[str, Callable[[], Reasoner]] = {
    "product": ProductReasoner,
    "probabilistic": ProbabilisticReasoner,
}


def make_reasoner(reasoner: str | Reasoner) -> Reasoner:
    """A reasoner from its registered name, or ``reasoner`` itself if it is one.

    >>> make_reasoner("product").name
    'product'
    """
    if isinstance(reasoner, str):
        if reasoner not in REASONERS:
            raise ValidationError(
                must("reasoner", "make_reasoner", f"one of {sorted(REASONERS)}", reasoner)
            )
        return REASONERS[reasoner]()
    if not isinstance(reasoner, Reasoner):
        raise ValidationError(
            must("reasoner", "make_reasoner", "a registered name or a Reasoner", reasoner)
        )
    return reasoner
