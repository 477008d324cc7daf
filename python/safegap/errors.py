"""The exceptions raised by safegap.

Every error from the Rust core arrives as one of these (the mapping is in
``src/python/errors.rs``). Errors caused by a bad argument also subclass :class:`ValueError`.
"""

from __future__ import annotations

import math

__all__ = [
    "InvalidParameterError",
    "ModelFileError",
    "SafegapError",
    "UnstableError",
    "check_seed",
]


class SafegapError(Exception):
    """Base class of every safegap error."""


class InvalidParameterError(SafegapError, ValueError):
    """A parameter is NaN, infinite or outside its valid range.

    The message names the parameter, the value received and the valid range; the same facts
    are available as :attr:`parameter`, :attr:`value` and :attr:`expected`.
    """

    def __init__(
        self,
        message: str,
        parameter: str | None = None,
        value: str | None = None,
        expected: str | None = None,
    ) -> None:
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.expected = expected


class UnstableError(SafegapError, ValueError):
    """The offered load has no finite delay bound (utilisation at or above 1).

    :attr:`utilisation` is the offered load divided by the capacity where it is defined, else NaN.
    """

    def __init__(self, message: str, utilisation: float = float("nan")) -> None:
        super().__init__(message)
        self.utilisation = utilisation


class ModelFileError(SafegapError):
    """A model file is missing, truncated, corrupt or of an incompatible format version."""

    def __init__(self, message: str, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


#: Largest seed a run takes: SUMO's ``--seed`` is a 32-bit signed integer.
MAX_SEED = 2**31 - 1


def invalid(name: str, value: str, expected: str) -> InvalidParameterError:
    """The :class:`InvalidParameterError` of parameter ``name`` given ``value`` (as shown) where
    ``expected`` is valid, with the core's message ``NAME = VALUE is invalid: expected ...``."""
    return InvalidParameterError(
        f"{name} = {value} is invalid: expected {expected}", name, value, expected
    )


def check_seed(seed: object, name: str = "seed") -> int:
    """``seed`` if it is an integer in [0, :data:`MAX_SEED`]; else
    :class:`InvalidParameterError` naming ``name`` and that range."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise invalid(name, repr(seed), f"an integer in [0, {MAX_SEED}]")
    return seed


def check_positive(value: object, name: str) -> float:
    """``value`` if it is a finite number > 0; else :class:`InvalidParameterError` naming
    ``name``."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise invalid(name, str(value), "a finite number > 0")
    return float(value)
