"""Output files: checked before the work, written in one step, never overwritten unasked.

Every verb (and the tools) writes through here, so that the same rules hold
for all of them:

* :func:`check_outputs` is called before any work: each output must be new
  (or ``overwrite`` given), its directory must exist or be creatable, and be
  writable. A bad path is a :class:`WheelthermError` naming it, not a
  traceback after a long run.
* :class:`AtomicFile` writes to a temp file beside the target and links it
  into place when done, so a failure never leaves half a file, and a file
  that appeared meanwhile still wins. The result gets the mode a plain
  ``open()`` would give (0666 less the umask), not mkstemp's 0600.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import IO

from .errors import WheelthermError


def exists_error(path: str | os.PathLike[str], hint: str = "use --force") -> WheelthermError:
    return WheelthermError(path, None, None, f"exists; not overwritten ({hint})")


def check_new(path: Path, overwrite: bool = False, hint: str = "use --force") -> None:
    """Refuse an output that exists unless overwrite is set."""
    if not overwrite and Path(path).exists():
        raise exists_error(path, hint)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe(directory: Path) -> None:
    """Create and remove a file: os.access() says yes to root even where the
    file system refuses (sysfs, read-only mounts)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".wheeltherm-probe-", dir=directory)
    except OSError as exc:
        raise WheelthermError(directory, None, None, f"directory not writable: {exc.strerror}") from None
    os.close(fd)
    os.unlink(name)


def check_dir(directory: Path, create: bool = False) -> None:
    """The directory an output goes to exists (or, with create, can be made) and is writable."""
    d = Path(directory) if str(directory) else Path(".")
    if d.exists():
        if not d.is_dir():
            raise WheelthermError(d, None, None, "not a directory")
        _probe(d)
        return
    if not create:
        raise WheelthermError(d, None, None, "no such directory")
    base = _nearest_existing(d)
    if not base.is_dir():
        raise WheelthermError(base, None, None, "not a directory")
    _probe(base)


def check_outputs(paths: Iterable[Path], overwrite: bool = False, hint: str = "use --force",
                  create_dirs: bool = False) -> None:
    """Every output usable before the work starts (see module doc)."""
    for p in paths:
        p = Path(p)
        if p.is_dir():
            raise WheelthermError(p, None, None, "is a directory")
        check_new(p, overwrite, hint)
        check_dir(p.parent, create=create_dirs)
        if overwrite and p.exists() and not os.access(p, os.W_OK):
            raise WheelthermError(p, None, None, "not writable")


def make_dir(directory: Path) -> None:
    try:
        Path(directory).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WheelthermError(directory, None, None, f"cannot create directory: {exc.strerror}") from None


class AtomicFile:
    """``with AtomicFile(path) as fh: fh.write(...)``: the file appears whole or not at all."""

    def __init__(self, path: str | os.PathLike[str], overwrite: bool = False, text: bool = False,
                 suffix: str = ".tmp") -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self.text = text
        self.suffix = suffix
        self.tmp: Path | None = None
        self._fh: IO | None = None  # type: ignore[type-arg]

    def open_temp(self) -> Path:
        """Create the temp file (closed) and return its path, for writers that open by name."""
        check_new(self.path, self.overwrite)
        parent = self.path.parent if str(self.path.parent) else Path(".")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=self.suffix, dir=parent)
        except OSError as exc:
            raise WheelthermError(self.path, None, None, f"cannot write: {exc.strerror}") from None
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())
        self.tmp = Path(tmp)
        return self.tmp

    def __enter__(self) -> IO:  # type: ignore[type-arg]
        tmp = self.open_temp()
        self._fh = open(tmp, "w" if self.text else "wb", **({"encoding": "utf-8", "newline": ""} if self.text else {}))
        return self._fh

    def commit(self) -> None:
        assert self.tmp is not None
        commit_temp(self.tmp, self.path, self.overwrite)

    def discard(self) -> None:
        if self.tmp is not None and self.tmp.exists():
            self.tmp.unlink()

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        assert self._fh is not None
        try:
            try:
                self._fh.close()
            except OSError as exc:
                if et is None:
                    raise WheelthermError(self.path, None, None, f"cannot write: {exc.strerror}") from None
            if et is None:
                self.commit()
        finally:
            self.discard()


def write_atomic(path: Path, data: bytes, overwrite: bool = False) -> None:
    """Put ``data`` at ``path`` in one step, so a failure never leaves half a file."""
    af = AtomicFile(path, overwrite)
    try:
        with af as fh:
            fh.write(data)
    except OSError as exc:
        raise WheelthermError(path, None, None, f"cannot write: {exc.strerror}") from None


def commit_temp(tmp: Path, path: Path, overwrite: bool) -> None:
    """Move a finished temp file to its place; without overwrite, a file that
    appeared meanwhile still wins (link fails instead of replacing)."""
    if overwrite:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise exists_error(path) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV):
            raise WheelthermError(path, None, None, f"cannot write: {exc.strerror}") from None
        # No hard links on this file system: rename, after a last check.
        check_new(path, False)
        os.replace(tmp, path)
        return
    os.unlink(tmp)
