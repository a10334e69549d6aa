"""A checkpoint save that hangs, for tests/test_faults.py (tests only).

With HANG_SAVE_VAR=<step> in the environment, importing this module (`--imports tests.slow_checkpoint`)
makes the rename that finalises checkpoint <step> (orbax writes `<step>.orbax-checkpoint-tmp-*`,
then renames it to `<step>`) write the marker file `<checkpoints>/hanging-<step>` and sleep instead,
so that a test can kill the process in the middle of that checkpoint's write. Without it, importing
changes nothing.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

HANG_SAVE_VAR = "SLOW_CHECKPOINT_HANG_AT"


def hang_on_final_rename(step: int) -> None:
    """Makes the os.rename that finalises checkpoint `step` mark itself and sleep until killed."""
    rename = os.rename

    def hanging_rename(src: Any, dst: Any, *args: Any, **kwargs: Any) -> None:
        dst_path = Path(dst)
        if dst_path.name == str(step) and ".orbax-checkpoint-tmp" in Path(src).name:
            (dst_path.parent / f"hanging-{step}").write_text(str(src))
            while True:
                time.sleep(1)
        rename(src, dst, *args, **kwargs)

    os.rename = hanging_rename


if os.environ.get(HANG_SAVE_VAR):
    hang_on_final_rename(int(os.environ[HANG_SAVE_VAR]))
