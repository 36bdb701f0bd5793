"""The landing benchmark writes its four outputs and is reproducible."""

import json

import pytest

from chute_env.eval.benchmark import Suite, load_suite, run_suite
from chute_env.params import ConfigError


def _suite():
    return Suite.model_validate({"levels": ["landing_calm", "landing"],
                                 "controllers": [{"name": "none"}, {"name": "heuristic"}],
                                 "drops": 4, "seed": 7, "batch_size": 3})


def test_outputs_and_reproducibility(tmp_path):
    a = run_suite(_suite(), tmp_path / "a", quiet=True)
    b = run_suite(_suite(), tmp_path / "b", quiet=True)
    for name in ("results.json", "results.csv", "results.md", "landing.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0
    rows = json.loads((tmp_path / "a" / "results.json").read_text())["results"]
    assert len(rows) == 4
    keys = {"scenario", "controller", "mean_miss_m", "median_miss_m", "cep50_m", "cep90_m", "within_50m",
            "within_100m", "touchdown_vertical_mps", "touchdown_horizontal_mps", "actuations_per_drop", "wall_s"}
    assert keys <= set(rows[0])
    for ra, rb in zip(a["results"], b["results"], strict=True):
        assert {k: v for k, v in ra.items() if k != "wall_s"} == {k: v for k, v in rb.items() if k != "wall_s"}
    r = rows[0]
    assert r["cep50_m"] <= r["cep90_m"] and 0 <= r["within_50m"] <= r["within_100m"] <= 1
    assert (tmp_path / "a" / "results.md").read_text().startswith("| scenario |")


def test_bad_suite_names_the_field(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("drops: 0\n")
    with pytest.raises(ConfigError, match="drops"):
        load_suite(p)
    p.write_text("controlers: []\n")
    with pytest.raises(ConfigError, match="controlers"):
        load_suite(p)
