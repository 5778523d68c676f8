"""Parameters from files and the command line: a flat YAML mapping read with
a safe loader that refuses a name set twice, ``NAME=VALUE`` assignments, and
:func:`load_parameters`, which applies the rules of
:mod:`spmsm.model.parameters` to whatever the values came from.  Nothing here
turns a value into code."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import yaml

from spmsm.model.parameters import ParameterError, Parameters, from_flat


class _DuplicateKey(Exception):
    def __init__(self, key: Any, first_line: int, line: int) -> None:
        super().__init__(key)
        self.key, self.first_line, self.line = key, first_line, line


class _ParameterFileLoader(yaml.SafeLoader):
    """PyYAML's safe loader (plain data only, no tags that build objects),
    refusing a mapping that gives one key twice."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    raise _DuplicateKey(key, seen[key], line)
                seen[key] = line
            except TypeError:  # unhashable key: the base class reports it
                pass
        return super().construct_mapping(node, deep=deep)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a parameter file: a flat YAML mapping ``name: value``, each name
    once (a safe loader: values are data, never code)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"parameter file '{path}': {exc.strerror}") from None
    try:
        data = yaml.load(text, Loader=_ParameterFileLoader)  # noqa: S506 (safe subclass)
    except _DuplicateKey as dup:
        raise ParameterError(f"parameter '{dup.key}' is set twice in parameter file "
                             f"'{path}' (lines {dup.first_line} and {dup.line}); "
                             f"each name may appear once") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid YAML"
        raise ParameterError(f"parameter file '{path}' is not valid YAML: {first}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file '{path}' must be a mapping of "
                             f"parameter names to values")
    return {str(k): v for k, v in data.items()}


def load_parameters(path_or_mapping: str | os.PathLike | Mapping[str, Any] | None = None,
                    overrides: Mapping[str, Any] | None = None) -> Parameters:
    """Parameters from the defaults, then ``path_or_mapping``, then ``overrides``.

    ``path_or_mapping``: a path (str or Path) is read as a parameter YAML file
    (the ``-f`` of the command line); a mapping is taken as flat
    ``{name: value}``; ``None`` is the paper's.  ``overrides`` (the
    ``--set`` values) win over both.  The same rules hold for every source.
    """
    if path_or_mapping is None:
        values: dict[str, Any] = {}
    elif isinstance(path_or_mapping, (str, os.PathLike)):
        values = load_yaml(path_or_mapping)
    elif isinstance(path_or_mapping, Mapping):
        values = dict(path_or_mapping)
    else:
        raise ParameterError(f"parameters must come from a file path or a mapping of "
                             f"names to values (got {type(path_or_mapping).__name__})")
    if overrides is not None:
        if not isinstance(overrides, Mapping):
            raise ParameterError(f"parameter overrides must be a mapping of names to values "
                                 f"(got {type(overrides).__name__})")
        values.update(overrides)
    return from_flat(values)


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a command-line ``NAME=VALUE`` into its two halves."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"'{text}' is not of the form NAME=VALUE")
    return name, value.strip()

