"""Orbax checkpoints of a learner's state, one directory per iteration under `<out>/checkpoints`.

A state is any pytree with an `iteration` () int32 leaf (`mjx_maml.learner`); it is saved as step
`iteration` and restored into the learner's `state_template()`.

Orbax writes each step into `<step>.orbax-checkpoint-tmp*` and renames it to `<step>` once complete
(`AtomicRenameTemporaryPath`), so a process killed mid-save leaves no half-written step behind:
`latest_step` only lists finalised steps.

A finalised step can still be unreadable (a file truncated, deleted or overwritten later). Restoring
one raises a `CheckpointError` whose message is one line (the checkpoint and the first line of
orbax's error); orbax's full error is its `__cause__`, with what orbax and TensorStore printed to
stderr meanwhile (often tens of lines of TensorStore specs and asyncio tracebacks, some from other
threads after the error) attached to it as a note instead of being shown. Orbax runs a restore's
reads in an event loop that it closes at the first failure; `retire_abandoned_reads` ends the reads
left behind while stderr is still captured, so that nothing of them prints later (at exit, say).
`restore_newest_readable`
falls back to older steps; `set_aside` renames an unreadable step to `<step>.unreadable` (which orbax
ignores), so that the step can be written again.

Opening a CheckpointManager starts JAX's backends, so code that must run before JAX starts (the
command lines' checks, before the host device count is set) lists steps with `finalised_steps`,
which reads directory names only; jax and orbax are imported when a Checkpointer is made.
"""

from __future__ import annotations

import gc
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

MESSAGE_CHARS = 240  # of orbax's first error line in a CheckpointError message


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable or does not match the learner's state; one-line message.

    Attributes:
      step: the checkpoint's step (None where there is none).
    """

    def __init__(self, message: str, step: int | None = None):
        super().__init__(message)
        self.step = step


class StderrCapture:
    """Redirects file descriptor 2 (native code's stderr), `sys.stderr` (Python's, which need not be
    fd 2, e.g. under pytest or in a notebook) and `sys.unraisablehook` (exceptions Python can only
    report, e.g. of callbacks on a closed event loop) into one temporary file while active; `text`
    holds what was captured once the block ends."""

    def __init__(self) -> None:
        self.text = ""

    def __enter__(self) -> StderrCapture:
        sys.stderr.flush()
        self._buffer = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._buffer.fileno(), 2)
        self._saved_stream, self._saved_hook = sys.stderr, sys.unraisablehook
        sys.stderr = open(self._buffer.fileno(), "w", buffering=1, closefd=False, errors="replace")
        sys.unraisablehook = self._unraisable
        return self

    def _unraisable(self, unraisable: Any) -> None:
        print(f"Exception ignored in: {unraisable.object!r}", file=sys.stderr)
        traceback.print_exception(unraisable.exc_type, unraisable.exc_value, unraisable.exc_traceback, file=sys.stderr)

    def settle(self, quiet_s: float = 0.3, max_s: float = 5.0) -> None:
        """Waits until nothing more is printed for `quiet_s` (at most `max_s`), collecting garbage, so
        that what orbax's abandoned reads print late (from their coroutines when collected, from
        TensorStore's callback threads when they complete) lands in the capture too."""
        deadline, quiet_since, size = time.monotonic() + max_s, time.monotonic(), -1
        while time.monotonic() < deadline and time.monotonic() - quiet_since < quiet_s:
            gc.collect()
            time.sleep(0.05)
            now = os.fstat(self._buffer.fileno()).st_size
            if now != size:
                size, quiet_since = now, time.monotonic()

    def __exit__(self, *exc_info: object) -> None:
        sys.stderr.close()
        sys.stderr, sys.unraisablehook = self._saved_stream, self._saved_hook
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._buffer.seek(0)
        self.text = self._buffer.read().decode(errors="replace")
        self._buffer.close()


def retire_abandoned_reads(timeout_s: float = 10.0) -> None:
    """Ends what a failed orbax restore leaves behind on its closed event loop, so that none of it
    prints later: TensorStore reads still in flight (which, once done, try to wake the closed loop
    and print "Event loop is closed") are cancelled and waited for (at most `timeout_s`), tasks that
    failed too are marked as retrieved (asyncio logs "Task exception was never retrieved" with the
    whole traceback when it collects one, often at exit) and pending tasks as not to be reported
    ("Task was destroyed but it is pending!"). Futures of loops still open are left alone."""
    import asyncio

    import tensorstore as ts

    reads = []
    for fut in [obj for obj in gc.get_objects() if isinstance(obj, asyncio.Future)]:
        if not fut.get_loop().is_closed():
            continue
        if fut.done():
            if not fut.cancelled():
                fut.exception()  # marks the exception as retrieved
            continue
        if isinstance(fut, asyncio.Task):
            fut._log_destroy_pending = False
        for callback, _ in fut._callbacks or ():  # an awaited TensorStore future cancels itself from here
            read = getattr(callback, "__self__", None)
            if isinstance(read, ts.Future) and not read.done():
                read.cancel()
                reads.append(read)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not all(read.done() for read in reads):
        time.sleep(0.01)


