"""What the command lines (`train`, `evaluate`) share: their --help listings, the quiet import of the
envs, progress lines, error exits and the saved options a --resume defaults to.

A plain-Python module: the commands parse their arguments (and answer `--help`) before anything
imports JAX, MJX or the envs (which they then import with `envs.runtime.configure()` called before
JAX starts a backend).

Output conventions: progress, warnings and errors go to stderr as `<prog>: ...` lines; results (the
evaluation's table, the final `done: ...` summary line) go to stdout. Exit codes: 0 success (also a
resume with nothing left to do), 2 a bad command line, config, path or run directory (reported
before any computation where it can be), 1 a run that started and then failed (a non-finite loss,
gradient, metric or parameter during training).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import textwrap
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

Config = TypeVar("Config")

# The Meta-World v3 task families the envs implement (`envs.TASK_NAMES`, listed here so that --help
# needs no import of the envs; tests/test_faults.py checks that the two agree).
META_WORLD_TASKS: tuple[str, ...] = (
    "reach-v3", "push-v3", "sweep-into-v3", "handle-pull-v3", "drawer-close-v3", "pick-place-v3", "door-open-v3",
    "drawer-open-v3", "button-press-v3", "window-open-v3", "sweep-v3", "coffee-push-v3", "button-press-topdown-v3",
    "lever-pull-v3", "door-close-v3", "peg-insert-side-v3", "basketball-v3", "shelf-place-v3",
    "window-close-v3", "button-press-wall-v3", "button-press-topdown-wall-v3", "reach-wall-v3", "push-wall-v3",
    "handle-press-v3", "handle-press-side-v3", "handle-pull-side-v3", "push-back-v3",
    "plate-slide-v3", "plate-slide-side-v3", "plate-slide-back-v3", "plate-slide-back-side-v3",
    "coffee-button-v3", "coffee-pull-v3", "dial-turn-v3", "faucet-open-v3", "faucet-close-v3", "hand-insert-v3", "pick-out-of-hole-v3",
    "pick-place-wall-v3",
    "stick-push-v3", "stick-pull-v3", "hammer-v3", "box-close-v3", "bin-picking-v3",
    "peg-unplug-side-v3", "assembly-v3", "soccer-v3", "door-lock-v3", "door-unlock-v3", "disassemble-v3",
)
# `envs.impls.CHOICES`, the envs' physics a command may ask for (tests/test_faults.py checks the two agree).
IMPL_CHOICES: tuple[str, ...] = ("jax", "warp", "auto")
# `envs.task_sets.MIXED_STEPS`, how a batch of several families is stepped (tests/test_faults.py checks the two agree).
MIXED_STEP_CHOICES: tuple[str, ...] = ("per-family", "union", "union-elliptic", "auto")
# `envs.task_sets.get` names, one line each (tests/test_faults.py checks them against the envs).
TASK_SETS: dict[str, str] = {
    "ML1:<task>": "Meta-World ML1: one family, 50 train goals (seed) and 50 test goals (seed + 1), goal hidden",
    "MT1:<task>": "Meta-World MT1: one family, 50 goals, goal observable (tested on the train goals)",
    "ML10": "Meta-World ML10: 10 train families, 5 unseen test families, goal hidden",
    "MT10": "Meta-World MT10: 10 families, goal observable (tested on the train goals)",
    "PAPER": "the paper's: 10 train families; test push, handle-pull (new goals), drawer-close, sweep-into",
    "ML25": "Meta-World ML25: 25 train families, 5 test families (basketball in both), goal hidden",
    "MT25": "Meta-World MT25: 25 families, goal observable (tested on the train goals)",
    "ML45": "Meta-World ML45: 45 train families, 5 unseen test families, goal hidden",
    "MT50": "Meta-World MT50: all 50 families, goal observable (tested on the train goals)",
}
EXTENSIONS_NOTE = "more task sets and task families come from the modules named in --imports (e.g. tests.pointmass: test:pointmass)"

def listing(title: str, entries: Mapping[str, str]) -> str:
    """`title:` and one aligned `  name  summary` line per entry, for a --help description."""
    width = max(map(len, entries))
    return f"{title}:\n" + "\n".join(f"  {name:<{width}}  {summary}" for name, summary in entries.items())


def task_sets_help() -> str:
    """The --task-set listing: Meta-World's task sets and families, one line each."""
    tasks = textwrap.fill(f"<task>: one of {', '.join(META_WORLD_TASKS)}", width=100, initial_indent="  ",
                          subsequent_indent="    ", break_on_hyphens=False)
    return f"{listing('Task sets (--task-set)', TASK_SETS)}\n{tasks}\n  ({EXTENSIONS_NOTE})"


