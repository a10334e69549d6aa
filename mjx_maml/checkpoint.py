"""Orbax checkpoints of a learner's state, one directory per iteration under `<out>/checkpoints`.

A state is any pytree with an `iteration` () int32 leaf (`mjx_maml.learner`); it is saved as step
`iteration` and restored into the learner's `state_template()`.

Orbax writes each step into `<step>.orbax-checkpoint-tmp*` and renames it to `<step>` once complete
(`AtomicRenameTemporaryPath`), so a process killed mid-save leaves no half-written step behind:
`latest_step` only lists finalised steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jax
import orbax.checkpoint as ocp


class Checkpointer:
    """Synchronous save / restore of learner states, keeping the `max_to_keep` newest."""

    def __init__(self, directory: Path, max_to_keep: int = 2):
        self.directory = Path(directory).absolute()
        self._manager = ocp.CheckpointManager(
            self.directory,
            options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True, enable_async_checkpointing=False),
        )

    def save(self, train_state: Any) -> None:
        """Writes `train_state` as step `train_state.iteration` and waits until it is final."""
        self._manager.save(int(train_state.iteration), args=ocp.args.StandardSave(train_state))
        self._manager.wait_until_finished()

    def latest_step(self) -> int | None:
        return self._manager.latest_step()

    def restore_latest(self, template: Any, context: str = "--resume") -> Any:
        """The newest finalised checkpoint, restored into `template`'s tree structure and dtypes.

        `context` prefixes the error messages (the operation that needed the checkpoint).

        Raises:
          ValueError: if there is no checkpoint, or it cannot be read or does not match `template`.
        """
        step = self.latest_step()
        if step is None:
            raise ValueError(f"{context}: no checkpoint in {self.directory}")
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, template)
        try:
            restored = self._manager.restore(step, args=ocp.args.StandardRestore(abstract))
        except Exception as err:  # orbax raises many types (FileNotFoundError, ValueError, tensorstore errors)
            raise ValueError(f"{context}: checkpoint {self.directory / str(step)} is corrupt or incompatible: {err}") from err
        if int(restored.iteration) != step:
            raise ValueError(f"{context}: checkpoint {self.directory / str(step)} holds iteration {int(restored.iteration)}")
        return restored

    def close(self) -> None:
        self._manager.close()
