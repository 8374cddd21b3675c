"""Long-term contextual memory (paper §II-E): the household's contexts, learned.

The user teaches each context with a few views; :meth:`LongTermMemory.learn`
trains SUSTAIN on them with the context as the category over the object
dimensions (all continuous), for several epochs in a seeded order. The
clusters it recruits are what the robot knows: which items each context holds
(its clusters' centroids) and how much each object dimension matters (λ).

Special contexts (storage) are taught and learned like any other but are not
patrolled; the runtime checks them only when it reports.

Examples
--------
>>> from ctxmem.encoding import Vocabulary
>>> m = LongTermMemory(Vocabulary(["milk", "book"]), storage=())
>>> m.teach("kitchen", [1.0, 0.0]); m.teach("office", [0.0, 1.0])
>>> _ = m.learn()
>>> m.items_of("kitchen")
('milk',)
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from ctxmem._typing import FloatArray
from ctxmem._validation import as_float_array, check_int, check_number, must
from ctxmem.encoding import Vocabulary, pad_lv
from ctxmem.exceptions import (
    EmptyMemoryError,
    NotFittedError,
    UnknownContextError,
    ValidationError,
)
from ctxmem.sustain import Sustain, SustainParams

__all__ = ["DEFAULT_STORAGE", "LongTermMemory"]

#: The storage context of the paper's Exp. 3.
DEFAULT_STORAGE: tuple[str, ...] = ("storage_space",)


class LongTermMemory:
    """Taught views per context, and the SUSTAIN model learned from them.

    Parameters
    ----------
    vocabulary : Vocabulary
        The object categories; LVs taught against a shorter, older
        vocabulary are padded with zeros at learning time.
    params : SustainParams, optional
        SUSTAIN's parameters (default: :class:`SustainParams` defaults).
    epochs : int, default 10
        Passes over the taught views.
    seed : int, default 0
        Seeds the order of the views in each epoch.
    storage : iterable of str, default ("storage_space",)
        Contexts that are not patrolled.

    Attributes
    ----------
    model_ : Sustain
        The learned network.
    centroids_ : array of shape (k, d)
        Cluster positions over the object dimensions.
    lambdas_ : array of shape (d,)
        Attention tunings of the object dimensions.
    cluster_contexts_ : tuple of str, length k
        The context each cluster was recruited for.
    """

    def __init__(
        self,
        vocabulary: Vocabulary | None = None,
        params: SustainParams | None = None,
        epochs: int = 10,
        seed: int = 0,
        storage: Iterable[str] = DEFAULT_STORAGE,
    ) -> None:
        if vocabulary is not None and not isinstance(vocabulary, Vocabulary):
            raise ValidationError(
                must("vocabulary", "LongTermMemory", "a Vocabulary or None", vocabulary)
            )
        if params is not None and not isinstance(params, SustainParams):
            raise ValidationError(
                must("params", "LongTermMemory", "a SustainParams or None", params)
            )
        check_int(epochs, "epochs", "LongTermMemory", low=1)
        check_int(seed, "seed", "LongTermMemory", low=0)
        storage = tuple(storage) if not isinstance(storage, str) else (storage,)
        for s in storage:
            if not isinstance(s, str) or not s:
                raise ValidationError(
                    must("storage", "LongTermMemory", "non-empty context names", s)
                )
        self.vocabulary = vocabulary if vocabulary is not None else Vocabulary()
        self.params = params if params is not None else SustainParams()
        self.epochs = epochs
        self.seed = seed
        self.storage = storage
        self._examples: dict[str, list[FloatArray]] = {}

    # -- teaching ------------------------------------------------------------------------
    def teach(self, context: str, lv: Any) -> None:
        """Store one taught view ``lv`` (shape (d,), non-negative) of ``context``."""
        if not isinstance(context, str) or not context:
            raise ValidationError(
                must("context", "LongTermMemory.teach", "a non-empty string", context)
            )
        x = as_float_array(lv, "lv", "LongTermMemory.teach", ndim=1, nonnegative=True)
        if x.shape[0] > len(self.vocabulary):
            raise ValidationError(
                must(
                    "lv",
                    "LongTermMemory.teach",
                    f"at most {len(self.vocabulary)} dimensions (the vocabulary)",
                    x,
                )
            )
        self._examples.setdefault(context, []).append(x.copy())

    def forget(self, context: str) -> None:
        """Drop every taught view of ``context`` (learn again to apply)."""
        self._require_context(context, "LongTermMemory.forget")
        del self._examples[context]

    def rename(self, old: str, new: str) -> None:
        """Call context ``old`` ``new`` from now on: its views, its place in the teaching
        order, and whether it is storage (learn again to apply)."""
        owner = "LongTermMemory.rename"
        self._require_context(old, owner)
        if not isinstance(new, str) or not new:
            raise ValidationError(must("new", owner, "a non-empty string", new))
        if new in self._examples and new != old:
            raise ValidationError(must("new", owner, "a name no other context has", new))
        self._examples = {(new if c == old else c): v for c, v in self._examples.items()}
        if old in self.storage:
            self.storage = tuple(new if s == old else s for s in self.storage)

    def drop_view(self, context: str, index: int) -> None:
        """Drop taught view ``index`` of ``context`` (in teaching order, from 0); the last
        view of a context takes the context with it (learn again to apply)."""
        owner = "LongTermMemory.drop_view"
        self._require_context(context, owner)
        views = self._examples[context]
        check_int(index, "index", owner, low=0, high=len(views) - 1)
        del views[index]
        if not views:
            del self._examples[context]

    def taught_state(self) -> tuple[dict[str, list[FloatArray]], tuple[str, ...]]:
        """The taught views and the storage names, for :meth:`restore_taught`."""
        return {c: list(v) for c, v in self._examples.items()}, self.storage

    def restore_taught(self, state: tuple[dict[str, list[FloatArray]], tuple[str, ...]]) -> None:
        """Put back a :meth:`taught_state`: what a change that could not complete undoes."""
        examples, self.storage = state
        self._examples = {c: list(v) for c, v in examples.items()}

    @property
    def contexts(self) -> tuple[str, ...]:
        """Every taught context, in teaching order."""
        return tuple(self._examples)

    @property
    def storage_contexts(self) -> tuple[str, ...]:
        """The taught contexts that are storage (not patrolled)."""
        return tuple(c for c in self._examples if c in self.storage)

    @property
    def patrolled_contexts(self) -> tuple[str, ...]:
        """The taught contexts the robot patrols."""
        return tuple(c for c in self._examples if c not in self.storage)

    def is_storage(self, context: str) -> bool:
        """Whether ``context`` is a storage context."""
        self._require_context(context, "LongTermMemory.is_storage")
        return context in self.storage

    def examples(self, context: str) -> FloatArray:
        """The taught LVs of ``context``, shape (n, d), padded to the vocabulary."""
        self._require_context(context, "LongTermMemory.examples")
        return np.stack([pad_lv(x, len(self.vocabulary)) for x in self._examples[context]])

    def n_examples(self) -> dict[str, int]:
        """How many views each context was taught with."""
        return {c: len(v) for c, v in self._examples.items()}

    # -- learning ------------------------------------------------------------------------
    def learn(self) -> Sustain:
        """Train SUSTAIN on every taught view; returns the learned model.

        Each epoch presents all views in an order drawn from ``seed``. On
        failure the previous model is kept.

        Raises
        ------
        EmptyMemoryError
            Nothing was taught, or the vocabulary is empty.
        """
        if not self._examples:
            raise EmptyMemoryError("LongTermMemory.learn: no context was taught; teach() first.")
        d = len(self.vocabulary)
        if d == 0:
            raise EmptyMemoryError(
                "LongTermMemory.learn: the vocabulary is empty; teach views with objects first."
            )
        X = np.stack([pad_lv(x, d) for xs in self._examples.values() for x in xs])
        y = [c for c, xs in self._examples.items() for _ in xs]
        model = Sustain(self.params, dims=["continuous"] * d)
        # learn_many without its per-trial results (a dict per trial and context)
        rng = np.random.default_rng(self.seed)
        model._learn_many("LongTermMemory.learn", X, y, self.epochs, True, rng, collect=False)
        self.model_ = model
        self.size_ = d
        self.centroids_: FloatArray = np.array(model.centroids_, dtype=np.float64)
        self.lambdas_: FloatArray = np.array(model.lambdas_, dtype=np.float64)
        self.cluster_contexts_: tuple[str, ...] = tuple(str(c) for c in model.cluster_labels_)
        return model

    def is_learned(self) -> bool:
        """Whether :meth:`learn` has run."""
        return hasattr(self, "model_")

    def learned_state(self) -> dict[str, Any]:
        """What :meth:`learn` set (the attributes ending in ``_``), for :meth:`restore_learned`."""
        return {k: v for k, v in vars(self).items() if k.endswith("_")}

    def restore_learned(self, state: dict[str, Any]) -> None:
        """Put back a :meth:`learned_state` (an empty one: as if :meth:`learn` never ran).

        The runtime uses it to undo a learning that a later step of the same call
        could not complete, so that the call changes nothing.
        """
        for k in [k for k in vars(self) if k.endswith("_")]:
            delattr(self, k)
        for k, v in state.items():
            setattr(self, k, v)

    def check_learned(self, caller: str) -> None:
        """Raise :class:`NotFittedError` naming ``caller`` if nothing was learned."""
        if not self.is_learned():
            raise NotFittedError(f"{caller}: the long-term memory has not learned; call learn().")

    # -- reading the learned model --------------------------------------------------------
    def patrolled_model(self) -> tuple[FloatArray, FloatArray, tuple[str, ...]]:
        """Centroids, λ and cluster contexts restricted to patrolled contexts.

        Centroids are padded with zeros to the current vocabulary: a category
        taught after learning is held by no cluster until the next ``learn``.
        """
        self.check_learned("LongTermMemory.patrolled_model")
        keep = [i for i, c in enumerate(self.cluster_contexts_) if c not in self.storage]
        if not keep:
            raise EmptyMemoryError(
                "LongTermMemory: every learned cluster belongs to a storage context; "
                "teach a patrolled context."
            )
        d = len(self.vocabulary)
        centroids = pad_lv(np.maximum(self.centroids_[keep], 0.0), d)
        lambdas = np.concatenate([self.lambdas_, np.ones(d - self.lambdas_.shape[0])])
        return centroids, lambdas, tuple(self.cluster_contexts_[i] for i in keep)

    def items_of(self, context: str, threshold: float = 0.5) -> tuple[str, ...]:
        """Items some cluster of ``context`` holds at ``threshold`` or more."""
        self.check_learned("LongTermMemory.items_of")
        self._require_context(context, "LongTermMemory.items_of")
        check_number(
            threshold, "threshold", "LongTermMemory.items_of", low=0.0, low_inclusive=False
        )
        rows = [i for i, c in enumerate(self.cluster_contexts_) if c == context]
        if not rows:
            return ()
        held = (self.centroids_[rows] >= threshold).any(axis=0)
        labels = self.vocabulary.labels
        return tuple(labels[j] for j in np.flatnonzero(held))

    def predict_context(self, lv: Any) -> str:
        """The context SUSTAIN assigns to a view."""
        self.check_learned("LongTermMemory.predict_context")
        x = pad_lv(
            as_float_array(lv, "lv", "LongTermMemory.predict_context", ndim=1, nonnegative=True),
            len(self.vocabulary),
        )
        return str(self.model_.predict_one(x[: self.size_]))

    def _require_context(self, context: str, caller: str) -> None:
        known = self.contexts
        if context not in known:
            raise UnknownContextError(
                must("context", caller, f"a taught context ({', '.join(known) or 'none'})", context)
            )
