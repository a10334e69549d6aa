"""A run's meta-training in blocks of iterations, from its metrics.jsonl: is meta-learning happening?

`python -m mjx_maml.training_summary --run-dir RUN [--block 40]` prints two Markdown tables on
stdout: the means over each block of `block` iterations of the diagnostics that say whether the
meta-learner adapts (pre- and post-adaptation success and return, their gap, the inner and outer
KL, the baseline's held-out explained variance, seconds per iteration), and the post-adaptation
success of every meta-training family per block. A plain-Python module (no JAX import): it reads a
finished or still-running run instantly. The metrics are those of README "What each iteration
logs"; a column whose metric a run does not log (another algorithm) is left out.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import tyro

from mjx_maml import cli
from mjx_maml.outputs import read_jsonl

PROG = "python -m mjx_maml.training_summary"
FAMILY_PREFIX = "post_success_per_family/"
# (column title, metrics.jsonl key, format) of the diagnostics table, in order.
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("pre success", "pre_success", ".3f"),
    ("post success", "post_success", ".3f"),
    ("gap", "gap_success", "+.3f"),
    ("pre return", "pre_return", ".0f"),
    ("post return", "post_return", ".0f"),
    ("inner KL", "inner_kl", ".2g"),
    ("inner KL max", "inner_kl_max", ".2g"),
    ("outer KL", "outer_kl", ".2g"),
    ("baseline EV held-out", "baseline_ev_heldout", ".2f"),
    ("s / iteration", "time/iteration_s", ".1f"),
)


@dataclasses.dataclass(frozen=True)
class SummaryConfig:
    """Summarise a run's meta-training in blocks of iterations.

    Attributes:
      run_dir: the training run (its metrics.jsonl).
      block: iterations per row (the last row holds what is left).
    """

    run_dir: Path
    block: int = 40

    def __post_init__(self):
        if isinstance(self.block, bool) or not isinstance(self.block, int) or self.block <= 0:
            raise ValueError(f"block must be a positive integer (iterations per row); got {self.block!r}")


def read_records(run_dir: Path) -> list[dict]:
    """The records of `run_dir`/metrics.jsonl, in order; a clear error if there are none."""
    path = Path(run_dir) / "metrics.jsonl"
    if not Path(run_dir).is_dir():
        raise ValueError(f"run dir {str(run_dir)!r} does not exist")
    if not path.is_file():
        raise ValueError(f"{str(path)!r} does not exist (a run writes it after its first iteration)")
    records = read_jsonl(path)
    if not records:
        raise ValueError(f"{str(path)!r} holds no iteration yet")
    return records


def blocks(records: list[dict], block: int) -> list[list[dict]]:
    """Consecutive blocks of `block` records (the last one shorter if they do not divide evenly)."""
    return [records[start:start + block] for start in range(0, len(records), block)]


def block_mean(rows: list[dict], key: str) -> float | None:
    """The mean of `key` over the rows that log it (None where none does)."""
    values = [row[key] for row in rows if row.get(key) is not None]
    return sum(values) / len(values) if values else None


def span(rows: list[dict]) -> str:
    return f"{rows[0].get('iteration', '?')}-{rows[-1].get('iteration', '?')}"


def env_steps_cell(rows: list[dict]) -> str:
    steps = rows[-1].get("env_steps")
    return "-" if steps is None else f"{steps / 1e6:.2f}"


def markdown_table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in body])


def diagnostics_markdown(records: list[dict], block: int) -> str:
    """Block means of COLUMNS (those the run logs), with the env steps at each block's end (millions)."""
    columns = [c for c in COLUMNS if any(c[1] in r for r in records)]
    body = []
    for rows in blocks(records, block):
        cells = []
        for _, key, fmt in columns:
            mean = block_mean(rows, key)
            cells.append("-" if mean is None else format(mean, fmt))
        body.append([span(rows), env_steps_cell(rows)] + cells)
    return markdown_table(["iterations", "env steps (M)"] + [c[0] for c in columns], body)


def families_markdown(records: list[dict], block: int) -> str | None:
    """Post-adaptation success per meta-training family and block (None if the run logs none)."""
    families = list(dict.fromkeys(k[len(FAMILY_PREFIX):] for r in records for k in r if k.startswith(FAMILY_PREFIX)))
    if not families:
        return None
    body = []
    for rows in blocks(records, block):
        means = [block_mean(rows, FAMILY_PREFIX + f) for f in families]
        body.append([span(rows)] + ["-" if m is None else f"{m:.2f}" for m in means])
    return markdown_table(["iterations"] + families, body)


def summary_markdown(records: list[dict], block: int) -> str:
    """Both tables, each under a one-line heading."""
    parts = [f"Meta-training diagnostics, means over blocks of {block} iterations:", "", diagnostics_markdown(records, block)]
    families = families_markdown(records, block)
    if families is not None:
        parts += ["", "Post-adaptation success per meta-training family:", "", families]
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> None:
    try:
        config = tyro.cli(SummaryConfig, args=argv, prog=PROG, description=__doc__.split("\n\n")[0])
        records = read_records(config.run_dir)
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    print(summary_markdown(records, config.block))


if __name__ == "__main__":
    main()
