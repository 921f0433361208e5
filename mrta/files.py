"""Files the package reads and writes: bounded reads, atomic writes, and one rule for every output.

The rule for a file a command writes (the CLI checks each output with :func:`check_output`
before any work starts, so a refusal changes nothing on disk):

* an empty name, a directory or a special file (FIFO, device, socket) is refused;
* a symbolic link is written *through*: the file it points to is replaced, the link stays;
* an existing file is replaced only when told to (``force``: the CLI's ``--force``);
* an input of the same command is never replaced, told to or not;
* a missing folder is created when the file is written (and the CLI says so).

Every write goes through a temporary file in the target's folder and a rename, so a reader
or a crash never sees half a file and an existing file stays intact when a write fails (a
full disk, a file-size limit). A write that must not replace anything (``replace=False``)
links the temporary file into place, which fails if a file appeared there meanwhile: two
commands started together cannot both write one output. Errors name the file.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)


class OutputError(ValueError):
    """An output that the rule refuses, or a write that failed; the message names the file."""


@dataclass(frozen=True)
class Output:
    """A checked output: where its bytes land, and the folder its write will create (if any)."""

    path: Path
    """The name as given."""
    target: Path
    """The file written: ``path`` with symbolic links resolved."""
    new_folder: Path | None
    """The outermost missing folder on the way to ``target`` (``None``: the folder exists)."""

    def wrote(self) -> str:
        """The line a command prints once the file is written."""
        made = f" (created folder {self.new_folder})" if self.new_folder is not None else ""
        return f"wrote {self.path}{made}"


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return os.path.realpath(a) == os.path.realpath(b)


def check_output(
    path: str | os.PathLike,
    option: str = "--out",
    inputs: Iterable[str | os.PathLike] = (),
    force: bool = False,
) -> Output:
    """``path`` checked against the rule (module docstring); an :class:`OutputError` names ``option`` and it."""
    text = os.fspath(path)
    if not text:
        raise OutputError(f"{option} '': an empty file name")
    given = Path(text)
    target = Path(os.path.realpath(text))
    if target.is_dir():
        raise OutputError(f"{option} {given}: is a directory; give a file name")
    if target.exists() and not stat.S_ISREG(target.stat().st_mode):
        raise OutputError(f"{option} {given}: is not a regular file (a FIFO, device or socket); not written")
    for source in inputs:
        if os.fspath(source) and _same_file(Path(source), target):
            raise OutputError(f"{option} {given}: is also an input of this command ({source}); it is never replaced")
    if target.exists() and not force:
        raise OutputError(f"{option} {given}: exists already; add --force to replace it")
    folder, new_folder = (target if given.is_symlink() else given).parent, None  # said as the user named it
    while not folder.exists():
        new_folder, folder = folder, folder.parent
    if not folder.is_dir():
        raise OutputError(f"{option} {given}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {given}: cannot write in folder {folder} (permission denied)")
    return Output(given, target, new_folder)


def atomic_write_bytes(path: str | os.PathLike, data: bytes, replace: bool = True) -> None:
    """Write ``data`` to ``path`` (through a symbolic link, to its target) via a temporary file and a rename.

    ``replace=False``: fail with an :class:`OutputError` if the file exists, also when it appeared meanwhile."""
    path = Path(os.path.realpath(path))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write it ({exc.strerror or exc})") from None
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes the file private; give it ordinary permissions
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if replace:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # atomic, and never over an existing file
            os.unlink(tmp)
    except FileExistsError:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: exists already (written meanwhile by another process); not replaced") from None
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write it ({exc.strerror or exc}); an existing file is unchanged") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str, replace: bool = True) -> None:
    atomic_write_bytes(path, text.encode(), replace)


def read_bounded(path: str | os.PathLike, limit: int) -> bytes:
    """At most ``limit`` bytes of ``path``; a longer file (or an endless one, such as ``/dev/zero``) is a
    ``ValueError``. Reads rather than trusting ``st_size``, which is 0 for devices and pipes."""
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"larger than {limit // 2**20} MiB")
    return data