def import_envs() -> None:
    """Imports `envs` (after argument parsing; MJX's warp notice is dropped there, see
    `envs.runtime.import_mjx_quietly`). Starts no JAX backend: call `envs.runtime.configure` next."""
    import envs  # noqa: F401


def configure_process(compile_cache: str) -> None:
    """What a command does once its arguments are parsed, before it computes anything: imports the
    envs (`import_envs`) and sets the process-level settings (`envs.runtime.configure`) with JAX's
    compilation cache at `compile_cache` ("default": the shared one; empty: left as it is)."""
    import_envs()
    import envs.runtime

    envs.runtime.configure(compile_cache=compile_cache or None)


def status(prog: str, message: str) -> None:
    """A progress or warning line `<prog>: message` on stderr."""
    print(f"{prog}: {message}", file=sys.stderr, flush=True)


def exit_with_error(prog: str, err: BaseException, code: int) -> None:
    """Prints `<prog>: error: <err>` (one line) on stderr and exits with `code`; the traceback stays
    in the exception chain."""
    print(f"{prog}: error: {' '.join(str(err).splitlines())}", file=sys.stderr, flush=True)
    raise SystemExit(code) from err


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as one dict with dotted keys: {"maml": {"outer_lr": 0.01}} -> {"maml.outer_lr": 0.01}
    (how a resume names the saved settings it differs from)."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def option_value(argv: list[str], name: str) -> str | None:
    """The value of the last `name X` or `name=X` in `argv` (e.g. name "--out-dir"), None if absent:
    what a command needs to find a saved run before its arguments are parsed against it."""
    value = None
    for i, arg in enumerate(argv):
        if arg == name and i + 1 < len(argv):
            value = argv[i + 1]
        elif arg.startswith(name + "="):
            value = arg.split("=", 1)[1]
    return value


def with_saved_options(config: Config, path: Path, per_call: tuple[str, ...], key: str | None = None,
                       upgrade: Callable[[dict], dict] | None = None) -> Config:
    """`config` (a frozen dataclass of a command line) with every field but those of `per_call` set to
    the value saved in the JSON file at `path` (or in its entry `key`), read through `upgrade` if given
    (e.g. `runs.upgraded`): a resume's defaults; nested dataclasses field by field, JSON lists back to
    tuples, strings of Path fields to paths. Saved fields the dataclass no longer has are left out.

    Raises:
      ValueError: a file that is not such a JSON object, naming it.
    """
    def replaced(default: Any, saved: dict, skip: tuple[str, ...] = ()) -> Any:
        fields = {f.name: f for f in dataclasses.fields(default) if f.name not in skip}
        return dataclasses.replace(default, **{k: value_of(fields[k], getattr(default, k), v)
                                               for k, v in saved.items() if k in fields})

    def value_of(field: dataclasses.Field, default: Any, saved: Any) -> Any:
        if dataclasses.is_dataclass(default):
            return replaced(default, saved)
        if isinstance(saved, str) and "Path" in str(field.type):
            return Path(saved)
        return tuple(saved) if isinstance(saved, list) else saved

    try:
        saved = json.loads(Path(path).read_text())
        saved = upgrade(saved) if upgrade else saved
        return replaced(config, saved if key is None else saved[key], per_call)
    except (OSError, json.JSONDecodeError, AttributeError, TypeError, KeyError) as err:
        raise ValueError(f"--resume: {path} does not hold the saved options of a run ({err!r})") from err
