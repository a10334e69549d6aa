"""Markdown tables and PNG figures of an evaluation, built only from its `eval.json` dict (and the run's
metrics.jsonl for the learning curves), so every printed or plotted number is one of eval.json's.

- `table2_markdown`: the paper's Table II layout: rows "PPO <s> steps" for each reported PPO step
  count and "MAML-PPO <K> steps", columns the meta-test families (push, sweep-into, handle-pull,
  drawer-close first, in the paper's order), cells success % with the 95 % interval.
- `steps_markdown`: MAML-PPO's success and return per family at every reported adaptation step.
- `adaptation_figure` (paper Fig. 3): return and success vs adaptation step per family, MAML-PPO vs
  PPO from scratch, with 95 % interval bands.
- `learning_curve_figure` (paper Fig. 4): meta-training post-adaptation return / success from
  metrics.jsonl and the PPO baseline's training curve vs env steps, log x axis, moving average of 10.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjx_maml.outputs import atomic_path, atomic_write_text, read_jsonl  # noqa: E402
from mjx_maml.stats import moving_average  # noqa: E402

PAPER_COLUMNS = ("push-v3", "sweep-into-v3", "handle-pull-v3", "drawer-close-v3")
SMOOTHING_WINDOW = 10


def table_columns(families: list[str]) -> list[str]:
    """The paper's four evaluation tasks first (in its Table II order), then any others in run order."""
    return [f for f in PAPER_COLUMNS if f in families] + [f for f in families if f not in PAPER_COLUMNS]


def percent_cell(estimate: dict) -> str:
    """'mean [lo, hi]' in percent with one decimal; an undefined interval prints as 'n/a'."""
    if estimate["lo"] is None:
        return f"{100 * estimate['mean']:.1f} [n/a]"
    return f"{100 * estimate['mean']:.1f} [{100 * estimate['lo']:.1f}, {100 * estimate['hi']:.1f}]"


def value_cell(estimate: dict) -> str:
    if estimate["lo"] is None:
        return f"{estimate['mean']:.1f} [n/a]"
    return f"{estimate['mean']:.1f} [{estimate['lo']:.1f}, {estimate['hi']:.1f}]"


def at_step(section: dict, key: str, family: str, step: int) -> dict:
    """The estimate of `key` ("success" / "return") of `family` after `step` updates in a section."""
    return section[key][family][section["steps"].index(step)]


def table2_sections(result: dict) -> list[tuple[str, str, int]]:
    """[(row label, eval.json section, step)] of Table II's rows, in order: PPO's reported steps (if
    evaluated; of a baseline stopped at its time budget, those it has reached, from "ppo_progress"), then
    the meta-learner after its last adaptation step."""
    section = "ppo" if "ppo" in result else "ppo_progress"
    reported = result.get(section, {}).get("report_steps", [])  # a stopped evaluation's before 2026-12-25: none
    rows = [(f"PPO {s} steps", section, s) for s in reported]
    k = result["maml"]["steps"][-1]
    return rows + [(f"MAML-PPO {k} steps", "maml", k)]


def table2_rows(result: dict) -> list[tuple[str, dict[str, dict]]]:
    """[(row label, {family: success estimate})] in Table II order."""
    columns = table_columns(result["families"])
    return [(label, {f: at_step(result[section], "success", f, step) for f in columns})
            for label, section, step in table2_sections(result)]


