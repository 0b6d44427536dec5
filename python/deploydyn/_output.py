"""Files written at a path the user names (``export --out``, ``sweep-export --output``,
``sweep-plot --output``, ``sweep-sensitivity``'s ``DIR/sensitivity.csv``) and the files a
command rewrites in its own directory (``report``, ``plot``): one rule for what may be replaced,
one atomic write.

:func:`check_output_file` refuses (:class:`OutputRefused`, a one-line :class:`ConfigError`, exit
2) a target that

- is a symbolic link, a directory, a device node, a FIFO or a socket (only a regular file is
  ever replaced);
- exists with another ending than the file written (``r/timeseries.csv`` is not a CZML file);
- is in a folder that does not exist;
- is one of the files a deploydyn directory keeps for itself (:data:`OWN_FILES`): in a result
  directory ``summary.json``, ``timeseries.*``, ``massprops.*``, ``attitude.aem``,
  ``report.html``, the figures and ``tables/``; in a sweep directory ``sweep.sqlite`` (and its
  ``-wal``/``-shm``/``-journal``), ``.sweep.lock`` and ``timeseries/``; in a design directory
  ``design.sqlite``, ``design.json``, ``best.toml``, ``convergence.png`` and ``compare/``.

:func:`write_atomic` writes through ``.<name>.tmp-<pid>`` beside the target and renames it into
place; a fault (a full disk, a read-only folder) removes the temporary file and raises the
``OSError`` with the user's path as its file name, never the temporary one's.

Nothing here imports a module above :mod:`deploydyn.errors`.
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Callable, Sequence
from pathlib import Path

from .errors import ConfigError

__all__ = ["OWN_FILES", "OutputRefused", "check_output_file", "write_atomic"]


class OutputRefused(ConfigError):
    """An output path that would replace something other than a file deploydyn may replace."""


#: What marks a deploydyn directory (a file in it), the directory's kind, and the names (full
#: match) of the files and folders it keeps for itself: an output option never writes them.
OWN_FILES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    (
        "summary.json",
        "result",
        (
            r"summary\.json",
            r"(timeseries|massprops)\..*",
            r"attitude\.aem",
            r"report\.html",
            r"fig[0-9]+_[A-Za-z0-9_]+\.(png|svg|pdf)",
            r"momentum_error\.(png|svg|pdf)",
            r"tables",
        ),
    ),
    ("sweep.sqlite", "sweep", (r"sweep\.sqlite(-wal|-shm|-journal)?", r"\.sweep\.lock", r"timeseries")),
    (
        "design.sqlite",
        "design",
        (
            r"design\.sqlite(-wal|-shm|-journal)?",
            r"design\.json",
            r"best\.toml",
            r"convergence\.(png|svg|pdf)",
            r"compare",
        ),
    ),
)

_ALLOWED = (
    "allowed: a new file, or a regular file ending in {ends}, in an existing folder, that is not a "
    "deploydyn directory's own (summary.json, timeseries.*, tables/, sweep.sqlite, design.sqlite, ...)"
)


def _kind(st: os.stat_result) -> str:
    m = st.st_mode
    if stat.S_ISLNK(m):
        return "a symbolic link"
    if stat.S_ISDIR(m):
        return "a directory"
    if stat.S_ISCHR(m) or stat.S_ISBLK(m):
        return "a device node"
    if stat.S_ISFIFO(m):
        return "a FIFO"
    if stat.S_ISSOCK(m):
        return "a socket"
    return "not a regular file"


def _owner(folder: Path, name: str) -> str | None:
    """``"the result directory r"`` when ``folder/name`` is (or is inside) a file or folder a
    deploydyn directory keeps for itself; None otherwise."""
    for d, inner in ((folder, name), (folder.parent, folder.name)):
        for mark, kind, patterns in OWN_FILES:
            if (d / mark).exists() and any(re.fullmatch(p, inner) for p in patterns):
                if d == folder.parent and not (d / inner).is_dir():
                    continue  # only a folder of the directory (tables/, timeseries/, compare/) holds own files
                return f"the {kind} directory {d}"
    return None


def check_output_file(
    target: str | os.PathLike[str], endings: Sequence[str], *, key: str = "--out", own: bool = False
) -> Path:
    """Refuse a target the write must not replace (see the module's rule); return it as a Path.

    ``endings``: the file endings of what is written (``(".czml",)``); an existing file must
    have one of them. ``own``: the target is the directory's own file being rewritten (report,
    plot): only the kind of an existing target is checked. ``key`` names the option.
    """
    p = Path(os.fspath(target))
    ends = " or ".join(endings)
    allowed = _ALLOWED.format(ends=ends)
    text = os.fspath(target)
    if not text or text.endswith(os.sep) or p.name in ("", ".", ".."):
        raise OutputRefused(key, message=f"{key} {text!r}: names a folder, not a file; {allowed}")
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputRefused(key, message=f"{key} {p}: cannot be checked ({e.strerror or e}); {allowed}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputRefused(key, message=f"{key} {p}: exists and is {_kind(st)}; refusing to replace it; {allowed}")
    if own:
        return p
    parent = p.parent
    if not parent.is_dir():
        what = "does not exist" if not os.path.lexists(parent) else "is not a directory"
        raise OutputRefused(key, message=f"{key} {p}: the folder {parent} {what}; {allowed}")
    owner = _owner(parent, p.name)
    if owner is not None:
        raise OutputRefused(key, message=f"{key} {p}: is a file of {owner}, which keeps it for itself; {allowed}")
    if st is not None and not any(p.name.lower().endswith(e.lower()) for e in endings):
        raise OutputRefused(
            key, message=f"{key} {p}: exists and does not end in {ends}: refusing to replace it with another kind of file; {allowed}"
        )
    return p


def write_atomic(target: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """``write(tmp)`` into ``.<name>.tmp-<pid>`` beside ``target``, then rename it into place.

    On any failure the temporary file is removed; an ``OSError`` is raised again with
    ``target`` as its file name (``"x.czml: No space left on device"``, not the temporary's).
    """
    p = Path(os.fspath(target))
    tmp = p.with_name(f".{p.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, p)
    except OSError as e:
        raise OSError(e.errno, e.strerror or " ".join(str(e).split()), os.fspath(p)) from None
    finally:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        except OSError:  # pragma: no cover - the folder went away
            pass
    return p
