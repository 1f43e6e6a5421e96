"""One atomic write for every file swarmnav produces (results, figures, keys, sweep tables).

The data goes to a temporary file in the destination's folder, is flushed to disk and renamed over the
destination, so a reader sees the old file or the new one, never half of one; on any failure the
temporary file is removed and the destination is untouched.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "default_file_mode", "read_yaml"]


def default_file_mode() -> int:
    """0o666 less the umask: what ``open()`` would have given (``mkstemp`` gives 0o600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str | os.PathLike[str], data: str | bytes, *, mode: int | None = None,
                 make_parents: bool = True) -> None:
    """Write ``data`` to ``path`` via a temporary file and a rename.

    Parameters
    ----------
    path : path-like
    data : str or bytes
        Text is written as UTF-8.
    mode : int, optional
        File mode of the result; default :func:`default_file_mode` (0600 for a key, say).
    make_parents : bool
        Create missing parent folders first.
    """
    target = Path(path)
    if make_parents:
        target.parent.mkdir(parents=True, exist_ok=True)
    blob = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, default_file_mode() if mode is None else mode)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def read_yaml(path: str | os.PathLike[str], option: str) -> Any:
    """The YAML document in ``path``; a ValueError of one line naming ``option`` and the file otherwise.

    The wording is shared by ``--scenario`` files and ROS ``--params-file`` files.
    """
    import yaml  # here: the message layer needs YAML only for files

    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{option} {path}: not UTF-8 text") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"{option} {path}: not valid YAML{where}") from None

