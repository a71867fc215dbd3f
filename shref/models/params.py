"""Model parameters: typed, validated, written back in one canonical spec string.

A model spec has the syntax of built-in maps, ``name?key=value&key=value``
(:func:`shref.registry.parse_spec`). Each model declares its parameters as
:class:`Parameter` objects; values come from a spec (strings) or from Python (typed), and
every problem is a :class:`~shref.errors.ShrefInputError` naming the spec, the parameter
and what is accepted. The canonical spec lists the parameters that differ from their
defaults, in declaration order, so two specs that mean the same model have one name
(``sg?lobes=12&fit=ls`` and ``sg`` are the same model: the canonical spec is ``sg``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import ShrefInputError

__all__ = ["Parameter", "resolve_parameters", "canonical_spec"]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One parameter of a model.

    Attributes
    ----------
    kind
        ``"int"``, ``"float"`` or ``"choice"``.
    default
        The value when the spec does not give one (None: computed by the model).
    help
        What it means, for messages and ``docs/models.md``.
    choices
        The accepted values of a ``"choice"``.
    low, high
        Inclusive bounds of numbers (None: unbounded).
    """

    kind: str
    default: Any
    help: str
    choices: Sequence[str] = ()
    low: float | None = None
    high: float | None = None

    def parse(self, name: str, value: Any, spec: str) -> Any:
        """The typed, validated value of ``value`` (a spec string or a Python value)."""
        def bad(what: str) -> ShrefInputError:
            return ShrefInputError(f"model parameter {name!r}: {what}", spec)

        if self.kind == "choice":
            text = str(value).strip() if isinstance(value, str) else value
            if text not in self.choices:
                raise bad(f"{value!r} is not one of {', '.join(self.choices)}")
            return text
        if isinstance(value, bool):
            raise bad(f"must be a number, got {value!r}")
        try:
            if self.kind == "int":
                number = int(value) if not isinstance(value, str) else int(value.strip())
                if not isinstance(value, str) and number != value:
                    raise ValueError
            else:
                number = float(value)
        except (TypeError, ValueError, OverflowError):
            raise bad(f"must be {'an integer' if self.kind == 'int' else 'a number'}, "
                      f"got {value!r}") from None
        if self.kind == "float" and not math.isfinite(number):
            raise bad(f"must be finite, got {value!r}")
        if (self.low is not None and number < self.low) or \
                (self.high is not None and number > self.high):
            low = "-inf" if self.low is None else f"{self.low:g}"
            high = "inf" if self.high is None else f"{self.high:g}"
            raise bad(f"must be in [{low}, {high}], got {value!r}")
        return number


def resolve_parameters(name: str, declared: Mapping[str, Parameter],
                       given: Mapping[str, Any], spec: str) -> dict[str, Any]:
    """All declared parameters of model ``name``: the given ones parsed, the others at
    their defaults. Unknown keys are a ``ShrefInputError`` listing the known ones."""
    unknown = sorted(set(given) - set(declared))
    if unknown:
        known = ", ".join(declared) or "none"
        raise ShrefInputError(f"model {name!r} has no parameter(s) {', '.join(unknown)}; "
                              f"its parameters are: {known}", spec)
    return {key: (p.parse(key, given[key], spec) if key in given else p.default)
            for key, p in declared.items()}


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}" if float(f"{value:g}") == value else repr(value)
    return str(value)


def canonical_spec(name: str, declared: Mapping[str, Parameter],
                   values: Mapping[str, Any]) -> str:
    """``name`` plus the parameters that differ from their defaults, in declared order."""
    items = [f"{key}={_text(values[key])}" for key, p in declared.items()
             if values.get(key) != p.default]
    return name + ("?" + "&".join(items) if items else "")
