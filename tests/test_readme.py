"""The README's code blocks as written: every ```python block runs, every ```bash command names only
entry points and options that exist."""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import envs.runtime

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
CACHE = envs.runtime.default_compile_cache_dir()


def blocks(language: str) -> list[str]:
    """The bodies of the README's ```<language> fenced blocks, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```", README, flags=re.S | re.M)


def commands() -> list[list[str]]:
    """Every command of the ```bash blocks as argv lists (continuation lines joined, comments dropped,
    `&&` / `;` chains split)."""
    out = []
    for block in blocks("bash"):
        text = re.sub(r"\\\n\s*", " ", block)
        for line in text.splitlines():
            line = line.split("#", 1)[0].strip()
            out += [shlex.split(part) for part in re.split(r"&&|;", line) if part.strip()]
    return out


def python_modules() -> list[tuple[str, list[str]]]:
    """(module, its arguments) of each `python -m <module> ...` command."""
    return [(argv[2], argv[3:]) for argv in commands() if argv[:2] in (["python", "-m"], ["python3", "-m"])]


def test_the_readme_has_the_blocks_this_test_runs():
    assert len(blocks("python")) >= 1 and {m for m, _ in python_modules()} >= {"mjx_maml.train", "mjx_maml.evaluate"}


@pytest.mark.parametrize("index", range(len(blocks("python"))))
def test_python_block_runs_verbatim(index, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO), "JAX_PLATFORMS": "cpu", "JAX_COMPILATION_CACHE_DIR": CACHE,
           "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "1"}
    run = subprocess.run([sys.executable, "-c", blocks("python")[index]], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]


@pytest.mark.parametrize("module, args", python_modules(), ids=lambda x: x if isinstance(x, str) else " ".join(x))
def test_bash_commands_name_existing_entry_points_and_options(module, args):
    assert importlib.util.find_spec(module) is not None, module
    if not module.startswith("mjx_maml"):
        return
    run = subprocess.run([sys.executable, "-m", module, "--help"], cwd=REPO, capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 0, run.stderr[-2000:]
    options = set(re.findall(r"--[\w.-]+", run.stdout))
    unknown = [a for a in args if a.startswith("--") and a.split("=")[0] not in options]
    assert not unknown, f"python -m {module} has no {unknown}"
