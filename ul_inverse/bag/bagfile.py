"""The bag file on disk, the part of writing a bag that mcap leaves to its output stream.

- :func:`create_bag_file`: a new file, created exclusively (a bag is never overwritten);
- :class:`BagFile`: the stream :class:`mcap.writer.Writer` writes to. A write is whole, or
  it raises OSError and the file is cut back to the end of the last complete flush; room
  can be kept allocated beyond the end of the file so that a full disk fails before a
  flush writes any byte, and the room is there to finish the file.
"""
from __future__ import annotations

import errno
import functools
import math
import os
import time
from pathlib import Path
from typing import Any, BinaryIO, Callable

from .errors import BagError, BagExistsError

BAG_SUFFIX = '.mcap'
DISK_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}
_FALLOC_FL_KEEP_SIZE = 0x01


def timestamp_name(prefix: str, when: float | None = None) -> str:
    """``<prefix>-YYYYmmdd-HHMMSS.mcap`` (local time)."""
    stamp = time.strftime('%Y%m%d-%H%M%S', time.localtime(time.time() if when is None else when))
    return f'{prefix}-{stamp}{BAG_SUFFIX}'


def _create_exclusive(path: Path) -> BinaryIO:
    path.parent.mkdir(parents=True, exist_ok=True)
    return open(path, 'xb', buffering=0)


def create_bag_file(path: str | os.PathLike | None = None, *, prefix: str = 'bag'
                    ) -> tuple[Path, BinaryIO]:
    """Create a new, empty bag file and open it for writing; never replaces a file.

    ``path`` None: a new name ``<prefix>-<time>[-N].mcap`` in ``bags_dir()``; an existing
    directory: the same inside it; otherwise exactly that file (``.mcap`` appended when it
    has another suffix), which must not exist yet (``BagExistsError``).
    """
    from ..paths import bags_dir
    target = Path(path) if path is not None else None
    try:
        if target is None or target.is_dir():
            folder = bags_dir() if target is None else target
            base = timestamp_name(prefix)
            for n in range(1000):
                name = base if n == 0 else base[:-len(BAG_SUFFIX)] + f'-{n}{BAG_SUFFIX}'
                try:
                    return folder / name, _create_exclusive(folder / name)
                except FileExistsError:
                    continue
            raise BagExistsError(f'{folder}: no free bag name for {base}')
        if target.suffix != BAG_SUFFIX:
            target = target.with_name(target.name + BAG_SUFFIX)
        try:
            return target, _create_exclusive(target)
        except FileExistsError as exc:
            raise BagExistsError(f'{target} already exists (a bag is never overwritten; '
                                 'choose another name)') from exc
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f'{target or bags_dir()}: cannot create the bag ({exc.strerror or exc})'
                       ) from exc


@functools.lru_cache(maxsize=1)
def _fallocate() -> tuple[Callable[..., int], Any] | None:
    """libc's ``fallocate`` and ``ctypes`` (for errno), or None where there is none."""
    try:
        import ctypes
        import ctypes.util
        libc = ctypes.CDLL(ctypes.util.find_library('c') or None, use_errno=True)
        fallocate = libc.fallocate
    except (OSError, AttributeError):
        return None
    fallocate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
    fallocate.restype = ctypes.c_int
    return fallocate, ctypes


def _file_size_limit() -> float:
    """The size a file of this process may grow to (RLIMIT_FSIZE; read each time, as it may
    be changed from outside while the process runs)."""
    try:
        import resource
    except ImportError:         # not on POSIX
        return math.inf
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    return math.inf if soft == resource.RLIM_INFINITY else soft


class BagFile:
    """The bag file as mcap's output stream (``write``, ``tell``, ``flush``), with what
    mcap leaves to its stream:

    - a write is whole, or it raises OSError and the file is cut back to where the last
      complete flush ended (``commit``);
    - ``reserve`` allocates room beyond the end of the file (``fallocate`` with
      FALLOC_FL_KEEP_SIZE: the file's size does not change, readers see nothing), so that
      a full disk fails there, before any byte; ``release`` frees it. Where ``fallocate``
      is missing or unsupported, ``reserve`` does nothing.
    """

    def __init__(self, file: BinaryIO) -> None:
        self._file = file               # unbuffered: each write is in the OS when it returns
        self.fd = file.fileno()
        self.offset = 0                 # bytes written
        self.committed = 0              # end of the last complete flush
        self.reserved = 0               # allocated up to this offset
        self._fallocate = _fallocate()

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        try:
            while view:
                n = self._file.write(view)
                if not n:
                    raise OSError(errno.EIO, 'write returned 0')
                self.offset += n
                view = view[n:]
        except OSError:
            self.cut_back()
            raise
        return len(data)

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing to do: the file is unbuffered."""

    def commit(self) -> None:
        self.committed = self.offset

    def reserve(self, length: int) -> None:
        """Have ``length`` bytes from the end of the file allocated; OSError(ENOSPC) if the
        disk is full, OSError(EFBIG) if the file may not grow that far (the process's
        RLIMIT_FSIZE: allocating with KEEP_SIZE does not check it, writing into the room
        would; a file system's own size limit, FAT's 4 GiB, is checked by fallocate)."""
        end = self.offset + length
        if end > _file_size_limit():
            raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))
        if self._fallocate is None or end <= self.reserved:
            return
        fallocate, ctypes = self._fallocate
        if fallocate(self.fd, _FALLOC_FL_KEEP_SIZE, self.offset, length) == 0:
            self.reserved = end
            return
        err = ctypes.get_errno()
        if err in DISK_FULL:
            raise OSError(err, os.strerror(err))
        self._fallocate = None          # not supported here: go on without a reserve

    def release(self) -> None:
        """Free what is allocated beyond the end of the file: a truncation to the file's
        own size does that (ext4, xfs, tmpfs; a hole punched past the end of the file is
        ignored by ext4)."""
        if self.reserved > self.offset:
            try:
                os.ftruncate(self.fd, self.offset)
            except OSError:
                pass
        self.reserved = self.offset

    def cut_back(self) -> None:
        try:
            self._file.truncate(self.committed)
            self._file.seek(self.committed)
        except OSError:     # nothing more can be done; recover reads up to the break
            pass
        self.offset = self.committed
        self.release()

    def close(self, fsync: bool) -> None:
        self.release()
        try:
            if fsync:
                os.fsync(self.fd)
        except OSError:
            pass
        finally:
            try:
                self._file.close()
            except OSError:
                pass
