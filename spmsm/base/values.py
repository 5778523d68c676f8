"""Checking one raw parameter value against the rules of its name.

Both parameter sets of the project, the study's (:mod:`spmsm.model.parameters`)
and the finite-element model's (:mod:`spmsm.fe.parameters`), read values
from YAML, ``--set NAME=VALUE`` and Python alike; :func:`coerce` turns each
into the parameter's type or raises a one-line :class:`ParameterError`
naming the parameter and the rule.  Strings are parsed with ``float`` only;
nothing is evaluated.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Mapping


class ParameterError(ValueError):
    """A parameter value or file that breaks one of the rules.

    The message is one line naming the parameter and the rule.
    """


@dataclass(frozen=True)
class ValueRules:
    """The rules of a parameter set, by name.

    ``choices``: the allowed values (strings, or numbers that are then whole
    numbers); ``positive`` / ``non_negative``: numbers that must be > 0 /
    >= 0; ``integers``: whole numbers; ``optional``: names that may be
    ``None`` (and, as text, any of ``none_words``); ``bools``: true or
    false; ``strings``: free non-empty text (a folder path); ``notes``: a word after the name in messages (``Br`` →
    "(remanence)").
    """

    choices: Mapping[str, tuple] = field(default_factory=dict)
    positive: frozenset = frozenset()
    non_negative: frozenset = frozenset()
    integers: frozenset = frozenset()
    optional: frozenset = frozenset()
    bools: frozenset = frozenset()
    strings: frozenset = frozenset()
    none_words: tuple[str, ...] = ()
    notes: Mapping[str, str] = field(default_factory=dict)


def coerce(name: str, value: Any, rules: ValueRules) -> Any:
    """``value`` checked against the rules of ``name`` and returned as the
    parameter's type (float, int, str, bool or ``None`` where allowed)."""
    if value is None and name in rules.optional:
        return None
    if name in rules.strings:
        if not isinstance(value, str) or not value.strip():
            raise ParameterError(f"parameter '{name}' must be a non-empty text (got {value!r})")
        text = value.strip()
        return None if name in rules.optional and text.lower() in rules.none_words else text
    if name in rules.bools:
        if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0"):
            return value.strip().lower() in ("true", "1")
        if isinstance(value, (bool, int)) and value in (0, 1):
            return bool(value)
        raise ParameterError(f"parameter '{name}' must be true or false (got {value!r})")
    choices = rules.choices.get(name)
    if choices is not None and isinstance(choices[0], str):
        if not isinstance(value, str) or value not in choices:
            raise ParameterError(f"parameter '{name}' must be one of "
                                 f"{', '.join(choices)} (got {value!r})")
        return value
    if isinstance(value, str):
        text = value.strip()
        if name in rules.optional and text.lower() in rules.none_words:
            return None
        try:
            value = float(text)
        except ValueError:
            raise ParameterError(f"parameter '{name}' must be a number "
                                 f"(got {value!r})") from None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"parameter '{name}' must be a number (got {value!r})")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"parameter '{name}' must be finite (got {value})")
    if name in rules.integers or choices is not None:
        if value != int(value):
            raise ParameterError(f"parameter '{name}' must be a whole number (got {value:g})")
        value = int(value)
    if choices is not None and value not in choices:
        raise ParameterError(f"parameter '{name}' must be one of "
                             f"{', '.join(map(str, choices))} (got {value!r})")
    note = f" {rules.notes[name]}" if name in rules.notes else ""
    if name in rules.positive and not value > 0:
        raise ParameterError(f"parameter '{name}'{note} must be positive (got {value:g})")
    if name in rules.non_negative and not value >= 0:
        raise ParameterError(f"parameter '{name}'{note} must not be negative (got {value:g})")
    return value
