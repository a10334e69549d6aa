"""benchmarks/expert_rate.py and envs.experts: Meta-World's scripted expert in a scene of ours."""

from __future__ import annotations

import json

import pytest

from envs import experts
from tests.scripts import load_script


@pytest.fixture(scope="module")
def expert_rate():
    return load_script("benchmarks/expert_rate.py")


def test_bad_arguments_are_refused_naming_the_value(expert_rate, capsys):
    with pytest.raises(SystemExit):
        expert_rate.main(["--family", "reach-v3", "--variants", "0"])
    assert "--variants must be >= 1; got 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        expert_rate.main(["--family", "battery-removal-v0"])  # examples/battery_removal.py: no Meta-World expert
    assert "invalid choice: 'battery-removal-v0'" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"'battery-removal-v0' has no Meta-World scripted policy; families with one: reach-v3"):
        experts.expert_success(None, "battery-removal-v0", 2)


def test_the_reach_expert_succeeds_in_its_scene_and_the_result_is_written(expert_rate, tmp_path):
    out = tmp_path / "reach.json"
    result = expert_rate.main(["--family", "reach-v3", "--variants", "3", "--out", str(out)])
    assert result["success_rate"] == 1.0 and result["failed_variants"] == []
    assert json.loads(out.read_text())["wilson_95"] == pytest.approx(result["wilson_95"])
    assert 0.0 < result["wilson_95"][0] < 1.0 == result["wilson_95"][1]
