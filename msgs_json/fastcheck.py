"""The fast checks: straight-line code generated, once at import, from the table of message kinds.

One function per kind, compiled from what each field spec's :meth:`~msgs_json.fields._Spec.emit` writes,
so the fast checks and :func:`msgs_json.schemas.validate` read one description of every message
(:data:`msgs_json.schemas._SCHEMAS`). Straight-line code rather than a walk of the spec objects, because
it runs on every message the nodes receive and send (an rx holds up to d_bar beliefs); the table is
fixed, so this happens once. :func:`msgs_json.schemas.fast_valid` calls them.

Nothing here imports rclpy.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from .fields import _Code, _Object

__all__ = ["compile_fast_checks"]

# What a generated check reads for a missing field: every spec refuses it (a null too: it is not None).
_absent = object()


def _compile_fast_check(kind: str, version: int, obj: _Object) -> tuple[Callable[[Any], bool], str]:
    code = _Code()
    obj.emit("p", code, schema=f"{kind}/{version}")
    code.line("return True")
    source = "\n".join([f"def fast_{kind}(p, _absent=_absent, _inf=_inf):", *code.lines])
    namespace: dict[str, Any] = {"_absent": _absent, "_inf": math.inf}
    exec(compile(source, f"<msgs_json.schemas fast check of {kind}>", "exec"), namespace)  # noqa: S102
    return namespace[f"fast_{kind}"], source


def compile_fast_checks(
    schemas: Mapping[str, tuple[int, _Object]],
) -> tuple[dict[str, Callable[[Any], bool]], dict[str, str]]:
    """The fast check of every kind of a table, and its source.

    Parameters
    ----------
    schemas : Mapping
        kind -> (version, the top-level :class:`~msgs_json.fields._Object` without ``"schema"``).

    Returns
    -------
    (checks, sources)
        kind -> ``check(payload) -> bool`` (True only if ``payload``, including ``"schema"``, is what
        the object's ``check`` returns unchanged, as plain JSON types), and kind -> the generated source.
    """
    compiled = {kind: _compile_fast_check(kind, version, obj) for kind, (version, obj) in schemas.items()}
    return ({kind: fn for kind, (fn, _) in compiled.items()},
            {kind: src for kind, (_, src) in compiled.items()})
