"""Output locations and atomic writes, shared by `train`, `evaluate` and `report`.

- `prepare_output_dir`: creates an output directory and proves it writable (by creating and removing a
  file in it, which also holds where permission bits say nothing, e.g. for root or on a read-only
  mount) before any computation, so a bad `--out-dir` fails in a second with one line, not after the
  run.
- `atomic_path` / `atomic_write_text`: a file is written under a temporary name in its own directory
  and renamed over the target (`os.replace`, atomic on POSIX) once complete, so a process killed
  mid-write leaves the previous version (or nothing), never half a file.
- `read_jsonl`: the records of a JSON-lines output (metrics.jsonl), a bad line named by its number.

Plain Python: importable before JAX starts.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path


def _first_non_directory(path: Path) -> Path | None:
    """The first existing ancestor of `path` (or `path` itself) that is not a directory."""
    for candidate in reversed((path, *path.parents)):
        if candidate.exists() and not candidate.is_dir():
            return candidate
    return None


def prepare_output_dir(path: Path, option: str = "--out-dir") -> Path:
    """Creates `path` (with its parents) and checks that files can be written in it.

    Args:
      path: the output directory.
      option: the command-line option that named it, for the message.

    Returns:
      `path`.

    Raises:
      ValueError: one line naming `option`, `path` and the problem: a file in the way (the path or
        one of its parents), no permission to create it, or a directory that is not writable.
    """
    path = Path(path)
    blocker = _first_non_directory(path)
    if blocker == path:
        raise ValueError(f"{option} {path} is a file, not a directory; choose a directory")
    if blocker is not None:
        raise ValueError(f"{option} {path} cannot be created: {blocker} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{option} {path} cannot be created: {err.strerror or err}") from err
    probe = path / f".write-test.{os.getpid()}.{secrets.token_hex(4)}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"{option} {path} is not writable: {err.strerror or err}") from err
    return path


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yields a fresh temporary path next to `path` (same suffix, so writers that infer the format
    from it still do); when the block completes, the file written there replaces `path` atomically.
    If the block raises, the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Writes `text` to `path` atomically (see `atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def read_jsonl(path: Path) -> list[dict]:
    """The records of the JSON-lines file `path`, in order (blank lines skipped).

    Raises:
      ValueError: naming the file and the number of a line that is not JSON.
    """
    records = []
    for number, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as err:
            raise ValueError(f"{str(path)!r} line {number} is not JSON ({err.msg})") from err
    return records
