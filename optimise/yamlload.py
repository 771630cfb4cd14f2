"""A strict YAML reader for the user's input files (studies, campaigns).

PyYAML's ``safe_load`` silently keeps the last of two equal keys, expands
aliases without bound and recurses without bound. This reader refuses, with
the file and the line named: duplicate keys in a mapping, documents larger
than ``max_bytes``, nesting deeper than ``max_depth`` and documents whose
aliases expand to more than ``max_nodes`` nodes (a "billion laughs" bomb).
"""

from __future__ import annotations

import yaml

from .input_errors import InputFileError

__all__ = ["load_yaml", "MAX_BYTES", "MAX_DEPTH", "MAX_NODES"]

MAX_BYTES = 1 << 20  #: 1 MiB: a study or campaign description is a few kB
MAX_DEPTH = 32  #: nesting of mappings and lists
MAX_NODES = 100_000  #: scalars, lists and mappings after expanding aliases


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue  # let the base class report unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r} (first at line {seen[key] + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _size(node, depth: int, memo: dict, max_depth: int) -> int:
    """Number of nodes of ``node`` with every alias expanded (memoised per node)."""
    if depth > max_depth:
        raise ValueError(f"nesting deeper than {max_depth} levels")
    key = id(node)
    if key in memo:
        return memo[key]
    if isinstance(node, yaml.MappingNode):
        n = 1 + sum(
            _size(k, depth + 1, memo, max_depth) + _size(v, depth + 1, memo, max_depth)
            for k, v in node.value
        )
    elif isinstance(node, yaml.SequenceNode):
        n = 1 + sum(_size(v, depth + 1, memo, max_depth) for v in node.value)
    else:
        n = 1
    memo[key] = n
    return n


def load_yaml(
    raw: bytes,
    file: str,
    *,
    max_bytes: int = MAX_BYTES,
    max_depth: int = MAX_DEPTH,
    max_nodes: int = MAX_NODES,
):
    """Parse ``raw`` (the bytes of ``file``) strictly; raise :class:`InputFileError`."""
    if len(raw) > max_bytes:
        raise InputFileError(
            file, "", f"{len(raw)} bytes", f"a YAML file of at most {max_bytes} bytes"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(
            file, f"byte {e.start}", ..., "not UTF-8 text: is this a YAML file?"
        ) from None
    try:
        node = yaml.compose(text, Loader=_StrictLoader)
    except RecursionError:
        raise InputFileError(file, "", ..., f"nesting deeper than {max_depth} levels") from None
    except yaml.YAMLError as e:
        raise _yaml_error(file, e) from None
    if node is None:
        return None
    try:
        n = _size(node, 0, {}, max_depth)
    except (ValueError, RecursionError) as e:
        raise InputFileError(file, "", ..., str(e) if str(e) else "nesting too deep") from None
    if n > max_nodes:
        raise InputFileError(
            file, "", f"{n} nodes", f"at most {max_nodes} after expanding aliases (&/*)"
        )
    try:
        return _StrictLoader(text).get_single_data()
    except yaml.YAMLError as e:
        raise _yaml_error(file, e) from None


def _yaml_error(file: str, e: yaml.YAMLError) -> InputFileError:
    mark = getattr(e, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return InputFileError(file, where, ..., f"not valid YAML: {getattr(e, 'problem', e)}")