def first_line(err: BaseException) -> str:
    """`Type: first line of the message`, without TensorStore's spec dump, cut to MESSAGE_CHARS."""
    lines = str(err).strip().splitlines()
    text = f"{type(err).__name__}: {lines[0].split(' [tensorstore_spec')[0] if lines else ''}"
    return text if len(text) <= MESSAGE_CHARS else text[: MESSAGE_CHARS - 3] + "..."


def finalised_steps(directory: Path) -> list[int]:
    """The finalised steps in `directory`, newest first, from the names alone (orbax names a finalised
    step `<step>` and an unfinished one `<step>.orbax-checkpoint-tmp-*`); starts nothing."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    return sorted((int(p.name) for p in directory.iterdir() if p.name.isdigit() and p.is_dir()), reverse=True)


class Checkpointer:
    """Synchronous save / restore of learner states, keeping the `max_to_keep` newest."""

    def __init__(self, directory: Path, max_to_keep: int = 2):
        import orbax.checkpoint as ocp

        self._ocp = ocp
        self.directory = Path(directory).absolute()
        self._manager = ocp.CheckpointManager(
            self.directory,
            options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True, enable_async_checkpointing=False),
        )

    def save(self, train_state: Any) -> None:
        """Writes `train_state` as step `train_state.iteration` and waits until it is final."""
        self._manager.save(int(train_state.iteration), args=self._ocp.args.StandardSave(train_state))
        self._manager.wait_until_finished()

    def latest_step(self) -> int | None:
        return self._manager.latest_step()

    def steps(self) -> list[int]:
        """The finalised steps, newest first."""
        return sorted(self._manager.all_steps(), reverse=True)

    def path(self, step: int) -> Path:
        return self.directory / str(step)

    def restore(self, step: int, template: Any, context: str = "--resume") -> Any:
        """Checkpoint `step`, restored into `template`'s tree structure and dtypes.

        `context` prefixes the error messages (the operation that needed the checkpoint).

        Raises:
          CheckpointError: one line naming the checkpoint, if it cannot be read, does not match
            `template` or holds another iteration.
        """
        import jax

        ocp = self._ocp
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, template)
        with StderrCapture() as printed:
            try:
                restored = self._manager.restore(step, args=ocp.args.StandardRestore(abstract))
                failure = None
            except Exception as err:  # orbax raises many types (FileNotFoundError, ValueError, tensorstore errors)
                failure = err
                retire_abandoned_reads()
                printed.settle()
        if failure is not None:
            if printed.text:
                failure.add_note(f"printed to stderr while restoring:\n{printed.text}")
            raise CheckpointError(
                f"{context}: checkpoint {self.path(step)} is corrupt or incompatible ({first_line(failure)})", step
            ) from failure
        sys.stderr.write(printed.text)  # a successful restore's warnings are shown
        if int(restored.iteration) != step:
            raise CheckpointError(f"{context}: checkpoint {self.path(step)} holds iteration {int(restored.iteration)}", step)
        return restored

    def restore_latest(self, template: Any, context: str = "--resume") -> Any:
        """The newest finalised checkpoint, restored into `template` (see `restore`).

        Raises:
          CheckpointError: if there is no checkpoint, or the newest one cannot be restored.
        """
        step = self.latest_step()
        if step is None:
            raise CheckpointError(f"{context}: no checkpoint in {self.directory}")
        return self.restore(step, template, context)

    def restore_newest_readable(self, template: Any, context: str = "--resume") -> tuple[Any, list[CheckpointError]]:
        """The newest checkpoint that restores, and the errors of the newer ones that did not.

        Raises:
          CheckpointError: if there is no checkpoint, or none restores (the newest one's error, with
            the number of checkpoints tried).
        """
        steps = self.steps()
        if not steps:
            raise CheckpointError(f"{context}: no checkpoint in {self.directory}")
        failures: list[CheckpointError] = []
        for step in steps:
            try:
                return self.restore(step, template, context), failures
            except CheckpointError as err:
                failures.append(err)
        newest = failures[0]
        others = f"; the {len(steps) - 1} older one(s) failed too" if len(steps) > 1 else ""
        raise CheckpointError(f"{newest}{others}", newest.step) from newest.__cause__

    def set_aside(self, step: int) -> Path:
        """Renames checkpoint `step` to `<step>.unreadable` (or `.unreadable-<n>`), out of orbax's
        sight, and returns the new path."""
        target = self.directory / f"{step}.unreadable"
        n = 1
        while target.exists():
            target, n = self.directory / f"{step}.unreadable-{n}", n + 1
        os.rename(self.path(step), target)
        self._manager.reload()
        return target

    def close(self) -> None:
        self._manager.close()
