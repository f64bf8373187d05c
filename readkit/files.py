"""Writing output files so that a reader never sees half of one: atomically, one file or a group;
and checking, before any work, that the output folder can be written at all."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def check_writable_dir(path) -> None:
    """Refuse an output folder that cannot be written, before any work is done on its behalf:
    ValueError "<path>: expected an output folder, found a file", "<path>: cannot create the output
    folder: <ancestor> is a file" or "... no permission to write in <folder>". Creates nothing."""
    path = Path(path)
    existing = path
    while not os.path.lexists(existing):        # the folder itself, or the nearest parent there is
        existing = existing.parent
    if existing == path and not path.is_dir():
        raise ValueError(f"{path}: expected an output folder, found a file")
    if not existing.is_dir():
        raise ValueError(f"{path}: cannot create the output folder: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{path}: cannot write the output folder: no permission to write in {existing}")


def _stage(path: Path, text) -> str:
    """`text` in a temporary file next to `path` (flushed to disk, with the mode `path` will have);
    `text` may also be an iterable of str pieces, written one by one (a page written as it is made)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:                      # named for the file being written, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            if isinstance(text, str):
                f.write(text)
            else:
                f.writelines(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode(path))
    except BaseException:
        _remove(tmp)
        raise
    return tmp


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def write_atomic(path, text: str) -> Path:
    """Write `text` to `path` atomically: a temporary file in the same folder, fsync, os.replace.
    A failure (or KeyboardInterrupt) before the replace leaves any previous file untouched."""
    path = Path(path)
    tmp = _stage(path, text)
    try:
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    return path


def write_atomic_group(files: dict) -> list[Path]:
    """Write several files so that they change together: every text goes to a temporary file first,
    then the renames run back to back with Ctrl-C held off, and a failure part-way rolls the renamed
    ones back: either all the old files or all the new ones remain (report.json never next to an
    index.html of another run)."""
    import signal
    import threading

    staged = []
    try:
        for path, text in files.items():
            staged.append((_stage(Path(path), text), Path(path)))
    except BaseException:
        for tmp, _ in staged:
            _remove(tmp)
        raise
    # keep the old files reachable (hard links) until every rename has gone through; on any failure
    # roll the renamed ones back, so the folder never mixes two runs
    backups = []
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        for tmp, path in staged:
            bak = None
            if path.exists():
                bak = path.with_name(f".{path.name}.{os.getpid()}.bak")
                if bak.exists():
                    bak.unlink()
                os.link(path, bak)
            backups.append((path, bak))
        done = []
        try:
            for tmp, path in staged:
                os.replace(tmp, path)
                done.append(path)
        except BaseException:
            for path, bak in backups:
                if path in done:
                    if bak is not None:
                        os.replace(bak, path)
                    else:
                        path.unlink()
            for tmp, path in staged:
                if path not in done and os.path.exists(tmp):
                    os.unlink(tmp)
            raise
    finally:
        for _, bak in backups:
            if bak is not None and bak.exists():
                bak.unlink()
        if main:
            signal.signal(signal.SIGINT, previous)
    return [path for _, path in staged]


def _file_mode(path: Path) -> int:
    """The mode to give the new file: the old file's, else 0o666 minus the process umask."""
    try:
        return path.stat().st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask
