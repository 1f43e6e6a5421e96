"""Where a node's parameter overrides come from on a ROS command line, by rcl's rules (no rclpy here).

rcl gives a node every ``-p name:=value`` of its process (``ros2 run`` starts one node: it is meant for
that node), every ``-p node:name:=value`` whose node is its name, and from each ``--params-file`` the
``ros__parameters`` of the sections keyed by its name and of the wildcard sections (``/**``, ``/**/name``,
``*``), which every node of a system reads. :func:`override_sources` tells, for each parameter, whether a
rule addressed it to this node by name (a name the node does not declare is then a mistake) or only a
wildcard did (a shared file may hold it for another node).

The shapes rcl parses are assumed valid: :func:`msgs_json.ros.ros_session` has let rcl refuse the others.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from .files import read_yaml

__all__ = ["Source", "override_sources", "ros_arguments"]


@dataclass(frozen=True)
class Source:
    """One rule giving a parameter: ``-p`` (``path`` None) or a params file's ``section``."""

    addressed: bool  # to this node by its name (or a plain -p), not by a wildcard
    path: str | None = None
    section: str | None = None

    def describe(self) -> str:
        """``-p`` or ``the /** section of swarm.yaml``: where the user wrote it."""
        return "-p" if self.path is None else f"the {self.section} section of {self.path}"


def ros_arguments(args: Sequence[str]) -> list[tuple[str, str]]:
    """(flag, value) of the ``--ros-args`` parts of ``args``: ``-p``/``--param`` and ``--params-file``."""
    out, inside = [], False
    it = iter(args)
    for arg in it:
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg in ("-p", "--param", "--params-file"):
            value = next(it, None)
            if value is not None:
                out.append(("--params-file" if arg == "--params-file" else "-p", value))
    return out


def _matches(key: str, names: Iterable[str], namespace: str) -> bool:
    """A section or ``-p`` node key without wildcards names this node (``name``, ``/name``, ``/ns/name``)."""
    key = key.strip("/")
    ns = namespace.strip("/")
    return any(key == (f"{ns}/{n}" if ns else n) or (not ns and key == n) for n in names)


def _flatten(params: Any, prefix: str = "") -> list[str]:
    if not isinstance(params, dict):
        return [prefix] if prefix else []
    out = []
    for k, v in params.items():
        name = f"{prefix}.{k}" if prefix else str(k)
        out.extend(_flatten(v, name) if isinstance(v, dict) else [name])
    return out


def _sections(doc: Any, prefix: str = "") -> list[tuple[str, list[str]]]:
    """(node key, parameter names) of every ``ros__parameters`` of a params file (namespaces nest)."""
    if not isinstance(doc, dict):
        return []
    out = []
    for k, v in doc.items():
        if k == "ros__parameters":
            out.append((prefix or "/", _flatten(v)))
        elif isinstance(v, dict):
            out.extend(_sections(v, f"{prefix}/{str(k).strip('/')}" if prefix else str(k)))
    return out


def override_sources(args: Sequence[str], names: Iterable[str], namespace: str = "/") -> dict[str, list[Source]]:
    """parameter -> the rules of ``args`` that give it to a node called any of ``names`` in ``namespace``.

    Rules for other nodes are left out; a params file that cannot be read contributes nothing (rcl has
    refused it already).
    """
    names = list(names)
    out: dict[str, list[Source]] = {}
    for flag, value in ros_arguments(args):
        if flag == "-p":
            lhs = value.split(":=", 1)[0]
            node, _, name = lhs.rpartition(":")
            if not node:
                out.setdefault(name, []).append(Source(True))
            elif "*" in node:
                out.setdefault(name, []).append(Source(False, section=node))
            elif _matches(node, names, namespace):
                out.setdefault(name, []).append(Source(True))
            continue
        try:
            doc = read_yaml(value, "--params-file")
        except ValueError:
            continue
        for key, params in _sections(doc):
            wild = "*" in key
            if not wild and not _matches(key, names, namespace):
                continue
            for name in params:
                out.setdefault(name, []).append(Source(not wild, value, key))
    return out
