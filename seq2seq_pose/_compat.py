"""Estimators whose model files predate one of their parameters.

A model file keeps an estimator's ``__dict__``. When a later release adds a
constructor parameter, a file written before it has no such attribute, and
``get_params``, ``clone`` and the estimator's own methods would fail on it.
:class:`NewParametersLoadAsDefaults` fills every missing parameter with its
default as the object is loaded, which is what the file's model did before the
parameter existed (a new parameter's default keeps the old behaviour, or says
so in the changelog).
"""

from __future__ import annotations

import inspect

__all__ = ["NewParametersLoadAsDefaults"]


class NewParametersLoadAsDefaults:
    """Mixin: parameters missing from a loaded state take their defaults.

    Examples
    --------
    >>> from sklearn.base import BaseEstimator
    >>> class Est(NewParametersLoadAsDefaults, BaseEstimator):
    ...     def __init__(self, a=1, b=2):
    ...         self.a, self.b = a, b
    >>> old = Est.__new__(Est)
    >>> old.__setstate__({"a": 5})  # written before ``b`` existed
    >>> old.get_params()
    {'a': 5, 'b': 2}
    """

    def __setstate__(self, state):
        state = dict(state)
        signature = inspect.signature(type(self).__init__)
        for name, parameter in signature.parameters.items():
            if name != "self" and parameter.default is not inspect.Parameter.empty:
                state.setdefault(name, parameter.default)
        parent = super()
        if hasattr(parent, "__setstate__"):
            parent.__setstate__(state)
        else:  # pragma: no cover - BaseEstimator defines it
            self.__dict__.update(state)
