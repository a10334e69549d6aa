"""benchmarks/step_trace.py: the per-env-step summary of a profiler trace, and its options."""

from __future__ import annotations

import json

import pytest

from scripts import load_script


@pytest.fixture(scope="module")
def script():
    return load_script("benchmarks/step_trace.py")


def test_the_summary_counts_kernels_per_step_and_merges_overlapping_streams(script):
    """Two steps traced in 1 000 us: on the GPU an XLA fusion (twice), a Warp kernel overlapping it on
    another stream and a copy; the busy time counts the overlap once, the idle share is the rest of the
    wall-clock, and the kernels are ranked by time with their origin. Host events are listed apart."""
    gpu, host = 1, 2
    events = [
        {"ph": "M", "name": "process_name", "pid": gpu, "args": {"name": "/device:GPU:0"}},
        {"ph": "M", "name": "process_name", "pid": host, "args": {"name": "/host:CPU"}},
        {"ph": "X", "pid": gpu, "tid": 1, "name": "loop_add_fusion", "ts": 0, "dur": 80},
        {"ph": "X", "pid": gpu, "tid": 2, "name": "_solve_ab12_cuda_kernel_forward", "ts": 50, "dur": 200},
        {"ph": "X", "pid": gpu, "tid": 1, "name": "loop_add_fusion", "ts": 500, "dur": 80},
        {"ph": "X", "pid": gpu, "tid": 1, "name": "MemcpyD2H", "ts": 700, "dur": 10},
        {"ph": "X", "pid": host, "tid": 9, "name": "ThunkExecutor::Execute", "ts": 0, "dur": 900},
        {"ph": "i", "pid": gpu, "name": "an instant event, not a kernel", "ts": 5},
    ]
    summary = script.summarize(events, steps=2, wall_s=1e-3, top=2)
    (device,) = summary["devices"].values()
    assert device["kernels_per_step"] == 2.0
    assert device["kernel_us_per_step"] == pytest.approx(185.0)  # (80 + 200 + 80 + 10) / 2
    assert device["busy_us_per_step"] == pytest.approx(170.0)  # [0, 250) + [500, 580) + [700, 710): 340 / 2
    assert device["idle_share"] == pytest.approx(1 - 340 / 1000)
    assert device["by_origin"] == {"copy": {"kernels_per_step": 0.5, "us_per_step": 5.0},
                                   "warp": {"kernels_per_step": 0.5, "us_per_step": 100.0},
                                   "xla": {"kernels_per_step": 1.0, "us_per_step": 80.0}}
    assert [(k["name"], k["origin"], k["per_step"], k["mean_us"]) for k in device["top_kernels"]] == [
        ("_solve_ab12_cuda_kernel_forward", "warp", 0.5, 200.0), ("loop_add_fusion", "xla", 1.0, 80.0)]
    assert summary["host_top"] == [{"name": "ThunkExecutor::Execute", "count": 1, "us_per_step": 450.0}]
    assert summary["wall_us_per_step"] == pytest.approx(500.0)
    json.dumps(summary)  # what --out writes


@pytest.mark.parametrize("argv, message", [
    (["--steps", "0"], "--steps must be >= 1; got 0"),
    (["--tasks", "nope-v3"], "--tasks: "),
    (["--tasks", "push-v3", "--mixed-step", "union"], "--mixed-step union steps a mix of families; --tasks push-v3 is one"),
])
def test_bad_options_are_refused_naming_the_value(script, argv, message):
    with pytest.raises(SystemExit, match=message):
        script.parse_args(argv)


@pytest.mark.slow
def test_a_traced_cpu_run_lists_the_hosts_events(script, tmp_path):
    """End to end on the CPU (no device records there): the untraced and traced per-step times, the
    host's busiest events, the summary in --out and the trace kept in --trace-dir."""
    out = tmp_path / "trace.json"
    script.main(["--tasks", "reach-v3", "--batch", "2", "--steps", "2", "--impl", "jax", "--top", "5",
                 "--trace-dir", str(tmp_path / "trace"), "--out", str(out)])
    result = json.loads(out.read_text())
    assert result["untraced_ms_per_step"] > 0 and result["wall_us_per_step"] > 0 and len(result["host_top"]) == 5
    assert list((tmp_path / "trace").glob("plugins/profile/*/perfetto_trace.json.gz"))