def table2_markdown(result: dict) -> str:
    columns = table_columns(result["families"])
    lines = [
        "| Method | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for label, cells in table2_rows(result):
        lines.append(f"| {label} | " + " | ".join(percent_cell(cells[f]) for f in columns) + " |")
    return "\n".join(lines) + "\n"


def steps_markdown(result: dict) -> str:
    maml = result["maml"]
    families = result["families"] + ["all"]
    lines = ["| Family | " + " | ".join(f"k={k}" for k in maml["steps"]) + " |", "|---|" + "---|" * len(maml["steps"])]
    for key, cell in (("success", percent_cell), ("return", value_cell)):
        for f in families:
            lines.append(f"| {f} {key} | " + " | ".join(cell(e) for e in maml[key][f]) + " |")
    return "\n".join(lines) + "\n"


def report_markdown(result: dict) -> str:
    intervals = result["intervals"]
    partial = "" if result.get("complete", True) else "**Partial results: the PPO baseline has not finished.**\n\n"
    if "ppo_progress" in result and "training" in result["ppo_progress"]:
        progress, columns = result["ppo_progress"], table_columns(result["families"])
        last = {f: progress["training"]["by_family"][f]["success"][-1] for f in columns}
        partial += (f"It stopped at update {progress['updates_done']} of {progress['updates']} (`--resume` continues it); "
                    f"its rollouts' success at update {progress['updates_done']}: "
                    + ", ".join(f"{f} {100 * v:.1f} %" for f, v in last.items()) + ".\n\n")
    return (
        f"# Evaluation of {result['run']['dir']} (iteration {result['run']['iteration']}, "
        f"task set {result['run']['task_set']}, protocol {result['protocol']})\n\n" + partial +
        f"Success % with 95 % intervals ({intervals['success']}); returns with {intervals['return']}.\n\n"
        "## Table II\n\n" + table2_markdown(result) + "\n## MAML-PPO per adaptation step\n\n" + steps_markdown(result)
    )


def _band(ax, x, estimates, label, scale=1.0):
    mean = np.array([e["mean"] for e in estimates]) * scale
    ax.plot(x, mean, marker="o", label=label)
    lo = np.array([np.nan if e["lo"] is None else e["lo"] for e in estimates]) * scale
    hi = np.array([np.nan if e["hi"] is None else e["hi"] for e in estimates]) * scale
    ax.fill_between(x, lo, hi, alpha=0.2)


def adaptation_figure(result: dict) -> plt.Figure:
    """Fig. 3: rows return / success %, one column per family; MAML-PPO (first line) and PPO per axes."""
    columns = table_columns(result["families"])
    fig, axes = plt.subplots(2, len(columns), figsize=(4 * len(columns), 6), squeeze=False)
    maml, ppo = result["maml"], result.get("ppo")
    for j, family in enumerate(columns):
        for i, (key, scale, ylabel) in enumerate((("return", 1.0, "return"), ("success", 100.0, "success %"))):
            ax = axes[i, j]
            _band(ax, maml["steps"], maml[key][family], "MAML-PPO", scale)
            if ppo is not None:
                steps = [s for s in ppo["steps"] if s <= maml["steps"][-1]]
                _band(ax, steps, [at_step(ppo, key, family, s) for s in steps], "PPO from scratch", scale)
            ax.set_xlabel("adaptation / update steps")
            ax.set_ylabel(ylabel)
            ax.set_title(family)
            ax.legend()
    fig.tight_layout()
    return fig


def read_metrics(path: Path) -> list[dict]:
    """The records of a run's metrics.jsonl; [] where the run dir has none (e.g. checkpoints copied alone)."""
    path = Path(path)
    return read_jsonl(path) if path.is_file() else []


def learning_curve_figure(result: dict, metrics: list[dict]) -> plt.Figure:
    """Fig. 4: return and success % vs env steps (log x), moving average of SMOOTHING_WINDOW points.

    Lines per axes, in order: MAML-PPO meta-training post-adaptation (all meta-training tasks' env
    steps), if `metrics` has records, then PPO from scratch on the meta-test variants (env steps per
    variant), if evaluated.
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), squeeze=False)
    steps = np.array([m["env_steps"] for m in metrics], np.float64)
    for ax, (key, scale, ylabel) in zip(axes[0], (("return", 1.0, "return"), ("success", 100.0, "success %"))):
        if metrics:
            ax.plot(steps, moving_average(np.array([m[f"post_{key}"] for m in metrics]) * scale, SMOOTHING_WINDOW),
                    label="MAML-PPO (meta-training, post-adaptation)")
        if "ppo" in result:
            curve = result["ppo"]["training"]
            ax.plot(np.array(curve["env_steps"], np.float64),
                    moving_average(np.array(curve[key]) * scale, SMOOTHING_WINDOW), label="PPO from scratch (per variant)")
        ax.set_xscale("log")
        ax.set_xlabel("env steps")
        ax.set_ylabel(f"{ylabel} (moving average of {SMOOTHING_WINDOW})")
        ax.legend()
    fig.tight_layout()
    return fig


def write_report(result: dict, metrics_path: Path, out_dir: Path, figures: bool = True) -> list[Path]:
    """Writes table.md and, if `figures`, adaptation.png (Fig. 3) and learning_curves.png (Fig. 4) into
    out_dir, each atomically (`mjx_maml.outputs.atomic_path`); returns their paths. Fig. 4 is left out
    when it would have no line: no metrics.jsonl at `metrics_path` and no PPO baseline."""
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "table.md", report_markdown(result))
    if not figures:
        return [out_dir / "table.md"]
    metrics = read_metrics(metrics_path)
    drawn = [(out_dir / "adaptation.png", adaptation_figure(result))]
    if metrics or "ppo" in result:
        drawn.append((out_dir / "learning_curves.png", learning_curve_figure(result, metrics)))
    for path, fig in drawn:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100)
        plt.close(fig)
    return [out_dir / "table.md", *(path for path, _ in drawn)]
